"""The diagnosis stage (grader/grading/diagnosis.py) on a reference side built on the numpy fake
engine: which mistake's model reproduces the outputs and what it costs, the NaN and loop causes,
and their order, without EGL."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from conftest import assert_no_gl, warm_reference
from grader import Settings
from grader.engine.fake import FakeEngine, FakeProgram, FakeShader, parse_spec
from grader.engine.host import find_light_uniforms
from grader.engine.protocol import Draw
from grader.engine.scene import HostState, Scene
from grader.explain.search import explain
from grader.grading import scoring
from grader.grading.capture import Captures, StudentRun
from grader.grading.checks import run_checks
from grader.grading.compare import PASS_FRACTION
from grader.grading.diagnosis import (
    diagnose,
    judged_mistake,
    loop_mistake,
    nan_mistake,
    non_finite_findings,
)
from grader.grading.exercises import Exercise
from grader.grading.reference import ReferenceSide
from grader.report.records import CheckResult, ExerciseResult
from grader.submission.widget import Widget

SETTINGS = Settings(image_size=64, image_checks=False)  # the diagnosis looks at captures only
FOREVER = float("inf")


pytestmark = pytest.mark.usefixtures("no_gl")


@pytest.fixture(scope="module")
def engine() -> FakeEngine:
    return FakeEngine.for_lab(SETTINGS)


@pytest.fixture(scope="module")
def ref(engine: FakeEngine, scene: Scene, ex2: Exercise) -> ReferenceSide:
    return warm_reference(SETTINGS, scene, engine, ex2)


@pytest.fixture(scope="module")
def states(ref: ReferenceSide, ex2: Exercise) -> list[HostState]:
    return ref.states(ex2, Widget(), SETTINGS.seed)


def checked(
    ref: ReferenceSide, ex2: Exercise, states: list[HostState], program: FakeProgram, checks: tuple[str, ...]
) -> StudentRun:
    """A run of `program` through some of exercise 2's checks (those that fail, to keep it
    fast): the evidence a diagnosis starts from."""
    run = StudentRun(
        program,
        find_light_uniforms(program.interface, ref.scene),
        "SCA",
        Captures(False),
    )
    some = replace(ex2, checks=tuple(c for c in ex2.checks if c.name in checks))
    assert [c.name for c in some.checks] == [c.name for c in ex2.checks if c.name in checks] != []
    run_checks(ref, some, states, run, Widget(), FOREVER)
    return run


def graded(ref, engine, ex2, states, knobs: str, checks: tuple[str, ...]) -> StudentRun:
    return checked(ref, ex2, states, engine.compile(f"fake: ex2 {knobs}"), checks)


@dataclass(frozen=True, eq=False)
class Stained:
    """A model whose colour is magenta at some of Patricio's samples (rows of his distinct draw):
    a known mistake, and something else wrong at those vertices."""

    model: FakeShader
    rows: np.ndarray
    samples: int

    def run(self, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
        colors, positions = self.model.run(draw)
        if draw.vertex_count == self.samples:
            colors[self.rows] = (1.0, 0.0, 1.0)
        return colors, positions


def stained(scene: Scene, knobs: str, every: int) -> FakeProgram:
    model = parse_spec(f"fake: ex2 {knobs}")
    count = len(scene.samples("figure").rows)
    shader = Stained(model, np.arange(0, count, every), count)
    name = f"stained {knobs} {every}"
    return FakeProgram(name, name, model.interface(), shader)  # type: ignore[arg-type]


def exercise_result(*checks: CheckResult) -> ExerciseResult:
    return ExerciseResult(2, "Phong", sum(c.score for c in checks), 10.0, list(checks))


STAINED = ("diffuse", "specular", "ambient")
"""The checks a stained ambient-missing shader is run through: where the stains and the ambient show."""
SWAPPED = CheckResult("keys", "K and L", 0.0, 2.0, False, "K and L are swapped.", {"mistake": "swapped_keys"})


def test_no_test_here_can_make_a_gl_context() -> None:
    assert_no_gl()


@pytest.mark.parametrize(
    ("knobs", "checks", "mistake"),
    [
        ("ambient=off", ("ambient",), "ambient_missing"),
        ("ambient=light", ("diffuse", "ambient"), "ambient_without_matamb"),
        ("specular_guard=off", ("guards",), "specular_without_guard"),
        ("normal=model_view", ("normals",), "no_normal_matrix"),
        ("reversed_matrices=on", ("position",), "wrong_matrix_order"),
        ("light_view=off", ("diffuse", "specular"), "light_not_in_sco"),
        ("unlit=on", ("diffuse",), "untouched_skeleton"),
    ],
)
def test_the_mistake_whose_model_reproduces_the_outputs_is_named(
    ref, engine, ex2, states, knobs, checks, mistake
) -> None:
    run = graded(ref, engine, ex2, states, knobs, checks)
    assert run.failed_samples
    found = explain(ref, ex2, run, states, FOREVER)
    assert found is not None and [t.knob.id for t in found.turned] == [mistake]
    assert found.agreement >= PASS_FRACTION and found.alternatives == ()


@pytest.mark.parametrize(
    ("knobs", "mistake", "value", "tolerance"),
    [
        ("light_position=1,0,1", "wrong_light_position", (1.0, 0.0, 1.0), 1e-3),
        ("light_position=-0.5,2,0.25", "wrong_light_position", (-0.5, 2.0, 0.25), 1e-3),
        ("light_color=1,1,1", "light_color_ignored", (1.0, 1.0, 1.0), 1e-3),
        ("shininess=12", "shininess_fixed", (12.0,), 0.05),
    ],
)
def test_a_fitted_mistake_is_named_with_its_value(
    ref, engine, ex2, states, knobs, mistake, value, tolerance
) -> None:
    run = graded(ref, engine, ex2, states, knobs, ("diffuse", "specular"))
    found = explain(ref, ex2, run, states, FOREVER)
    assert found is not None and [t.knob.id for t in found.turned] == [mistake]
    assert found.turned[0].value == pytest.approx(value, abs=tolerance)


def test_two_mistakes_are_named_together_when_no_single_one_explains(ref, engine, ex2, states) -> None:
    run = graded(ref, engine, ex2, states, "ambient=off normalize_light=off", ("diffuse", "ambient"))
    found = explain(ref, ex2, run, states, FOREVER)
    assert found is not None
    assert [t.knob.id for t in found.turned] == ["light_vector_not_normalized", "ambient_missing"]


@pytest.mark.parametrize("every", [4, 60])
def test_outputs_no_model_reproduces_get_no_name(ref, scene, ex2, states, every) -> None:
    """Ambient missing, and something else wrong at some of Patricio's vertices (one in 60 is
    still many more than the checks' slack): no knob explains every sample, so none is named."""
    run = checked(ref, ex2, states, stained(scene, "ambient=off", every=every), STAINED)
    assert run.failed_samples
    assert explain(ref, ex2, run, states, FOREVER) is None


@pytest.mark.parametrize("knobs", ["reflect_flipped=on", "view_flipped=on"])
def test_mistakes_with_the_same_outputs_are_named_together(ref, engine, ex2, states, knobs) -> None:
    """reflect(L, N) and V = normalize(vertSCO) both negate R.V: either is named with the other
    as its alternative, in the order of the knobs."""
    program = engine.compile(f"fake: ex2 {knobs}")
    found = explain(ref, ex2, checked(ref, ex2, states, program, ("diffuse", "specular")), states, FOREVER)
    assert found is not None
    assert ([t.knob.id for t in found.turned], found.alternatives) == (
        ["reflect_wrong_sign"],
        ("view_vector_flipped",),
    )


def test_an_explained_mistake_costs_its_owning_check_and_no_other(ref, engine, ex2, states) -> None:
    program = engine.compile("fake: ex2 light_position=1,0,1")
    run = StudentRun(program, find_light_uniforms(program.interface, ref.scene), "SCA", Captures(False))
    checks, left_out = run_checks(ref, ex2, states, run, Widget(), FOREVER)
    before = scoring.exercise_result(ex2, checks, left_out)
    assert sum(not c.passed for c in before.checks) >= 3  # today's grading: several checks fail
    after = diagnose(ref, ex2, run, before, states, FOREVER)
    lost = {c.name: c.max_score - c.score for c in after.checks if c.score < c.max_score}
    # The image check is off here: the other checks stand for the exercise's 10 points.
    assert lost == {"light_position": 1.0} and after.score == round(8.5 * 10 / 9.5, 2)
    assert after.mistake is not None and after.mistake.costs == {"light_position": 1.0}
    owner = next(c for c in after.checks if c.name == "light_position")
    assert owner.message.startswith("The light is at (1.00, 0.00, 1.00) in SCA. ")
    assert "exercise 2 has it at (1.00, 1.00, 1.00) in SCA" in owner.message
    failed_before = {c.name for c in before.checks if not c.passed} - {"light_position"}
    explained = {c.name for c in after.checks if c.details.get("explained_by") == "wrong_light_position"}
    assert explained == failed_before


def test_missing_work_is_named_but_every_check_keeps_its_verdict(ref, engine, ex2, states) -> None:
    program = engine.compile("fake: ex2 specular=off")
    run = StudentRun(program, find_light_uniforms(program.interface, ref.scene), "SCA", Captures(False))
    checks, left_out = run_checks(ref, ex2, states, run, Widget(), FOREVER)
    before = scoring.exercise_result(ex2, checks, left_out)
    after = diagnose(ref, ex2, run, before, states, FOREVER)
    assert after.mistake is not None and after.mistake.id == "lambert_for_phong" and after.mistake.costs == {}
    assert after.checks == before.checks and after.score == before.score < 8


def test_nan_output_is_its_own_mistake_and_finding(ref, engine, ex2, states) -> None:
    run = graded(ref, engine, ex2, states, "rv_guard=off", ("diffuse", "guards"))
    assert run.non_finite and all(isinstance(s, HostState) for s in run.non_finite.values())
    found = nan_mistake(run)
    assert found is not None and found.id == "nan_output" and found.agreement == 1.0
    findings = non_finite_findings(ref, ex2, run)
    assert [(f.kind, f.exercise) for f in findings] == [("non_finite", 2)]
    message = findings[0].message
    assert message.startswith(f"Exercise 2: the shader writes NaN or Inf in {len(run.non_finite)} draws")
    assert "Patricio's Eyes" in message and "pow() of a negative base" in message


def test_a_shader_without_nan_has_no_nan_mistake_nor_finding(ref, engine, ex2, states) -> None:
    run = graded(ref, engine, ex2, states, "ambient=off", ("ambient",))
    assert run.failed_samples and not run.non_finite
    assert nan_mistake(run) is None and non_finite_findings(ref, ex2, run) == []


def test_unnormalized_vectors_overflowing_are_told_apart_from_nan(ref, engine, ex2, states) -> None:
    run = graded(ref, engine, ex2, states, "normalize_view=off specular_guard=off", ("specular", "guards"))
    message = non_finite_findings(ref, ex2, run)[0].message
    assert "overflowed to Inf" in message and "pow() of a negative base" not in message


def test_a_draw_far_slower_than_the_references_is_a_loop(ref, engine, monkeypatch) -> None:
    program = engine.compile("fake: ex2")
    run = StudentRun(program, find_light_uniforms(program.interface, ref.scene), "SCA", Captures(False))
    monkeypatch.setattr(ref, "fastest_figure_s", 0.001)
    assert loop_mistake(ref, run) is None  # nothing drawn yet
    run.captures.fastest_figure_s = 0.5
    found = loop_mistake(ref, run)
    assert found is not None and found.id == "endless_loop" and found.agreement == 1.0
    assert "at least 500 ms, 500x the reference's" in found.message
    run.captures.fastest_figure_s = 0.029  # under 30x the reference's
    assert loop_mistake(ref, run) is None
    monkeypatch.setattr(ref, "fastest_figure_s", 0.0001)  # 30x is 3 ms: the 20 ms floor holds
    run.captures.fastest_figure_s = 0.019
    assert loop_mistake(ref, run) is None
    run.captures.fastest_figure_s = 0.021
    assert loop_mistake(ref, run) is not None


def test_a_judged_check_names_its_mistake() -> None:
    found = judged_mistake(
        exercise_result(CheckResult("position", "gl_Position", 1.0, 1.0, True, ""), SWAPPED)
    )
    assert found is not None
    # Named as a mistake, not by the check's title (which says the goal).
    assert (found.id, found.title, found.message, found.agreement) == (
        "swapped_keys",
        "K and L are swapped",
        "K and L are swapped.",
        1.0,
    )
    passed = CheckResult("keys", "K and L", 2.0, 2.0, True, "", {"mistake": "swapped_keys"})
    plain = CheckResult("diffuse", "Diffuse", 0.0, 1.0, False, "wrong")
    assert judged_mistake(exercise_result(passed, plain)) is None


def test_diagnose_puts_a_loop_before_a_named_mistake_before_nan_before_a_judged_one(
    ref, engine, ex2, states, monkeypatch
) -> None:
    run = graded(ref, engine, ex2, states, "ambient=off", ("ambient",))
    result = exercise_result(SWAPPED)
    monkeypatch.setattr(ref, "fastest_figure_s", 0.001)
    run.captures.fastest_figure_s = 1.0
    run.non_finite[("figure", states[0].label)] = states[0]
    order = []
    for clear in (
        lambda: setattr(run.captures, "fastest_figure_s", FOREVER),
        run.failed_samples.clear,
        run.non_finite.clear,
        result.checks.clear,
    ):
        found = diagnose(ref, ex2, run, result, states, FOREVER).mistake
        order.append(found.id if found else None)
        clear()
    order.append(diagnose(ref, ex2, run, result, states, FOREVER).mistake)
    assert order == ["endless_loop", "ambient_missing", "nan_output", "swapped_keys", None]


def test_a_check_of_the_program_naming_the_same_mistake_is_not_charged_twice(ref, engine, exercises) -> None:
    """A light fixed in the shader: exercise 5's uniforms check names it (no posFocus uniform)
    and the model explains it; the light's check pays, the uniforms check does not again."""
    ex5 = exercises[5]
    states = ref.states(ex5, Widget(), SETTINGS.seed)
    program = engine.compile("fake: ex5 light_position=1,0,1")
    run = StudentRun(program, find_light_uniforms(program.interface, ref.scene), "SCA", Captures(False))
    checks, left_out = run_checks(ref, ex5, states, run, Widget(), FOREVER)
    before = scoring.exercise_result(ex5, checks, left_out)
    assert {c.name for c in before.checks if not c.passed} >= {"uniforms", "light_position"}
    after = diagnose(ref, ex5, run, before, states, FOREVER)
    assert after.mistake is not None and after.mistake.id == "light_hardcoded"
    assert {c.name for c in after.checks if not c.passed} == {"light_position"}
    assert next(c for c in after.checks if c.name == "uniforms").details["explained_by"] == "light_hardcoded"
