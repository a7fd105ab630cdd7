"""Each reference shader gets full marks on its exercise and on every earlier exercise it
applies to; the exercise 6 one on all six."""

from __future__ import annotations

import pytest

from conftest import FULL_WIDGET, REFERENCES, grade_file

APPLIES_TO = {1: [1], 2: [1, 2], 3: [1, 2, 3], 4: [4], 5: [1, 2, 3, 4, 5], 6: [1, 2, 3, 4, 5, 6]}


@pytest.mark.parametrize("number", sorted(APPLIES_TO))
def test_reference_gets_full_marks(grader, number):
    report = grade_file(grader, REFERENCES / f"ex{number}.vert", APPLIES_TO[number], FULL_WIDGET)
    assert report.status == "graded"
    failed = [(e.exercise, c.name, c.message) for e in report.exercises for c in e.checks if not c.passed]
    assert failed == []
    assert report.score == report.max_score == 10 * len(APPLIES_TO[number])
    assert not [f for f in report.findings if f.kind != "info"]


@pytest.mark.parametrize("seed", [1, 7, 123456])
def test_final_reference_full_marks_under_other_seeds(seed):
    from grader import Grader, Settings

    with Grader(Settings(seed=seed)) as g:
        report = grade_file(g, REFERENCES / "ex6.vert", None, FULL_WIDGET)
    assert report.score == report.max_score == 60


def test_widget_checks_score_zero_without_widget(grader):
    report = grade_file(grader, REFERENCES / "ex6.vert", [3, 6])
    by_exercise = {e.exercise: {c.name: c for c in e.checks} for e in report.exercises}
    material = by_exercise[3]["material"]
    keys = by_exercise[6]["keys"]
    assert material.score == 0 and "floor_wall_material" in material.message
    assert keys.score == 0 and "key_moves" in keys.message
    # The rendering checks still ran, with the reference plastic and a step of 0.1.
    assert by_exercise[3]["floor_wall"].passed
    assert by_exercise[6]["follows_light"].passed
