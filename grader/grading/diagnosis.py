"""The diagnosis stage: what mistake explains the student's outputs where checks failed. How
the shader behaves (a loop the driver cut short, NaN) is the root cause when seen; otherwise the
known mistake whose outputs the student's match is named; and where NaN or Inf appear, which
undefined construct of the lab's formula meets them there."""

from __future__ import annotations

import time

import numpy as np

from grader.engine.protocol import ShaderBuildError
from grader.engine.scene import HostState
from grader.grading.capture import StudentRun, student_outputs
from grader.grading.compare import colors_agree, compare_positions, full_tolerance
from grader.grading.exercises import Exercise
from grader.grading.reference import ReferenceSide, canonical
from grader.oracle import undefined_causes
from grader.report.records import ExerciseResult, Finding, MistakeMatch

# A named mistake must match the student's outputs on this fraction of the failing samples,
# over the draws with the most of them.
MISTAKE_AGREEMENT = 0.9
MISTAKE_EVIDENCE_DRAWS = 6
# A student's draw this much slower than the reference's (and at least SLOW_CAPTURE_S) is a loop.
SLOW_FACTOR = 30.0
SLOW_CAPTURE_S = 0.02
OVERFLOW = "a value overflowed to Inf, e.g. pow() of a base above 1 because a vector was not normalized"

Evidence = tuple[HostState, str, str, np.ndarray]


def diagnose(
    ref: ReferenceSide, exercise: Exercise, run: StudentRun, result: ExerciseResult, deadline: float
) -> MistakeMatch | None:
    """The one mistake named for an exercise that lost points, or None when none explains it."""
    return (
        loop_mistake(ref, run)
        or (name_mistake(ref, exercise, run, deadline) if run.failed_samples else None)
        or nan_mistake(run)
        or judged_mistake(result)
    )


def _evidence(ref: ReferenceSide, run: StudentRun) -> list[Evidence]:
    """The draws with the most failing samples (MISTAKE_EVIDENCE_DRAWS of them)."""
    merged: dict[tuple[HostState, str, str], tuple[HostState, set[int]]] = {}
    for state, obj, quantity, index in run.failed_samples:
        key = (canonical(state, obj), obj, quantity)
        merged.setdefault(key, (state, set()))[1].update(index.tolist())
    return sorted(
        (
            (state, obj, quantity, np.array(sorted(index)))
            for (_, obj, quantity), (state, index) in merged.items()
        ),
        key=lambda e: -int(ref.scene.weights(e[1])[e[3]].sum()),
    )[:MISTAKE_EVIDENCE_DRAWS]


def name_mistake(
    ref: ReferenceSide, exercise: Exercise, run: StudentRun, deadline: float
) -> MistakeMatch | None:
    """The known mistake whose outputs the student's match best on the failing samples. A
    candidate that disagrees on the first draw is dropped before the others are drawn: most
    candidates cost one draw."""
    evidence = _evidence(ref, run)
    best: MistakeMatch | None = None
    for mistake in ref.mistakes:
        if time.perf_counter() > deadline:
            break
        source = ref.mistake_source(mistake, exercise)
        if source is None:
            continue
        try:
            fraction = _agreement(ref, run, evidence, source, deadline)
        except ShaderBuildError as error:
            ref.broken_mistake(mistake, exercise, error)
            continue
        if fraction < MISTAKE_AGREEMENT:
            continue
        if best is None or fraction > best.agreement:
            best = MistakeMatch(mistake.id, mistake.title, mistake.message, fraction)
        elif fraction == best.agreement and mistake.id != best.id and mistake.id not in best.alternatives:
            # Some mistakes give the same outputs (reflect(L, N) and a flipped V both negate
            # R.V); the outputs cannot tell them apart, so both are named.
            best.alternatives.append(mistake.id)
    return best


def _agreement(
    ref: ReferenceSide, run: StudentRun, evidence: list[Evidence], source: str, deadline: float
) -> float:
    """The weighted fraction of the evidence where the mistake's outputs match the student's
    (raises ShaderBuildError when the mistake's shader does not build)."""
    agree = total = 0
    for state, obj, quantity, index in evidence:
        student = student_outputs(ref, run, state, obj, deadline)
        theirs = ref.outputs(source, state, obj)
        if quantity == "position":
            ok = compare_positions(student[1][index], theirs[1][index]).ok
        else:
            tolerance = full_tolerance(ref.lighting(state, obj))[index]
            ok = colors_agree(student[0][index], theirs[0][index], tolerance)
        weight = ref.scene.weights(obj)[index]
        agree += int(weight[ok].sum())
        total += int(weight.sum())
        if agree < MISTAKE_AGREEMENT * total:
            break
    return round(agree / total, 4) if total else 0.0


def nan_mistake(run: StudentRun) -> MistakeMatch | None:
    if not run.non_finite:
        return None
    return MistakeMatch(
        "nan_output",
        "The shader writes NaN or Inf",
        "Some vertices get NaN or Inf (see the findings): an undefined operation such as "
        "pow() of a negative base or normalize() of a zero vector.",
        1.0,
    )


def loop_mistake(ref: ReferenceSide, run: StudentRun) -> MistakeMatch | None:
    """A loop the driver cut short is the cause of whatever else is wrong."""
    if not is_slow(ref, run):
        return None
    fastest = run.captures.fastest_figure_s
    return MistakeMatch(
        "endless_loop",
        "The shader runs a very long loop",
        f"Drawing Patricio took at least {fastest * 1000:.0f} ms, "
        f"{fastest / ref.fastest_figure_s:.0f}x the reference's: "
        "a loop that never ends (the driver cuts it short) or runs far too many times.",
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
            return MistakeMatch(check.details["mistake"], check.title, check.message, 1.0)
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
        f" Likely cause: {max(causes, key=lambda c: causes[c])}."
        if causes
        else " GLSL leaves pow(x, y) undefined for x < 0 and for x = 0 with y <= 0, "
        "normalize() of a zero vector and inverse() of a singular matrix."
    )
    message = (
        f"Exercise {exercise.number}: the shader writes NaN or Inf in {len(run.non_finite)} "
        f"draws (up to {most} vertices, in {example}), on {', '.join(sorted(places))}.{why}"
    )
    return [Finding("non_finite", message, exercise.number)]


def _places(ref: ReferenceSide, obj: str, bad: np.ndarray) -> set[str]:
    if obj != "figure":
        return {f"the {obj}"}
    figure = ref.scene.figure
    index = figure.material_index[ref.scene.samples(obj).rows[bad]]
    return {f"Patricio's {figure.materials[i].name}" for i in set(index.tolist())}
