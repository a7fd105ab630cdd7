"""Scores and feedback as typed records, and their serializations (JSON and text)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

STATUS_GRADED = "graded"
STATUS_COMPILE_ERROR = "compile_error"
STATUS_TIMEOUT = "timeout"
STATUS_ERROR = "error"


@dataclass
class CheckResult:
    name: str
    title: str
    score: float
    max_score: float
    passed: bool
    message: str
    """What is wrong and how to fix it; empty when the check passed."""
    details: dict[str, Any] = field(default_factory=dict)


@dataclass
class Finding:
    """Something about the submission worth telling, whatever the scores: NaN output, an
    attribute the program does not provide, the detected convention of a uniform."""

    kind: str
    message: str
    exercise: int | None = None


@dataclass
class MistakeMatch:
    id: str
    title: str
    message: str
    agreement: float
    """Fraction of the failing checks' samples where the student's outputs match the mistake's."""
    alternatives: list[str] = field(default_factory=list)
    """Other mistakes whose outputs are the same as this one's on those samples."""


@dataclass
class ExerciseResult:
    exercise: int
    title: str
    score: float
    max_score: float
    checks: list[CheckResult]
    mistake: MistakeMatch | None = None
    light_position_space: str | None = None
    samples_left_out: int = 0
    """Samples too sensitive to judge (on a branch of the formula), over all checks."""
    status: str = STATUS_GRADED


@dataclass
class CompileResult:
    ok: bool
    log: str = ""
    explanation: str = ""
    errors: list[dict[str, Any]] = field(default_factory=list)
    """The compiler's messages with the student's line numbers and the line's text."""


@dataclass
class Report:
    score: float
    max_score: float
    status: str
    compile: CompileResult
    exercises: list[ExerciseResult]
    findings: list[Finding] = field(default_factory=list)
    seed: int = 0
    driver: dict[str, str] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)
    """Seconds spent per stage; the only part of a report that changes between runs."""
    images: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    """Rendered pictures by name (ex2_student, ex2_reference, ex2_difference); not in the JSON."""

    def to_dict(self, *, timing: bool = True) -> dict[str, Any]:
        data = asdict(replace(self, images={}))
        data.pop("images")
        if not timing:
            data.pop("timing")
        return data

    def to_json(self, *, timing: bool = True, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(timing=timing), indent=indent, sort_keys=False)


def _points(x: float) -> str:
    return f"{x:.1f}".rstrip("0").rstrip(".") if x != int(x) else f"{int(x)}"


def to_text(report: Report, *, name: str = "") -> str:
    """The report for people: a table of exercises and checks, then what to fix."""
    lines = []
    head = f"{name}: " if name else ""
    lines.append(f"{head}{_points(report.score)} / {_points(report.max_score)} points  [{report.status}]")
    if not report.compile.ok:
        lines.append("")
        lines.append("The shader does not compile or link:")
        if report.compile.explanation:
            lines.append(f"  {report.compile.explanation}")
        for error in report.compile.errors:
            where = f"line {error['line']}: " if error.get("line") else ""
            lines.append(f"  {where}{error['message']}")
            if error.get("text"):
                lines.append(f"      {error['text']}")
    for finding in report.findings:
        lines.append(f"! {finding.message}")
    for ex in report.exercises:
        lines.append("")
        lines.append(f"Exercise {ex.exercise}: {ex.title}   {_points(ex.score)} / {_points(ex.max_score)}")
        width = max((len(c.title) for c in ex.checks), default=10)
        for check in ex.checks:
            mark = "ok  " if check.passed else "FAIL"
            lines.append(
                f"  {mark} {check.title.ljust(width)}  {_points(check.score):>4} / {_points(check.max_score)}"
            )
        if ex.light_position_space:
            lines.append(f"  (light position uniform taken in {ex.light_position_space})")
        fixes = [c for c in ex.checks if not c.passed]
        if ex.mistake is not None:
            lines.append(f"  Likely mistake: {ex.mistake.title}.")
            lines.append(f"    {ex.mistake.message}")
        for check in fixes:
            lines.append(f"  - {check.title}: {check.message}")
    return "\n".join(lines)
