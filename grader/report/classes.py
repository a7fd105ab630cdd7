"""A class's results: one row per student from their SubmissionReport, written as CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from grader.i18n import N_, Joined, Message, translator
from grader.report.localize import localized
from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_ERROR,
    STATUS_GRADED,
    STATUS_INVALID,
    Report,
    SubmissionReport,
    format_points,
)

# The worst status among a student's files is the row's status.
_STATUS_ORDER = (STATUS_GRADED, STATUS_COMPILE_ERROR, "timeout", "error", STATUS_INVALID)


@dataclass
class StudentResult:
    """One row of the class's results."""

    student: str
    scores: dict[int, float | None]
    """Score per exercise; None where the student handed in nothing gradable for it."""
    total: float | None
    """None where the grader failed on any of the student's files: no total goes to a gradebook."""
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


def student_result(student: str, result: SubmissionReport, exercises: Sequence[int]) -> StudentResult:
    """The row of one student. A file that is no shader text counts as nothing handed in for
    its exercises, and the row says why."""
    scores: dict[int, float | None] = dict.fromkeys(exercises)
    files = []
    statuses = []
    notes = list(result.problems)
    max_score = 0.0
    for shader in result.shaders:
        report = shader.report
        if report.status == STATUS_INVALID:
            notes.extend(f.message for f in report.findings)
            continue
        if report.status != STATUS_ERROR:  # the grader failed: no score, not a 0 in the gradebook
            for exercise in report.exercises:
                scores[exercise.exercise] = exercise.score
        max_score += report.max_score
        statuses.append(report.status)
        if report.status != STATUS_GRADED:
            notes.append(Message("{file}: {status}", file=shader.name, status=_status_words(report)))
        files.append(
            {"file": shader.name, "exercises": list(shader.exercises), "report": report.to_dict(timing=False)}
        )
    status = max(statuses, key=_STATUS_ORDER.index) if statuses else STATUS_INVALID
    total = None if STATUS_ERROR in statuses else round(sum(s for s in scores.values() if s is not None), 2)
    return StudentResult(student, scores, total, max_score, status, Joined("; ", notes), files)


def _status_words(report: Report) -> str:
    if report.status == STATUS_COMPILE_ERROR:
        first = report.compile.errors[0] if report.compile.errors else None
        if first and first.get("line"):
            return Message(
                "does not compile (line {line}: {message})", line=str(first["line"]), message=first["message"]
            )
        return N_("does not compile")
    if report.findings:
        return report.findings[-1].message
    return report.status


def csv_columns(exercises: Iterable[int]) -> list[str]:
    return ["student", *(f"ex{n}" for n in exercises), "total", "status", "message"]


def results_csv(results: Sequence[StudentResult], exercises: Sequence[int], *, lang: str = "en") -> str:
    """One row per student: a score per exercise (empty where nothing was handed in), the
    total, and the status with the reason when something could not be graded (in `lang`; the
    numbers as a spreadsheet reads them, whatever the language)."""
    tr = translator(lang)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(csv_columns(exercises))
    for row in results:
        scores = ["" if row.scores.get(n) is None else format_points(row.scores[n] or 0.0) for n in exercises]
        writer.writerow(
            [
                _text(row.student),
                *scores,
                "" if row.total is None else format_points(row.total),
                row.status,
                _text(tr.text(row.message)),
            ]
        )
    return out.getvalue()


def _text(cell: str) -> str:
    """A cell a spreadsheet shows as text, never runs as a formula (OWASP's CSV injection advice):
    a student folder named `=1+2` stays `=1+2` on screen."""
    return f"'{cell}" if cell[:1] in ("=", "+", "-", "@", "\t", "\r") else cell


def results_json(results: Sequence[StudentResult], *, lang: str = "en") -> str:
    """Every student's row and reports, the text in `lang`, the ids as they are."""
    tr = translator(lang)
    return json.dumps([localized(r, tr).to_dict() for r in results], indent=2)
