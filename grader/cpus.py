"""The CPUs this process may use: the CPUs it may run on (its affinity), capped by the CPU quota of
its cgroup, so that a 2-CPU pod on a 64-core node starts 2 grading workers, not 64.

The quota is read along the process's cgroup path up to the mount's root (the tightest level
wins): cgroup v2's `cpu.max` ("max 100000": none, "200000 100000": 2 CPUs) and cgroup v1's
`cpu.cfs_quota_us` over `cpu.cfs_period_us` (a quota of -1: none). A fractional quota is rounded
up (1.5 CPUs: 2 workers), and the answer is at least 1.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Iterator
from pathlib import Path

CGROUP_ROOT = Path("/sys/fs/cgroup")
"""Where the cgroup file systems are mounted."""
MEMBERSHIP = Path("/proc/self/cgroup")
"""The process's cgroups: `ID:CONTROLLERS:PATH` a line; ID 0 with no controllers is cgroup v2."""


def available_cpus(
    root: Path = CGROUP_ROOT, *, membership: Path = MEMBERSHIP, affinity: int | None = None
) -> int:
    """The CPUs this process may use: `affinity` (by default `len(os.sched_getaffinity(0))`),
    capped by the cgroup quota found under `root` for the cgroups listed in `membership`."""
    cpus = _affinity() if affinity is None else affinity
    quota = cgroup_quota(root, membership=membership)
    if quota is not None:
        cpus = min(cpus, math.ceil(quota))
    return max(1, cpus)


@functools.cache
def process_cpus() -> int:
    """`available_cpus()` of this process, read once."""
    return available_cpus()


def cgroup_quota(root: Path = CGROUP_ROOT, *, membership: Path = MEMBERSHIP) -> float | None:
    """The tightest CPU quota, in CPUs, of the process's cgroups (v2 and v1); None without one."""
    quotas = [_quota(folder, version) for folder, version in _cpu_folders(root, membership)]
    return min((q for q in quotas if q is not None), default=None)


def _affinity() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def _memberships(membership: Path) -> list[tuple[str, str]]:
    """(controllers, path) of each of the process's cgroups; the root of each when unreadable."""
    try:
        lines = membership.read_text(encoding="ascii", errors="replace").splitlines()
    except OSError:
        return [("", "/"), ("cpu", "/")]
    found = []
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) == 3:
            found.append((parts[1], parts[2]))
    return found


def _cpu_folders(root: Path, membership: Path) -> Iterator[tuple[Path, int]]:
    """The cgroup folders whose CPU quota applies to the process, from its own up to the mount's
    root, each with its cgroup version."""
    for controllers, path in _memberships(membership):
        names = controllers.split(",")
        if controllers == "":
            mount, version = root, 2
        elif "cpu" in names:
            mount = next((m for m in (root / controllers, root / "cpu") if m.is_dir()), root / "cpu")
            version = 1
        else:
            continue
        own = mount / path.strip("/")
        # In a container the mount is often the container's own cgroup, and the path (the host's
        # view) is not under it: the mount's root is then the process's cgroup.
        folder = own if path.strip("/") and own.is_dir() else mount
        while True:
            yield folder, version
            if folder == mount or mount not in folder.parents:
                break
            folder = folder.parent


def _quota(folder: Path, version: int) -> float | None:
    """The CPU quota set on one cgroup folder, in CPUs; None when unlimited or unreadable."""
    try:
        if version == 2:
            quota, _, period = (folder / "cpu.max").read_text(encoding="ascii").strip().partition(" ")
        else:
            quota = (folder / "cpu.cfs_quota_us").read_text(encoding="ascii").strip()
            period = (folder / "cpu.cfs_period_us").read_text(encoding="ascii").strip()
        if quota == "max":
            return None
        shares, per = int(quota), int(period or "100000")
    except (OSError, ValueError):
        return None
    if shares <= 0 or per <= 0:  # v1's -1: no quota
        return None
    return shares / per
