"""The README's Python example runs as written, from the checkout's root."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT


def test_the_from_python_example_runs(capsys):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("### From Python") :]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.DOTALL)[:1]
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        namespace: dict[str, object] = {}
        exec(compile(code, "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
    printed = capsys.readouterr().out
    assert printed.startswith("9.0 ") and "Exercise 2: Phong" in printed
    assert namespace["report"].status == "compile_error"  # the second, a source cut short


def _commands(heading: str) -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index(heading) :]
    block = re.findall(r"```bash\n(.*?)```", section, re.DOTALL)[0]
    return [line.split("  #")[0].strip() for line in block.splitlines() if line.strip()]


@pytest.mark.slow
@pytest.mark.parametrize("heading", ["## Grading a shader", "## Batch", "## In CI, Gradescope"])
def test_the_command_examples_run(heading, tmp_path):
    """Each command of the README's blocks, in a folder holding the files they name."""
    final = ROOT / "examples" / "final"
    for name in ("shader.vert", "ex2.vert", "ex6.vert"):
        shutil.copy(final / "shader.vert", tmp_path / name)
    shutil.copy(final / "widget.json", tmp_path / "widget.json")
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    shutil.copytree(ROOT / "examples", tmp_path / "CLASS")
    shutil.copytree(final, tmp_path / "student-repo")
    grader = str(Path(sys.executable).parent / "grader")
    for command in _commands(heading):
        if "selftest" in command:
            continue  # run by tests/test_selftest.py, at length
        line = command.replace(".venv/bin/grader", grader)
        result = subprocess.run(
            ["bash", "-c", line], cwd=tmp_path, capture_output=True, text=True, timeout=180
        )
        assert result.returncode == 0, f"{command}: {result.stderr}"
