"""The checks that need no capture (grader/grading/judge.py): the floor/wall material and the K/L
key moves judged from the widget values, with a part of the points per criterion met and the
mistake each failure names, and the light uniforms judged from a LightUniforms. No EGL."""

from __future__ import annotations

from typing import Any

import pytest

from conftest import BLUE_PLASTIC, FULL_WIDGET
from grader.engine.host import LightUniforms
from grader.engine.scene import Scene
from grader.grading.exercises import Check, Exercise
from grader.grading.judge import MISTAKE_TITLES, judge_floor_wall_material, judge_keys, judge_light_uniforms
from grader.report.records import CheckResult
from grader.submission.widget import Widget, parse_widget

pytestmark = pytest.mark.usefixtures("no_gl")


def of_kind(exercise: Exercise, kind: str) -> Check:
    return next(c for c in exercise.checks if c.kind == kind)


def material(scene: Scene, exercises: dict[int, Exercise], **changes: Any) -> CheckResult:
    widget = parse_widget({"floor_wall_material": {**BLUE_PLASTIC, **changes}})
    return judge_floor_wall_material(of_kind(exercises[3], "floor_wall_material"), widget, scene)


def keys(exercises: dict[int, Exercise], moves: dict[str, list[float]] | None) -> CheckResult:
    widget = Widget() if moves is None else parse_widget({"key_moves": moves})
    return judge_keys(of_kind(exercises[6], "keys"), widget, exercises[6])


def test_shiny_blue_plastic_gets_every_point(scene: Scene, exercises: dict[int, Exercise]) -> None:
    check = of_kind(exercises[3], "floor_wall_material")
    result = material(scene, exercises)
    assert (result.name, result.title) == (check.name, check.title)
    assert result.passed and result.score == result.max_score == check.points
    assert result.message == "" and result.details == {}


def test_no_material_scores_nothing_and_shows_the_reference_plastic(
    scene: Scene, exercises: dict[int, Exercise]
) -> None:
    check = of_kind(exercises[3], "floor_wall_material")
    result = judge_floor_wall_material(check, Widget(), scene)
    assert not result.passed and result.score == 0.0 and result.max_score == check.points
    assert result.details == {"mistake": "no_material"}
    assert str(list(scene.reference_plastic.diff)) in result.message


@pytest.mark.parametrize(
    ("changes", "mistake", "met", "says"),
    [
        ({"spec": [0, 0, 1]}, "spec_blue", 3, "is blue"),
        ({"spec": [0.1, 0.1, 0.1]}, "floor_not_shiny", 3, "too weak"),
        ({"amb": [0, 0, 0.8]}, "ambient_as_strong", 3, "as strong as the diffuse"),
        ({"diff": [0.8, 0, 0]}, "not_blue", 3, "not clearly blue"),
        ({"shin": 2}, None, 3, "not a plastic's"),
        # Two faults: half the points, the weak highlight named before the strong ambient.
        ({"spec": [0.1, 0.1, 0.1], "amb": [0.9, 0.9, 0.9]}, "floor_not_shiny", 2, "as strong as"),
    ],
)
def test_a_material_gets_a_quarter_of_the_points_per_criterion_met(
    scene: Scene,
    exercises: dict[int, Exercise],
    changes: dict[str, Any],
    mistake: str | None,
    met: int,
    says: str,
) -> None:
    result = material(scene, exercises, **changes)
    assert not result.passed
    assert result.score == round(result.max_score * met / 4, 2)
    assert result.details == ({"mistake": mistake} if mistake else {})
    assert says in result.message
    if mistake:
        assert mistake in MISTAKE_TITLES


def test_the_keys_check_passes_ks_and_ls_moves_along_x(exercises: dict[int, Exercise]) -> None:
    result = keys(exercises, FULL_WIDGET["key_moves"])
    assert result.passed and result.score == result.max_score == of_kind(exercises[6], "keys").points
    assert result.message == "" and result.details == {}


@pytest.mark.parametrize(
    ("moves", "mistake", "met", "says"),
    [
        ({"K": [0.1, 0, 0], "L": [-0.1, 0, 0]}, "swapped_keys", 2, "swapped"),
        ({"K": [-0.1, 0.1, 0], "L": [0.1, 0, 0]}, None, 3, "along X only"),
        ({"K": [-2, 0, 0], "L": [2, 0, 0]}, None, 3, "between 0.01 and 1"),
        ({"K": [-0.1, 0, 0], "L": [-0.1, 0, 0]}, None, 3, "towards X+"),
    ],
)
def test_wrong_key_moves_lose_a_quarter_per_criterion(
    exercises: dict[int, Exercise], moves: dict[str, list[float]], mistake: str | None, met: int, says: str
) -> None:
    result = keys(exercises, moves)
    assert not result.passed
    assert result.score == round(result.max_score * met / 4, 2)
    assert result.details == ({"mistake": mistake} if mistake else {})
    assert says in result.message


def test_missing_key_moves_score_nothing_and_say_the_step_used(exercises: dict[int, Exercise]) -> None:
    step = float(exercises[6].host["default_key_step"])
    for moves in (None, {"K": [-0.1, 0, 0]}):
        result = keys(exercises, moves)
        assert not result.passed and result.score == 0.0
        assert result.details == {"mistake": "no_key_moves"}
        assert f"a step of {step:g}" in result.message


def test_light_uniforms_need_both_the_position_and_the_colour(exercises: dict[int, Exercise]) -> None:
    check = of_kind(exercises[5], "light_uniforms")
    both = judge_light_uniforms(check, LightUniforms("posFocus", "colorFocus", "llumAmbient"))
    assert both.passed and both.score == check.points and both.details == {}

    no_colour = judge_light_uniforms(check, LightUniforms("posFocus", None, None))
    assert not no_colour.passed and no_colour.score == round(check.points / 2, 2)
    assert no_colour.details == {"mistake": "light_color_ignored"}
    assert "colorFocus" in no_colour.message and "posFocus" not in no_colour.message

    no_position = judge_light_uniforms(check, LightUniforms(None, "colorFocus", None))
    assert no_position.score == round(check.points / 2, 2)
    assert no_position.details == {"mistake": "light_hardcoded"}

    neither = judge_light_uniforms(check, LightUniforms(None, None, None))
    assert neither.score == 0.0 and neither.details == {"mistake": "light_hardcoded"}
    assert "posFocus" in neither.message and "colorFocus" in neither.message
