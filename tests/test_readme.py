"""The README's Python example runs as written, from the checkout's root."""

from __future__ import annotations

import os
import re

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
    assert printed.startswith("2.3 ") and "Exercise 2: Phong" in printed
    assert namespace["report"].status == "compile_error"  # the second, a source cut short
