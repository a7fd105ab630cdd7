"""The scoring stage: an exercise's checks summed into its score, a submission's exercises into
its total. Points are rounded to two decimals here, once, and every output shows them as they are."""

from __future__ import annotations

from collections.abc import Sequence

from grader.grading.exercises import Exercise
from grader.report.records import CheckResult, ExerciseResult


def exercise_result(exercise: Exercise, checks: list[CheckResult], left_out: int) -> ExerciseResult:
    """The exercise's result from its checks. Where image checks were skipped (the settings
    turn them off) the other checks stand for the whole exercise."""
    score = sum(c.score for c in checks)
    graded = sum(c.max_score for c in checks)
    if graded < exercise.max_score:
        score = score * exercise.max_score / graded
    return ExerciseResult(
        exercise=exercise.number,
        title=exercise.title,
        score=round(score, 2),
        max_score=exercise.max_score,
        checks=checks,
        samples_left_out=left_out,
    )


def total(results: Sequence[ExerciseResult]) -> float:
    return round(sum(r.score for r in results), 2)
