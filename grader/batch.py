"""Grading a class: a folder (or a zip) with one folder per student -> grading jobs -> one row
per student, written as CSV or JSON. Used by `grader batch` and by the service's POST /batch.

The class layout, per student folder:

- `exN.vert` is graded for exercise N;
- one other `*.vert` (a lone shader) is graded for every exercise no `exN.vert` covers (all six
  when there is none);
- `widget.json` holds the values the student set in MyGLWidget, for all their files.

A student whose files are broken (empty, binary, too large, a bad widget.json, no shader) gets a
row that says why; the rest of the class is graded all the same.
"""

from __future__ import annotations

import csv
import io
import json
import re
import stat
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any, Protocol

from grader.errors import InvalidClass, InvalidSubmission, InvalidWidget
from grader.grading.exercises import load_exercises
from grader.grading.pool import GradeJob
from grader.report.records import STATUS_GRADED, Report
from grader.settings import Settings
from grader.submission.source import Source, decode_source
from grader.submission.widget import load_widget_text

WIDGET_FILE = "widget.json"
MAX_WIDGET_BYTES = 64 * 1024
STATUS_INVALID = "invalid"
"""A student's row when none of their files could be graded."""
# The worst status among a student's files is the row's status.
_STATUS_ORDER = ("graded", "compile_error", "timeout", "error", STATUS_INVALID)
_EXERCISE_FILE = re.compile(r"^ex(\d+)\.vert$", re.IGNORECASE)


class Pool(Protocol):
    """What grading a class needs of a worker pool: a WorkerPool, or a fake in tests."""

    settings: Settings

    def submit(self, job: GradeJob) -> Future[Any]: ...

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        """The job's report, a timeout or a crashed worker included; never raises."""
        ...


@dataclass(frozen=True, kw_only=True)
class ZipLimits:
    """What a class zip may hold: it is read in memory, entry by entry, never extracted."""

    max_bytes: int = 32 * 1024 * 1024
    max_entries: int = 5000
    max_students: int = 1000
    max_total_bytes: int = 64 * 1024 * 1024
    """Uncompressed bytes read from the zip, summed over the entries read (a zip bomb stops here)."""


@dataclass(frozen=True)
class ShaderFile:
    """One of a student's shaders and the exercises it is graded for."""

    name: str
    exercises: tuple[int, ...]
    text: str


@dataclass(frozen=True)
class StudentWork:
    """What one student handed in, checked and ready to grade."""

    student: str
    files: tuple[ShaderFile, ...] = ()
    widget: dict[str, Any] = field(default_factory=dict)
    problems: tuple[str, ...] = ()
    """Why some or all of the student's files cannot be graded, in words for the teacher."""

    def jobs(self, seed: int | None = None) -> list[GradeJob]:
        return [GradeJob(Source(f.text, f.name), f.exercises, dict(self.widget), seed) for f in self.files]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StudentWork:
        return cls(
            student=data["student"],
            files=tuple(ShaderFile(f["name"], tuple(f["exercises"]), f["text"]) for f in data["files"]),
            widget=dict(data["widget"]),
            problems=tuple(data["problems"]),
        )


@dataclass
class StudentResult:
    """One row of the class's results."""

    student: str
    scores: dict[int, float | None]
    """Score per exercise; None where the student handed in nothing gradable for it."""
    total: float
    max_score: float
    status: str
    message: str
    files: list[dict[str, Any]] = field(default_factory=list)
    """Per graded file: its name, exercises, and the report (Report.to_dict without timing)."""

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["scores"] = {str(k): v for k, v in self.scores.items()}
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StudentResult:
        values = dict(data)
        values["scores"] = {int(k): v for k, v in data["scores"].items()}
        return cls(**values)


# ---- reading a class ---------------------------------------------------------------------------


def plan_student(
    student: str, files: Mapping[str, bytes], exercises: Sequence[int], max_source_bytes: int
) -> StudentWork:
    """The gradable work in one student's files (name -> content, already bounded in size)."""
    problems: list[str] = []
    widget: dict[str, Any] = {}
    if WIDGET_FILE in files:
        try:
            text = files[WIDGET_FILE].decode("utf-8-sig")
            widget = load_widget_text(text).to_json()
        except UnicodeDecodeError:
            problems.append(f"{WIDGET_FILE} is not UTF-8 text; graded without widget values")
        except InvalidWidget as exc:
            problems.append(f"{WIDGET_FILE}: {exc}; graded without widget values")
    shaders = sorted(name for name in files if name.lower().endswith(".vert"))
    numbered: dict[int, str] = {}
    lone: list[str] = []
    for name in shaders:
        match = _EXERCISE_FILE.match(name)
        if match is None:
            lone.append(name)
        elif int(match.group(1)) not in exercises:
            known = ", ".join(str(n) for n in exercises)
            problems.append(f"{name}: there is no exercise {int(match.group(1))} (the exercises are {known})")
        else:
            numbered[int(match.group(1))] = name
    plan: list[tuple[str, tuple[int, ...]]] = [(name, (n,)) for n, name in sorted(numbered.items())]
    rest = tuple(n for n in exercises if n not in numbered)
    if len(lone) == 1 and rest:
        plan.append((lone[0], rest))
    elif len(lone) == 1:
        problems.append(f"{lone[0]} not graded: the exN.vert files cover every exercise")
    elif len(lone) > 1:
        problems.append(
            f"cannot tell which shader to grade among {', '.join(lone)}: name them ex1.vert ... "
            "ex6.vert, or hand in one .vert for all exercises"
        )
    if not shaders:
        problems.append("no .vert file")
    graded: list[ShaderFile] = []
    for name, numbers in plan:
        data = files[name]
        if len(data) > max_source_bytes:
            problems.append(f"{name} is larger than the limit of {max_source_bytes} bytes")
            continue
        try:
            source = decode_source(data, name, max_source_bytes)
        except InvalidSubmission as exc:
            problems.append(str(exc))
            continue
        graded.append(ShaderFile(name, numbers, source.text))
    return StudentWork(student, tuple(graded), widget, tuple(problems))


def known_exercises(settings: Settings) -> list[int]:
    return sorted(load_exercises(settings.scenes_dir, settings.reference_dir))


def _wanted(name: str) -> bool:
    return name.lower().endswith(".vert") or name == WIDGET_FILE


def discover_class(folder: Path, settings: Settings) -> list[StudentWork]:
    """The students of a class folder, in name order; raises InvalidClass when there are none."""
    if not folder.is_dir():
        raise InvalidClass(f"{folder} is not a folder")
    exercises = known_exercises(settings)
    students = []
    for student in sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith(".")):
        files: dict[str, bytes] = {}
        for path in sorted(student.iterdir()):
            if not path.is_file() or not _wanted(path.name):
                continue
            limit = MAX_WIDGET_BYTES if path.name == WIDGET_FILE else settings.max_source_bytes
            with path.open("rb") as handle:
                files[path.name] = handle.read(limit + 1)
        students.append(plan_student(student.name, files, exercises, settings.max_source_bytes))
    if not students:
        raise InvalidClass(f"{folder} has no student folders (one folder per student, with .vert files)")
    return students


def _zip_parts(info: zipfile.ZipInfo) -> tuple[str, ...] | None:
    """The path of a zip entry as safe parts, or None for an entry to skip (a folder, a link,
    metadata). Raises InvalidClass for a name that tries to leave the folder."""
    name = info.filename.replace("\\", "/")
    if info.is_dir():
        return None
    mode = info.external_attr >> 16
    if stat.S_ISLNK(mode):
        return None
    path = PurePosixPath(name)
    if path.is_absolute() or re.match(r"^[A-Za-z]:", name) or ".." in path.parts:
        raise InvalidClass(f"the zip holds an unsafe path ({info.filename!r}); zip the class folder as it is")
    parts = tuple(p for p in path.parts if p not in ("", "."))
    if not parts or any(p.startswith(".") or p == "__MACOSX" for p in parts):
        return None
    return parts


def read_class_zip(data: bytes, settings: Settings, limits: ZipLimits | None = None) -> list[StudentWork]:
    """The students of a class zip (the layout of `grader batch`, optionally inside one top
    folder). Nothing is written to disk; each entry read is bounded, so a zip bomb cannot
    inflate past the limits."""
    limits = limits or ZipLimits()
    if len(data) > limits.max_bytes:
        raise InvalidClass(f"the zip is {len(data)} bytes; the limit is {limits.max_bytes} bytes")
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, ValueError):
        raise InvalidClass("the upload is not a zip file") from None
    with archive:
        entries = archive.infolist()
        if len(entries) > limits.max_entries:
            raise InvalidClass(f"the zip holds {len(entries)} entries; the limit is {limits.max_entries}")
        paths = [(info, parts) for info in entries if (parts := _zip_parts(info)) is not None]
        wanted = [parts for _, parts in paths if _wanted(parts[-1])]
        if len({parts[0] for parts in wanted}) == 1 and all(len(parts) > 2 for parts in wanted):
            paths = [(info, parts[1:]) for info, parts in paths]  # a zip of the class folder itself
        budget = limits.max_total_bytes
        classes: dict[str, dict[str, bytes]] = {}
        for info, parts in paths:
            if len(parts) != 2:
                continue  # loose files at the top, or deeper folders: not the class layout
            student, name = parts
            if not _wanted(name):
                classes.setdefault(student, {})
                continue
            if info.flag_bits & 0x1:
                raise InvalidClass(f"{info.filename} is encrypted; zip the class without a password")
            limit = MAX_WIDGET_BYTES if name == WIDGET_FILE else settings.max_source_bytes
            try:
                with archive.open(info) as handle:
                    content = handle.read(limit + 1)
            except (zipfile.BadZipFile, OSError, NotImplementedError, RuntimeError) as exc:
                raise InvalidClass(f"cannot read {info.filename} from the zip: {exc}") from None
            budget -= len(content)
            if budget < 0:
                raise InvalidClass(f"the zip unpacks to more than {limits.max_total_bytes} bytes")
            classes.setdefault(student, {})[name] = content
    if not classes:
        raise InvalidClass("the zip has no student folders (one folder per student, with .vert files)")
    if len(classes) > limits.max_students:
        raise InvalidClass(f"the zip holds {len(classes)} students; the limit is {limits.max_students}")
    exercises = known_exercises(settings)
    return [
        plan_student(student, files, exercises, settings.max_source_bytes)
        for student, files in sorted(classes.items())
    ]


# ---- grading -----------------------------------------------------------------------------------


def student_result(work: StudentWork, reports: Sequence[Report], exercises: Sequence[int]) -> StudentResult:
    """The row of one student from the reports of their files, in the order of work.files."""
    scores: dict[int, float | None] = dict.fromkeys(exercises)
    files = []
    statuses = []
    notes = list(work.problems)
    max_score = 0.0
    for shader, report in zip(work.files, reports, strict=True):
        for result in report.exercises:
            scores[result.exercise] = result.score
        max_score += report.max_score
        statuses.append(report.status)
        if report.status != STATUS_GRADED:
            notes.append(f"{shader.name}: {_status_words(report)}")
        files.append(
            {"file": shader.name, "exercises": list(shader.exercises), "report": report.to_dict(timing=False)}
        )
    status = max(statuses, key=_STATUS_ORDER.index) if statuses else STATUS_INVALID
    total = round(sum(s for s in scores.values() if s is not None), 2)
    return StudentResult(work.student, scores, total, max_score, status, "; ".join(notes), files)


def _status_words(report: Report) -> str:
    if report.status == "compile_error":
        first = report.compile.errors[0] if report.compile.errors else None
        where = f" (line {first['line']}: {first['message']})" if first and first.get("line") else ""
        return f"does not compile{where}"
    if report.findings:
        return report.findings[-1].message
    return report.status


def grade_class(
    students: Sequence[StudentWork],
    pool: Pool,
    *,
    seed: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[StudentResult]:
    """Grades every student's files in the pool; `progress(n)` is called as n more files finish."""
    exercises = known_exercises(pool.settings)
    # Copies happen in a class: a byte-identical shader with the same widget values is graded
    # once, whichever worker would have had it.
    submitted: dict[Future[Any], tuple[GradeJob, list[tuple[int, int]]]] = {}
    by_content: dict[tuple[Any, ...], Future[Any]] = {}
    for i, work in enumerate(students):
        for j, job in enumerate(work.jobs(seed)):
            key = (
                job.source.text,
                job.exercises,
                json.dumps(job.widget, sort_keys=True),
                job.seed,
                job.images,
            )
            if key not in by_content:
                by_content[key] = pool.submit(job)
                submitted[by_content[key]] = (job, [])
            submitted[by_content[key]][1].append((i, j))
    reports: list[list[Report | None]] = [[None] * len(w.files) for w in students]
    pending = set(submitted)
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for future in done:
            job, places = submitted[future]
            report = pool.result(job, future)
            for i, j in places:
                reports[i][j] = report
            if progress is not None:
                progress(len(places))
    return [
        student_result(work, [r for r in got if r is not None], exercises)
        for work, got in zip(students, reports, strict=True)
    ]


# ---- writing results ---------------------------------------------------------------------------


def csv_columns(exercises: Iterable[int]) -> list[str]:
    return ["student", *(f"ex{n}" for n in exercises), "total", "status", "message"]


def results_csv(results: Sequence[StudentResult], exercises: Sequence[int]) -> str:
    """One row per student: a score per exercise (empty where nothing was handed in), the
    total, and the status with the reason when something could not be graded."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(csv_columns(exercises))
    for row in results:
        scores = ["" if row.scores.get(n) is None else _number(row.scores[n]) for n in exercises]
        writer.writerow([row.student, *scores, _number(row.total), row.status, row.message])
    return out.getvalue()


def results_json(results: Sequence[StudentResult]) -> str:
    return json.dumps([r.to_dict() for r in results], indent=2)


def _number(x: float | None) -> str:
    return "" if x is None else f"{x:g}"
