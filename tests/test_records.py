"""Scores and feedback as records and JSON (grader/report/records.py): points as outputs write them,
a Report's JSON (no images, no score where the grader failed), a SubmissionReport's total, status
and JSON, and the headline of an exercise's mistake from the record or from its JSON. No EGL."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_ERROR,
    STATUS_GRADED,
    STATUS_INVALID,
    STATUS_TIMEOUT,
    CheckResult,
    CompileResult,
    ExerciseResult,
    Finding,
    GradedShader,
    MistakeMatch,
    Report,
    SubmissionReport,
    format_points,
    mistake_headline,
)

pytestmark = pytest.mark.usefixtures("no_gl")


def exercise(
    n: int, score: float, max_score: float = 10.0, mistake: MistakeMatch | None = None
) -> ExerciseResult:
    checks = [
        CheckResult("specular", "The specular highlight", score, max_score, score == max_score, "", {}),
        CheckResult("guards", "The specular guards", 0.0, 0.0, True, ""),
    ]
    return ExerciseResult(n, f"Exercise {n}", score, max_score, checks, mistake)


def report(score: float, status: str = STATUS_GRADED, images: dict[str, np.ndarray] | None = None) -> Report:
    return Report(
        score,
        10.0,
        status,
        CompileResult(ok=True),
        [exercise(2, score)],
        findings=[Finding("nan", "NaN at 3 vertices", 2)],
        seed=11,
        timing={"grade": 0.5},
        images=images or {},
    )


@pytest.mark.parametrize(
    ("points", "written"),
    [(2.0, "2"), (0.5, "0.5"), (1.25, "1.25"), (1 / 3, "0.33"), (2.996, "3"), (0.0, "0"), (12.0, "12")],
)
def test_points_are_written_with_at_most_two_decimals(points: float, written: str) -> None:
    assert format_points(points) == written


def test_a_reports_json_is_its_dict_without_images() -> None:
    pixels = {"ex2_student": np.zeros((2, 2, 3), np.uint8)}
    shown = report(7.5, images=pixels)
    data = shown.to_dict()
    assert json.loads(shown.to_json()) == data
    assert "images" not in data and shown.images is pixels  # the record keeps its pictures
    assert data["score"] == 7.5 and data["exercises"][0]["score"] == 7.5
    assert data["findings"] == [{"kind": "nan", "message": "NaN at 3 vertices", "exercise": 2}]
    assert data["timing"] == {"grade": 0.5}
    assert "timing" not in shown.to_dict(timing=False)
    assert json.loads(shown.to_json(timing=False)) == shown.to_dict(timing=False)


def test_a_report_the_grader_failed_on_has_no_score_but_a_students_fault_scores_zero() -> None:
    failed = report(0.0, STATUS_ERROR).to_dict()
    assert failed["score"] is None and [e["score"] for e in failed["exercises"]] == [None]
    assert failed["max_score"] == 10.0
    for status in (STATUS_TIMEOUT, STATUS_COMPILE_ERROR, STATUS_INVALID):
        data = report(0.0, status).to_dict()
        assert data["score"] == 0.0 and data["exercises"][0]["score"] == 0.0


def test_a_failed_report_sums_the_exercises_max_score_at_zero() -> None:
    results = [exercise(1, 0.0, 9.0), exercise(2, 0.0, 10.5)]
    failed = Report.failed(results, STATUS_TIMEOUT, findings=[Finding(STATUS_TIMEOUT, "too slow")], seed=3)
    assert (failed.score, failed.max_score, failed.status, failed.seed) == (0.0, 19.5, STATUS_TIMEOUT, 3)
    assert failed.compile.ok and failed.findings[0].message == "too slow"


def test_a_submissions_score_status_and_gradable() -> None:
    shaders = [GradedShader("ex1.vert", (2,), report(3.333)), GradedShader("ex2.vert", (2,), report(3.333))]
    whole = SubmissionReport(shaders, single=False)
    assert whole.score == 6.67 and whole.max_score == 20.0
    assert whole.status == STATUS_GRADED and whole.gradable
    shaders.append(GradedShader("ex3.vert", (3,), report(0.0, STATUS_TIMEOUT)))
    shaders.append(GradedShader("ex4.vert", (4,), report(0.0, STATUS_ERROR)))
    assert whole.status == STATUS_TIMEOUT  # the first status that is not graded
    assert not whole.gradable
    data = whole.to_dict()
    assert data["score"] is None and data["status"] == STATUS_TIMEOUT
    assert [s["file"] for s in data["shaders"]] == ["ex1.vert", "ex2.vert", "ex3.vert", "ex4.vert"]
    assert SubmissionReport([]).status == STATUS_INVALID


def test_a_single_shaders_json_is_its_reports_and_a_sets_lists_its_shaders() -> None:
    alone = report(8.0)
    assert SubmissionReport.of(alone, "mine.vert").to_dict() == alone.to_dict()
    assert SubmissionReport.of(alone).shaders[0].exercises == (2,)
    widget = {"key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}
    origin = {"read_from": {"key_moves": "widget.json"}}
    shader = GradedShader("ex2.vert", (2,), alone, widget, origin)
    data = SubmissionReport([shader], "widget.json", ["two widget.json files"], single=False).to_dict()
    assert data["score"] == 8.0 and data["widget"] == "widget.json"
    assert data["problems"] == ["two widget.json files"]
    (written,) = data["shaders"]
    assert written["widget"]["key_moves"] == widget["key_moves"]
    assert written["widget"]["floor_wall_material"] is None
    assert written["widget"]["read_from"] == origin["read_from"]
    assert written["score"] == 8.0 and written["file"] == "ex2.vert"


def test_pictures_two_shaders_share_are_named_by_their_shaders() -> None:
    a, b = np.zeros((1, 1, 3), np.uint8), np.ones((1, 1, 3), np.uint8)
    shaders = [
        GradedShader("ex1.vert", (1,), report(1.0, images={"ex2_student": a, "ex1_student": a})),
        GradedShader("dir/ex2.vert", (2,), report(1.0, images={"ex2_student": b})),
    ]
    images = SubmissionReport(shaders, single=False).images
    assert set(images) == {"ex1_student", "ex1_ex2_student", "ex2_ex2_student"}
    assert images["ex2_ex2_student"] is b and images["ex1_ex2_student"] is a


def test_a_mistakes_headline_is_the_same_from_the_record_and_from_its_json() -> None:
    priced = MistakeMatch("spec_blue", "Blue highlight", "", 0.9, costs={"specular": 1.5, "guards": 1.0})
    result = exercise(2, 7.5, mistake=priced)
    headline = mistake_headline(result)
    assert headline == (
        "Mistake: Blue highlight. It costs 2.5 points (The specular highlight; The specular guards)."
    )
    assert mistake_headline(report_of(result).to_dict()["exercises"][0]) == headline
    one = MistakeMatch("x", "One", "", 1.0, costs={"unknown_check": 1.0})
    assert (
        mistake_headline(exercise(2, 9.0, mistake=one)) == "Mistake: One. It costs 1 point (unknown_check)."
    )
    almost_one = MistakeMatch("z", "Almost one", "", 1.0, costs={"a": 0.333, "b": 0.666})
    assert mistake_headline(exercise(2, 9.0, mistake=almost_one)).startswith(
        "Mistake: Almost one. It costs 1 point "
    )
    unpriced = MistakeMatch("y", "Swapped keys", "", 0.8)
    assert mistake_headline(exercise(2, 9.0, mistake=unpriced)) == "Likely mistake: Swapped keys."


def test_a_mistake_owns_the_checks_it_names_even_when_joined() -> None:
    joined = MistakeMatch("ambient_missing+spec_blue", "Two", "", 1.0)
    check = CheckResult("c", "C", 0.0, 1.0, False, "", {"mistake": "spec_blue"})
    other = CheckResult("d", "D", 0.0, 1.0, False, "", {"mistake": "spec"})
    assert joined.owns(check) and not joined.owns(other)
    assert not joined.owns(CheckResult("e", "E", 0.0, 1.0, False, ""))


def report_of(result: ExerciseResult) -> Report:
    return Report(result.score, result.max_score, STATUS_GRADED, CompileResult(ok=True), [result])
