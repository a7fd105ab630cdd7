"""Host states of the exercises (grader/grading/variants.py): seeded draws that repeat for a seed
and change with it, every variant of an exercise's TOML with its count and within its ranges,
key presses that move the light by the widget's moves, and the base state's floor/wall material.
Pure Python over the scene's data: no EGL."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
import pytest

from conftest import BLUE_PLASTIC
from grader.engine.scene import HostState, Scene
from grader.grading.exercises import Exercise
from grader.grading.variants import base_state, variant_states
from grader.submission.widget import parse_widget

SEED = 1234

pytestmark = pytest.mark.usefixtures("no_gl")


def expected_count(spec: dict[str, Any]) -> int:
    """How many states a variant's spec asks for at scale 1: its count, one state per
    `capture_every` presses, or one fixed state."""
    if "presses" in spec:
        return len(spec["presses"]) // int(spec.get("capture_every", 1))
    return int(spec.get("count", 1))


def test_the_same_seed_gives_the_same_states_and_another_seed_others(
    exercises: dict[int, Exercise], scene: Scene
) -> None:
    for exercise in exercises.values():
        first = variant_states(exercise, scene, SEED)
        assert variant_states(exercise, scene, SEED) == first
    camera = [s for s in variant_states(exercises[2], scene, SEED) if s.variant == "camera"]
    other = [s for s in variant_states(exercises[2], scene, SEED + 1) if s.variant == "camera"]
    assert len(camera) == len(other)
    assert all(a.angle_y != b.angle_y for a, b in zip(camera, other, strict=True))


def test_every_variant_appears_with_its_count_in_file_order(
    exercises: dict[int, Exercise], scene: Scene
) -> None:
    for exercise in exercises.values():
        states = variant_states(exercise, scene, SEED)
        names = [str(spec["name"]) for spec in exercise.variants]
        assert Counter(s.variant for s in states) == {
            str(spec["name"]): expected_count(spec) for spec in exercise.variants
        }
        # In file order: the variants' first states follow the TOML's order.
        assert list(dict.fromkeys(s.variant for s in states)) == names
        counted = [s for s in states if s.variant == "camera"]
        assert [s.label for s in counted] == [f"camera {i + 1}" for i in range(len(counted))]


def test_drawn_values_stay_within_the_variants_ranges(exercises: dict[int, Exercise], scene: Scene) -> None:
    materials = len(scene.figure.materials)
    checked = Counter[str]()
    for exercise in exercises.values():
        specs = {str(spec["name"]): spec for spec in exercise.variants}
        for state in variant_states(exercise, scene, SEED):
            spec = specs[state.variant]
            for field in ("angle_y", "angle_x"):
                if field in spec:
                    low, high = spec[field]
                    assert low <= getattr(state, field) <= high
                    checked[field] += 1
            if "rotate" in spec:
                assert state.model_rotation is not None
                angle, axis = state.model_rotation
                assert spec["rotate"][0] <= angle <= spec["rotate"][1]
                assert np.linalg.norm(axis) == pytest.approx(1.0)
                checked["rotate"] += 1
            if "scale" in spec:
                assert all(spec["scale"][0] <= s <= spec["scale"][1] for s in state.model_scale)
            if "model_specular" in spec:
                low, high = spec["model_specular"]
                assert state.model_specular is not None and len(state.model_specular) == materials
                assert all(r == g == b and low <= r <= high for r, g, b in state.model_specular)
                checked["model_specular"] += 1
            if "model_shininess" in spec:
                low, high = spec["model_shininess"]
                assert state.model_shininess is not None and len(state.model_shininess) == materials
                assert all(low <= s <= high for s in state.model_shininess)
            if "model_ambient" in spec:
                assert state.model_ambient is not None and len(state.model_ambient) == materials
                low, high = spec["model_ambient"]
                assert all(low <= c <= high for colour in state.model_ambient for c in colour)
            if "light_position" in spec:
                box = spec["light_position"]
                assert all(b[0] <= p <= b[1] for p, b in zip(state.light_position, box, strict=True))
                assert np.linalg.norm(state.light_position) > 1.3  # away from the figure
                checked["light_position"] += 1
            for field in ("light_color", "ambient_light"):
                if field in spec:
                    low, high = spec[field]
                    assert all(low <= c <= high for c in getattr(state, field))
    # The lab's files do exercise each kind of range checked above.
    assert set(checked) == {"angle_y", "angle_x", "rotate", "model_specular", "light_position"}


def test_exercises_with_the_same_variant_share_its_draws(
    exercises: dict[int, Exercise], scene: Scene
) -> None:
    def camera(exercise: Exercise) -> dict[str, Any]:
        return next(spec for spec in exercise.variants if spec["name"] == "camera")

    assert camera(exercises[2]) == camera(exercises[3])  # the files say so: the captures are shared

    def angles(n: int) -> list[tuple[float, float]]:
        states = variant_states(exercises[n], scene, SEED)
        return [(s.angle_y, s.angle_x) for s in states if s.variant == "camera"]

    assert angles(2) == angles(3)
    assert angles(2) != angles(4)  # exercise 4's cameras have other ranges


def test_key_presses_move_the_light_by_the_widgets_moves(
    exercises: dict[int, Exercise], scene: Scene
) -> None:
    ex6 = exercises[6]
    moves = {"K": (-0.25, 0.0, 0.0), "L": (0.5, 0.0, 0.0)}
    start = np.array(base_state(ex6, scene, None).light_position)
    spec = next(s for s in ex6.variants if s["name"] == "keys")
    every = int(spec["capture_every"])
    keys = [s for s in variant_states(ex6, scene, SEED, key_moves=moves) if s.variant == "keys"]
    assert len(keys) == len(spec["presses"]) // every
    for number, state in enumerate(keys, 1):
        pressed = spec["presses"][: number * every]
        expected = (
            start + pressed.count("K") * np.array(moves["K"]) + pressed.count("L") * np.array(moves["L"])
        )
        np.testing.assert_allclose(state.light_position, expected, atol=1e-5)
        assert f"after {number * every} presses" in state.label


def test_without_key_moves_the_exercises_default_step_is_used(
    exercises: dict[int, Exercise], scene: Scene
) -> None:
    ex6 = exercises[6]
    step = float(ex6.host["default_key_step"])
    widget_step = variant_states(ex6, scene, SEED, key_moves={"K": (-step, 0, 0), "L": (step, 0, 0)})
    assert variant_states(ex6, scene, SEED) == widget_step
    doubled = variant_states(ex6, scene, SEED, key_moves={"K": (-2 * step, 0, 0), "L": (2 * step, 0, 0)})
    first = next(s for s in widget_step if s.variant == "shiny_keys")  # K only: the light goes to X-
    first_doubled = next(s for s in doubled if s.variant == "shiny_keys")
    start = base_state(ex6, scene, None).light_position[0]
    assert first.light_position[0] < start
    assert first_doubled.light_position[0] - start == pytest.approx(2 * (first.light_position[0] - start))


def test_scale_multiplies_the_counts_but_keeps_fixed_states_single(
    exercises: dict[int, Exercise], scene: Scene
) -> None:
    ex2 = exercises[2]
    halved = Counter(s.variant for s in variant_states(ex2, scene, SEED, scale=0.5))
    for spec in ex2.variants:
        if "count" in spec:
            assert halved[spec["name"]] == max(1, round(int(spec["count"]) * 0.5))
        else:
            assert halved[spec["name"]] == 1
    doubled = Counter(s.variant for s in variant_states(ex2, scene, SEED, scale=2.0))
    assert doubled["default"] == 1
    camera = next(spec for spec in ex2.variants if spec["name"] == "camera")
    assert doubled["camera"] == 2 * int(camera["count"])


def test_the_base_state_takes_the_widgets_material_only_where_the_exercise_says(
    exercises: dict[int, Exercise], scene: Scene
) -> None:
    material = parse_widget({"floor_wall_material": {**BLUE_PLASTIC, "shin": 42}}).floor_wall_material
    assert material is not None
    assert exercises[3].host["floor_wall_material"] == "widget"
    assert exercises[2].host["floor_wall_material"] == "default"
    assert base_state(exercises[3], scene, material).floor_wall_material == material
    assert base_state(exercises[3], scene, None).floor_wall_material == scene.reference_plastic
    assert base_state(exercises[2], scene, material).floor_wall_material == scene.default_floor_material
    # Every state of the exercise is drawn from that base.
    states: list[HostState] = variant_states(exercises[3], scene, SEED, floor_wall=material)
    assert {s.floor_wall_material for s in states} == {material}
    ex1 = base_state(exercises[1], scene, None)
    assert ex1.figure_specular is False
    assert ex1.light_position == tuple(exercises[1].host["light_position"])
