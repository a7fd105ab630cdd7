"""Shared fixtures: one EGL context (one Grader) for the whole session, as moderngl's own tests
do, and the corpus of student-like shaders in scenes/corpus/."""

from __future__ import annotations

import io
import tomllib
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from grader import Grader, Report, Settings, Widget, decode_source, parse_widget

ROOT = Path(__file__).resolve().parent.parent
SHADERS = ROOT / "scenes" / "corpus"
REFERENCES = ROOT / "reference_shaders"
BLUE_PLASTIC = {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100}
FULL_WIDGET = {"floor_wall_material": BLUE_PLASTIC, "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}


@dataclass(frozen=True)
class CorpusEntry:
    file: str
    exercises: tuple[int, ...]
    expect: str
    mistake: str | None
    also_accept: tuple[str, ...]
    widget: dict[str, Any]
    note: str

    @property
    def path(self) -> Path:
        return SHADERS / self.file


def load_corpus() -> list[CorpusEntry]:
    data = tomllib.loads((SHADERS / "corpus.toml").read_text(encoding="utf-8"))
    return [
        CorpusEntry(
            file=e["file"],
            exercises=tuple(e["exercises"]),
            expect=e["expect"],
            mistake=e.get("mistake"),
            also_accept=tuple(e.get("also_accept", ())),
            widget=e.get("widget", {}),
            note=e.get("note", ""),
        )
        for e in data["shader"]
    ]


@pytest.fixture(scope="session")
def grader() -> Iterator[Grader]:
    with Grader(Settings(time_limit_s=6.0)) as g:
        yield g


def grade_file(
    grader: Grader,
    path: Path,
    exercises: list[int] | tuple[int, ...] | None = None,
    widget: dict[str, Any] | None = None,
) -> Report:
    source = decode_source(path.read_bytes(), path.name)
    return grader.grade(source, exercises, parse_widget(widget) if widget else Widget())


def grade_text(
    grader: Grader, text: str, exercises: list[int] | None = None, widget: dict[str, Any] | None = None
) -> Report:
    return grader.grade(
        decode_source(text.encode(), "test.vert"), exercises, parse_widget(widget) if widget else Widget()
    )


def reference(n: int) -> str:
    return (REFERENCES / f"ex{n}.vert").read_text(encoding="utf-8")


def class_zip(students: dict[str, dict[str, bytes]], root: str = "") -> bytes:
    """A zip in the class layout of `grader batch`: one folder per student, under `root`."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for student, files in students.items():
            for name, data in files.items():
                archive.writestr(f"{root}{student}/{name}", data)
    return buffer.getvalue()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-reports", action="store_true", help="Save the reports tests/test_saved_reports.py compares."
    )
