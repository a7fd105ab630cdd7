"""Shared fixtures: one EGL context (one Grader) for the whole session, as moderngl's own tests
do, and the corpus of student-like shaders in scenes/corpus/."""

from __future__ import annotations

import io
import threading
import tomllib
import zipfile
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
import pytest

from grader import Grader, Report, Settings, Widget, decode_source, parse_widget
from grader.engine.scene import OBJECTS, Scene
from grader.grading.exercises import Exercise, load_exercises
from grader.grading.job import GradeJob
from grader.grading.mistakes import load_mistakes
from grader.grading.reference import ReferenceSide
from grader.report.records import CheckResult, CompileResult, ExerciseResult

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


@contextmanager
def refusing_gl() -> Iterator[None]:
    """Within it, asking for an OpenGL context fails: what the EGL-free tests run under."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a test meant to run without EGL asked for an OpenGL context")

    from grader.engine.gl import GLContext

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(GLContext, "__init__", refuse)
        patch.setattr(moderngl, "create_standalone_context", refuse)
        yield


@pytest.fixture(scope="module")
def no_gl() -> Iterator[None]:
    """A module of EGL-free tests uses it (`pytestmark = pytest.mark.usefixtures("no_gl")`)."""
    with refusing_gl():
        yield


def assert_no_gl() -> None:
    """The guard holds: neither moderngl nor the grader can make a context here."""
    from grader.engine.gl import GLContext

    with pytest.raises(AssertionError, match="OpenGL context"):
        GLContext()
    with pytest.raises(AssertionError, match="OpenGL context"):
        moderngl.create_standalone_context()


@pytest.fixture(scope="session")
def scene() -> Scene:
    """The lab's scene, as the default settings load it (no GL needed)."""
    return Scene.load(Settings().scenes_dir)


@pytest.fixture(scope="session")
def exercises() -> dict[int, Exercise]:
    settings = Settings()
    return load_exercises(settings.scenes_dir, settings.reference_dir)


@pytest.fixture(scope="session")
def ex2(exercises: dict[int, Exercise]) -> Exercise:
    return exercises[2]


def warm_reference(settings: Settings, scene: Scene, engine: Any, exercise: Exercise) -> ReferenceSide:
    """A reference side on `engine` with `exercise`'s outputs and lighting computed up front (as a
    worker's warm-up does), rather than in whichever test comes first."""
    mistakes = load_mistakes(settings.scenes_dir, settings.reference_dir)
    side = ReferenceSide(settings, scene, mistakes, lambda: engine)
    for state in side.states(exercise, Widget(), settings.seed):
        for obj in OBJECTS:
            side.outputs(exercise.reference_source, state, obj)
            side.lighting(state, obj)
    return side


class FakePool:
    """A worker pool for the service's tests: answers every job with full marks (and a picture
    per exercise when asked), after `gate` opens; keeps the jobs it was given."""

    def __init__(self, settings: Settings | None = None) -> None:
        self.settings = settings or Settings()
        self.jobs: list[GradeJob] = []
        self.gate = threading.Event()
        self.gate.set()
        self._threads = ThreadPoolExecutor(4)

    def submit(self, job: GradeJob) -> Future[Any]:
        self.jobs.append(job)
        return self._threads.submit(self._answer, job)

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        return future.result()

    def _answer(self, job: GradeJob) -> Report:
        self.gate.wait(30)
        numbers = job.exercises or (1, 2, 3, 4, 5, 6)
        images = {f"ex{n}_{k}": np.full((4, 4, 3), 200, np.uint8) for n in numbers for k in ("student",)}
        return Report(
            score=10.0 * len(numbers),
            max_score=10.0 * len(numbers),
            status="graded",
            compile=CompileResult(ok=True),
            exercises=[
                ExerciseResult(
                    n, f"Exercise {n}", 10.0, 10.0, [CheckResult("c", "A check", 10, 10, True, "")]
                )
                for n in numbers
            ],
            images=images if job.images else {},
        )
