"""The package stays readable as it grows: modules a reader takes in at once, functions and
classes that do one thing; one module talks to OpenGL; the installed package reads nothing of
the checkout's tests or examples."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGE = ROOT / "grader"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80
MAX_CLASS_LINES = 300
MODULES = sorted(PACKAGE.rglob("*.py"))


def _span(node: ast.AST) -> int:
    return node.end_lineno - node.lineno + 1  # type: ignore[attr-defined]


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_modules_functions_and_classes_stay_small(path: Path):
    text = path.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= MAX_MODULE_LINES
    tree = ast.parse(text)
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            assert _span(node) <= MAX_FUNCTION_LINES, f"{node.name} is {_span(node)} lines"
        elif isinstance(node, ast.ClassDef):
            assert _span(node) <= MAX_CLASS_LINES, f"{node.name} is {_span(node)} lines"


def test_only_the_engine_imports_moderngl():
    importers = {
        path.relative_to(PACKAGE).as_posix()
        for path in MODULES
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if (isinstance(node, ast.Import) and any(a.name.startswith("moderngl") for a in node.names))
        or (isinstance(node, ast.ImportFrom) and (node.module or "").startswith("moderngl"))
    }
    assert importers == {"engine/gl.py"}


def test_the_package_reads_nothing_of_tests_or_examples():
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
                folder = node.right.value if isinstance(node.right, ast.Constant) else None
                assert folder not in ("tests", "examples"), f"{path.name} reads the checkout's {folder}/"
