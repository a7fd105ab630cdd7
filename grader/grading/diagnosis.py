"""The diagnosis stage: what mistake explains the student's outputs where checks failed. A loop
the driver cut short is the root cause when seen; otherwise the lighting model's knobs
(`grader.explain`) are searched for the one mistake whose model reproduces every captured output,
and the exercise is charged for it once; else NaN is named; and where NaN or Inf appear, which
undefined construct of the lab's formula meets them there."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from grader.engine.scene import HostState
from grader.explain.search import Explanation, describe, explain
from grader.grading.capture import StudentRun, student_outputs
from grader.grading.exercises import Exercise
from grader.grading.judge import MISTAKE_TITLES
from grader.grading.reference import ReferenceSide
from grader.grading.scoring import exercise_result
from grader.i18n import N_, Joined, Message
from grader.oracle import undefined_causes
from grader.report.records import ExerciseResult, Finding, MistakeMatch

# A student's draw this much slower than the reference's (and at least SLOW_CAPTURE_S) is a loop.
SLOW_FACTOR = 30.0
SLOW_CAPTURE_S = 0.02
OVERFLOW = N_("a value overflowed to Inf, e.g. pow() of a base above 1 because a vector was not normalized")
THE_OBJECT = {"floor": N_("the floor"), "wall": N_("the wall")}
JUDGED_KINDS = ("floor_wall_material", "keys", "light_uniforms")


def diagnose(
    ref: ReferenceSide,
    exercise: Exercise,
    run: StudentRun,
    result: ExerciseResult,
    states: list[HostState],
    deadline: float,
) -> ExerciseResult:
    """The result of an exercise that lost points, with its mistake named where one explains
    it: a loop the driver cut short first; then the model's explanation of the outputs, which
    charges the checks that own its concepts and no other; then NaN, or a check of the widget
    values that names its own."""
    loop = loop_mistake(ref, run)
    if loop is not None:
        return replace(result, mistake=loop)
    if run.failed_samples:
        explanation = explain(ref, exercise, run, states, deadline)
        if explanation is not None:
            return explained(exercise, result, explanation, states)
    return replace(result, mistake=nan_mistake(run) or judged_mistake(result))


def explained(
    exercise: Exercise, result: ExerciseResult, explanation: Explanation, states: list[HostState]
) -> ExerciseResult:
    """One mistake, one deduction: each knob's owning check loses its points and says why; the
    other checks of the outputs are judged against the explaining model, which reproduces them,
    and pass. A knob that means the work is missing (no specular term at all) names the mistake
    and leaves every check's verdict as it was."""
    described = [describe(turned, exercise, states) for turned in explanation.turned]
    ids = [d[0] for d in described]
    mistake_id = "+".join(ids)
    if len(described) == 1:
        title, message = described[0][1], described[0][2]
    else:
        title = Message("Two mistakes: {titles}", titles=Joined("; ", (d[1] for d in described)))
        message = Joined(" ", (d[2] for d in described))
    priced = all(t.knob.priced for t in explanation.turned)
    owners: dict[str, tuple[str, str, str]] = {}
    for turned, (knob_id, knob_title, knob_message) in zip(explanation.turned, described, strict=True):
        owner = exercise.owner(turned.knob.concept)
        if priced and owner is not None:
            owners.setdefault(owner.name, (knob_id, knob_title, knob_message))
    kinds = {c.name: c.kind for c in exercise.checks}
    checks = []
    for check in result.checks:
        if priced and kinds.get(check.name) in JUDGED_KINDS and check.details.get("mistake") in ids:
            # A check of the program's side that names the same mistake (the light no uniform):
            # the owner already charges it.
            details = {**check.details, "explained_by": mistake_id}
            checks.append(replace(check, score=check.max_score, passed=True, message="", details=details))
        elif not priced or kinds.get(check.name) in JUDGED_KINDS:
            checks.append(check)
        elif check.name in owners:
            knob_id, knob_title, knob_message = owners[check.name]
            details = {**check.details, "mistake": knob_id}
            checks.append(
                replace(
                    check,
                    score=0.0,
                    passed=False,
                    message=Joined(". ", (knob_title, knob_message)),
                    details=details,
                )
            )
        elif not check.passed:
            details = {**check.details, "explained_by": mistake_id}
            checks.append(replace(check, score=check.max_score, passed=True, message="", details=details))
        else:
            checks.append(check)
    costs = {c.name: c.max_score for c in checks if c.name in owners}
    rescored = exercise_result(exercise, checks, result.samples_left_out)
    mistake = MistakeMatch(
        mistake_id,
        title,
        message,
        explanation.agreement,
        list(explanation.alternatives),
        costs=costs,
        # Rounded as far as the fit is good: the report is the same for the same outputs.
        fitted={
            d[0]: [round(v, 3) for v in t.value]
            for t, d in zip(explanation.turned, described, strict=True)
            if t.value
        },
    )
    return replace(result, score=rescored.score, checks=checks, mistake=mistake)


def unexplained_findings(exercise: Exercise, run: StudentRun, result: ExerciseResult) -> list[Finding]:
    """Said plainly where the outputs are wrong and no mistake explains them: the checks then
    show where they differ, and nothing is named that would not explain them."""
    named = result.mistake is not None and result.mistake.id not in ("nan_output",)
    if not run.failed_samples or named:
        return []
    return [
        Finding(
            "unexplained",
            Message(
                "Exercise {number}: no known mistake, alone or with one other, reproduces what the "
                "shader computes; the failing checks show where it differs from the reference.",
                number=exercise.number,
            ),
            exercise.number,
        )
    ]


def nan_mistake(run: StudentRun) -> MistakeMatch | None:
    if not run.non_finite:
        return None
    return MistakeMatch(
        "nan_output",
        N_("The shader writes NaN or Inf"),
        N_(
            "Some vertices get NaN or Inf (see the findings): an undefined operation such as "
            "pow() of a negative base or normalize() of a zero vector."
        ),
        1.0,
    )


def loop_mistake(ref: ReferenceSide, run: StudentRun) -> MistakeMatch | None:
    """A loop the driver cut short is the cause of whatever else is wrong."""
    if not is_slow(ref, run):
        return None
    fastest = run.captures.fastest_figure_s
    return MistakeMatch(
        "endless_loop",
        N_("The shader runs a very long loop"),
        Message(
            "Drawing Patricio took at least {ms:.0f} ms, {times:.0f}x the reference's: a loop that "
            "never ends (the driver cuts it short) or runs far too many times.",
            ms=fastest * 1000,
            times=fastest / ref.fastest_figure_s,
        ),
        1.0,
    )


def is_slow(ref: ReferenceSide, run: StudentRun) -> bool:
    limit = max(SLOW_CAPTURE_S, SLOW_FACTOR * ref.fastest_figure_s)
    fastest = run.captures.fastest_figure_s
    return fastest != float("inf") and fastest > limit


def judged_mistake(result: ExerciseResult) -> MistakeMatch | None:
    """A mistake named by a check of the widget values (e.g. swapped keys)."""
    for check in result.checks:
        if not check.passed and "mistake" in check.details:
            mistake = check.details["mistake"]
            return MistakeMatch(mistake, MISTAKE_TITLES.get(mistake, check.title), check.message, 1.0)
    return None


def non_finite_findings(ref: ReferenceSide, exercise: Exercise, run: StudentRun) -> list[Finding]:
    """Where the student's shader writes NaN or Inf, and what undefined construct the lab's
    formula meets there: one finding per exercise."""
    if not run.non_finite:
        return []
    places: set[str] = set()
    causes: dict[str, int] = {}
    most, example = 0, ""
    for (obj, label), state in sorted(run.non_finite.items(), key=lambda kv: kv[0]):
        colors, positions = student_outputs(ref, run, state, obj, float("inf"))
        weight = ref.scene.weights(obj)
        bad = np.flatnonzero(~(np.isfinite(colors).all(axis=1) & np.isfinite(positions).all(axis=1)))
        places.update(_places(ref, obj, bad))
        nan = np.flatnonzero(np.isnan(colors).any(axis=1) | np.isnan(positions).any(axis=1))
        bad_count, nan_count = int(weight[bad].sum()), int(weight[nan].sum())
        for cause in undefined_causes(ref.lighting(state, obj), nan)[:1]:
            causes[cause] = causes.get(cause, 0) + nan_count
        if bad_count > nan_count:
            causes[OVERFLOW] = causes.get(OVERFLOW, 0) + bad_count - nan_count
        if bad_count > most:
            most, example = bad_count, label
    why = (
        Message("Likely cause: {cause}.", cause=max(causes, key=lambda c: causes[c]))
        if causes
        else N_(
            "GLSL leaves pow(x, y) undefined for x < 0 and for x = 0 with y <= 0, "
            "normalize() of a zero vector and inverse() of a singular matrix."
        )
    )
    message = Message(
        "Exercise {number}: the shader writes NaN or Inf in {draws} draws (up to {most} vertices, in "
        "{example}), on {places}. {why}",
        number=exercise.number,
        draws=len(run.non_finite),
        most=most,
        example=example,
        places=Joined(", ", sorted(places)),
        why=why,
    )
    return [Finding("non_finite", message, exercise.number)]


def _places(ref: ReferenceSide, obj: str, bad: np.ndarray) -> set[str]:
    if obj != "figure":
        return {THE_OBJECT.get(obj) or f"the {obj}"}
    figure = ref.scene.figure
    index = figure.material_index[ref.scene.samples(obj).rows[bad]]
    return {Message("Patricio's {material}", material=figure.materials[i].name) for i in set(index.tolist())}
