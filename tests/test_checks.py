"""The check stage (grader/grading/checks.py) on a reference side built on the numpy fake engine:
capture checks with their weights, partial credit and worst sample, the widget and image checks,
without EGL, in milliseconds."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from conftest import assert_no_gl, warm_reference
from grader import Settings
from grader.engine.fake import REFERENCES, FakeEngine, FakeProgram, FakeShader
from grader.engine.host import find_light_uniforms
from grader.engine.protocol import Draw
from grader.engine.scene import HostState, Scene
from grader.errors import GradingTimeout, SceneError
from grader.grading.capture import Captures, StudentRun, differences
from grader.grading.checks import capture_check, describe_sample, image_check, run_checks
from grader.grading.exercises import Check, Exercise
from grader.grading.judge import judge_floor_wall_material, judge_keys, judge_light_uniforms
from grader.grading.reference import ReferenceSide
from grader.submission.widget import Widget, parse_widget

SETTINGS = Settings(image_size=64)
FOREVER = float("inf")
"""A deadline that never passes."""


pytestmark = pytest.mark.usefixtures("no_gl")


@pytest.fixture(scope="module")
def engine() -> FakeEngine:
    return FakeEngine.for_lab(SETTINGS)


@pytest.fixture(scope="module")
def ref(engine: FakeEngine, scene: Scene, ex2: Exercise) -> ReferenceSide:
    side = warm_reference(SETTINGS, scene, engine, ex2)
    side.image(ex2, side.states(ex2, Widget(), SETTINGS.seed)[0])
    return side


@pytest.fixture(scope="module")
def states(ref: ReferenceSide, ex2: Exercise) -> list[HostState]:
    return ref.states(ex2, Widget(), SETTINGS.seed)


def student(engine: FakeEngine, scene: Scene, source: str, keep_images: bool = False) -> StudentRun:
    program = engine.compile(source)
    return StudentRun(program, find_light_uniforms(program.interface, scene), "SCA", Captures(keep_images))


def named(exercise: Exercise, name: str) -> Check:
    return next(c for c in exercise.checks if c.name == name)


def vector(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in values) + ")"


@dataclass(frozen=True, eq=False)
class Shifted:
    """Exercise 2's reference with gl_Position moved at some of Patricio's samples (rows of his
    distinct draw), each by its own amount: a shader wrong at those vertices alone."""

    rows: np.ndarray
    offsets: np.ndarray
    samples: int  # Patricio's distinct vertices, the rows of his draw
    model: FakeShader = REFERENCES[2]

    def run(self, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
        colors, positions = self.model.run(draw)
        if draw.vertex_count == self.samples:
            positions[self.rows] += self.offsets[:, None].astype(np.float32)
        return colors, positions


def test_no_test_here_can_make_a_gl_context() -> None:
    assert_no_gl()


@pytest.mark.parametrize(
    "name", ["position", "diffuse", "specular", "highlight_moves", "guards", "normals", "ambient"]
)
def test_a_capture_check_passes_on_the_reference(ref, engine, scene, ex2, states, name) -> None:
    check = named(ex2, name)
    run = student(engine, scene, ex2.reference_source)
    result, left_out = capture_check(ref, ex2, check, states, run, FOREVER)
    assert result.passed and result.score == result.max_score == check.points
    assert result.message == "" and "worst" not in result.details
    assert result.details["agree"] == result.details["samples"] > 0
    assert result.details["left_out"] == left_out
    assert not run.failed_samples


@pytest.mark.parametrize(
    ("name", "knobs", "failing"),
    [
        ("position", "reversed_matrices=on", {"position"}),
        ("specular", "specular=off", {"specular", "highlight_moves"}),
        ("guards", "specular_guard=off", {"guards"}),
        ("normals", "normal=model_view", {"normals"}),
        ("ambient", "ambient=off", {"ambient", "light_position"}),
    ],
)
def test_a_capture_check_fails_with_at_most_half_on_a_variant_that_breaks_its_subject(
    ref, engine, scene, ex2, states, name, knobs, failing
) -> None:
    """The check fails, at most half its points, with its message and an example; the checks
    of what the variant leaves alone pass."""
    run = student(engine, scene, f"fake: ex2 {knobs}")
    results = {
        c.name: capture_check(ref, ex2, c, states, run, FOREVER)[0] for c in ex2.checks if c.kind == "capture"
    }
    assert {n for n, r in results.items() if not r.passed} == failing
    result = results[name]
    assert 0 <= result.score <= named(ex2, name).points / 2
    assert result.details["agree"] < result.details["samples"]
    assert result.message.startswith(named(ex2, name).message) and "For example" in result.message
    quantity = named(ex2, name).quantity
    assert run.failed_samples and {q for _, _, q, _ in run.failed_samples} >= {quantity}


def test_samples_count_the_drawn_vertices_they_stand_for(ref, engine, scene, ex2, states) -> None:
    """gl_Position wrong at 60 of Patricio's distinct vertices: the check counts the drawn
    vertices they stand for, and its partial credit is half the weighted fraction that agrees."""
    check = named(ex2, "position")
    weights = scene.weights("figure")
    bad = np.arange(60)
    assert int(weights[bad].sum()) != len(bad)  # the weights make a difference here
    offsets = np.linspace(0.5, 0.9, len(bad))  # the last one the worst
    shader = Shifted(bad, offsets, len(scene.samples("figure").rows))
    program = FakeProgram("shifted", "shifted", REFERENCES[2].interface(), shader)  # type: ignore[arg-type]
    run = StudentRun(program, find_light_uniforms(program.interface, scene), "SCA", Captures(False))
    result, _ = capture_check(ref, ex2, check, states, run, FOREVER)

    judged = [s for s in states if s.variant in check.variants]
    drawn = scene.figure.vertex_count + len(scene.floor_positions) + len(scene.wall_positions)
    assert result.details["samples"] == len(judged) * drawn
    assert result.details["agree"] == len(judged) * (drawn - int(weights[bad].sum()))
    fraction = result.details["agree"] / result.details["samples"]
    assert not result.passed and 0 < result.score == round(check.points * 0.5 * fraction, 2) <= 0.5
    assert [(s, o, q) for s, o, q, _ in run.failed_samples] == [(s, "figure", "position") for s in judged]
    assert all(np.array_equal(index, bad) for *_, index in run.failed_samples)


def test_the_worst_sample_is_the_example_with_its_values(ref, engine, scene, ex2, states) -> None:
    check = named(ex2, "position")
    bad = np.array([3, 40, 7, 25])
    offsets = np.array([0.5, 0.6, 2.0, 0.7])  # the sample in row 7 is the worst
    shader = Shifted(bad, offsets, len(scene.samples("figure").rows))
    program = FakeProgram("shifted worst", "shifted-worst", REFERENCES[2].interface(), shader)  # type: ignore[arg-type]
    run = StudentRun(program, find_light_uniforms(program.interface, scene), "SCA", Captures(False))
    result, _ = capture_check(ref, ex2, check, states, run, FOREVER)

    worst = result.details["worst"]
    row = int(scene.samples("figure").rows[7])
    material = scene.figure.materials[int(scene.figure.material_index[row])].name
    # The same shift in every state (float32 rounding decides which state shows it most).
    assert (worst["object"], worst["vertex"]) == ("figure", row)
    state = next(s for s in states if s.label == worst["variant"])
    assert state.variant in check.variants
    assert worst["where"] == f"Patricio's vertex {row} (material {material}), {state.describe()}"
    expected = ref.outputs(ex2.reference_source, state, "figure")[1][7]
    assert np.allclose(worst["expected"], expected) and np.allclose(worst["got"], expected + 2.0)
    assert result.message == (
        f"{check.message} For example {worst['where']}: "
        f"expected {vector(expected)}, got {vector(expected + np.float32(2.0))}."
    )


def test_a_colour_check_shows_the_reference_and_the_students_colour(ref, engine, scene, ex2, states) -> None:
    """Ambient missing, judged with ambient on Patricio: the example is the largest error, with
    the reference's colour and the student's."""
    check = named(ex2, "ambient")
    run = student(engine, scene, "fake: ex2 ambient=off")
    result, _ = capture_check(ref, ex2, check, states, run, FOREVER)
    worst = result.details["worst"]
    state = next(s for s in states if s.label == worst["variant"])
    obj = worst["object"]
    rows = scene.samples("figure").rows
    sample = int(np.flatnonzero(rows == worst["vertex"])[0]) if obj == "figure" else worst["vertex"]
    found = differences(ref, ex2, run, state, obj, FOREVER)
    assert np.allclose(worst["expected"], found.reference[0][sample]) and max(worst["expected"]) > 0
    assert np.allclose(worst["got"], found.student[0][sample]) and max(worst["got"]) < max(worst["expected"])
    got = vector(found.student[0][sample])
    assert f"expected {vector(found.reference[0][sample])}, got {got}." in result.message
    largest = max(
        float(differences(ref, ex2, run, s, o, FOREVER).color_error[index].max())
        for s, o, _, index in run.failed_samples
    )
    assert np.isclose(float(np.abs(np.subtract(worst["expected"], worst["got"])).max()), largest, rtol=1e-5)


def test_run_checks_grades_every_check_in_order(ref, engine, scene, ex2, states) -> None:
    run = student(engine, scene, ex2.reference_source)
    results, left_out = run_checks(ref, ex2, states, run, Widget(), FOREVER)
    assert [r.name for r in results] == [c.name for c in ex2.checks]
    assert all(r.passed and r.score == c.points for r, c in zip(results, ex2.checks, strict=True))
    assert left_out == sum(r.details.get("left_out", 0) for r in results)


BLUE_SPEC = {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [0, 0, 1], "shin": 100}


@pytest.mark.parametrize(
    ("number", "source", "widget", "mistake"),
    [
        (3, None, {"floor_wall_material": BLUE_SPEC}, "spec_blue"),
        (3, None, {}, "no_material"),
        (6, None, {"key_moves": {"K": [0.1, 0, 0], "L": [-0.1, 0, 0]}}, "swapped_keys"),
        (5, "fake: ex5 light_position=1,0,1", {}, "light_hardcoded"),
        (5, "fake: ex5 light_color=1,1,1", {}, "light_color_ignored"),
    ],
)
def test_run_checks_judges_the_widget_checks(
    ref, engine, scene, exercises, number, source, widget, mistake
) -> None:
    """The floor/wall material, the keys and the light uniforms are judged by their own judges,
    on the widget values and the program's uniforms; no capture is drawn for them."""
    exercise = exercises[number]
    exercise = replace(
        exercise, checks=tuple(c for c in exercise.checks if c.kind not in ("capture", "image"))
    )
    given = parse_widget(widget)
    run = student(engine, scene, source or exercise.reference_source)
    results, left_out = run_checks(
        ref, exercise, ref.states(exercise, given, SETTINGS.seed), run, given, FOREVER
    )
    judges = {
        "floor_wall_material": lambda c: judge_floor_wall_material(c, given, scene),
        "keys": lambda c: judge_keys(c, given, exercise),
        "light_uniforms": lambda c: judge_light_uniforms(c, run.lights),
    }
    assert results == [judges[c.kind](c) for c in exercise.checks] and len(results) == 1
    assert not results[0].passed and results[0].details["mistake"] == mistake
    assert left_out == 0 and not run.captures.outputs


def test_run_checks_skips_the_image_checks_when_the_settings_turn_them_off(
    ref, engine, scene, exercises
) -> None:
    exercise = exercises[3]
    exercise = replace(
        exercise, checks=tuple(c for c in exercise.checks if c.kind in ("image", "floor_wall_material"))
    )
    assert {c.kind for c in exercise.checks} == {"image", "floor_wall_material"}
    widget = parse_widget({"floor_wall_material": BLUE_SPEC})
    states = ref.states(exercise, widget, SETTINGS.seed)
    off = ReferenceSide(replace(SETTINGS, image_checks=False), scene, lambda: engine)
    results = {}
    for side in (ref, off):
        run = student(engine, scene, exercise.reference_source, keep_images=True)
        results[side.settings.image_checks] = [
            r.name for r in run_checks(side, exercise, states, run, widget, FOREVER)[0]
        ]
        assert bool(run.images) == side.settings.image_checks
    assert results == {True: [c.name for c in exercise.checks], False: ["material"]}


def test_an_image_check_passes_on_the_reference_picture(ref, engine, scene, ex2, states) -> None:
    check = named(ex2, "image")
    run = student(engine, scene, ex2.reference_source)
    result = image_check(ref, ex2, check, states, run, FOREVER)
    assert result.passed and result.score == check.points and result.message == ""
    assert result.details == {"mismatch_fraction": 0.0, "variant": "default"}
    assert run.images == {}  # not asked for


def test_an_image_check_fails_on_another_picture_and_keeps_the_pictures(
    ref, engine, scene, ex2, states
) -> None:
    check = named(ex2, "image")
    run = student(engine, scene, "fake: ex2 ambient=off", keep_images=True)
    result = image_check(ref, ex2, check, states, run, FOREVER)
    assert not result.passed and 0 < result.score <= check.points / 2
    mismatch = result.details["mismatch_fraction"]
    assert 0.005 < mismatch < 1 and result.message == f"{check.message} {mismatch:.1%} of the pixels differ."
    assert set(run.images) == {"student", "reference", "difference"}
    assert all(image.shape == (64, 64, 3) for image in run.images.values())
    assert np.array_equal(run.images["reference"], ref.image(ex2, states[0]))
    assert not np.array_equal(run.images["student"], run.images["reference"])


def test_an_image_check_past_the_deadline_renders_nothing(ref, engine, scene, ex2, states) -> None:
    run = student(engine, scene, ex2.reference_source, keep_images=True)
    with pytest.raises(GradingTimeout):
        image_check(ref, ex2, named(ex2, "image"), states, run, deadline=0.0)
    assert run.images == {}


@pytest.mark.parametrize(("obj", "sample"), [("floor", 2), ("wall", 5)])
def test_a_floor_or_wall_sample_is_described_by_its_vertex(ref, states, obj, sample) -> None:
    got, want = np.array([0.1, 0.2, 0.3]), np.array([0.4, 0.5, 0.6])
    state = states[1]
    described = describe_sample(ref, (0.3, state, obj, sample, got, want))
    assert described == {
        "where": f"the {obj}'s vertex {sample}, {state.describe()}",
        "object": obj,
        "vertex": sample,
        "variant": state.label,
        "expected": [0.4, 0.5, 0.6],
        "got": [0.1, 0.2, 0.3],
    }
    assert "camera angleY" in described["where"]


def test_a_check_that_judges_no_sample_is_the_teachers_error(ref, engine, scene, ex2, states) -> None:
    """The floor's default material has no specular term: a check of the specular highlight on
    the floor would pass whatever the shader does, so it is refused, naming the check."""
    check = replace(named(ex2, "specular"), variants=("default",), objects=("floor",))
    with pytest.raises(SceneError, match=r"exercise 2's check 'specular' judges no sample on this model"):
        capture_check(ref, ex2, check, states, student(engine, scene, "fake: ex2"), FOREVER)
