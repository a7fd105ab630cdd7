"""Grading a class: a folder (or a zip) with one folder per student -> each student's work
planned by the one discovery rule (`grader.submission.discover`) -> gradings, copies graded
once -> one row per student, and with `ClassPages` the class's page and each student's.
Used by `grader batch` and by the service's batch jobs.

A student whose files are broken (empty, binary, too large, a bad widget.json, no shader) gets a
row that says why; the rest of the class is graded all the same.
"""

from __future__ import annotations

import io
import re
import stat
import time
import zipfile
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any
from urllib.parse import quote

from grader.errors import InvalidClass, UsageError, said
from grader.grading.exercises import Exercise
from grader.i18n import N_, Message, translator
from grader.report.classes import StudentResult, student_result
from grader.report.localize import localized
from grader.report.records import SubmissionReport
from grader.settings import Settings
from grader.submission.discover import EXERCISE_FOLDER, Plan, ShaderFile, plan
from grader.submission.files import SHADER_SUFFIX, HandIn, limit, wanted
from grader.submit import ClassGrading, Prepared, exercise_table, prepare_plan

if TYPE_CHECKING:  # the worker pool's module imports pebble (~6 ms), which a batch does not use
    from grader.grading.pool import Runner


@dataclass(frozen=True, kw_only=True)
class ZipLimits:
    """What a class zip may hold: it is read in memory, entry by entry, never extracted."""

    max_bytes: int = 32 * 1024 * 1024
    max_entries: int = 5000
    max_students: int = 1000
    max_total_bytes: int = 64 * 1024 * 1024
    """Uncompressed bytes read from the zip, summed over the entries read (a zip bomb stops here)."""


@dataclass(frozen=True)
class StudentWork:
    """One student's planned work, as a batch job stores it."""

    student: str
    plan: Plan = field(default_factory=lambda: Plan(()))

    @property
    def files(self) -> tuple[ShaderFile, ...]:
        return self.plan.shaders

    @property
    def problems(self) -> tuple[str, ...]:
        return self.plan.problems

    @property
    def sources(self) -> list[tuple[str, str]]:
        """The texts of the shaders that could be read, by file name."""
        return [(f.name, f.text) for f in self.plan.shaders if f.text is not None]

    def to_dict(self) -> dict[str, Any]:
        return {"student": self.student, "plan": self.plan.to_dict()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StudentWork:
        if "plan" in data:
            return cls(data["student"], Plan.from_dict(data["plan"]))
        # Stored by an earlier version: readable files only, the rest said in the problems.
        shaders = tuple(ShaderFile(f["name"], tuple(f["exercises"]), f["text"]) for f in data["files"])
        return cls(data["student"], Plan(shaders, dict(data["widget"]), None, tuple(data["problems"])))


def plan_student(
    student: str,
    files: Mapping[str, bytes],
    exercises: Sequence[int],
    max_source_bytes: int,
    problems: Sequence[str] = (),
) -> StudentWork:
    """One student's files (path inside their folder -> content, bounded in size), planned; with
    `problems` found before (a zip they handed in that cannot be read) said in their row."""
    planned = plan(HandIn(files, student), exercises, (), max_source_bytes)
    return StudentWork(student, replace(planned, problems=(*problems, *planned.problems)))


MOODLE_FLAT = re.compile(r"^(?P<student>.+?_\d+)_(?:assignsubmission|onlinetext)_[a-z]+_(?P<file>.+)$")
"""Moodle's "download all submissions" without folders: Ana Garcia_123456_assignsubmission_file_ex1.vert."""
STRAY = N_(
    "{name} sits at the top of the class, outside any student's folder, so it was not graded: "
    "give each student a folder of their own ({example})"
)


def _top_level(name: str) -> tuple[str, str] | None:
    """A file at the top of a class as (student, its path in their folder) where Moodle's flat
    download names it so; None for any other."""
    found = MOODLE_FLAT.match(name)
    return (found["student"], found["file"]) if found else None


def _stray(name: str) -> StudentWork | None:
    """The row of a shader (or zip) at the top of a class that is nobody's: never dropped unsaid."""
    if not name.lower().endswith((SHADER_SUFFIX, ".zip")):
        return None  # a README, the teacher's own notes
    example = f"{PurePosixPath(name).stem}/{name}"
    return StudentWork(name, Plan((), problems=(Message(STRAY, name=name, example=example),)))


def _with_zips(
    files: dict[str, bytes], zips: Mapping[str, bytes], settings: Settings, limits: ZipLimits
) -> list[str]:
    """Adds to a student's files those of each zip they handed in (a platform keeps uploads as
    they came), under the zip's name; returns what could not be read, in words."""
    problems = []
    for relative, data in zips.items():
        try:
            inner = read_work_zip(data, settings, limits, relative).files
        except InvalidClass as exc:
            problems.append(Message("{file}: {problem}", file=relative, problem=said(exc)))
            continue
        files.update({f"{relative[: -len('.zip')]}/{path}": content for path, content in inner.items()})
    return problems


def discover_class(folder: Path, settings: Settings) -> list[StudentWork]:
    """The students of a class folder, in name order; raises InvalidClass when there are none."""
    if not folder.is_dir():
        raise InvalidClass(f"{folder} is not a folder")
    exercises = sorted(exercise_table(settings))
    limits = ZipLimits()
    found: dict[str, dict[str, bytes]] = {}
    zips: dict[str, dict[str, bytes]] = {}
    strays = []
    for entry in sorted(p for p in folder.iterdir() if not p.name.startswith(".") and not p.is_symlink()):
        if entry.is_dir():
            found.setdefault(entry.name, {}).update(HandIn.from_path(entry, settings.max_source_bytes).files)
            zips.setdefault(entry.name, {}).update(_zips_in(entry, limits))
        elif (place := _top_level(entry.name)) is not None:
            student, relative = place
            target = zips if relative.lower().endswith(".zip") else found
            target.setdefault(student, {})[relative] = _read_zip(entry, limits)
            found.setdefault(student, {})
        elif (row := _stray(entry.name)) is not None:
            strays.append(row)
    students = []
    for student, files in sorted(found.items()):
        problems = _with_zips(files, zips.get(student, {}), settings, limits)
        students.append(plan_student(student, files, exercises, settings.max_source_bytes, problems))
    if not students:
        raise InvalidClass(f"{folder} has no student folders (one folder per student, with .vert files)")
    return students + strays


def _zips_in(folder: Path, limits: ZipLimits) -> dict[str, bytes]:
    """The zips in a student's folder (outside hidden folders), by their path in it."""
    found = {}
    for path in sorted(folder.rglob("*.zip")):
        relative = path.relative_to(folder)
        if path.is_file() and not path.is_symlink() and not any(p.startswith(".") for p in relative.parts):
            found[relative.as_posix()] = _read_zip(path, limits)
    return found


def _read_zip(path: Path, limits: ZipLimits) -> bytes:
    """A file of the class folder, no more than a zip may be (the rest is refused as too big)."""
    with path.open("rb") as handle:
        return handle.read(limits.max_bytes + 1)


def read_class_zip(data: bytes, settings: Settings, limits: ZipLimits | None = None) -> list[StudentWork]:
    """The students of a class zip (one folder per student, optionally inside one top folder).
    Nothing is written to disk; each entry read is bounded, so a zip bomb cannot inflate past
    the limits."""
    limits = limits or ZipLimits()
    archive = _open_zip(data, limits)
    with archive:
        classes, zips, strays = _zip_students(archive, settings, limits)
    if not classes:
        raise InvalidClass("the zip has no student folders (one folder per student, with .vert files)")
    if len(classes) + len(strays) > limits.max_students:
        raise InvalidClass(f"the zip holds {len(classes)} students; the limit is {limits.max_students}")
    exercises = sorted(exercise_table(settings))
    students = []
    for student, files in sorted(classes.items()):
        problems = _with_zips(files, zips.get(student, {}), settings, limits)
        students.append(plan_student(student, files, exercises, settings.max_source_bytes, problems))
    return students + strays


def _open_zip(data: bytes, limits: ZipLimits) -> zipfile.ZipFile:
    """The upload as a zip, read in memory; InvalidClass past the limits or for no zip."""
    if len(data) > limits.max_bytes:
        raise InvalidClass(f"the zip is {len(data)} bytes; the limit is {limits.max_bytes} bytes")
    try:
        return zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, ValueError):
        raise InvalidClass("the upload is not a zip file") from None


def _entries(archive: zipfile.ZipFile, limits: ZipLimits) -> list[zipfile.ZipInfo]:
    """The zip's entries; InvalidClass for more than the limit."""
    entries = archive.infolist()
    if len(entries) > limits.max_entries:
        raise InvalidClass(f"the zip holds {len(entries)} entries; the limit is {limits.max_entries}")
    return entries


def _zip_students(
    archive: zipfile.ZipFile, settings: Settings, limits: ZipLimits
) -> tuple[dict[str, dict[str, bytes]], dict[str, dict[str, bytes]], list[StudentWork]]:
    """Each student's files, the zips they handed in, and the rows of files that are nobody's."""
    entries = _entries(archive, limits)
    paths = [(info, parts) for info in entries if (parts := _zip_parts(info)) is not None]
    if _is_class_folder([parts for _, parts in paths]):
        paths = [(info, parts[1:]) for info, parts in paths]
    budget = limits.max_total_bytes
    classes: dict[str, dict[str, bytes]] = {}
    zips: dict[str, dict[str, bytes]] = {}
    strays = []
    for info, parts in paths:
        if len(parts) < 2 and (place := _top_level(parts[0])) is None:
            if (row := _stray(parts[0])) is not None:
                strays.append(row)
            continue
        student, relative = place if len(parts) < 2 else (parts[0], "/".join(parts[1:]))
        files = classes.setdefault(student, {})
        is_zip = relative.lower().endswith(".zip")
        if not (is_zip or wanted(relative)):
            continue
        content = _read_entry(archive, info, relative, settings, limits.max_bytes if is_zip else None)
        budget -= len(content)
        if budget < 0:
            raise InvalidClass(f"the zip unpacks to more than {limits.max_total_bytes} bytes")
        (zips.setdefault(student, {}) if is_zip else files)[relative] = content
    return classes, zips, strays


def _read_entry(
    archive: zipfile.ZipFile,
    info: zipfile.ZipInfo,
    relative: str,
    settings: Settings,
    size: int | None = None,
) -> bytes:
    """One entry's bytes, read no further than `size` or discovery's limit for that file (and one
    more)."""
    if info.flag_bits & 0x1:
        raise InvalidClass(f"{info.filename} is encrypted; zip it without a password")
    try:
        with archive.open(info) as handle:
            return handle.read((size or limit(relative, settings.max_source_bytes)) + 1)
    except (zipfile.BadZipFile, OSError, NotImplementedError, RuntimeError) as exc:
        raise InvalidClass(f"cannot read {info.filename} from the zip: {exc}") from None


def read_work_zip(data: bytes, settings: Settings, limits: ZipLimits | None = None, name: str = "") -> HandIn:
    """One student's work as a zip (a Qt project, their exercise folders): the files discovery
    reads, each bounded, nothing written to disk."""
    limits = limits or ZipLimits()
    archive = _open_zip(data, limits)
    files: dict[str, bytes] = {}
    budget = limits.max_total_bytes
    with archive:
        for info in _entries(archive, limits):
            parts = _zip_parts(info)
            relative = "/".join(parts) if parts else ""
            if not parts or not wanted(relative):
                continue
            files[relative] = _read_entry(archive, info, relative, settings)
            budget -= len(files[relative])
            if budget < 0:
                raise InvalidClass(f"the zip unpacks to more than {limits.max_total_bytes} bytes")
    return HandIn(files, name)


def _is_class_folder(paths: list[tuple[str, ...]]) -> bool:
    """Whether the zip holds the class folder itself: every shader (or, with none, every file)
    is below one top folder, none sits directly in it, and what is below it is not a part of one
    student's work (a folder named for exercises, the skeleton's shaders/)."""
    basis = [parts for parts in paths if wanted("/".join(parts))] or paths
    if len({parts[0] for parts in basis}) != 1 or not all(len(parts) > 2 for parts in basis):
        return False
    return not any(parts[1] == "shaders" or EXERCISE_FOLDER.match(parts[1]) for parts in basis)


def _zip_parts(info: zipfile.ZipInfo) -> tuple[str, ...] | None:
    """The path of a zip entry as safe parts, or None for an entry to skip (a folder, a link,
    metadata). Raises InvalidClass for a name that tries to leave the folder."""
    name = info.filename.replace("\\", "/")
    if info.is_dir():
        return None
    if stat.S_ISLNK(info.external_attr >> 16):
        return None
    path = PurePosixPath(name)
    if path.is_absolute() or re.match(r"^[A-Za-z]:", name) or ".." in path.parts:
        raise InvalidClass(f"the zip holds an unsafe path ({info.filename!r}); zip the class folder as it is")
    parts = tuple(p for p in path.parts if p not in ("", "."))
    if not parts or any(p.startswith(".") or p == "__MACOSX" for p in parts):
        return None
    return parts


def grade_class(
    students: Sequence[StudentWork],
    runner: Runner,
    *,
    seed: int | None = None,
    progress: Callable[[int], None] | None = None,
    pages: ClassPages | None = None,
) -> list[StudentResult]:
    """Grades every student's files in the runner, copies once; `progress(n)` is called as n
    more files finish. With `pages`, each student's page is written, with pictures, as soon as
    they are graded."""
    table = exercise_table(runner.settings)
    results: list[StudentResult | None] = [None] * len(students)
    grading = ClassGrading(runner)
    prepared = [prepare_work(work, table, seed, images=pages is not None) for work in students]
    waiting = Counter(job.key for p in prepared for job in p.jobs if job is not None)
    for i, (work, ready) in enumerate(zip(students, prepared, strict=True)):
        paging = None if pages is None else (pages, ready, waiting)
        grading.add(ready, _store(results, i, work.student, sorted(table), paging))
    while grading.pending:
        delivered = grading.wait()
        if progress is not None:
            progress(delivered)
    return [r for r in results if r is not None]


def prepare_work(
    work: StudentWork, table: dict[int, Exercise], seed: int | None, *, images: bool = False
) -> Prepared:
    """A student's gradings, as the submission path prepares them."""
    return prepare_plan(work.plan, table, seed=seed, images=images)


def _store(
    results: list[StudentResult | None],
    index: int,
    student: str,
    exercises: list[int],
    paging: tuple[ClassPages, Prepared, Counter[Any]] | None,
) -> Callable[[SubmissionReport], None]:
    def done(report: SubmissionReport) -> None:
        results[index] = row = student_result(student, report, exercises)
        if paging is not None:
            pages, prepared, waiting = paging
            pages.student(index, row, report)
            # A class's reports are kept until it is done (copies are graded once): the pictures
            # (~3.5 MB a student) go once no other student waits for the same grading.
            for shader, job in zip(report.shaders, prepared.jobs, strict=True):
                if job is not None:
                    waiting[job.key] -= 1
                    if not waiting[job.key]:
                        shader.report.images.clear()

    return done


class ClassPages:
    """The teacher's pages of a class, as files: the class's page at `path` (`class.html`) and
    each student's page, with their pictures, in the folder beside it (`class-students/`).
    Links between them are relative, so the two travel together; each page stands alone.
    (The pages' modules are imported here, not at the top: Jinja costs ~30 ms at every start.)"""

    def __init__(
        self,
        path: Path,
        class_folder: Path,
        students: Sequence[StudentWork],
        settings: Settings,
        *,
        lang: str = "en",
    ) -> None:
        """Raises UsageError where the pages cannot go (before anything is graded). The pages
        are in `lang`."""
        from grader.report.classview import copies

        self.path = path
        self.folder = path.with_name(f"{path.stem}-students")
        if not path.parent.is_dir():
            raise UsageError(f"cannot write the report: {path.parent} is not a folder")
        if class_folder.resolve() in (self.folder.resolve(), *self.folder.resolve().parents):
            raise UsageError("write the report outside the class folder, where it would be read as a student")
        self.folder.mkdir(exist_ok=True)
        self.students = list(students)
        self.titles = {n: e.title for n, e in exercise_table(settings).items()}
        self.heading = Message("Class report: {name}", name=class_folder.resolve().name)
        self.lang = lang
        self.seed = settings.seed
        self._groups = copies([s.student for s in students], {s.student: s.sources for s in students})
        width = max(3, len(str(len(students))))
        self._files = [f"{i + 1:0{width}d}-{_file_safe(s.student)}.html" for i, s in enumerate(students)]
        self._pictures: dict[bytes, str] = {}
        for old in self.folder.glob("*.html"):  # an earlier run's pages of students gone since
            if re.fullmatch(r"\d{3,}-[A-Za-z0-9_-]+\.html", old.name) and old.name not in self._files:
                old.unlink()

    def link(self, index: int) -> str:
        """Row `index`'s page, relative to the class's page."""
        return quote(f"{self.folder.name}/{self._files[index]}")

    def student(self, index: int, row: StudentResult, report: SubmissionReport) -> None:
        from grader.report.classpage import student_page
        from grader.report.images import picture_urls

        pictures = {s.name: picture_urls(s.report.images, self._pictures) for s in report.shaders}
        groups = tuple(g.name for g in self._groups if index in g.students)
        page = student_page(row, pictures, back=quote(f"../{self.path.name}"), groups=groups, lang=self.lang)
        (self.folder / self._files[index]).write_text(page, encoding="utf-8")

    def finish(self, results: Sequence[StudentResult]) -> None:
        """Writes the class's page, once every student is graded."""
        from grader.report.classpage import class_page
        from grader.report.classview import class_view

        tr = translator(self.lang)
        titles = {n: tr.text(title) for n, title in self.titles.items()}
        view = class_view(localized(list(results), tr), titles, {s.student: s.sources for s in self.students})
        facts = (
            Message(
                "Graded {time} with seed {seed}.", time=time.strftime("%Y-%m-%d %H:%M"), seed=str(self.seed)
            ),
        )
        page = class_page(view, self.link, heading=self.heading, facts=facts, lang=self.lang)
        self.path.write_text(page, encoding="utf-8")


def _file_safe(name: str) -> str:
    """A student's folder name as a file name that needs no quoting (the number makes it unique)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_")[:40] or "student"
