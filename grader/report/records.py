"""Scores and feedback as typed records and their JSON: one shader's `Report`, and a whole
submission's `SubmissionReport` (its shaders' reports, the widget values, what could not be
graded). Renderings other than JSON live beside this module, as functions of these records."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import PurePosixPath
from typing import Any

import numpy as np

from grader.i18n import ENGLISH, N_, Translator

STATUS_GRADED = "graded"
STATUS_COMPILE_ERROR = "compile_error"
STATUS_TIMEOUT = "timeout"
STATUS_ERROR = "error"
STATUS_INVALID = "invalid"
"""A file that is no shader text (empty, binary, too large), or a submission with nothing to grade."""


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
    """The mistake's id; two found together are joined by '+'."""
    title: str
    message: str
    agreement: float
    """Weighted fraction of the captured samples the mistake's model reproduces."""
    alternatives: list[str] = field(default_factory=list)
    """Other mistakes whose model reproduces the outputs as well."""
    costs: dict[str, float] = field(default_factory=dict)
    """Points the mistake cost, by check; empty where the checks' own verdicts stand."""
    fitted: dict[str, list[float]] = field(default_factory=dict)
    """Values fitted from the student's outputs, by mistake (where the light is, the exponent)."""

    def headline(self, titles: dict[str, str], tr: Translator = ENGLISH) -> str:
        """The mistake as a report names it: with what it cost where the diagnosis priced it
        (`titles`: the checks' titles by name), in the language of `tr` (the record's text is
        translated already)."""
        if not self.costs:
            return tr.say("Likely mistake: {title}.", title=self.title)
        where = "; ".join(titles.get(name, name) for name in self.costs)
        cost = round(sum(self.costs.values()), 2)  # as it is written: 0.999 is "1 point"
        points = tr.say(N_("{points} point") if cost == 1 else N_("{points} points"), points=tr.points(cost))
        return tr.say(
            "Mistake: {title}. It costs {points} ({where}).", title=self.title, points=points, where=where
        )

    def owns(self, check: CheckResult) -> bool:
        """Whether a check's message is this mistake's (it is the one the mistake cost)."""
        return check.details.get("mistake") in self.id.split("+")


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
    uniforms: dict[str, str] = field(default_factory=dict)
    """What the program sets in each of the shader's uniforms, and why (its name, the widget)."""

    @classmethod
    def failed(
        cls,
        exercises: Sequence[ExerciseResult],
        status: str,
        *,
        compile: CompileResult | None = None,
        findings: Sequence[Finding] = (),
        seed: int = 0,
        driver: dict[str, str] | None = None,
        timing: dict[str, float] | None = None,
    ) -> Report:
        """The report of a shader that was not graded (it does not compile, is no shader text,
        its worker died or ran out of time): every exercise at 0, each saying why."""
        return cls(
            score=0.0,
            max_score=sum(e.max_score for e in exercises),
            status=status,
            compile=compile or CompileResult(ok=True),
            exercises=list(exercises),
            findings=list(findings),
            seed=seed,
            driver=dict(driver or {}),
            timing=dict(timing or {}),
        )

    def to_dict(self, *, timing: bool = True) -> dict[str, Any]:
        data = asdict(replace(self, images={}))
        data.pop("images")
        if not timing:
            data.pop("timing")
        if self.status == STATUS_ERROR:  # the grader failed: no score at all, not a 0 to record
            data["score"] = None
            for exercise in data["exercises"]:
                exercise["score"] = None
        return data

    def to_json(self, *, timing: bool = True, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(timing=timing), indent=indent, sort_keys=False)


def mistake_headline(exercise: ExerciseResult | dict[str, Any], tr: Translator = ENGLISH) -> str:
    """An exercise's mistake as every report names it, from the record or from its JSON (what
    the pages are given), in the language of `tr`."""
    if isinstance(exercise, dict):
        titles = {c["name"]: c["title"] for c in exercise["checks"]}
        return MistakeMatch(**exercise["mistake"]).headline(titles, tr)
    assert exercise.mistake is not None
    return exercise.mistake.headline({c.name: c.title for c in exercise.checks}, tr)


def format_points(x: float) -> str:
    """Points as every output writes them: at most two decimals, as scores are rounded."""
    return f"{round(x, 2):g}"


@dataclass
class GradedShader:
    name: str
    """The shader's path inside the submission."""
    exercises: tuple[int, ...]
    report: Report
    widget: dict[str, Any] = field(default_factory=dict)
    """The widget values it was graded with (as widget.json writes them)."""
    origin: dict[str, Any] = field(default_factory=dict)
    """Where each came from (`read_from`: the widget.json, or the C++ lines of a Qt project), and
    what could not be read and why (`unread`)."""

    def widget_used(self) -> dict[str, Any]:
        """The report's `widget` object: every value the grading used, null where none was
        given, with where each came from."""
        return {
            "floor_wall_material": self.widget.get("floor_wall_material"),
            "key_moves": self.widget.get("key_moves"),
            "uniform_names": dict(self.widget.get("uniform_names", {})),
            "light_position_space": self.widget.get("light_position_space"),
            "read_from": dict(self.origin.get("read_from", {})),
            "unread": dict(self.origin.get("unread", {})),
        }


@dataclass
class SubmissionReport:
    """What a submission got: each graded shader's report, with their total."""

    shaders: list[GradedShader]
    widget: str | None = None
    """The widget file the values came from, as shown to the student."""
    problems: list[str] = field(default_factory=list)
    """What of the submission could not be graded, in words (two candidate files, a bad widget.json)."""
    single: bool = True
    """One shader handed in alone; otherwise a set of files (a folder, a student of a class)."""
    seconds: float = 0.0
    """Wall-clock time of the whole grading."""

    @classmethod
    def of(cls, report: Report, name: str = "") -> SubmissionReport:
        """One shader's report as a submission of that shader alone."""
        return cls([GradedShader(name, tuple(e.exercise for e in report.exercises), report)])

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
            (s.report.status for s in self.shaders if s.report.status != STATUS_GRADED),
            STATUS_GRADED if self.shaders else STATUS_INVALID,
        )

    @property
    def gradable(self) -> bool:
        """False only where the grader itself failed (a worker died), never for the student's faults."""
        return all(s.report.status != STATUS_ERROR for s in self.shaders)

    @property
    def images(self) -> dict[str, np.ndarray]:
        """Every shader's pictures; a name two shaders share is prefixed with the shader's stem."""
        counts: dict[str, int] = {}
        for shader in self.shaders:
            for name in shader.report.images:
                counts[name] = counts.get(name, 0) + 1
        merged = {}
        for shader in self.shaders:
            stem = PurePosixPath(shader.name).stem
            for name, pixels in shader.report.images.items():
                merged[name if counts[name] == 1 else f"{stem}_{name}"] = pixels
        return merged

    def to_dict(self, *, timing: bool = True) -> dict[str, Any]:
        if self.single and len(self.shaders) == 1:
            return self.shaders[0].report.to_dict(timing=timing)
        data: dict[str, Any] = {
            "score": self.score if self.gradable else None,
            "max_score": self.max_score,
            "status": self.status,
            "widget": self.widget,
            "shaders": [
                {"file": s.name, "widget": s.widget_used(), **s.report.to_dict(timing=timing)}
                for s in self.shaders
            ],
        }
        if self.problems:
            data["problems"] = list(self.problems)
        return data

    def to_json(self, *, timing: bool = True, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(timing=timing), indent=indent)
