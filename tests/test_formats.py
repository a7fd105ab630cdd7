"""Gradescope, PrairieLearn and JUnit output: each platform's contract, checked field by field,
and the JUnit XML against a strict schema (tests/schemas/junit.xsd)."""

from __future__ import annotations

import base64
import io
import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import xmlschema
from PIL import Image

from conftest import FULL_WIDGET, REFERENCES, ROOT, SHADERS, grade_file
from grader import Report
from grader.report.formats import (
    PRAIRIELEARN_MAX_BYTES,
    render,
    to_gradescope,
    to_junit,
    to_prairielearn,
)
from grader.report.records import CheckResult, CompileResult, ExerciseResult, GradedShader, SubmissionReport

SCHEMA = xmlschema.XMLSchema(ROOT / "tests" / "schemas" / "junit.xsd")
JENKINS = xmlschema.XMLSchema(ROOT / "tests" / "schemas" / "jenkins-junit.xsd")
GRADER = [sys.executable, "-m", "grader.cli"]


@pytest.fixture(scope="module")
def reports(grader) -> dict[str, Report]:
    """A correct shader, a mistaken one and one that does not compile, each with its pictures."""

    def grade(path: Path, exercises: list[int]) -> Report:
        from grader import decode_source, parse_widget

        source = decode_source(path.read_bytes(), path.name)
        return grader.grade(source, exercises, parse_widget(FULL_WIDGET), images=True)

    return {
        "correct": grade(REFERENCES / "ex2.vert", [2]),
        "mistake": grade(SHADERS / "mistakes" / "lambert_for_phong.vert", [2]),
        "broken": grade(SHADERS / "mistakes" / "compile_error_semicolon.vert", [1, 2]),
    }


@pytest.fixture(scope="module")
def folder(reports) -> SubmissionReport:
    return SubmissionReport(
        [
            GradedShader("ex1.vert", (1,), reports["broken"]),
            GradedShader("ex2.vert", (2,), reports["mistake"]),
        ],
        widget="widget.json",
        single=False,
        seconds=1.25,
    )


# ---- Gradescope ------------------------------------------------------------------------------


def _check_gradescope(data: dict, result: SubmissionReport) -> None:
    assert set(data) >= {"score", "execution_time", "output", "tests"}
    assert isinstance(data["score"], float) and isinstance(data["output"], str) and data["output"]
    assert isinstance(data["execution_time"], int | float) and data["execution_time"] >= 0
    checks = [c for s in result.shaders for e in s.report.exercises for c in e.checks]
    assert len(data["tests"]) == len(checks)
    numbers = [t["number"] for t in data["tests"]]
    assert len(set(numbers)) == len(numbers)
    for test, check in zip(data["tests"], checks, strict=True):
        assert set(test) >= {"name", "number", "score", "max_score", "output", "visibility"}
        assert test["score"] == check.score and test["max_score"] == check.max_score
        assert test["visibility"] == "visible" and check.title in test["name"]
        assert isinstance(test["output"], str) and test["output"]
    assert data["score"] == pytest.approx(sum(t["score"] for t in data["tests"]))
    json.dumps(data)  # serialisable as it is


def test_gradescope_one_test_per_check(reports):
    mistake = reports["mistake"]
    data = to_gradescope(mistake)
    _check_gradescope(data, SubmissionReport.of(mistake))
    assert data["score"] == mistake.score
    failing = [t for t in data["tests"] if t["score"] < t["max_score"]]
    assert failing and all("Likely mistake: No specular term" in t["output"] for t in failing)
    assert data["tests"][0]["number"] == "2.1" and data["tests"][0]["name"].startswith("Exercise 2: ")


def test_gradescope_folder_names_each_shader_and_shows_the_compile_log(folder):
    data = to_gradescope(folder, visibility="after_published")
    assert all(t["visibility"] == "after_published" for t in data["tests"])
    ex1 = [t for t in data["tests"] if t["name"].startswith("Exercise 1 (ex1.vert)")]
    assert ex1 and all("does not compile" in t["output"] and "line" in t["output"] for t in ex1)
    assert data["execution_time"] == 1.25
    assert "Total:" in data["output"]


def test_gradescope_rejects_an_unknown_visibility(reports):
    with pytest.raises(ValueError, match="visibility"):
        to_gradescope(reports["correct"], visibility="public")


# ---- PrairieLearn ----------------------------------------------------------------------------


def _png(url: str) -> Image.Image:
    prefix = "data:image/png;base64,"
    assert url.startswith(prefix)
    return Image.open(io.BytesIO(base64.b64decode(url[len(prefix) :])))


def _check_prairielearn(data: dict, max_bytes: int = PRAIRIELEARN_MAX_BYTES) -> None:
    assert len(json.dumps(data).encode()) <= max_bytes
    assert 0.0 <= data["score"] <= 1.0
    assert isinstance(data["gradable"], bool) and isinstance(data["message"], str)
    for test in data["tests"]:
        assert set(test) >= {"name", "points", "max_points", "message"}
        assert 0 <= test["points"] <= test["max_points"]
    for image in data["images"]:
        assert set(image) == {"label", "url"}
        assert _png(image["url"]).format == "PNG"
    if "format_errors" in data:
        assert data["gradable"] is False and all(isinstance(e, str) and e for e in data["format_errors"])


def test_prairielearn_results_with_pictures(reports):
    mistake = reports["mistake"]
    data = to_prairielearn(mistake)
    _check_prairielearn(data)
    assert data["score"] == pytest.approx(mistake.score / mistake.max_score, abs=1e-4)
    assert data["gradable"] is True
    assert sum(t["points"] for t in data["tests"]) == pytest.approx(mistake.score)
    labels = [i["label"] for i in data["images"]]
    assert labels == ["Exercise 2: your render", "Exercise 2: reference", "Exercise 2: difference"]
    assert _png(data["images"][0]["url"]).size == (256, 256)


def test_a_compile_error_is_not_gradable_and_lists_the_compilers_messages(reports):
    # PrairieLearn's convention: a typo does not use up an attempt; the reason is shown.
    data = to_prairielearn(reports["broken"])
    _check_prairielearn(data)
    assert data["gradable"] is False and data["score"] == 0.0
    assert "does not compile" in data["message"]
    assert data["format_errors"] and all("line" in e or "compile" in e for e in data["format_errors"])


def test_a_grader_failure_is_not_gradable(reports):
    failed = Report(0.0, 10.0, "error", CompileResult(ok=True), [])
    assert to_prairielearn(failed)["gradable"] is False


def _noise_report(exercises: int) -> Report:
    """Pictures PNG cannot compress: 18 of them are 0.9 MB, 1.2 MB as data URLs."""
    rng = np.random.default_rng(0)
    images = {}
    results = []
    for n in range(1, exercises + 1):
        for kind in ("student", "reference", "difference"):
            images[f"ex{n}_{kind}"] = rng.integers(0, 256, (128, 128, 3), dtype=np.uint8)
        check = CheckResult("image", "Rendered image", 0.0 if n == 1 else 1.0, 1.0, n != 1, "differs")
        results.append(ExerciseResult(n, f"Exercise {n}", check.score, 1.0, [check]))
    return Report(5.0, 6.0, "graded", CompileResult(ok=True), results, images=images)


def test_prairielearn_stays_under_1_mb_by_shrinking_then_dropping_pictures():
    shrunk = to_prairielearn(_noise_report(6))
    _check_prairielearn(shrunk)
    assert len(shrunk["images"]) == 18 and _png(shrunk["images"][0]["url"]).size == (64, 64)
    dropped = to_prairielearn(_noise_report(6), max_bytes=40_000)
    _check_prairielearn(dropped, max_bytes=40_000)
    assert 0 < len(dropped["images"]) < 18
    # The exercise that lost points keeps its pictures longest.
    assert [i["label"] for i in dropped["images"][:3]] == [
        "Exercise 1: your render",
        "Exercise 1: reference",
        "Exercise 1: difference",
    ]


def test_prairielearn_budget_is_respected_even_when_tiny(reports):
    data = to_prairielearn(reports["mistake"], max_bytes=20_000)
    _check_prairielearn(data, max_bytes=20_000)


# ---- JUnit -----------------------------------------------------------------------------------


def _check_junit(text: str) -> ET.Element:
    SCHEMA.validate(text)
    JENKINS.validate(text)
    root = ET.fromstring(text)
    suites = root.findall("testsuite")
    for key in ("tests", "failures", "errors"):
        assert int(root.get(key)) == sum(int(s.get(key)) for s in suites)
    for suite in suites:
        cases = suite.findall("testcase")
        assert int(suite.get("tests")) == len(cases)
        assert int(suite.get("failures")) == sum(c.find("failure") is not None for c in cases)
        assert int(suite.get("errors")) == sum(c.find("error") is not None for c in cases)
        assert int(suite.get("skipped")) == sum(c.find("skipped") is not None for c in cases)
    return root


def test_junit_a_suite_per_exercise_a_case_per_check(reports):
    mistake = reports["mistake"]
    root = _check_junit(to_junit(mistake))
    (suite,) = root.findall("testsuite")
    assert suite.get("name").startswith("Exercise 2: ")
    exercise = mistake.exercises[0]
    failures = {
        c.get("name"): c.find("failure") for c in suite.findall("testcase") if c.find("failure") is not None
    }
    assert set(failures) == {c.title for c in exercise.checks if not c.passed}
    for check in exercise.checks:
        if not check.passed:
            assert failures[check.title].get("message") == check.message
    properties = {p.get("name"): p.get("value") for p in suite.iter("property")}
    assert properties["likely_mistake"] == "lambert_for_phong"


def test_junit_compile_error_is_an_error_with_the_log(reports):
    broken = reports["broken"]
    root = _check_junit(to_junit(broken))
    errors = root.findall(".//error")
    assert len(errors) == sum(len(e.checks) for e in broken.exercises) and not root.findall(".//failure")
    assert all(e.get("type") == "compile_error" and broken.compile.log in e.text for e in errors)


def test_junit_of_a_folder_and_of_a_passing_shader(folder, reports):
    root = _check_junit(to_junit(folder))
    names = [s.get("name") for s in root.findall("testsuite")]
    assert names[0].startswith("ex1.vert: Exercise 1") and names[-1].startswith("ex2.vert: Exercise 2")
    passing = _check_junit(to_junit(reports["correct"]))
    assert passing.get("failures") == "0" and passing.get("errors") == "0"


def test_junit_escapes_markup_and_drops_control_characters():
    check = CheckResult("c", 'a <b> & "c"', 0.0, 1.0, False, "bad \x01 byte \x1b[31m <tag>")
    report = Report(
        0.0, 1.0, "graded", CompileResult(ok=True), [ExerciseResult(1, "E & <1>", 0.0, 1.0, [check])]
    )
    root = _check_junit(to_junit(report))
    assert root.find(".//testcase").get("name") == 'a <b> & "c"'
    assert "<tag>" in root.find(".//failure").get("message")


def test_the_schema_says_no():
    """A negative control: the validator rejects what breaks the layout."""
    counts = 'tests="1" failures="0" errors="0" time="0"'
    case = '<testcase name="n" time="0"/>'  # no classname
    suite = f'<testsuite name="s" {counts} skipped="0">{case}</testsuite>'
    assert not SCHEMA.is_valid(f'<testsuites name="x" {counts}>{suite}</testsuites>')
    # Jenkins' xunit rejects skipped on <testsuites> (what the grader once wrote).
    assert JENKINS.is_valid(f'<testsuites name="x" {counts}>{suite}</testsuites>')
    assert not JENKINS.is_valid(f'<testsuites name="x" {counts} skipped="0">{suite}</testsuites>')


# ---- the command line ------------------------------------------------------------------------


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*GRADER, *args], capture_output=True, text=True, timeout=120, cwd=ROOT)


def test_render_knows_every_format(reports):
    for fmt in ("text", "json", "gradescope", "prairielearn"):
        assert render(reports["correct"], fmt)
    with pytest.raises(ValueError, match="unknown format"):
        render(reports["correct"], "xml")


def test_grade_a_repository_for_gradescope_with_junit_and_a_passing_score(tmp_path):
    repo = tmp_path / "repo"
    (repo / "shaders").mkdir(parents=True)
    (repo / "ex1.vert").write_bytes((REFERENCES / "ex1.vert").read_bytes())
    (repo / "ex2.vert").write_bytes(b"")  # an empty file is that shader's result, not a usage error
    (repo / "shaders" / "basicLlumShader.vert").write_bytes((REFERENCES / "ex6.vert").read_bytes())
    (repo / "widget.json").write_text(json.dumps(FULL_WIDGET))
    out, junit = tmp_path / "results" / "results.json", tmp_path / "junit.xml"
    args = ["grade", str(repo), "-e", "1", "-e", "2", "-e", "3", "--format", "gradescope", "--out", str(out)]
    result = run(*args, "--junit", str(junit), "--min-score", "25")
    assert result.returncode == 1, result.stderr
    assert result.stderr.strip() == "grader: 20 / 30 points is below --min-score 25"
    data = json.loads(out.read_text())
    assert data["score"] == 20.0
    assert {t["name"].split(":")[0] for t in data["tests"]} == {
        "Exercise 1 (ex1.vert)",
        "Exercise 2 (ex2.vert)",
        "Exercise 3 (shaders/basicLlumShader.vert)",
    }
    root = _check_junit(junit.read_text())
    assert int(root.get("errors")) == 9  # every check of exercise 2: the file is empty
    assert run("grade", str(repo), "-e", "1", "--min-score", "100%").returncode == 0


def test_grade_for_prairielearn_writes_pictures(tmp_path):
    out = tmp_path / "results.json"
    shader = SHADERS / "mistakes" / "lambert_for_phong.vert"
    result = run("grade", str(shader), "-e", "2", "--format", "prairielearn", "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    _check_prairielearn(data)
    assert len(data["images"]) == 3 and 0 < data["score"] < 1


def test_a_bad_min_score_is_a_usage_error():
    result = run("grade", str(REFERENCES / "ex1.vert"), "--min-score", "lots")
    assert result.returncode == 2 and "not a number of points" in result.stderr


def test_grade_file_keeps_its_single_report_json(grader):
    """A single file prints one Report object, as before folders existed."""
    report = grade_file(grader, REFERENCES / "ex1.vert", [1])
    assert json.loads(render(report, "json"))["exercises"][0]["exercise"] == 1
