"""The CPUs the service starts workers for: the process's affinity capped by its cgroup's CPU
quota (v2's cpu.max, v1's cfs quota), read from fake cgroup trees."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from grader.cpus import available_cpus, cgroup_quota, process_cpus
from grader.service import ServiceSettings
from grader.service import settings as service_settings


def tree(root: Path, files: dict[str, str], membership: str) -> Path:
    """A fake /sys/fs/cgroup under root, and a fake /proc/self/cgroup (returned)."""
    for name, text in files.items():
        path = root / "sys" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    (root / "sys").mkdir(parents=True, exist_ok=True)
    listing = root / "self_cgroup"
    listing.write_text(membership)
    return listing


def cpus(tmp_path: Path, files: dict[str, str], membership: str = "0::/\n", affinity: int = 64) -> int:
    listing = tree(tmp_path, files, membership)
    return available_cpus(tmp_path / "sys", membership=listing, affinity=affinity)


@pytest.mark.parametrize(
    ("cpu_max", "expected"),
    [
        ("max 100000\n", 64),
        ("200000 100000\n", 2),
        ("150000 100000\n", 2),  # 1.5 CPUs: rounded up
        ("50000 100000\n", 1),  # half a CPU: at least one worker
        ("400000 50000\n", 8),
        ("100000000 100000\n", 64),  # a quota above the affinity: the affinity
        ("garbage\n", 64),
        ("", 64),
    ],
)
def test_cgroup_v2_cpu_max_caps_the_affinity(tmp_path, cpu_max, expected):
    assert cpus(tmp_path, {"cpu.max": cpu_max}) == expected


def test_no_cgroup_files_leave_the_affinity(tmp_path):
    assert cpus(tmp_path, {}, affinity=3) == 3
    assert cpus(tmp_path / "other", {}, membership="", affinity=5) == 5


def test_cgroup_v2_nested_path_takes_the_tightest_level(tmp_path):
    files = {
        "kubepods.slice/cpu.max": "400000 100000",
        "kubepods.slice/pod1/cpu.max": "max 100000",
        "kubepods.slice/pod1/grader/cpu.max": "300000 100000",
    }
    assert cpus(tmp_path, files, membership="0::/kubepods.slice/pod1/grader\n") == 3
    files["kubepods.slice/cpu.max"] = "100000 100000"
    assert cpus(tmp_path / "b", files, membership="0::/kubepods.slice/pod1/grader\n") == 1


def test_a_container_whose_cgroup_is_the_mount_root(tmp_path):
    # With a private cgroup namespace /proc/self/cgroup says "/", or names a path (the host's view)
    # that is not under the mount: the mount's own cpu.max is the container's.
    assert cpus(tmp_path, {"cpu.max": "200000 100000"}, membership="0::/\n") == 2
    files = {"cpu.max": "200000 100000"}
    assert cpus(tmp_path / "b", files, membership="0::/docker/0123abcd\n") == 2


@pytest.mark.parametrize("mount", ["cpu", "cpu,cpuacct"])
def test_cgroup_v1_cfs_quota(tmp_path, mount):
    files = {f"{mount}/cpu.cfs_quota_us": "250000\n", f"{mount}/cpu.cfs_period_us": "100000\n"}
    membership = f"5:memory:/x\n3:{mount}:/\n0::/\n"
    assert cpus(tmp_path, files, membership=membership) == 3


def test_cgroup_v1_minus_one_is_no_quota_and_nested_levels_count(tmp_path):
    files = {
        "cpu/cpu.cfs_quota_us": "-1",
        "cpu/cpu.cfs_period_us": "100000",
        "cpu/docker/abc/cpu.cfs_quota_us": "-1",
        "cpu/docker/abc/cpu.cfs_period_us": "100000",
    }
    assert cpus(tmp_path, files, membership="4:cpu:/docker/abc\n") == 64
    files["cpu/docker/cpu.cfs_quota_us"] = "100000"
    files["cpu/docker/cpu.cfs_period_us"] = "50000"
    assert cpus(tmp_path / "b", files, membership="4:cpu:/docker/abc\n") == 2


def test_both_versions_the_tighter_wins(tmp_path):
    files = {
        "cpu.max": "600000 100000",
        "cpu/cpu.cfs_quota_us": "200000",
        "cpu/cpu.cfs_period_us": "100000",
    }
    listing = tree(tmp_path, files, "1:cpu:/\n0::/\n")
    assert cgroup_quota(tmp_path / "sys", membership=listing) == 2.0
    assert available_cpus(tmp_path / "sys", membership=listing, affinity=4) == 2


def test_an_unreadable_membership_looks_at_the_roots(tmp_path):
    files = {"cpu.max": "300000 100000"}
    tree(tmp_path, files, "")
    missing = tmp_path / "no-such-file"
    assert available_cpus(tmp_path / "sys", membership=missing, affinity=8) == 3


def test_this_machine_is_counted_by_its_affinity_and_quota():
    count = available_cpus()
    assert 1 <= count <= len(os.sched_getaffinity(0))
    assert process_cpus() == count


def test_worker_count_is_the_available_cpus_unless_set(monkeypatch):
    monkeypatch.setattr(service_settings, "process_cpus", lambda: 2)
    assert ServiceSettings().worker_count == 2
    assert ServiceSettings(workers=0).worker_count == 2
    assert ServiceSettings(workers=5).worker_count == 5
