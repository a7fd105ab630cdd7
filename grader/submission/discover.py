"""A submission as the command line and the autograders see it: one shader file, or a folder (a
student's repository, Gradescope's /autograder/submission) holding `exN.vert` files or the course
skeleton's `shaders/basicLlumShader.vert`, and perhaps a `widget.json`.

    submission = find_submission(Path("student-repo"), exercises=grader.exercises)
    with WorkerPool(settings, jobs=1, warm=False) as pool:
        result = grade_submission(submission, pool)
    print(result.to_text())

Finding files is kept apart from grading so that both can be tested on their own.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grader.errors import InvalidSubmission, InvalidWidget, UnknownExercise, UsageError
from grader.grading.exercises import load_exercises, select
from grader.grading.pool import GradeJob, WorkerPool
from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_ERROR,
    STATUS_GRADED,
    CompileResult,
    ExerciseResult,
    Report,
    to_text,
)
from grader.settings import Settings
from grader.submission.source import Source, decode_source
from grader.submission.widget import Widget, load_widget_text

SKELETON_SHADER = Path("shaders") / "basicLlumShader.vert"
"""Where the course's skeleton keeps the vertex shader the student edits."""
WIDGET_FILE = "widget.json"
_EXERCISE_FILE = re.compile(r"^ex(\d+)\.vert$", re.IGNORECASE)
# Folders a repository keeps that never hold the student's shaders.
_SKIPPED_DIRS = {"node_modules", "__pycache__", "build", "venv"}


@dataclass(frozen=True)
class ShaderFile:
    """One shader of a submission and the exercises it is graded on (empty: all)."""

    path: Path
    name: str
    """As reports show it: the path relative to the submission's folder."""
    exercises: tuple[int, ...] = ()


@dataclass(frozen=True)
class Submission:
    root: Path
    shaders: tuple[ShaderFile, ...]
    widget: Path | None = None
    """The widget.json found in the folder, if any."""
    is_folder: bool = False


def _walk(root: Path) -> Iterator[Path]:
    """Files under `root`, shallowest first, skipping hidden folders (.git, .venv) and build
    folders; sorted so that the same folder always gives the same submission."""
    level = [root]
    while level:
        folders: list[Path] = []
        for folder in level:
            try:
                entries = sorted(folder.iterdir())
            except OSError:
                continue
            for entry in entries:
                if entry.is_dir() and not entry.is_symlink():
                    if not entry.name.startswith(".") and entry.name not in _SKIPPED_DIRS:
                        folders.append(entry)
                elif entry.is_file():
                    yield entry
        level = folders


def _shallowest(found: list[Path], root: Path, what: str) -> Path | None:
    """The one shallowest of `found`; two at the same depth are ambiguous."""
    if not found:
        return None
    depth = min(len(p.relative_to(root).parts) for p in found)
    top = [p for p in found if len(p.relative_to(root).parts) == depth]
    if len(top) > 1:
        names = " and ".join(str(p.relative_to(root)) for p in top[:2])
        raise InvalidSubmission(f"{root} has two {what}: {names}; keep one")
    return top[0]


def find_submission(path: Path, exercises: Collection[int], chosen: Sequence[int] = ()) -> Submission:
    """The shaders to grade at `path`. A file is graded on `chosen` (all exercises when empty).
    In a folder, each `exN.vert` is graded on exercise N, and the skeleton's
    `shaders/basicLlumShader.vert` (or else the folder's one other .vert, as `grader batch` takes)
    on the exercises no `exN.vert` covers; `chosen`, when given, limits the exercises. Raises a
    UsageError saying what is missing."""
    if path.is_file():
        return Submission(path.parent, (ShaderFile(path, path.name, tuple(chosen)),))
    if not path.is_dir():
        raise InvalidSubmission(f"cannot read {path}: No such file or folder")
    files = list(_walk(path))
    widget = _shallowest([f for f in files if f.name == WIDGET_FILE], path, WIDGET_FILE)
    by_exercise: dict[int, list[Path]] = {}
    for f in files:
        match = _EXERCISE_FILE.match(f.name)
        if match and int(match[1]) in exercises:
            by_exercise.setdefault(int(match[1]), []).append(f)
    skeletons = [f for f in files if f.relative_to(path).parts[-2:] == SKELETON_SHADER.parts]
    skeleton = _shallowest(skeletons, path, SKELETON_SHADER.as_posix())
    if skeleton is None:  # as `grader batch` does: the folder's one other shader
        lone = [
            f for f in files if f.parent == path and f.suffix == ".vert" and not _EXERCISE_FILE.match(f.name)
        ]
        skeleton = lone[0] if len(lone) == 1 else None
    wanted = list(dict.fromkeys(chosen)) or sorted(exercises)
    shaders = []
    for number in wanted:
        if number in by_exercise:
            found = _shallowest(by_exercise[number], path, f"ex{number}.vert files")
            assert found is not None
            shaders.append(ShaderFile(found, found.relative_to(path).as_posix(), (number,)))
    rest = tuple(n for n in wanted if n not in by_exercise)
    if skeleton is not None and rest:
        shaders.append(ShaderFile(skeleton, skeleton.relative_to(path).as_posix(), rest))
    elif rest and chosen:
        raise UnknownExercise(f"{path} has no ex{rest[0]}.vert and no {SKELETON_SHADER.as_posix()}")
    if not shaders:
        raise InvalidSubmission(
            f"{path} has no shader to grade: name the shaders ex1.vert ... ex6.vert, or keep the "
            f"skeleton's {SKELETON_SHADER.as_posix()}"
        )
    return Submission(path, tuple(shaders), widget, is_folder=True)


def load_widget_file(path: Path) -> Widget:
    """The widget values in a JSON file; raises InvalidWidget naming the file."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidWidget(f"cannot read the widget file {path}: {exc}") from None
    try:
        return load_widget_text(text)
    except UsageError as exc:
        raise InvalidWidget(f"{path}: {exc}") from None


@dataclass
class GradedShader:
    name: str
    report: Report


@dataclass
class SubmissionReport:
    """The reports of a submission's shaders, with their total."""

    shaders: list[GradedShader]
    widget: str | None = None
    """The widget file the values came from, as shown to the student."""
    seconds: float = 0.0
    """Wall-clock time of the whole grading."""
    is_folder: bool = False
    images: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    """Every shader's pictures; a name two shaders share is prefixed with the shader's stem."""

    @classmethod
    def of(cls, report: Report, name: str = "") -> SubmissionReport:
        return cls([GradedShader(name, report)], images=dict(report.images))

    @property
    def score(self) -> float:
        return round(sum(s.report.score for s in self.shaders), 2)

    @property
    def max_score(self) -> float:
        return sum(s.report.max_score for s in self.shaders)

    @property
    def status(self) -> str:
        """graded when every shader was graded; otherwise the first other status."""
        return next(
            (s.report.status for s in self.shaders if s.report.status != STATUS_GRADED), STATUS_GRADED
        )

    @property
    def gradable(self) -> bool:
        """False only where the grader itself failed (a worker died), never for the student's faults."""
        return all(s.report.status != STATUS_ERROR for s in self.shaders)

    def to_dict(self, *, timing: bool = True) -> dict[str, Any]:
        if not self.is_folder and len(self.shaders) == 1:
            return self.shaders[0].report.to_dict(timing=timing)
        return {
            "score": self.score,
            "max_score": self.max_score,
            "status": self.status,
            "widget": self.widget,
            "shaders": [{"file": s.name, **s.report.to_dict(timing=timing)} for s in self.shaders],
        }

    def to_json(self, *, timing: bool = True, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(timing=timing), indent=indent)

    def to_text(self) -> str:
        parts = [to_text(s.report, name=s.name) for s in self.shaders]
        if self.is_folder or len(self.shaders) > 1:
            widget = f"widget values from {self.widget}" if self.widget else "no widget.json"
            parts.append(
                f"Total: {_points(self.score)} / {_points(self.max_score)} points "
                f"({len(self.shaders)} shader{'s' if len(self.shaders) != 1 else ''}, {widget})"
            )
        return "\n\n".join(parts)


def _points(x: float) -> str:
    return f"{x:g}"


def _unreadable_report(message: str, exercises: Sequence[ExerciseResult]) -> Report:
    """A shader of a folder that is no shader text (empty, binary, too big): a result that says
    why, so that the folder's other shaders are still graded."""
    return Report(
        score=0.0,
        max_score=sum(e.max_score for e in exercises),
        status=STATUS_COMPILE_ERROR,
        compile=CompileResult(ok=False, log=message, explanation=message),
        exercises=list(exercises),
    )


def grade_submission(
    submission: Submission,
    pool: WorkerPool,
    *,
    widget: Widget | None = None,
    seed: int | None = None,
    images: bool = False,
) -> SubmissionReport:
    """Grades every shader of `submission` in `pool`. `widget` overrides the folder's
    widget.json. A single file that is no shader text raises InvalidSubmission (the caller's
    mistake); in a folder it becomes that shader's result."""
    started = time.perf_counter()
    widget_name = None
    if widget is None and submission.widget is not None:
        widget = load_widget_file(submission.widget)
        widget_name = submission.widget.relative_to(submission.root).as_posix()
    elif widget is not None:
        widget_name = "--widget"
    values = (widget or Widget()).to_json()
    settings = pool.settings
    jobs: list[GradeJob | Report] = []
    for shader in submission.shaders:
        try:
            data = shader.path.read_bytes()
        except OSError as exc:
            raise InvalidSubmission(f"cannot read {shader.path}: {exc.strerror or exc}") from None
        try:
            source: Source = decode_source(data, shader.name, settings.max_source_bytes)
        except InvalidSubmission as exc:
            if not submission.is_folder:
                raise
            jobs.append(_unreadable_report(str(exc), _zero_results(settings, shader.exercises, str(exc))))
            continue
        jobs.append(
            GradeJob(source=source, exercises=shader.exercises, widget=values, seed=seed, images=images)
        )
    futures = [pool.submit(job) if isinstance(job, GradeJob) else None for job in jobs]
    graded = []
    for shader, job, future in zip(submission.shaders, jobs, futures, strict=True):
        report = job if isinstance(job, Report) else pool.result(job, future)
        graded.append(GradedShader(shader.name, report))
    result = SubmissionReport(
        graded, widget_name, time.perf_counter() - started, is_folder=submission.is_folder
    )
    result.images = _merge_images(graded)
    return result


def _zero_results(settings: Settings, exercises: tuple[int, ...], message: str) -> list[ExerciseResult]:
    chosen = select(load_exercises(settings.scenes_dir, settings.reference_dir), list(exercises) or None)
    return [e.ungraded(message, STATUS_COMPILE_ERROR) for e in chosen]


def _merge_images(graded: list[GradedShader]) -> dict[str, np.ndarray]:
    counts: dict[str, int] = {}
    for shader in graded:
        for name in shader.report.images:
            counts[name] = counts.get(name, 0) + 1
    merged = {}
    for shader in graded:
        stem = Path(shader.name).stem
        for name, pixels in shader.report.images.items():
            merged[name if counts[name] == 1 else f"{stem}_{name}"] = pixels
    return merged
