"""Babel extractors for the messages that are not gettext calls in Python: the exercises' TOML
(titles, summaries, the checks' titles and messages) and the class pages' Jinja templates, which
are Python strings (`grader.report.pagetemplates`). babel.cfg names them; `scripts/translations`
runs the extraction."""

from __future__ import annotations

import ast
import io
import tomllib
from collections.abc import Collection, Iterator, Mapping
from typing import IO, Any

Extracted = tuple[int, str | None, str, list[str]]
EXERCISE_TEXT = ("title", "summary")
CHECK_TEXT = ("title", "message")


def exercise_messages(data: Mapping[str, Any]) -> list[str]:
    """The text of an exercise's TOML that students read, in the file's order."""
    found = [data[key] for key in EXERCISE_TEXT if data.get(key)]
    for check in data.get("check", []):
        found += [check[key] for key in CHECK_TEXT if check.get(key)]
    return found


def extract_exercises(
    fileobj: IO[bytes], keywords: Collection[str], comment_tags: Collection[str], options: Mapping[str, Any]
) -> Iterator[Extracted]:
    """Babel's extractor of an exercise TOML file (scenes/exercises/exN.toml)."""
    text = fileobj.read().decode("utf-8")
    lines = text.splitlines()
    for message in exercise_messages(tomllib.loads(text)):
        yield _line_of(lines, message), None, message, []


def _line_of(lines: list[str], message: str) -> int:
    """The line a TOML string starts on (where a translator finds it); 1 when it is not plain."""
    start = message.split("\n", 1)[0][:40]
    return next((n for n, line in enumerate(lines, 1) if start and start in line), 1)


def extract_page_templates(
    fileobj: IO[bytes], keywords: Collection[str], comment_tags: Collection[str], options: Mapping[str, Any]
) -> Iterator[Extracted]:
    """Babel's extractor of a Python module whose string constants are Jinja templates (a constant,
    or constants and earlier ones joined by +): each is given to Jinja's own extractor, its line
    numbers counted from the assignment's."""
    from jinja2.ext import babel_extract

    known: dict[str, str] = {}
    for node in ast.parse(fileobj.read()).body:
        if not (
            isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)
        ):
            continue
        template = _joined(node.value, known)
        if template is None:
            continue
        known[node.targets[0].id] = template
        if "{{" in template:
            found = babel_extract(io.BytesIO(template.encode("utf-8")), keywords, comment_tags, options)
            for lineno, function, message, comments in found:
                yield node.lineno + lineno - 1, function, message, list(comments)


def _joined(node: ast.expr, known: Mapping[str, str]) -> str | None:
    """The text of a string constant, a module's earlier one, or their concatenation; else None."""
    if isinstance(node, ast.Constant):
        return node.value if isinstance(node.value, str) else None
    if isinstance(node, ast.Name):
        return known.get(node.id)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = _joined(node.left, known), _joined(node.right, known)
        return None if left is None or right is None else left + right
    return None
