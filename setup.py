"""Build hook: the wheel carries the project's data, scenes/ and reference_shaders/ (top-level
folders of the checkout, where the project's design names them), as grader/_data/, so that an
installed grader stands alone; grader/settings.py reads them from there, or from the checkout
when there is no such copy (an editable install, or PYTHONPATH=checkout). It also compiles the
feedback's catalogues (grader/locale/<lang>/LC_MESSAGES/grader.po) into the .mo files gettext
reads; a checkout compiles them in memory instead (grader/i18n.py). Everything else is in
pyproject.toml."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the package's own catalogue compiler (stdlib and Babel only)
from grader.i18n import compile_po  # noqa: E402

DATA = ("scenes", "reference_shaders")
TARGET = Path("grader") / "_data"
LOCALE = Path("grader") / "locale"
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
        for po in sorted((HERE / LOCALE).glob("*/LC_MESSAGES/*.po")):
            mo = Path(self.build_lib) / po.relative_to(HERE).with_suffix(".mo")
            mo.parent.mkdir(parents=True, exist_ok=True)
            mo.write_bytes(compile_po(po))

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = list(super().get_outputs(include_bytecode))
        if not getattr(self, "editable_mode", False):
            build = Path(self.build_lib)
            outputs += [str(p) for p in sorted((build / TARGET).rglob("*")) if p.is_file()]
            outputs += [str(p) for p in sorted((build / LOCALE).glob("*/LC_MESSAGES/*.mo"))]
        return outputs


setup(cmdclass={"build_py": BuildPyWithData})
