"""The check stage: each check of an exercise judged on the captures (the samples where its
subject matters, with their tolerances), on a rendered picture, or on the widget values; with
partial credit, and the worst sample as an example for the student."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from grader.engine.scene import OBJECTS, HostState
from grader.errors import GradingTimeout, SceneError
from grader.grading.capture import StudentRun, differences
from grader.grading.compare import (
    IMAGE_PASS_FRACTION,
    compare_images,
    difference_image,
    partial_credit,
    selection,
)
from grader.grading.exercises import Check, Exercise
from grader.grading.judge import judge_floor_wall_material, judge_keys, judge_light_uniforms
from grader.grading.reference import ReferenceSide, render
from grader.i18n import N_, Joined, Message, Point
from grader.report.records import CheckResult
from grader.submission.widget import Widget

# The sample a failing check shows the student: (error, state, object, sample, got, expected).
Worst = tuple[float, HostState, str, int, np.ndarray, np.ndarray]


def run_checks(
    ref: ReferenceSide,
    exercise: Exercise,
    states: list[HostState],
    run: StudentRun,
    widget: Widget,
    deadline: float,
) -> tuple[list[CheckResult], int]:
    """Every check of `exercise`, and how many samples were left out as too sensitive to judge."""
    checks: list[CheckResult] = []
    left_out = 0
    for check in exercise.checks:
        if check.kind == "floor_wall_material":
            checks.append(judge_floor_wall_material(check, widget, ref.scene))
        elif check.kind == "keys":
            checks.append(judge_keys(check, widget, exercise))
        elif check.kind == "light_uniforms":
            checks.append(judge_light_uniforms(check, run.lights))
        elif check.kind == "image":
            if ref.settings.image_checks:
                checks.append(image_check(ref, exercise, check, states, run, deadline))
        else:
            result, skipped = capture_check(ref, exercise, check, states, run, deadline)
            checks.append(result)
            left_out += skipped
    return checks, left_out


def capture_check(
    ref: ReferenceSide,
    exercise: Exercise,
    check: Check,
    states: list[HostState],
    run: StudentRun,
    deadline: float,
) -> tuple[CheckResult, int]:
    """A check of the captured outputs: the fraction of its samples (each weighted by the drawn
    vertices it stands for) within tolerance of the reference."""
    ok = total = left_out = 0
    worst: Worst | None = None
    failing: list[tuple[HostState, str, str, np.ndarray]] = []
    position = check.quantity == "position"
    objects = OBJECTS if position else check.objects
    for state in (s for s in states if s.variant in check.variants):
        for obj in objects:
            weight = ref.scene.weights(obj)
            found = differences(ref, exercise, run, state, obj, deadline)
            if position:
                if found.positions_agree:  # the usual case, counted without per-sample work
                    ok, total = ok + int(weight.sum()), total + int(weight.sum())
                    continue
                index, good, error = found.positions.index, found.positions.ok, found.positions.error
                got, want = found.student[1], found.reference[1]
            else:
                chosen = selection(ref.lighting(state, obj), check.where)
                left_out += chosen.left_out
                if found.colors_equal:
                    ok, total = ok + chosen.weight, total + chosen.weight
                    continue
                index, error = chosen.index, found.color_error[chosen.index]
                good = error <= chosen.tolerance
                got, want = found.student[0], found.reference[0]
            counted = weight[index]
            ok += int(counted[good].sum())
            total += int(counted.sum())
            if not good.all():
                bad = index[~good]
                failing.append((state, obj, check.quantity, bad))
                i = int(np.argmax(error[~good]))
                if worst is None or error[~good][i] > worst[0]:
                    worst = (float(error[~good][i]), state, obj, int(bad[i]), got[bad[i]], want[bad[i]])
    if total + left_out == 0:
        # Nothing to judge: the check would pass whatever the shader does.
        raise SceneError(
            f"exercise {exercise.number}'s check {check.name!r} judges no sample on this model "
            f"({ref.scene.model_path.name}): its 'where' {check.where!r} selects no vertex of "
            f"{', '.join(objects)} in its variants {', '.join(check.variants)}; give it other variants, "
            "objects or 'where' in the exercise's file"
        )
    return _capture_result(ref, check, run, ok, total, left_out, worst, failing), left_out


def _capture_result(
    ref: ReferenceSide,
    check: Check,
    run: StudentRun,
    ok: int,
    total: int,
    left_out: int,
    worst: Worst | None,
    failing: list[tuple[HostState, str, str, np.ndarray]],
) -> CheckResult:
    score = partial_credit(check.points, ok / total if total else 1.0)
    passed = score >= check.points
    details: dict[str, Any] = {"samples": total, "agree": ok, "left_out": left_out}
    message = ""
    if not passed:
        run.failed_samples.extend(failing)
        message = check.message
        if worst is not None:
            details["worst"] = describe_sample(ref, worst)
            example = Message(
                "For example {where}: expected {expected:.3f}, got {got:.3f}.",
                where=details["worst"]["where"],
                expected=Point(worst[5]),
                got=Point(worst[4]),
            )
            message = Joined(" ", (message, example))
    return CheckResult(check.name, check.title, score, check.points, passed, message, details)


def describe_sample(ref: ReferenceSide, worst: Worst) -> dict[str, Any]:
    """Where a sample is, in the lab's words (Patricio's vertex and material, the camera)."""
    _, state, obj, sample, got, want = worst
    index = ref.scene.drawn_row(obj, sample)
    if obj == "figure":
        material = ref.scene.figure.materials[int(ref.scene.figure.material_index[index])].name
        place = Message(
            "Patricio's vertex {index} (material {material})", index=str(index), material=material
        )
    else:
        vertex = N_("the floor's vertex {index}") if obj == "floor" else N_("the wall's vertex {index}")
        place = Message(vertex, index=str(index))
    return {
        "where": Joined(", ", (place, state.describe())),
        "object": obj,
        "vertex": index,
        "variant": state.label,
        "expected": want.tolist(),
        "got": got.tolist(),
    }


def image_check(
    ref: ReferenceSide,
    exercise: Exercise,
    check: Check,
    states: list[HostState],
    run: StudentRun,
    deadline: float,
) -> CheckResult:
    """A check of the rendered picture against the reference's, tolerant to a pixel's shift."""
    state = next(s for s in states if s.variant in check.variants)
    if time.perf_counter() > deadline:
        raise GradingTimeout
    student = render(ref.engine, ref.scene, run.program, state, run.lights, run.space)
    reference = ref.image(exercise, state)
    compared = compare_images(student, reference, ref.settings.image_compare)
    if run.captures.keep_images:
        run.images.update(
            student=student,
            reference=reference,
            difference=difference_image(student, reference, compared.mask),
        )
    score = partial_credit(check.points, compared.ok_fraction, IMAGE_PASS_FRACTION)
    passed = score >= check.points
    differ = Message("{fraction:.1%} of the pixels differ.", fraction=compared.mismatch_fraction)
    message = "" if passed else Joined(" ", (check.message, differ))
    return CheckResult(
        check.name,
        check.title,
        score,
        check.points,
        passed,
        message,
        {"mismatch_fraction": round(compared.mismatch_fraction, 5), "variant": state.label},
    )
