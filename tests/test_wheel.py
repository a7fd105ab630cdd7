"""The installed package stands alone: a wheel built from the project, installed into a fresh
virtual environment outside the checkout, carries its data (scenes/ with the selftest's goldens
and the bench's corpus, reference_shaders/, the service's templates) and passes `grader selftest`
from there, reading nothing of the checkout."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow

# Local state a checkout may hold that is no part of the project's source (top level only).
_LOCAL = {".git", ".venv", ".cache", ".ci", "build", "dist", "data", "out", ".hypothesis", ".pytest_cache"}


def _ignore(folder: str, names: list[str]) -> set[str]:
    skipped = {n for n in names if n == "__pycache__" or n.endswith((".pyc", ".egg-info"))}
    if Path(folder).resolve() == ROOT:
        skipped |= _LOCAL & set(names) | {n for n in names if n.startswith(".") and n.endswith("_cache")}
    return skipped


def _run(command: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    # Nothing of the caller's environment may point the new interpreter at the checkout.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH" and not k.startswith("GRADER_")}
    env["PYTHONNOUSERSITE"] = "1"
    return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built from a copy of the checkout (so that the build leaves nothing in it)."""
    work = tmp_path_factory.mktemp("wheel")
    source = work / "source"
    shutil.copytree(ROOT, source, ignore=_ignore)
    dist = work / "dist"
    command = [sys.executable, "-m", "pip", "wheel", "-q", "--disable-pip-version-check"]
    command += ["--no-deps", "--no-build-isolation", "-w", str(dist), str(source)]
    result = _run(command, cwd=work)
    assert result.returncode == 0, result.stdout + result.stderr
    (built,) = dist.glob("*.whl")
    return built


@pytest.fixture(scope="module")
def venv(tmp_path_factory, wheel) -> Path:
    """A fresh virtual environment outside the checkout with the wheel installed; the
    dependencies come from this interpreter's site-packages through a .pth file, whose lines are
    appended to sys.path after the new environment's own site-packages (and whose folder's own
    .pth files, among them the editable install's finder, are not run)."""
    where = tmp_path_factory.mktemp("venv")
    env = where / "env"
    result = _run([sys.executable, "-m", "venv", str(env)], cwd=where)
    assert result.returncode == 0, result.stderr
    python = env / "bin" / "python"
    result = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=where)
    site_packages = Path(result.stdout.strip())
    assert site_packages.is_relative_to(env), result.stdout + result.stderr
    ours = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    (site_packages / "zz_grader_dependencies.pth").write_text("".join(f"{p}\n" for p in ours))
    command = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    result = _run([*command, "--no-deps", "--no-index", str(wheel)], cwd=where)
    assert result.returncode == 0, result.stdout + result.stderr
    return env


def test_the_wheel_carries_the_data_and_nothing_from_the_tests(wheel):
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    for folder in ("scenes", "reference_shaders"):
        files = [p for p in (ROOT / folder).rglob("*") if p.is_file() and "__pycache__" not in p.parts]
        assert files
        missing = [p for p in files if f"grader/_data/{p.relative_to(ROOT).as_posix()}" not in names]
        assert not missing, f"not in the wheel: {missing}"
    for name in (
        "grader/_data/scenes/model/figure.obj",
        "grader/_data/scenes/selftest/goldens.json",
        "grader/_data/scenes/selftest/ex6.png",
        "grader/_data/scenes/selftest/widget.json",
        "grader/_data/scenes/corpus/corpus.toml",
        "grader/_data/reference_shaders/ex6.vert",
    ):
        assert name in names
    templates = [p.name for p in (ROOT / "grader" / "service" / "templates").glob("*.html")]
    assert templates and all(f"grader/service/templates/{t}" in names for t in templates)
    # The feedback's catalogues, compiled at build time (setup.py), for gettext.
    assert {"grader/locale/ca/LC_MESSAGES/grader.mo", "grader/locale/es/LC_MESSAGES/grader.mo"} <= names
    assert not [n for n in names if n.startswith("tests/") or "/tests/" in n or "__pycache__" in n]


def test_the_installed_wheel_runs_on_its_own_data(venv, tmp_path):
    python = str(venv / "bin" / "python")
    probe = (
        "import grader, grader.settings as s, grader.selfcheck.bench as b\n"
        "print(grader.__file__); print(s.DEFAULT_SCENES); print(s.DEFAULT_REFERENCE_SHADERS)\n"
        "print(b.CORPUS); print(len(b.load_cases()))\n"
    )
    result = _run([python, "-c", probe], cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    *paths, cases = result.stdout.split()
    for path in paths:
        assert Path(path).is_relative_to(venv), f"{path} is not the wheel's copy"
        assert not Path(path).is_relative_to(ROOT)
    from grader.selfcheck.bench import load_cases

    assert int(cases) == len(load_cases()) > 0

    # In Catalan from the wheel's own compiled catalogue (no .po beside it to compile).
    shader = tmp_path / "ex2.vert"
    shader.write_bytes((ROOT / "examples" / "broken" / "ex2.vert").read_bytes())
    result = _run([python, "-m", "grader.cli", "grade", str(shader), "--lang", "ca"], cwd=tmp_path)
    assert result.returncode == 0 and result.stdout.startswith("ex2.vert: 9 / 10 punts"), result.stderr

    # The installed `grader` command, on every exercise, as the Gradescope bundle and the image run it.
    result = _run([str(venv / "bin" / "grader"), "selftest", "-q"], cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = re.search(r"selftest OK: (\d+) passed, 0 failed, .* (\d+) skipped", result.stdout)
    assert summary, result.stdout + result.stderr
    # The goldens were found and compared (none skipped), and something was checked.
    assert int(summary[1]) > 0 and int(summary[2]) == 0, result.stdout

    # The bench on the wheel's corpus, its cold and resident rows included (its own daemon).
    result = _run(
        [str(venv / "bin" / "grader"), "bench", "--quick", "--out", str(tmp_path / "bench")], cwd=tmp_path
    )
    assert result.returncode == 0, result.stdout + result.stderr
    table = (tmp_path / "bench" / "bench.md").read_text()
    assert "| resident: `grader grade ex2.vert -e 2` after `grader daemon start`" in table


def test_the_checkout_reads_its_own_folders():
    import grader.settings as settings

    assert not (ROOT / "grader" / "_data").exists()
    assert settings.DEFAULT_SCENES == ROOT / "scenes"
    assert settings.DEFAULT_REFERENCE_SHADERS == ROOT / "reference_shaders"
