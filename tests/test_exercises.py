"""Exercises are data: every file in scenes/ loads, sums to 10 points, and gives reproducible
variants in which every check has samples to judge."""

from __future__ import annotations

import shutil

import pytest

from conftest import ROOT
from grader import SceneError, Settings
from grader.engine.scene import OBJECTS, Scene
from grader.grading.compare import sample_mask, stable_mask
from grader.grading.exercises import load_exercises
from grader.grading.variants import variant_states

SCENES = ROOT / "scenes"
EXERCISES = load_exercises(SCENES, ROOT / "reference_shaders")
SCENE = Scene.load(SCENES)


def test_six_exercises_of_ten_points():
    assert sorted(EXERCISES) == [1, 2, 3, 4, 5, 6]
    assert all(e.max_score == 10 for e in EXERCISES.values())


@pytest.mark.parametrize("number", sorted(EXERCISES))
def test_variants_are_seeded(number):
    exercise = EXERCISES[number]
    first = variant_states(exercise, SCENE, seed=42)
    assert first == variant_states(exercise, SCENE, seed=42)
    if len(first) > 1:
        assert first != variant_states(exercise, SCENE, seed=43)


@pytest.mark.parametrize("seed", [Settings().seed, 1, 99])
@pytest.mark.parametrize("number", sorted(EXERCISES))
def test_every_check_has_samples_to_judge(number, seed):
    exercise = EXERCISES[number]
    states = variant_states(exercise, SCENE, seed, SCENE.reference_plastic)
    from grader.oracle import evaluate

    for check in (c for c in exercise.checks if c.kind == "capture" and c.quantity == "color"):
        judged = 0
        for state in (s for s in states if s.variant in check.variants):
            for obj in check.objects:
                lighting = evaluate(SCENE, state, obj)
                judged += int((sample_mask(check.where, lighting) & stable_mask(lighting)).sum())
        # Distinct vertices: a corner that six triangles share is one sample, not six.
        assert judged >= 20, (check.name, judged)


def test_exercise_1_has_no_specular_anywhere():
    for state in variant_states(EXERCISES[1], SCENE, 5):
        for obj in OBJECTS:
            assert not state.attributes(SCENE, obj)["matspec"].any()


def test_key_presses_move_the_light_along_x():
    states = [
        s
        for s in variant_states(EXERCISES[6], SCENE, 5, key_moves={"K": (-0.2, 0, 0), "L": (0.2, 0, 0)})
        if s.variant == "keys"
    ]
    xs = [s.light_position[0] for s in states]
    assert xs[0] < 1.0 and min(xs) < -2 and xs[-1] > min(xs)
    assert all(s.light_position[1:] == (1.0, 1.0) for s in states)


def test_a_teachers_edit_changes_the_weights(tmp_path):
    scenes = tmp_path / "scenes"
    shutil.copytree(SCENES, scenes)
    path = scenes / "exercises" / "ex1.toml"
    path.write_text(path.read_text().replace("points = 2.0", "points = 4.5", 1))
    assert load_exercises(scenes, ROOT / "reference_shaders")[1].max_score == 12.5


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (('kind = "image"', 'kind = "pixels"'), r"check 'image'\.kind: Input should be 'capture'"),
        (('where = "diffuse"', 'where = "sometimes"'), r"check 'diffuse'\.where: Input should be 'all'"),
        (('variants = ["model"]', 'variants = ["nope"]'), "unknown variants"),
        (('reference = "ex1.vert"', 'reference = "missing.vert"'), "not found"),
    ],
)
def test_broken_exercise_files_say_why(tmp_path, edit, words):
    scenes = tmp_path / "scenes"
    shutil.copytree(SCENES, scenes)
    path = scenes / "exercises" / "ex1.toml"
    path.write_text(path.read_text().replace(*edit, 1))
    with pytest.raises(SceneError, match=words):
        load_exercises(scenes, ROOT / "reference_shaders")


@pytest.mark.parametrize("scale", [0.17, 0.5, 2.0])
def test_variant_scale_multiplies_counts_and_keeps_a_fixed_state_single(scale):
    exercise = EXERCISES[2]
    states = variant_states(exercise, SCENE, Settings().seed, scale=scale)
    by_variant: dict[str, int] = {}
    for state in states:
        by_variant[state.variant] = by_variant.get(state.variant, 0) + 1
    for spec in exercise.variants:
        want = max(1, round(int(spec["count"]) * scale)) if "count" in spec else 1
        assert by_variant[spec["name"]] == want, spec["name"]
    assert len({s.label for s in states}) == len(states)  # no state drawn twice
