"""The capture stage: what the student's program computes at each vertex (fcolor and
gl_Position by transform feedback), drawn once per distinct host state and kept for every check
that looks at it, and how it differs from the reference's. A draw far slower than the
reference's stops the grading: a loop the driver cut short."""

from __future__ import annotations

import time
from collections.abc import Hashable
from dataclasses import dataclass, field

import numpy as np

from grader.engine.host import LightSpace, LightUniforms, make_draw
from grader.engine.protocol import CompiledProgram, Draw
from grader.engine.scene import HostState
from grader.errors import GradingTimeout
from grader.grading.compare import SampleCompare, color_errors, compare_positions
from grader.grading.exercises import Exercise
from grader.grading.reference import ReferenceSide, canonical
from grader.i18n import N_, Message


@dataclass(frozen=True)
class Differences:
    """The student's and the reference's outputs for one draw, and how they differ."""

    student: tuple[np.ndarray, np.ndarray]
    reference: tuple[np.ndarray, np.ndarray]
    color_error: np.ndarray  # (n,), inf where the student wrote NaN
    positions: SampleCompare
    colors_equal: bool  # every colour within half an 8-bit step: every selection agrees
    positions_agree: bool


@dataclass
class Captures:
    """What one submission's exercises share: its captures (each object is drawn once per
    distinct host state), and whether the caller wants the pictures."""

    keep_images: bool

    outputs: dict[Hashable, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    """(fcolor, gl_Position, which vertices are free of NaN and Inf) per draw."""
    differences: dict[Hashable, Differences] = field(default_factory=dict)
    fastest_figure_s: float = float("inf")
    """The first draw of a new source pays the driver's compile, so a loop shows in the fastest."""
    light_space: tuple[LightSpace, str] | None = None
    """The space the light's position uniform is taken in for the whole submission, and why."""
    uniforms: dict[str, str] = field(default_factory=dict)
    """Each uniform the program sets, with its role and why (the report says it)."""
    diagnosis_s: float = 0.0
    """Time spent naming mistakes, over the exercises (the report's timing says it)."""
    copies_checked: bool = False
    """Patricio drawn whole once, to see whether the shader shades a vertex's copies alike."""
    copies_differ: bool = False
    """Drawn whole (it reads gl_VertexID), the shader gave copies of one vertex different outputs."""


@dataclass
class StudentRun:
    """One program graded on one exercise with the light taken in one space: where captures
    come from, and the evidence kept for the diagnosis."""

    program: CompiledProgram
    lights: LightUniforms
    space: LightSpace
    captures: Captures
    failed_samples: list[tuple[HostState, str, str, np.ndarray]] = field(default_factory=list)
    """(state, object, quantity, vertex indices) where the student's outputs are wrong."""
    non_finite: dict[tuple[str, str], HostState] = field(default_factory=dict)
    """(object, variant label) -> state, where the student's outputs hold NaN or Inf."""
    images: dict[str, np.ndarray] = field(default_factory=dict)


def student_outputs(
    ref: ReferenceSide, run: StudentRun, state: HostState, obj: str, deadline: float
) -> tuple[np.ndarray, np.ndarray]:
    """The student's fcolor and gl_Position for `obj`, from the draw it is part of."""
    drawn, rows = ref.scene.part(obj)
    key = (canonical(state, drawn), drawn, run.space if run.lights.position else "")
    found = run.captures.outputs.get(key)
    if found is None:
        if time.perf_counter() > deadline:
            raise GradingTimeout
        found = _capture(ref, run, state, drawn, deadline)
        run.captures.outputs[key] = found
    if not found[2][rows].all():
        run.non_finite[(obj, state.label)] = state
    return found[0][rows], found[1][rows]


def _capture(
    ref: ReferenceSide, run: StudentRun, state: HostState, drawn: str, deadline: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # A shader that reads gl_VertexID may shade a vertex's copies differently: it is drawn
    # whole, and its outputs at the samples' rows are kept.
    whole = run.captures.copies_differ or "gl_VertexID" in run.program.source
    draw = make_draw(
        run.program.interface, ref.scene, state, drawn, run.lights, run.space, distinct=not whole
    )
    colors, positions, elapsed, cpu = _timed(ref, run.program, draw)
    if too_slow(ref, elapsed, cpu) and time.perf_counter() < deadline:
        # A program's first draw pays the driver's compile, and so may a later one (llvmpipe
        # compiles a variant per vertex layout and state, slower on a loaded machine); a second
        # draw tells that from a loop, which costs it one more slow draw at most.
        colors, positions, elapsed, cpu = _timed(ref, run.program, draw)
    if whole:
        colors, positions = _sample_rows(ref, run, drawn, colors, positions)
    if drawn == "figure":
        run.captures.fastest_figure_s = min(run.captures.fastest_figure_s, elapsed)
    if too_slow(ref, elapsed, cpu):
        # A draw the reference makes in a fraction of a millisecond: a loop the driver cut
        # short (or one that ends too late). The rest would only take the worker longer.
        reference = (
            Message("the reference takes {ms:.1f} ms", ms=1000 * ref.fastest_figure_s)
            if ref.fastest_figure_s < float("inf")
            else N_("the reference takes well under a millisecond")
        )
        raise GradingTimeout(
            Message(
                "Grading stopped: one draw of the scene took {seconds:.2f} s, where {reference}. "
                "Look for a loop that never ends or runs very many times.",
                seconds=elapsed,
                reference=reference,
            )
        )
    if drawn == "figure" and not run.captures.copies_checked:
        # A macro can spell gl_VertexID: the submission's first draw of Patricio is also drawn
        # whole, once, and tells whether copies of a vertex shade alike.
        run.captures.copies_checked = True
        if not whole:
            full = make_draw(run.program.interface, ref.scene, state, drawn, run.lights, run.space)
            found = _sample_rows(ref, run, drawn, *ref.engine.capture(run.program, full))
            if run.captures.copies_differ:
                colors, positions = found
    if np.isfinite(colors).all() and np.isfinite(positions).all():  # one reduction each
        finite = np.ones(len(colors), dtype=bool)
    else:
        finite = np.isfinite(colors).all(axis=1) & np.isfinite(positions).all(axis=1)
    return colors, positions, finite


def _sample_rows(
    ref: ReferenceSide, run: StudentRun, drawn: str, colors: np.ndarray, positions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A whole draw's outputs at the samples' rows; noted where copies of a vertex differ."""
    samples = ref.scene.samples(drawn)
    if not np.array_equal(colors, colors[samples.rows][samples.of_row], equal_nan=True):
        run.captures.copies_differ = True
    return colors[samples.rows], positions[samples.rows]


def _timed(
    ref: ReferenceSide, program: CompiledProgram, draw: Draw
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """A capture, its wall time and the CPU time of this thread."""
    started, cpu = time.perf_counter(), time.thread_time()
    colors, positions = ref.engine.capture(program, draw)
    return colors, positions, time.perf_counter() - started, time.thread_time() - cpu


def too_slow(ref: ReferenceSide, elapsed: float, cpu: float) -> bool:
    # The CPU time as well: a draw held up by the machine (another process, a container's CPU
    # quota) is not the shader's doing. llvmpipe shades in this thread; a GPU driver that
    # sleeps while it waits is left to the time limit.
    limit = ref.settings.slow_draw_s
    return elapsed > limit and cpu > limit / 2


def differences(
    ref: ReferenceSide, exercise: Exercise, run: StudentRun, state: HostState, obj: str, deadline: float
) -> Differences:
    """How the student's outputs differ from the reference's for one draw, computed once per
    submission however many checks look at it."""
    key = (exercise.reference_source, canonical(state, obj), obj, run.space)
    found = run.captures.differences.get(key)
    if found is None:
        student = student_outputs(ref, run, state, obj, deadline)
        reference = ref.outputs(exercise.reference_source, state, obj)
        positions = compare_positions(student[1], reference[1])
        errors = color_errors(student[0], reference[0])
        found = Differences(student, reference, errors, positions, not errors.any(), bool(positions.ok.all()))
        run.captures.differences[key] = found
    return found
