"""Build hook: the wheel carries the project's data, scenes/ and reference_shaders/ (top-level
folders of the checkout, where the project's design names them), as grader/_data/, so that an
installed grader stands alone; grader/settings.py reads them from there, or from the checkout
when there is no such copy (an editable install, or PYTHONPATH=checkout). Everything else is in
pyproject.toml."""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
DATA = ("scenes", "reference_shaders")
TARGET = Path("grader") / "_data"
_IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")


class BuildPyWithData(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the checkout's folders themselves
        target = Path(self.build_lib) / TARGET
        shutil.rmtree(target, ignore_errors=True)  # no stale files from an earlier build
        for name in DATA:
            shutil.copytree(HERE / name, target / name, ignore=_IGNORED)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = list(super().get_outputs(include_bytecode))
        if not getattr(self, "editable_mode", False):
            target = Path(self.build_lib) / TARGET
            outputs += [str(p) for p in sorted(target.rglob("*")) if p.is_file()]
        return outputs


setup(cmdclass={"build_py": BuildPyWithData})
