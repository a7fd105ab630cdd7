"""The diagnosis stage (grader/grading/diagnosis.py) on a reference side built on the numpy fake
engine: which known mistake is named, the NaN and loop causes, and their order, without EGL."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

import grader.grading.diagnosis as diagnosis
from conftest import assert_no_gl, warm_reference
from grader import Settings
from grader.engine.fake import FakeEngine, FakeProgram, FakeShader, parse_spec
from grader.engine.host import find_light_uniforms
from grader.engine.protocol import Draw
from grader.engine.scene import HostState, Scene
from grader.grading.capture import Captures, StudentRun
from grader.grading.checks import run_checks
from grader.grading.diagnosis import (
    MISTAKE_AGREEMENT,
    diagnose,
    judged_mistake,
    loop_mistake,
    name_mistake,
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
    run = StudentRun(program, find_light_uniforms(program.interface, ref.scene), "SCA", Captures(False))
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
    ],
)
def test_the_mistake_whose_model_the_student_is_is_named(
    ref, engine, ex2, states, knobs, checks, mistake
) -> None:
    run = graded(ref, engine, ex2, states, knobs, checks)
    assert run.failed_samples
    found = name_mistake(ref, ex2, run, FOREVER)
    assert found is not None and found.id == mistake and found.agreement == 1.0
    known = next(m for m in ref.mistakes if m.id == mistake)
    assert (found.title, found.message, found.alternatives) == (known.title, known.message, [])


def test_a_student_no_known_mistake_explains_gets_none(ref, engine, ex2, states) -> None:
    run = graded(ref, engine, ex2, states, "shininess=12", ("specular",))  # the known mistake fixes it at 10
    assert run.failed_samples
    assert name_mistake(ref, ex2, run, FOREVER) is None


def test_a_mistake_is_named_only_above_the_agreement(ref, scene, ex2, states, monkeypatch) -> None:
    """Ambient missing, and something else wrong at some of Patricio's vertices: named while
    the mistake's outputs match on MISTAKE_AGREEMENT of the failing samples, not below."""
    few = checked(ref, ex2, states, stained(scene, "ambient=off", every=60), STAINED)
    found = name_mistake(ref, ex2, few, FOREVER)
    assert found is not None and found.id == "ambient_missing"
    assert MISTAKE_AGREEMENT <= found.agreement < 1.0
    many = checked(ref, ex2, states, stained(scene, "ambient=off", every=4), STAINED)
    assert name_mistake(ref, ex2, many, FOREVER) is None
    # It is the threshold that leaves it unnamed: held to less, the same evidence names it.
    monkeypatch.setattr(diagnosis, "MISTAKE_AGREEMENT", 0.5)
    lower = name_mistake(ref, ex2, many, FOREVER)
    assert lower is not None and lower.id == "ambient_missing" and 0.5 <= lower.agreement < MISTAKE_AGREEMENT
    monkeypatch.setattr(diagnosis, "MISTAKE_AGREEMENT", found.agreement + 0.001)
    assert name_mistake(ref, ex2, few, FOREVER) is None


@pytest.mark.parametrize("knobs", ["reflect_flipped=on", "view_flipped=on"])
def test_mistakes_with_the_same_outputs_are_named_together(ref, engine, ex2, states, knobs) -> None:
    """reflect(L, N) and V = normalize(vertSCO) both negate R.V: either is named with the other
    as its alternative, in the order of the mistakes file."""
    reflected, flipped = (
        ref.outputs(f"fake: ex2 {k}", states[0], "figure")[0]
        for k in ("reflect_flipped=on", "view_flipped=on")
    )
    assert np.array_equal(reflected, flipped) and not np.array_equal(
        reflected, ref.outputs(ex2.reference_source, states[0], "figure")[0]
    )
    program = engine.compile(f"fake: ex2 {knobs}")
    found = name_mistake(ref, ex2, checked(ref, ex2, states, program, ("diffuse", "specular")), FOREVER)
    assert found is not None
    assert (found.id, found.alternatives) == ("reflect_wrong_sign", ["view_vector_flipped"])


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
    assert (found.id, found.title, found.message, found.agreement) == (
        "swapped_keys",
        "K and L",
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
        found = diagnose(ref, ex2, run, result, FOREVER)
        order.append(found.id if found else None)
        clear()
    order.append(diagnose(ref, ex2, run, result, FOREVER))
    assert order == ["endless_loop", "ambient_missing", "nan_output", "swapped_keys", None]
