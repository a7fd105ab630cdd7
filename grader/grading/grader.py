"""The library's entry point: source in -> compiled program -> scene variants -> captured
outputs -> comparisons -> scores and feedback -> Report.

A `Grader` holds one GL context, the scene, the exercises, the reference programs and their
outputs, so that a process grading many submissions computes the reference side once.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np

from grader.engine.gl import Draw, GLContext, Program, ShaderBuildError
from grader.engine.host import LightSpace, LightUniforms, find_light_uniforms, make_draw
from grader.engine.model import Material
from grader.engine.scene import DRAWN, OBJECTS, HostState, Scene
from grader.errors import GradingTimeout
from grader.grading.compare import (
    IMAGE_PASS_FRACTION,
    ImageCompare,
    SampleCompare,
    color_errors,
    colors_agree,
    compare_images,
    compare_positions,
    difference_image,
    full_tolerance,
    partial_credit,
    selection,
)
from grader.grading.exercises import Check, Exercise, load_exercises, select, variant_states
from grader.grading.judge import judge_floor_wall_material, judge_keys, judge_light_uniforms
from grader.grading.mistakes import Mistake, load_mistakes
from grader.oracle import Lighting, evaluate, undefined_causes
from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_GRADED,
    STATUS_TIMEOUT,
    CheckResult,
    CompileResult,
    ExerciseResult,
    Finding,
    MistakeMatch,
    Report,
)
from grader.settings import Settings
from grader.submission.source import Source, explain_build_error, interface_findings
from grader.submission.widget import Widget

logger = logging.getLogger(__name__)

# Stands for "any floor/wall material" in the canonical state of Patricio's draw.
_ANY_MATERIAL = Material("any", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
VERTEX_ID_DEPENDENT = (
    "The shader reads gl_VertexID and gives the copies of one vertex (a corner shared by several "
    "triangles) different colours or positions: lighting depends on a vertex's attributes, not "
    "on its index. It was graded on each vertex's first copy."
)
OVERFLOW = "a value overflowed to Inf, e.g. pow() of a base above 1 because a vector was not normalized"
# A named mistake must match the student's outputs on this fraction of the failing samples,
# over the draws with the most of them.
MISTAKE_AGREEMENT = 0.9
MISTAKE_EVIDENCE_DRAWS = 6
# Entries of each cache a Grader keeps (reference and known-mistake outputs, lighting, states,
# reports). Captures of Patricio are ~250 KB each, so the output cache can reach ~600 MB, within
# a worker's default address-space limit of 4 GB.
_CACHE_ENTRIES = 2500
# A student's draw this much slower than the reference's (and at least SLOW_CAPTURE_S) is a loop.
SLOW_FACTOR = 30.0
SLOW_CAPTURE_S = 0.02


class _LRU(OrderedDict[Hashable, Any]):
    """A small bounded cache for reference outputs shared across submissions."""

    def get_or_make(self, key: Hashable, make: Callable[[], Any]) -> Any:
        if key in self:
            self.move_to_end(key)
            return self[key]
        value = make()
        self[key] = value
        if len(self) > _CACHE_ENTRIES:
            self.popitem(last=False)
        return value


@lru_cache(maxsize=8192)
def _canonical(state: HostState, obj: str) -> HostState:
    """The part of a host state that one object's draw depends on, so that exercises that
    differ only on the floor and wall share Patricio's captures."""
    state = replace(state, label="", variant="")
    if obj == "figure":
        return replace(state, floor_wall_material=_ANY_MATERIAL)
    return replace(
        state,
        model_rotation=None,
        model_scale=(1.0, 1.0, 1.0),
        model_ambient=None,
        model_specular=None,
        model_shininess=None,
    )


@dataclass(frozen=True)
class _Differences:
    """The student's and the reference's outputs for one draw, and how they differ."""

    student: tuple[np.ndarray, np.ndarray]
    reference: tuple[np.ndarray, np.ndarray]
    color_error: np.ndarray  # (n,), inf where the student wrote NaN
    positions: SampleCompare
    colors_equal: bool  # every colour within half an 8-bit step: every selection agrees
    positions_agree: bool


@dataclass
class _Submission:
    """What one submission's exercises share: its captures (each object is drawn once per
    distinct host state), and whether the caller wants the pictures."""

    keep_images: bool

    outputs: dict[Hashable, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    """(fcolor, gl_Position, which vertices are free of NaN and Inf) per draw."""
    differences: dict[Hashable, _Differences] = field(default_factory=dict)
    fastest_figure_s: float = float("inf")
    """The first draw of a new source pays the driver's compile, so a loop shows in the fastest."""
    copies_differ: bool = False
    """Drawn whole (it reads gl_VertexID), the shader gave copies of one vertex different outputs."""


@dataclass
class _Run:
    """One program graded on one exercise: where captures come from and the evidence kept for
    naming a mistake."""

    program: Program
    lights: LightUniforms
    space: LightSpace
    submission: _Submission
    failed_samples: list[tuple[HostState, str, str, np.ndarray]] = field(default_factory=list)
    """(state, object, quantity, vertex indices) where the student's outputs are wrong."""
    non_finite: dict[tuple[str, str], HostState] = field(default_factory=dict)
    """(object, variant label) -> state, where the student's outputs hold NaN or Inf."""
    images: dict[str, np.ndarray] = field(default_factory=dict)


class Grader:
    """Grades vertex shaders on the lab's exercises. Not thread-safe: one per process."""

    def __init__(self, settings: Settings | None = None, gl: GLContext | None = None) -> None:
        self.settings = settings or Settings()
        self.scene = Scene.load(self.settings.scenes_dir, self.settings.model_path)
        self.exercises = load_exercises(self.settings.scenes_dir, self.settings.reference_dir)
        self.mistakes: tuple[Mistake, ...] = load_mistakes(
            self.settings.scenes_dir, self.settings.reference_dir
        )
        self._gl = gl
        self._pinned: dict[str, tuple[Program, LightUniforms]] = {}
        self._reference: _LRU = _LRU()
        self._lighting: _LRU = _LRU()
        self._states: _LRU = _LRU()
        self._fastest_reference_s = float("inf")
        self._results: _LRU = _LRU()
        self._broken: set[tuple[str, int]] = set()  # (mistake, exercise) whose shader fails

    @property
    def gl(self) -> GLContext:
        if self._gl is None:
            self._gl = GLContext(self.settings.image_size, samples=self.settings.msaa_samples)
        return self._gl

    def close(self) -> None:
        if self._gl is not None:
            self._gl.release()
            self._gl = None

    def __enter__(self) -> Grader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- the reference side, computed once per process -------------------------------------

    def _pinned_program(self, source: str) -> tuple[Program, LightUniforms]:
        """A reference or known-mistake program, kept for the life of the process."""
        found = self._pinned.get(source)
        if found is None:
            program = self.gl.compile(source)
            found = (program, find_light_uniforms(program.interface, self.scene))
            self._pinned[source] = found
        return found

    def states(self, exercise: Exercise, widget: Widget, seed: int) -> list[HostState]:
        key = (
            exercise.number,
            seed,
            widget.floor_wall_material,
            tuple(sorted((widget.key_moves or {}).items())),
        )
        return self._states.get_or_make(
            key,
            lambda: variant_states(
                exercise,
                self.scene,
                seed,
                widget.floor_wall_material,
                widget.key_moves,
                self.settings.variant_scale,
            ),
        )

    def lighting(self, state: HostState, obj: str) -> Lighting:
        """The oracle's lighting of `obj` (figure, floor or wall), computed once per draw: the
        floor's and the wall's are parts of the room's."""
        drawn, rows = self.scene.part(obj)
        whole = (_canonical(state, drawn), drawn)
        if drawn == obj:
            return self._lighting.get_or_make(whole, lambda: evaluate(self.scene, state, obj))
        return self._lighting.get_or_make(
            (whole[0], obj),
            lambda: self._lighting.get_or_make(whole, lambda: evaluate(self.scene, state, drawn)).part(rows),
        )

    def known_outputs(self, source: str, state: HostState, obj: str) -> tuple[np.ndarray, np.ndarray]:
        """fcolor and gl_Position of a reference or known-mistake shader, computed once."""
        program, lights = self._pinned_program(source)
        drawn, rows = self.scene.part(obj)
        key = (program.key, _canonical(state, drawn), drawn)

        def capture() -> tuple[np.ndarray, np.ndarray]:
            started = time.perf_counter()
            draw = make_draw(program.interface, self.scene, state, drawn, lights, distinct=True)
            out = self.gl.capture(program, draw)
            if drawn == "figure":
                self._fastest_reference_s = min(self._fastest_reference_s, time.perf_counter() - started)
            return out

        colors, positions = self._reference.get_or_make(key, capture)
        return colors[rows], positions[rows]

    def warm(self) -> None:
        """Computes the reference side of every exercise (captures, oracle, images) before the
        first submission, as a worker does when it starts, so that no student waits for it."""
        blue = self.scene.reference_plastic
        widget = Widget(floor_wall_material=blue)
        for number, exercise in self.exercises.items():
            self.grade(Source(exercise.reference_source, f"ex{number}.vert"), [number], widget)
            # Naming a mistake draws the known mistakes' programs: each pays the driver's compile
            # at its first draw (~15 ms, ~110 programs), here rather than in a student's grading.
            state = self.states(exercise, widget, self.settings.seed)[0]
            for mistake in self.mistakes:
                source = self._mistake_source(mistake, exercise)
                if source is not None:
                    try:
                        self.known_outputs(source, state, "figure")
                    except ShaderBuildError as error:
                        self._broken_mistake(mistake, exercise, error)

    def _mistake_source(self, mistake: Mistake, exercise: Exercise) -> str | None:
        """The known mistake's shader for `exercise`; None where it does not apply, or where a
        course's mistakes file gives one that cannot be read or built (said once in the log)."""
        if (mistake.id, exercise.number) in self._broken:
            return None
        try:
            return mistake.source_for(exercise)
        except OSError as error:
            self._broken_mistake(mistake, exercise, error)
            return None

    def _broken_mistake(self, mistake: Mistake, exercise: Exercise, error: Exception) -> None:
        self._broken.add((mistake.id, exercise.number))
        logger.error("known mistake %r cannot be used on exercise %d: %s", mistake.id, exercise.number, error)

    # ---- grading -----------------------------------------------------------------------------

    def grade(
        self,
        source: Source,
        exercises: Sequence[int] | None = None,
        widget: Widget | None = None,
        seed: int | None = None,
        images: bool = False,
    ) -> Report:
        """Grades `source` on `exercises` (all when None), under the variants of `seed` (the
        settings' seed when None). Student faults are results, never exceptions. With `images`,
        the report carries the student, reference and difference pictures.

        A byte-identical source with the same exercises, widget values and seed gets its earlier
        report again (copies happen in a class), unless pictures are asked for."""
        widget = widget or Widget()
        seed = self.settings.seed if seed is None else seed
        chosen = select(self.exercises, list(exercises) if exercises else None)
        started = time.perf_counter()
        key = (
            hashlib.sha256(source.text.encode("utf-8")).hexdigest(),
            tuple(e.number for e in chosen),
            json.dumps(widget.to_json(), sort_keys=True),
            seed,
        )
        earlier: Report | None = None if images else self._results.get(key)
        if earlier is not None:
            self._results.move_to_end(key)
            return replace(earlier, timing={"total": time.perf_counter() - started, "reused": 1.0})
        report = self._grade(source, chosen, widget, seed, images, started)
        # A timeout may come from the machine's load rather than the source; pictures are too
        # big to keep by the hundred.
        if report.status != STATUS_TIMEOUT and not images:
            self._results.get_or_make(key, lambda: report)
        return report

    def _grade(
        self, source: Source, chosen: list[Exercise], widget: Widget, seed: int, images: bool, started: float
    ) -> Report:
        timing: dict[str, float] = {}
        deadline = started + self.settings.time_limit_s
        max_score = sum(e.max_score for e in chosen)
        driver = self.gl.info
        try:
            program = self.gl.compile(source.text)
        except ShaderBuildError as error:
            compile_result = explain_build_error(source.text, error)
            timing["total"] = time.perf_counter() - started
            return Report(
                score=0.0,
                max_score=max_score,
                status=STATUS_COMPILE_ERROR,
                compile=compile_result,
                exercises=[
                    e.ungraded("The shader does not compile; nothing was graded.", STATUS_COMPILE_ERROR)
                    for e in chosen
                ],
                seed=seed,
                driver=driver,
                timing=timing,
            )
        timing["compile"] = time.perf_counter() - started
        results: list[ExerciseResult] = []
        findings: list[Finding] = []
        status = STATUS_GRADED
        pictures: dict[str, np.ndarray] = {}
        submission = _Submission(keep_images=images)
        try:  # from here on the student's program is released whatever happens
            lights = find_light_uniforms(program.interface, self.scene, widget.uniform_names)
            set_uniforms = self._set_uniforms(program, lights)
            findings.extend(interface_findings(program.interface, self.scene.names, set_uniforms))
            for exercise in chosen:
                result, run = self._grade_exercise(
                    exercise, program, lights, widget, seed, submission, deadline
                )
                results.append(result)
                findings.extend(self._non_finite_findings(exercise, run))
                pictures.update({f"ex{exercise.number}_{k}": v for k, v in run.images.items()})
            if submission.copies_differ:
                findings.append(Finding("vertex_id", VERTEX_ID_DEPENDENT))
        except GradingTimeout as stop:
            status = STATUS_TIMEOUT
            limit = self.settings.time_limit_s
            message = str(stop) or (
                f"Grading stopped at the time limit ({limit:g} s). The shader is far too slow "
                "per vertex: look for a loop that never ends or runs very many times."
            )
            done = {r.exercise for r in results}
            results.extend(e.ungraded(message, STATUS_TIMEOUT) for e in chosen if e.number not in done)
            findings.append(Finding("timeout", message))
        finally:
            if program.source not in self._pinned:
                self.gl.forget(program)
        timing["total"] = time.perf_counter() - started
        return Report(
            score=round(sum(r.score for r in results), 2),
            max_score=max_score,
            status=status,
            compile=CompileResult(ok=True),
            exercises=results,
            findings=findings,
            seed=seed,
            driver=driver,
            timing=timing,
            images=pictures,
        )

    def _set_uniforms(self, program: Program, lights: LightUniforms) -> set[str]:
        """The shader's uniforms the program sets: by name, and declared with the right type."""
        wanted = {"proj": (16,), "view": (16,), "TG": (16,)}
        wanted.update((n, (9, 16)) for n in self.scene.names.normal_matrix)
        wanted.update((n, (3, 4)) for n in (lights.position, lights.color, lights.ambient) if n)
        interface = program.interface
        return {
            n
            for n, sizes in wanted.items()
            if interface.uniforms.get(n) in sizes and interface.uniform_arrays.get(n, 1) == 1
        }

    def _grade_exercise(
        self,
        exercise: Exercise,
        program: Program,
        lights: LightUniforms,
        widget: Widget,
        seed: int,
        submission: _Submission,
        deadline: float,
    ) -> tuple[ExerciseResult, _Run]:
        states = self.states(exercise, widget, seed)
        if lights.ambient is None:
            # A shader may keep llumAmbient a constant (the handout makes the uniform optional):
            # the program then has no ambient to set, and the reference uses the skeleton's.
            states = [replace(s, ambient_light=self.scene.ambient_light) for s in states]
        if lights.position is None:
            spaces: list[LightSpace] = ["SCA"]
        elif widget.light_position_space is not None:
            spaces = [widget.light_position_space]  # type: ignore[list-item]
        else:
            spaces = ["SCA", "SCO"]
        best: tuple[ExerciseResult, _Run] | None = None
        for space in spaces:
            run = _Run(program, lights, space, submission)
            result = self._evaluate(exercise, states, run, widget, deadline)
            if best is None or result.score > best[0].score:
                best = (result, run)
            if result.score >= result.max_score:
                break
        assert best is not None
        result, run = best
        if lights.position is not None:
            how = "stated" if widget.light_position_space else "detected"
            result.light_position_space = f"{run.space} ({how})"
        if result.score < result.max_score:
            # How the shader behaves (NaN, a loop the driver cut short) is the root cause when
            # seen; otherwise the library names what the outputs match.
            result.mistake = (
                self._loop_mistake(run)
                or (self._name_mistake(exercise, run, deadline) if run.failed_samples else None)
                or self._nan_mistake(run)
                or _judged_mistake(result)
            )
        return result, run

    def _student_capture(
        self, run: _Run, state: HostState, obj: str, deadline: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The student's fcolor and gl_Position for `obj`, from the draw it is part of."""
        drawn, rows = self.scene.part(obj)
        key = (_canonical(state, drawn), drawn, run.space if run.lights.position else "")
        found = run.submission.outputs.get(key)
        if found is None:
            if time.perf_counter() > deadline:
                raise GradingTimeout
            # A shader that reads gl_VertexID may shade a vertex's copies differently: it is
            # drawn whole, and its outputs at the samples' rows are kept.
            whole = "gl_VertexID" in run.program.source
            draw = make_draw(
                run.program.interface, self.scene, state, drawn, run.lights, run.space, distinct=not whole
            )
            first = not run.submission.outputs
            colors, positions, elapsed, cpu = self._timed_capture(run.program, draw)
            if first and self._too_slow(elapsed, cpu) and time.perf_counter() < deadline:
                # The program's first draw pays the driver's compile; a second one tells that
                # from a loop.
                colors, positions, elapsed, cpu = self._timed_capture(run.program, draw)
            if whole:
                samples = self.scene.samples(drawn)
                copies_agree = np.array_equal(colors, colors[samples.rows][samples.of_row], equal_nan=True)
                if not copies_agree:
                    run.submission.copies_differ = True
                colors, positions = colors[samples.rows], positions[samples.rows]
            if drawn == "figure":
                run.submission.fastest_figure_s = min(run.submission.fastest_figure_s, elapsed)
            if self._too_slow(elapsed, cpu):
                # A draw the reference makes in a fraction of a millisecond: a loop the driver
                # cut short (or one that ends too late). The rest would only take the worker longer.
                reference = (
                    f"the reference takes {1000 * self._fastest_reference_s:.1f} ms"
                    if self._fastest_reference_s < float("inf")
                    else "the reference takes well under a millisecond"
                )
                raise GradingTimeout(
                    f"Grading stopped: one draw of the scene took {elapsed:.2f} s, where {reference}. "
                    "Look for a loop that never ends or runs very many times."
                )
            if np.isfinite(colors).all() and np.isfinite(positions).all():  # one reduction each
                finite = np.ones(len(colors), dtype=bool)
            else:
                finite = np.isfinite(colors).all(axis=1) & np.isfinite(positions).all(axis=1)
            found = (colors, positions, finite)
            run.submission.outputs[key] = found
        if not found[2][rows].all():
            run.non_finite[(obj, state.label)] = state
        return found[0][rows], found[1][rows]

    def _timed_capture(self, program: Program, draw: Draw) -> tuple[np.ndarray, np.ndarray, float, float]:
        """A capture, its wall time and the CPU time of this thread."""
        started, cpu = time.perf_counter(), time.thread_time()
        colors, positions = self.gl.capture(program, draw)
        return colors, positions, time.perf_counter() - started, time.thread_time() - cpu

    def _too_slow(self, elapsed: float, cpu: float) -> bool:
        # The CPU time as well: a draw held up by the machine (another process, a container's
        # CPU quota) is not the shader's doing. llvmpipe shades in this thread; a GPU driver
        # that sleeps while it waits is left to the time limit.
        return elapsed > self.settings.slow_draw_s and cpu > self.settings.slow_draw_s / 2

    def _evaluate(
        self, exercise: Exercise, states: list[HostState], run: _Run, widget: Widget, deadline: float
    ) -> ExerciseResult:
        checks: list[CheckResult] = []
        left_out = 0
        for check in exercise.checks:
            if check.kind == "floor_wall_material":
                checks.append(judge_floor_wall_material(check, widget, self.scene))
            elif check.kind == "keys":
                checks.append(judge_keys(check, widget, exercise))
            elif check.kind == "light_uniforms":
                checks.append(judge_light_uniforms(check, run.lights))
            elif check.kind == "image":
                if self.settings.image_checks:
                    checks.append(self._image_check(exercise, check, states, run, deadline))
            else:
                result, skipped = self._capture_check(exercise, check, states, run, deadline)
                checks.append(result)
                left_out += skipped
        score = sum(c.score for c in checks)
        graded = sum(c.max_score for c in checks)
        if graded < exercise.max_score:  # image checks skipped: the rest stands for the whole
            score = score * exercise.max_score / graded
        return ExerciseResult(
            exercise=exercise.number,
            title=exercise.title,
            score=round(score, 2),
            max_score=exercise.max_score,
            checks=checks,
            samples_left_out=left_out,
        )

    def _differences(
        self, exercise: Exercise, run: _Run, state: HostState, obj: str, deadline: float
    ) -> _Differences:
        """How the student's outputs differ from the reference's for one draw, computed once
        per submission however many checks look at it."""
        key = (exercise.reference_source, _canonical(state, obj), obj, run.space)
        found = run.submission.differences.get(key)
        if found is None:
            student = self._student_capture(run, state, obj, deadline)
            reference = self.known_outputs(exercise.reference_source, state, obj)
            positions = compare_positions(student[1], reference[1])
            errors = color_errors(student[0], reference[0])
            found = _Differences(
                student, reference, errors, positions, not errors.any(), bool(positions.ok.all())
            )
            run.submission.differences[key] = found
        return found

    def _capture_check(
        self,
        exercise: Exercise,
        check: Check,
        states: list[HostState],
        run: _Run,
        deadline: float,
    ) -> tuple[CheckResult, int]:
        ok = total = left_out = 0
        worst: tuple[float, HostState, str, int, np.ndarray, np.ndarray] | None = None
        failing: list[tuple[HostState, str, str, np.ndarray]] = []
        objects = OBJECTS if check.quantity == "position" else check.objects
        position = check.quantity == "position"
        for state in (s for s in states if s.variant in check.variants):
            for obj in objects:
                weight = self.scene.weights(obj)
                found = self._differences(exercise, run, state, obj, deadline)
                if position:
                    if found.positions_agree:  # the usual case, counted without per-sample work
                        ok, total = ok + int(weight.sum()), total + int(weight.sum())
                        continue
                    index, good, error = found.positions.index, found.positions.ok, found.positions.error
                else:
                    chosen = selection(self.lighting(state, obj), check.where)
                    left_out += chosen.left_out
                    if found.colors_equal:
                        ok, total = ok + chosen.weight, total + chosen.weight
                        continue
                    index, error = chosen.index, found.color_error[chosen.index]
                    good = error <= chosen.tolerance
                counted = weight[index]
                ok += int(counted[good].sum())
                total += int(counted.sum())
                if not good.all():
                    bad = index[~good]
                    failing.append((state, obj, check.quantity, bad))
                    i = int(np.argmax(error[~good]))
                    if worst is None or error[~good][i] > worst[0]:
                        got, want = (
                            (found.student[1], found.reference[1])
                            if position
                            else (found.student[0], found.reference[0])
                        )
                        worst = (float(error[~good][i]), state, obj, int(bad[i]), got[bad[i]], want[bad[i]])
        fraction = ok / total if total else 1.0
        score = partial_credit(check.points, fraction)
        passed = score >= check.points
        details: dict[str, Any] = {"samples": total, "agree": ok, "left_out": left_out}
        message = ""
        if not passed:
            run.failed_samples.extend(failing)
            message = check.message
            if worst is not None:
                details["worst"] = self._describe_sample(worst)
                where, want, got = details["worst"]["where"], _fmt(worst[5]), _fmt(worst[4])
                message += f" For example {where}: expected {want}, got {got}."
        return CheckResult(check.name, check.title, score, check.points, passed, message, details), left_out

    def _describe_sample(
        self, worst: tuple[float, HostState, str, int, np.ndarray, np.ndarray]
    ) -> dict[str, Any]:
        _, state, obj, sample, got, want = worst
        index = self.scene.drawn_row(obj, sample)
        if obj == "figure":
            material = self.scene.figure.materials[int(self.scene.figure.material_index[index])].name
            place = f"Patricio's vertex {index} (material {material})"
        else:
            place = f"the {obj}'s vertex {index}"
        return {
            "where": f"{place}, {state.describe()}",
            "object": obj,
            "vertex": index,
            "variant": state.label,
            "expected": want.tolist(),
            "got": got.tolist(),
        }

    def _image_check(
        self, exercise: Exercise, check: Check, states: list[HostState], run: _Run, deadline: float
    ) -> CheckResult:
        state = next(s for s in states if s.variant in check.variants)
        if time.perf_counter() > deadline:
            raise GradingTimeout
        student = self._render(run.program, state, run.lights, run.space)
        program, lights = self._pinned_program(exercise.reference_source)
        reference = self._reference.get_or_make(
            ("image", program.key, replace(state, label="", variant="")),
            lambda: self._render(program, state, lights, "SCA"),
        )
        compared: ImageCompare = compare_images(student, reference, self.settings.image_compare)
        if run.submission.keep_images:
            run.images.update(
                student=student,
                reference=reference,
                difference=difference_image(student, reference, compared.mask),
            )
        score = partial_credit(check.points, compared.ok_fraction, IMAGE_PASS_FRACTION)
        passed = score >= check.points
        message = "" if passed else f"{check.message} {compared.mismatch_fraction:.1%} of the pixels differ."
        return CheckResult(
            check.name,
            check.title,
            score,
            check.points,
            passed,
            message,
            {"mismatch_fraction": round(compared.mismatch_fraction, 5), "variant": state.label},
        )

    def _render(
        self, program: Program, state: HostState, lights: LightUniforms, space: LightSpace
    ) -> np.ndarray:
        draws = [make_draw(program.interface, self.scene, state, obj, lights, space) for obj in DRAWN]
        return self.gl.render(program, draws, self.scene.clear_color)

    def _name_mistake(self, exercise: Exercise, run: _Run, deadline: float) -> MistakeMatch | None:
        """The known mistake whose outputs the student's match best on the failing samples.

        The evidence is the draws with the most failing samples (MISTAKE_EVIDENCE_DRAWS of
        them), and a candidate that disagrees on the first is dropped before the others are
        drawn: most candidates cost one draw."""
        merged: dict[tuple[HostState, str, str], tuple[HostState, set[int]]] = {}
        for state, obj, quantity, index in run.failed_samples:
            key = (_canonical(state, obj), obj, quantity)
            merged.setdefault(key, (state, set()))[1].update(index.tolist())
        evidence = sorted(
            (
                (state, obj, quantity, np.array(sorted(index)))
                for (_, obj, quantity), (state, index) in merged.items()
            ),
            key=lambda e: -int(self.scene.weights(e[1])[e[3]].sum()),
        )[:MISTAKE_EVIDENCE_DRAWS]
        best: MistakeMatch | None = None
        for mistake in self.mistakes:
            if time.perf_counter() > deadline:
                break
            source = self._mistake_source(mistake, exercise)
            if source is None:
                continue
            agree = total = 0
            for state, obj, quantity, index in evidence:
                student = self._student_capture(run, state, obj, deadline)
                try:
                    theirs = self.known_outputs(source, state, obj)
                except ShaderBuildError as error:
                    self._broken_mistake(mistake, exercise, error)
                    break
                if quantity == "position":
                    ok = compare_positions(student[1][index], theirs[1][index]).ok
                else:
                    tolerance = full_tolerance(self.lighting(state, obj))[index]
                    ok = colors_agree(student[0][index], theirs[0][index], tolerance)
                weight = self.scene.weights(obj)[index]
                agree += int(weight[ok].sum())
                total += int(weight.sum())
                if agree < MISTAKE_AGREEMENT * total:
                    break
            fraction = round(agree / total, 4) if total else 0.0
            if fraction < MISTAKE_AGREEMENT:
                continue
            if best is None or fraction > best.agreement:
                best = MistakeMatch(mistake.id, mistake.title, mistake.message, fraction)
            elif fraction == best.agreement and mistake.id != best.id and mistake.id not in best.alternatives:
                # Some mistakes give the same outputs (reflect(L, N) and a flipped V both negate
                # R.V); the outputs cannot tell them apart, so both are named.
                best.alternatives.append(mistake.id)
        return best

    @staticmethod
    def _nan_mistake(run: _Run) -> MistakeMatch | None:
        if not run.non_finite:
            return None
        return MistakeMatch(
            "nan_output",
            "The shader writes NaN or Inf",
            "Some vertices get NaN or Inf (see the findings): an undefined operation such as "
            "pow() of a negative base or normalize() of a zero vector.",
            1.0,
        )

    def _loop_mistake(self, run: _Run) -> MistakeMatch | None:
        """A loop the driver cut short is the cause of whatever else is wrong."""
        if self._is_slow(run):
            return MistakeMatch(
                "endless_loop",
                "The shader runs a very long loop",
                f"Drawing Patricio took at least {run.submission.fastest_figure_s * 1000:.0f} ms, "
                f"{run.submission.fastest_figure_s / self._fastest_reference_s:.0f}x the reference's: "
                "a loop that never ends (the driver cuts it short) or runs far too many times.",
                1.0,
            )
        return None

    def _non_finite_findings(self, exercise: Exercise, run: _Run) -> list[Finding]:
        """Where the student's shader writes NaN or Inf, and what undefined construct the lab's
        formula meets there: one finding per exercise."""
        if not run.non_finite:
            return []
        places: set[str] = set()
        causes: dict[str, int] = {}
        most, example = 0, ""
        for (obj, label), state in sorted(run.non_finite.items(), key=lambda kv: kv[0]):
            colors, positions = self._student_capture(run, state, obj, float("inf"))
            weight = self.scene.weights(obj)
            bad = np.flatnonzero(~(np.isfinite(colors).all(axis=1) & np.isfinite(positions).all(axis=1)))
            if obj == "figure":
                index = self.scene.figure.material_index[self.scene.samples(obj).rows[bad]]
                places.update(
                    f"Patricio's {self.scene.figure.materials[i].name}" for i in set(index.tolist())
                )
            else:
                places.add(f"the {obj}")
            nan = np.flatnonzero(np.isnan(colors).any(axis=1) | np.isnan(positions).any(axis=1))
            bad_count, nan_count = int(weight[bad].sum()), int(weight[nan].sum())
            for cause in undefined_causes(self.lighting(state, obj), nan)[:1]:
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

    def _is_slow(self, run: _Run) -> bool:
        limit = max(SLOW_CAPTURE_S, SLOW_FACTOR * self._fastest_reference_s)
        return run.submission.fastest_figure_s != float("inf") and run.submission.fastest_figure_s > limit


def _judged_mistake(result: ExerciseResult) -> MistakeMatch | None:
    """A mistake named by a check of the widget values (e.g. swapped keys)."""
    for check in result.checks:
        if not check.passed and "mistake" in check.details:
            return MistakeMatch(check.details["mistake"], check.title, check.message, 1.0)
    return None


def _fmt(values: np.ndarray) -> str:
    return "(" + ", ".join("nan" if not np.isfinite(v) else f"{v:.3f}" for v in values) + ")"
