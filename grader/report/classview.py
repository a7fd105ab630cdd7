"""What a teacher asks of a class, computed from its rows (`StudentResult`): per exercise the
scores and each check's pass rate, the mistakes the diagnosis named by how many students made
them, who needs attention, and the shaders that are the same once comments and whitespace are
removed. `grader.report.classpage` draws it."""

from __future__ import annotations

import re
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from grader.i18n import N_
from grader.report.classes import StudentResult
from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_ERROR,
    STATUS_GRADED,
    STATUS_INVALID,
    STATUS_TIMEOUT,
)
from grader.report.text import compile_error

ATTENTION = {
    STATUS_COMPILE_ERROR: N_("Did not compile"),
    STATUS_TIMEOUT: N_("Ran out of time (a loop that never ends, or runs very many times)"),
    STATUS_ERROR: N_("Not graded: the grader itself failed (grade them again)"),
    STATUS_INVALID: N_("No shader to grade"),
}
"""The kinds of student who need attention, as the page heads them, in the page's order."""


@dataclass(frozen=True)
class CheckRate:
    title: str
    passed: int
    graded: int
    """Students graded on the exercise (a shader that does not compile has no check results)."""


@dataclass(frozen=True)
class ExerciseView:
    number: int
    title: str
    max_score: float
    scores: tuple[float, ...]
    """Every score the CSV holds for it: 0 for a shader that does not compile or ran out of time."""
    not_graded: int
    """Students with no score for it: nothing gradable handed in, or the grader failed."""
    checks: tuple[CheckRate, ...]

    @property
    def median(self) -> float | None:
        return statistics.median(self.scores) if self.scores else None

    @property
    def full_marks(self) -> int:
        return sum(1 for s in self.scores if s >= self.max_score - 1e-9)


@dataclass(frozen=True)
class NamedMistake:
    id: str
    title: str
    message: str
    """One student's message, as an example."""
    exercises: tuple[int, ...]
    students: tuple[int, ...]
    """Indices of the rows."""


@dataclass(frozen=True)
class Flag:
    """A student who needs attention: which file, and why in one line."""

    student: int
    file: str
    detail: str


@dataclass(frozen=True)
class CopyGroup:
    """Students whose shaders are the same once comments and whitespace are removed."""

    name: str
    members: tuple[tuple[int, str], ...]
    """(row index, file) of each copy."""
    exact: bool
    """Byte for byte the same file."""

    @property
    def students(self) -> tuple[int, ...]:
        return tuple(dict.fromkeys(i for i, _ in self.members))

    @property
    def file(self) -> str | None:
        """The file's name when every copy has the same (the skeleton's, usually)."""
        names = {file for _, file in self.members}
        return names.pop() if len(names) == 1 else None


@dataclass(frozen=True)
class ClassView:
    rows: tuple[StudentResult, ...]
    exercises: tuple[ExerciseView, ...]
    mistakes: tuple[NamedMistake, ...]
    """Most students first."""
    attention: dict[str, tuple[Flag, ...]]
    """By kind, in the order of ATTENTION; kinds nobody is in are left out."""
    copies: tuple[CopyGroup, ...]

    @property
    def median_total(self) -> float | None:
        totals = [r.total for r in self.rows if r.status != STATUS_INVALID and r.status != STATUS_ERROR]
        return statistics.median(totals) if totals else None

    @property
    def max_total(self) -> float:
        return sum(e.max_score for e in self.exercises)

    def statuses(self) -> dict[str, int]:
        """How many rows have each status, graded first."""
        counts = {STATUS_GRADED: 0, **dict.fromkeys(ATTENTION, 0)}
        for row in self.rows:
            counts[row.status] = counts.get(row.status, 0) + 1
        return counts

    def copy_group_of(self, index: int) -> list[CopyGroup]:
        return [g for g in self.copies if index in g.students]


def class_view(
    rows: Sequence[StudentResult],
    titles: Mapping[int, str],
    sources: Mapping[str, Sequence[tuple[str, str]]] | None = None,
) -> ClassView:
    """The class seen whole. `titles`: the exercises graded; `sources`: each student's shader
    texts by file name (without them, no copies are looked for)."""
    return ClassView(
        rows=tuple(rows),
        exercises=tuple(_exercise(rows, n, title) for n, title in sorted(titles.items())),
        mistakes=_mistakes(rows),
        attention=_attention(rows),
        copies=copies([r.student for r in rows], sources or {}),
    )


def _graded_exercises(row: StudentResult) -> list[dict[str, Any]]:
    return [e for f in row.files for e in f["report"]["exercises"]]


def _exercise(rows: Sequence[StudentResult], number: int, title: str) -> ExerciseView:
    scores = [s for row in rows if (s := row.scores.get(number)) is not None]
    found = [e for row in rows for e in _graded_exercises(row) if e["exercise"] == number]
    rates: dict[str, list[Any]] = {}
    for exercise in found:
        if exercise.get("status", STATUS_GRADED) != STATUS_GRADED:
            continue
        for check in exercise["checks"]:
            rate = rates.setdefault(check["name"], [check["title"], 0, 0])
            rate[1] += bool(check["passed"])
            rate[2] += 1
    max_score = max((e["max_score"] for e in found), default=10.0)
    return ExerciseView(
        number=number,
        title=title,
        max_score=max_score,
        scores=tuple(scores),
        not_graded=len(rows) - len(scores),
        checks=tuple(CheckRate(t, p, g) for t, p, g in rates.values()),
    )


def _mistakes(rows: Sequence[StudentResult]) -> tuple[NamedMistake, ...]:
    seen: dict[str, dict[str, Any]] = {}
    for index, row in enumerate(rows):
        for exercise in _graded_exercises(row):
            mistake = exercise.get("mistake")
            if not mistake:
                continue
            entry = seen.setdefault(
                mistake["id"],
                {"title": mistake["title"], "message": mistake["message"], "ex": set(), "who": {}},
            )
            entry["ex"].add(exercise["exercise"])
            entry["who"][index] = True
    named = [
        NamedMistake(key, e["title"], e["message"], tuple(sorted(e["ex"])), tuple(e["who"]))
        for key, e in seen.items()
    ]
    return tuple(sorted(named, key=lambda m: (-len(m.students), m.title)))


def _attention(rows: Sequence[StudentResult]) -> dict[str, tuple[Flag, ...]]:
    flags: dict[str, list[Flag]] = {kind: [] for kind in ATTENTION}
    for index, row in enumerate(rows):
        if row.status == STATUS_INVALID:  # no file could be graded
            flags[STATUS_INVALID].append(Flag(index, "", row.message or N_("nothing handed in")))
        for graded in row.files:
            report = graded["report"]
            if report["status"] in flags and report["status"] != STATUS_INVALID:
                flags[report["status"]].append(Flag(index, graded["file"], _why(report)))
    return {kind: tuple(found) for kind, found in flags.items() if found}


def _why(report: Mapping[str, Any]) -> str:
    """One line saying why a file was not graded: its first compiler message, or the finding."""
    if report["status"] == STATUS_COMPILE_ERROR:
        compile = report["compile"]
        if compile["errors"]:
            first = compile["errors"][0]
            return compile_error(first)
        return compile["explanation"] or (compile["log"].splitlines() or [N_("does not compile")])[0]
    findings = report.get("findings") or []
    return findings[-1]["message"] if findings else report["status"]


_COMMENTS = re.compile(r"//[^\n]*|/\*.*?(?:\*/|\Z)", re.DOTALL)
_SPACE = re.compile(r"\s+")


def without_comments_and_whitespace(text: str) -> str:
    return _SPACE.sub("", _COMMENTS.sub(" ", text))


def copies(
    students: Sequence[str], sources: Mapping[str, Sequence[tuple[str, str]]]
) -> tuple[CopyGroup, ...]:
    """Shaders that two or more of `students` handed in and that are the same without comments
    and whitespace; the biggest groups first, named A, B, ... (Z, then AA, AB ...)."""
    by_text: dict[str, list[tuple[int, str, str]]] = {}
    for index, student in enumerate(students):
        for name, text in sources.get(student, ()):
            by_text.setdefault(without_comments_and_whitespace(text), []).append((index, name, text))
    shared = [found for found in by_text.values() if len({i for i, _, _ in found}) > 1]
    shared.sort(key=lambda found: (-len({i for i, _, _ in found}), found[0][0]))
    return tuple(
        CopyGroup(_group_name(n), tuple((i, file) for i, file, _ in found), len({t for *_, t in found}) == 1)
        for n, found in enumerate(shared)
    )


def _group_name(n: int) -> str:
    letters = ""
    n += 1
    while n:
        n, rest = divmod(n - 1, 26)
        letters = chr(ord("A") + rest) + letters
    return letters
