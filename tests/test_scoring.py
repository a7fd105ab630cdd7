"""The scoring stage (grader/grading/scoring.py) and the partial credit of a check
(grader/grading/compare.py): pure functions of the checks' results, no engine at all."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import assert_no_gl
from grader.grading.compare import IMAGE_PASS_FRACTION, PASS_FRACTION, partial_credit
from grader.grading.exercises import Check, Exercise
from grader.grading.scoring import exercise_result, total
from grader.report.records import CheckResult, ExerciseResult

pytestmark = pytest.mark.usefixtures("no_gl")


def check(name: str, points: float, kind: str = "capture") -> Check:
    return Check(
        name, name.title(), points, kind, ("default",), ("figure",), "all", "color", f"{name} is wrong"
    )


# Points as in exercise 2: capture checks and one image check, 10 in all.
EXERCISE = Exercise(
    number=2,
    title="Phong",
    summary="",
    reference=Path("ex2.vert"),
    host={},
    variants=({"name": "default"},),
    checks=(
        check("diffuse", 2.0),
        check("specular", 3.0),
        check("guards", 4.0),
        check("image", 1.0, "image"),
    ),
)


def result(name: str, score: float, points: float) -> CheckResult:
    return CheckResult(name, name.title(), score, points, score >= points, "" if score >= points else "wrong")


def test_no_test_here_can_make_a_gl_context() -> None:
    assert_no_gl()


def test_an_exercise_scores_the_sum_of_its_checks() -> None:
    checks = [result("diffuse", 2.0, 2.0), result("specular", 1.25, 3.0), result("guards", 0.0, 4.0)]
    checks.append(result("image", 0.5, 1.0))
    found = exercise_result(EXERCISE, checks, left_out=7)
    assert found.score == 3.75 and found.max_score == 10.0 == EXERCISE.max_score
    assert found.exercise == 2 and found.title == "Phong"
    assert found.checks is checks and found.samples_left_out == 7
    assert found.mistake is None and found.status == "graded"


def test_skipped_image_checks_scale_the_others_to_the_full_points() -> None:
    """Without the image check (1 of 10 points) the other 9 points stand for all 10."""
    checks = [result("diffuse", 2.0, 2.0), result("specular", 3.0, 3.0), result("guards", 4.0, 4.0)]
    assert exercise_result(EXERCISE, checks, 0).score == 10.0
    checks[2] = result("guards", 1.0, 4.0)
    assert exercise_result(EXERCISE, checks, 0).score == round(6.0 * 10 / 9, 2) == 6.67


def test_points_are_rounded_to_two_decimals_once() -> None:
    checks = [result("diffuse", 2 / 3, 2.0), result("specular", 1 / 3, 3.0), result("guards", 4.0, 4.0)]
    checks.append(result("image", 0.006, 1.0))
    assert exercise_result(EXERCISE, checks, 0).score == 5.01
    # Once, on the sum: three checks of 0.004 each make 0.01, not three times 0.
    tiny = [
        result(name, 0.004, points) for name, points in (("diffuse", 2.0), ("specular", 3.0), ("guards", 4.0))
    ]
    assert exercise_result(EXERCISE, [*tiny, result("image", 0.0, 1.0)], 0).score == 0.01


def test_a_full_exercise_is_not_scaled() -> None:
    """Every check graded: the sum as it is, even when it is far from the maximum."""
    checks = [result("diffuse", 0.1, 2.0), result("specular", 0.2, 3.0), result("guards", 0.0, 4.0)]
    checks.append(result("image", 0.0, 1.0))
    assert exercise_result(EXERCISE, checks, 0).score == 0.3


def test_total_sums_the_exercises_rounded() -> None:
    results = [
        ExerciseResult(1, "Lambert", 0.1, 10.0, []),
        ExerciseResult(2, "Phong", 0.2, 10.0, []),
        ExerciseResult(3, "Plastic", 9.125, 10.0, []),
    ]
    assert total(results[:2]) == 0.3  # not 0.30000000000000004
    assert total(results) == 9.43
    assert total([]) == 0


@pytest.mark.parametrize(
    ("fraction", "score"),
    [
        (1.0, 2.5),
        (PASS_FRACTION, 2.5),  # exactly the pass fraction passes
        (0.9979, 1.25),  # just under: at most half, in proportion
        (0.5, 0.62),  # 0.625 rounded to two decimals
        (0.0, 0.0),
    ],
)
def test_partial_credit_is_full_at_the_pass_fraction_and_at_most_half_below(fraction, score) -> None:
    assert partial_credit(2.5, fraction) == score


def test_partial_credit_takes_the_image_checks_pass_fraction() -> None:
    assert IMAGE_PASS_FRACTION < PASS_FRACTION
    assert partial_credit(1.0, IMAGE_PASS_FRACTION, IMAGE_PASS_FRACTION) == 1.0
    assert partial_credit(1.0, IMAGE_PASS_FRACTION) == 0.5  # the capture checks' stricter fraction
    assert partial_credit(1.0, 0.99, IMAGE_PASS_FRACTION) == 0.49  # 0.495 rounded
