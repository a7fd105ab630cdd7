"""Reports in the formats of the places that grade: Gradescope's results.json, PrairieLearn's
external-grader results, and JUnit XML for CI pipelines. Pure conversions of a `Report` (or a
`SubmissionReport` of several shaders): nothing here grades.

The contracts, as the platforms document them:

- Gradescope: `score`, `execution_time`, `output`, `tests[]` of `{name, number, score, max_score,
  output, visibility, status}`; the file goes to /autograder/results/results.json.
- PrairieLearn: `score` in [0, 1], `gradable`, `message`, `tests[]` of `{name, description, points,
  max_points, message, output}`, `images[]` of `{label, url}` with data URLs; at most 1 MB in all.
- JUnit: a `<testsuite>` per exercise, a `<testcase>` per check; a `<failure>` carries the
  feedback, an `<error>` what stopped the grading (the compile log, a timeout).
"""

from __future__ import annotations

import base64
import json
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grader.i18n import ENGLISH, N_, Translator, translator
from grader.report.images import to_png
from grader.report.localize import localized
from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_GRADED,
    CheckResult,
    ExerciseResult,
    Report,
    SubmissionReport,
    format_points,
)
from grader.report.text import compile_error, points_of, submission_text

FORMATS = ("text", "json", "gradescope", "prairielearn")
PRAIRIELEARN_MAX_BYTES = 1_000_000
"""PrairieLearn rejects a results file over 1 MB."""
GRADESCOPE_VISIBILITY = ("visible", "hidden", "after_due_date", "after_published")

Graded = Report | SubmissionReport


def _submission(result: Graded) -> SubmissionReport:
    return result if isinstance(result, SubmissionReport) else SubmissionReport.of(result)


def _checks(result: SubmissionReport) -> Iterator[tuple[str, Report, ExerciseResult, int, CheckResult]]:
    """(shader name, its report, exercise, check number, check) for every check."""
    for shader in result.shaders:
        for exercise in shader.report.exercises:
            for k, check in enumerate(exercise.checks, 1):
                yield shader.name, shader.report, exercise, k, check


def _exercise_label(result: SubmissionReport, name: str, exercise: ExerciseResult, tr: Translator) -> str:
    label = tr.say("Exercise {number}", number=exercise.exercise)
    return f"{label} ({name})" if name and len(result.shaders) > 1 else label


def _not_run(report: Report, tr: Translator = ENGLISH) -> str:
    """Why a check was not run, with the compile log where there is one."""
    if report.status == STATUS_COMPILE_ERROR and not report.compile.ok:
        lines = [tr.gettext("The shader does not compile or link.")]
        if report.compile.explanation:
            lines.append(report.compile.explanation)
        for error in report.compile.errors:
            lines.append(compile_error(error, tr))
            if error.get("text"):
                lines.append(f"    {error['text']}")
        if (
            not report.compile.errors
            and report.compile.log
            and report.compile.log != report.compile.explanation
        ):
            lines.append(report.compile.log)
        return "\n".join(lines)
    return ""


def check_feedback(
    report: Report, exercise: ExerciseResult, check: CheckResult, tr: Translator = ENGLISH
) -> str:
    """What a student reads for one check: the feedback, the likely mistake, or the compile log
    (of a report in the language of `tr` already)."""
    if exercise.status != STATUS_GRADED:
        return _not_run(report, tr) or check.message
    if check.passed:
        return tr.gettext("Passed.")
    lines = [check.message]
    if exercise.mistake is not None and not exercise.mistake.owns(check):
        titles = {c.name: c.title for c in exercise.checks}
        lines.append(f"{exercise.mistake.headline(titles, tr)} {exercise.mistake.message}")
    return "\n".join(line for line in lines if line)


def _findings(report: Report) -> list[str]:
    return [f.message for f in report.findings]


# ---- Gradescope ----------------------------------------------------------------------------


def to_gradescope(result: Graded, *, visibility: str = "visible", lang: str = "en") -> dict[str, Any]:
    """Gradescope's results.json: one test per check, the whole text report as the output."""
    if visibility not in GRADESCOPE_VISIBILITY:
        raise ValueError(f"visibility must be one of {', '.join(GRADESCOPE_VISIBILITY)}")
    tr = translator(lang)
    result = _submission(result)
    said = localized(result, tr)
    tests = []
    for name, report, exercise, k, check in _checks(said):
        tests.append(
            {
                "name": f"{_exercise_label(said, name, exercise, tr)}: {check.title}",
                "number": f"{exercise.exercise}.{k}",
                "score": check.score,
                "max_score": check.max_score,
                "status": "passed" if check.passed else "failed",
                "output": check_feedback(report, exercise, check, tr),
                "tags": [f"exercise {exercise.exercise}", check.name],
                "visibility": visibility,
            }
        )
    return {
        "score": result.score,
        "execution_time": round(result.seconds, 3),
        "output": submission_text(result, lang=lang),
        "output_format": "text",
        "test_output_format": "text",
        "visibility": visibility,
        "tests": tests,
    }


def gradescope_failure(message: str) -> dict[str, Any]:
    """results.json for a grading that could not run at all (no shader found, the grader broke):
    no points, and the reason where the student sees it."""
    return {"score": 0.0, "execution_time": 0, "output": message, "visibility": "visible", "tests": []}


# ---- PrairieLearn --------------------------------------------------------------------------


def _data_url(pixels: np.ndarray) -> str:
    return "data:image/png;base64," + base64.b64encode(to_png(pixels)).decode("ascii")


def _shrink(pixels: np.ndarray, factor: int) -> np.ndarray:
    if factor == 1:
        return pixels
    from PIL import Image  # only PrairieLearn's pictures are drawn here

    h, w = pixels.shape[:2]
    size = (max(1, w // factor), max(1, h // factor))
    return np.asarray(Image.fromarray(pixels, "RGB").resize(size, Image.Resampling.BOX))


_PICTURE = re.compile(r"^(?:(?P<prefix>.+)_)?ex(?P<n>\d+)_(?P<kind>student|reference|difference)$")
_PICTURE_LABEL = {"student": N_("your render"), "reference": N_("reference"), "difference": N_("difference")}


def _pictures(result: SubmissionReport, tr: Translator) -> list[tuple[str, np.ndarray]]:
    """(label, pixels), the exercises that lost points first, so that they are the last dropped."""
    lost = {e.exercise for s in result.shaders for e in s.report.exercises if e.score < e.max_score}
    order = {"student": 0, "reference": 1, "difference": 2}
    found = []
    for key, pixels in result.images.items():
        match = _PICTURE.match(key)
        if match is None:
            continue
        n = int(match["n"])
        prefix = f"{match['prefix']}: " if match["prefix"] else ""
        label = prefix + tr.say(
            "Exercise {number}: {title}", number=n, title=tr.gettext(_PICTURE_LABEL[match["kind"]])
        )
        found.append(((n not in lost, n, order[match["kind"]], key), label, pixels))
    return [(label, pixels) for _, label, pixels in sorted(found, key=lambda f: f[0])]


def _size(data: dict[str, Any]) -> int:
    return len(json.dumps(data).encode("utf-8"))


def to_prairielearn(
    result: Graded, *, max_bytes: int = PRAIRIELEARN_MAX_BYTES, lang: str = "en"
) -> dict[str, Any]:
    """PrairieLearn's external-grader results. The pictures are downscaled, then dropped (those
    of exercises with full marks first), until the file fits in `max_bytes`."""
    tr = translator(lang)
    result = _submission(result)
    said = localized(result, tr)
    tests = []
    for name, report, exercise, _, check in _checks(said):
        tests.append(
            {
                "name": f"{_exercise_label(said, name, exercise, tr)}: {check.title}",
                "description": exercise.title,
                "points": check.score,
                "max_points": check.max_score,
                "message": check_feedback(report, exercise, check, tr),
                "output": "",
            }
        )
    score = result.score / result.max_score if result.max_score else 0.0
    summary = [points_of(tr, result.score, result.max_score)]
    summary.extend(said.problems)
    format_errors = []
    for shader in said.shaders:
        summary.extend(_findings(shader.report))
        if not shader.report.compile.ok:
            summary.append(f"{shader.name or tr.gettext('The shader')}: {_not_run(shader.report, tr)}")
            format_errors.extend(_compile_errors(shader.name, shader.report, tr))
    data: dict[str, Any] = {
        # A shader that does not compile is not graded, so the attempt is not used up (PL's way).
        "gradable": result.gradable and not format_errors,
        "score": min(1.0, max(0.0, round(score, 4))),
        "message": "\n".join(summary),
        "output": submission_text(result, lang=lang),
        "tests": tests,
        "images": [],
    }
    if format_errors:
        data["format_errors"] = format_errors
    return _fit(data, _pictures(result, tr), max_bytes)


def _compile_errors(name: str, report: Report, tr: Translator) -> list[str]:
    """Each compiler message of a shader, with the student's line, as PrairieLearn lists them."""
    where = f"{name}: " if name else ""
    errors = [f"{where}{compile_error(e, tr)}" for e in report.compile.errors]
    return errors or [f"{where}{report.compile.explanation or tr.gettext('the shader does not compile')}"]


def prairielearn_not_gradable(message: str) -> dict[str, Any]:
    """PrairieLearn's results for a submission that cannot be graded as handed in (nothing to
    grade, several unnamed shaders, no shader text): not gradable, so the attempt is not used
    up, and the reason where the student sees it."""
    return {
        "gradable": False,
        "score": 0.0,
        "message": message,
        "format_errors": [message],
        "output": message,
        "tests": [],
    }


def _fit(data: dict[str, Any], pictures: list[tuple[str, np.ndarray]], max_bytes: int) -> dict[str, Any]:
    for factor in (1, 2, 4):
        data["images"] = [{"label": label, "url": _data_url(_shrink(p, factor))} for label, p in pictures]
        if _size(data) <= max_bytes:
            return data
    while data["images"] and _size(data) > max_bytes:
        data["images"].pop()
    if _size(data) > max_bytes:
        # Only a pathological report gets here (megabytes of compile log): keep the scores.
        data["output"] = ""
        for test in data["tests"]:
            test["message"] = test["message"][:500]
        data["message"] = data["message"][:2000]
    return data


# ---- JUnit ---------------------------------------------------------------------------------


@dataclass
class JUnitCase:
    name: str
    classname: str
    time: float | None = None
    failure: tuple[str, str] | None = None
    """(message, text) of a check that ran and did not hold."""
    error: tuple[str, str, str] | None = None
    """(type, message, text) of a check that could not run."""
    skipped: str | None = None
    output: str = ""


@dataclass
class JUnitSuite:
    name: str
    cases: list[JUnitCase]
    time: float | None = None
    properties: dict[str, str] = field(default_factory=dict)


# XML 1.0 allows no control characters but tab, newline and carriage return.
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


def _clean(text: str) -> str:
    return _NOT_XML.sub("\ufffd", text)


def _seconds(value: float) -> str:
    return f"{value:.3f}"


def junit_xml(suites: Sequence[JUnitSuite], name: str) -> str:
    """A <testsuites> document; counts are computed from the cases."""
    import xml.etree.ElementTree as ET  # here, not at the top: ~10 ms of every command's start

    root = ET.Element("testsuites", name=_clean(name))
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    total_time = 0.0
    for suite in suites:
        counts = {
            "tests": len(suite.cases),
            "failures": sum(c.failure is not None for c in suite.cases),
            "errors": sum(c.error is not None for c in suite.cases),
            "skipped": sum(c.skipped is not None for c in suite.cases),
        }
        element = ET.SubElement(root, "testsuite", name=_clean(suite.name))
        for key, value in counts.items():
            element.set(key, str(value))
            totals[key] += value
        suite_time = suite.time if suite.time is not None else sum(c.time or 0.0 for c in suite.cases)
        element.set("time", _seconds(suite_time))
        total_time += suite_time
        if suite.properties:
            properties = ET.SubElement(element, "properties")
            for key, value in suite.properties.items():
                ET.SubElement(properties, "property", name=_clean(key), value=_clean(value))
        for case in suite.cases:
            item = ET.SubElement(
                element, "testcase", name=_clean(case.name), classname=_clean(case.classname)
            )
            item.set("time", _seconds(case.time or 0.0))
            if case.skipped is not None:
                ET.SubElement(item, "skipped", message=_clean(case.skipped))
            elif case.error is not None:
                kind, message, text = case.error
                ET.SubElement(item, "error", message=_clean(message), type=_clean(kind)).text = _clean(text)
            elif case.failure is not None:
                message, text = case.failure
                ET.SubElement(item, "failure", message=_clean(message), type="check").text = _clean(text)
            if case.output:
                ET.SubElement(item, "system-out").text = _clean(case.output)
    for key, value in totals.items():
        if key != "skipped":  # Jenkins' xunit schema allows skipped on a testsuite, not here
            root.set(key, str(value))
    root.set("time", _seconds(total_time))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _classname(name: str, exercise: int) -> str:
    stem = re.sub(r"[^A-Za-z0-9_]+", "_", name.rsplit(".", 1)[0]) if name else ""
    return f"{stem}.exercise{exercise}" if stem else f"exercise{exercise}"


def to_junit(result: Graded, *, name: str = "grader", lang: str = "en") -> str:
    """A testsuite per exercise (per shader and exercise), a testcase per check."""
    tr = translator(lang)
    result = localized(_submission(result), tr)
    suites = []
    for shader in result.shaders:
        report = shader.report
        exercises = report.exercises
        for exercise in exercises:
            cases = []
            for check in exercise.checks:
                case = JUnitCase(
                    name=check.title,
                    classname=_classname(shader.name, exercise.exercise),
                    output=points_of(tr, check.score, check.max_score),
                )
                if exercise.status != STATUS_GRADED:
                    kind = exercise.status
                    text = _not_run(report, tr) or check.message
                    message = text.splitlines()[0] if text else exercise.status
                    case.error = (kind, message, report.compile.log or text)
                elif not check.passed:
                    case.failure = (check.message, check_feedback(report, exercise, check, tr))
                cases.append(case)
            properties = {
                "score": format_points(exercise.score),
                "max_score": format_points(exercise.max_score),
                "status": exercise.status,
            }
            if exercise.mistake is not None:
                properties["likely_mistake"] = exercise.mistake.id
            label = f"{shader.name}: " if shader.name else ""
            title = tr.say("Exercise {number}: {title}", number=exercise.exercise, title=exercise.title)
            suites.append(JUnitSuite(f"{label}{title}", cases, None, properties))
    total = sum(s.report.timing.get("total", 0.0) for s in result.shaders)
    if suites and total:
        # The report times the whole grading, not each check: the time goes to the suites evenly.
        for suite in suites:
            suite.time = total / len(suites)
    return junit_xml(suites, name)


# ---- one entry point for the command line ----------------------------------------------------


def render(result: Graded, fmt: str, lang: str = "en") -> str:
    """The report as the command line prints it in format `fmt` (one of FORMATS), in `lang`;
    the JSON keeps its ids (check names, mistake ids, statuses) in every language."""
    result = _submission(result)
    if fmt == "text":
        return submission_text(result, lang=lang)
    if fmt == "json":
        return localized(result, translator(lang)).to_json()
    if fmt == "gradescope":
        return json.dumps(to_gradescope(result, lang=lang), indent=2)
    if fmt == "prairielearn":
        return json.dumps(to_prairielearn(result, lang=lang))
    raise ValueError(f"unknown format {fmt!r}; the formats are {', '.join(FORMATS)}")
