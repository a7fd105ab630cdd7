"""The coordinator of one grading: source in -> compiled program (`compile`) -> host states
(`variants`) -> captures (`capture`) -> checks (`checks`) -> diagnosis (`diagnosis`) -> scores
(`scoring`) -> Report.

A `Grader` holds one engine (a GL context, or a fake in tests), the scene, the exercises and the
reference side (`reference`), so that a process grading many submissions computes the reference
side once.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from grader.engine.host import LightSpace, LightUniforms, lights_from_roles
from grader.engine.model import read_obj
from grader.engine.protocol import CompiledProgram, Engine, ShaderBuildError
from grader.engine.roles import ROLE_WORDS, assign_roles, role_choices, space_hint
from grader.engine.scene import HostState, Scene
from grader.errors import GradingTimeout, said
from grader.grading.capture import Captures, StudentRun
from grader.grading.checks import run_checks
from grader.grading.compile import (
    NOT_COMPILED,
    bounded_compile,
    check_expansion,
    explain_build_error,
    interface_findings,
    set_uniforms,
)
from grader.grading.diagnosis import diagnose, non_finite_findings, unexplained_findings
from grader.grading.exercises import Exercise, load_exercises, select
from grader.grading.job import grading_key
from grader.grading.mistakes import Mistake, load_mistakes
from grader.grading.reference import LRU, ReferenceSide
from grader.grading.roles import roles_from_outputs
from grader.grading.scoring import exercise_result, total
from grader.grading.store import LightingStore, stored_model
from grader.i18n import N_, Message
from grader.oracle import Lighting
from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_GRADED,
    STATUS_TIMEOUT,
    CompileResult,
    ExerciseResult,
    Finding,
    Report,
)
from grader.settings import Settings
from grader.submission.source import Source
from grader.submission.widget import Widget

VERTEX_ID_DEPENDENT = N_(
    "The shader reads gl_VertexID and gives the copies of one vertex (a corner shared by several "
    "triangles) different colours or positions: lighting depends on a vertex's attributes, not "
    "on its index. It was graded on each vertex's first copy."
)


class Grader:
    """Grades vertex shaders on the lab's exercises. Not thread-safe: one per process. `engine`
    replaces the GL context (a fake in tests); by default one is made on first use. `cache`: a
    folder where the oracle's lighting and the model are kept across processes (`store`)."""

    def __init__(
        self, settings: Settings | None = None, engine: Engine[Any] | None = None, cache: Path | None = None
    ) -> None:
        self.settings = settings or Settings()
        read = read_obj if cache is None else partial(stored_model, cache)
        self.scene = Scene.load(self.settings.scenes_dir, self.settings.model_path, read)
        self.exercises = load_exercises(self.settings.scenes_dir, self.settings.reference_dir)
        self.mistakes: tuple[Mistake, ...] = load_mistakes(
            self.settings.scenes_dir, self.settings.reference_dir
        )
        self._engine = engine
        store = LightingStore(cache, self.scene) if cache is not None else None
        self.reference = ReferenceSide(self.settings, self.scene, lambda: self.gl, store)
        self._reports = LRU()

    @property
    def gl(self) -> Engine[Any]:
        """The engine: the GL context (made on first use), or the one given."""
        if self._engine is None:
            from grader.engine.gl import GLContext  # moderngl only where GL is drawn

            self._engine = GLContext(self.settings.image_size, samples=self.settings.msaa_samples)
        return self._engine

    def close(self) -> None:
        if self._engine is not None:
            self._engine.release()
            self._engine = None

    def __enter__(self) -> Grader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def states(self, exercise: Exercise, widget: Widget, seed: int) -> list[HostState]:
        return self.reference.states(exercise, widget, seed)

    def lighting(self, state: HostState, obj: str) -> Lighting:
        return self.reference.lighting(state, obj)

    def known_outputs(self, source: str, state: HostState, obj: str) -> Any:
        return self.reference.outputs(source, state, obj)

    def warm(self) -> None:
        """Computes the reference side of every exercise (captures, oracle, images) before the
        first submission, as a worker does when it starts, so that no student waits for it."""
        widget = Widget(floor_wall_material=self.scene.reference_plastic)
        for number, exercise in self.exercises.items():
            self.grade(Source(exercise.reference_source, f"ex{number}.vert"), [number], widget)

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
        key = grading_key(source.text, [e.number for e in chosen], widget.to_json(), seed)
        earlier: Report | None = None if images else self._reports.get(key)
        if earlier is not None:
            self._reports.move_to_end(key)
            return replace(earlier, timing={"total": time.perf_counter() - started, "reused": 1.0})
        report = self._grade(source, chosen, widget, seed, images, started)
        # A timeout may come from the machine's load rather than the source; pictures are too
        # big to keep by the hundred.
        if report.status != STATUS_TIMEOUT and not images:
            self._reports.get_or_make(key, lambda: report)
        return report

    def _grade(
        self, source: Source, chosen: list[Exercise], widget: Widget, seed: int, images: bool, started: float
    ) -> Report:
        driver = self.gl.info
        try:
            check_expansion(source.text)  # a compile bomb: a compile error, never given to the driver
            with bounded_compile():  # in a worker, a compile past its bounds ends the worker
                program = self.gl.compile(source.text)
        except ShaderBuildError as error:
            return Report.failed(
                [e.ungraded(NOT_COMPILED, STATUS_COMPILE_ERROR) for e in chosen],
                STATUS_COMPILE_ERROR,
                compile=explain_build_error(source.text, error),
                seed=seed,
                driver=driver,
                timing={"total": time.perf_counter() - started},
            )
        timing = {"compile": time.perf_counter() - started}
        captures = Captures(keep_images=images)
        try:  # from here on the student's program is released whatever happens
            results, findings, pictures, status = self._grade_program(
                program, chosen, widget, seed, captures, started + self.settings.time_limit_s
            )
        finally:
            if not self.reference.is_pinned(program):
                self.gl.forget(program)
        if captures.diagnosis_s:
            timing["diagnosis"] = captures.diagnosis_s
        timing["total"] = time.perf_counter() - started
        return Report(
            score=total(results),
            max_score=sum(e.max_score for e in chosen),
            status=status,
            compile=CompileResult(ok=True),
            exercises=results,
            findings=findings,
            seed=seed,
            driver=driver,
            timing=timing,
            images=pictures,
            uniforms=captures.uniforms,
        )

    def _grade_program(
        self,
        program: CompiledProgram,
        chosen: list[Exercise],
        widget: Widget,
        seed: int,
        captures: Captures,
        deadline: float,
    ) -> tuple[list[ExerciseResult], list[Finding], dict[str, Any], str]:
        """Every chosen exercise graded on a built program; a timeout ends the grading with the
        exercises done so far kept."""
        order = [e.number for e in chosen]
        results: list[ExerciseResult] = []
        pictures: dict[str, Any] = {}
        findings: list[Finding] = []
        # Exercise 5, where the program sets the light, decides the light's space first.
        graded_first = sorted(chosen, key=lambda e: e.number != 5)
        try:
            lights = self._light_uniforms(program, graded_first[0], widget, seed, deadline)
            findings = interface_findings(program.interface, self.scene.names, set_uniforms(program, lights))
            captures.uniforms = {
                name: Message("{role} ({why})", role=ROLE_WORDS[role], why=why)
                for name, role, why in lights.roles
            }
            captures.light_space = _stated_space(lights, widget, program.source)
            for exercise in graded_first:
                result, run = self._grade_exercise(
                    exercise, program, lights, widget, seed, captures, deadline
                )
                results.append(result)
                findings.extend(non_finite_findings(self.reference, exercise, run))
                findings.extend(unexplained_findings(exercise, run, result))
                pictures.update({f"ex{exercise.number}_{k}": v for k, v in run.images.items()})
            if captures.copies_differ:
                findings.append(Finding("vertex_id", VERTEX_ID_DEPENDENT))
            results.sort(key=lambda r: order.index(r.exercise))
        except GradingTimeout as stop:
            limit = self.settings.time_limit_s
            message = said(stop) or Message(
                "Grading stopped at the time limit ({limit:g} s). The shader is far too slow "
                "per vertex: look for a loop that never ends or runs very many times.",
                limit=limit,
            )
            graded = {r.exercise: r for r in results}
            results = [graded.get(e.number) or e.ungraded(message, STATUS_TIMEOUT) for e in chosen]
            findings.append(Finding("timeout", message))
            return results, findings, pictures, STATUS_TIMEOUT
        return results, findings, pictures, STATUS_GRADED

    def _light_uniforms(
        self, program: CompiledProgram, first: Exercise, widget: Widget, seed: int, deadline: float
    ) -> LightUniforms:
        """What the program sets in each uniform: by the widget and the names, and where those
        leave uniforms and roles open, by which way of setting them explains `first`'s outputs."""
        given = widget.uniform_names
        roles = assign_roles(program.interface, self.scene.names, given)
        choices = role_choices(program.interface, roles, given)
        if len(choices) > 1:
            roles = roles_from_outputs(
                self.reference,
                program,
                first,
                roles,
                choices,
                lambda lights: self._states(first, lights, widget, seed),
                lambda lights: _spaces(lights, widget, program.source),
                deadline,
            )
        return lights_from_roles(roles)

    def _states(
        self, exercise: Exercise, lights: LightUniforms, widget: Widget, seed: int
    ) -> list[HostState]:
        states = self.states(exercise, widget, seed)
        if lights.ambient is None:
            # A shader may keep llumAmbient a constant (the handout makes the uniform optional):
            # the program then has no ambient to set, and the reference uses the skeleton's.
            states = [replace(s, ambient_light=self.scene.ambient_light) for s in states]
        return states

    def _grade_exercise(
        self,
        exercise: Exercise,
        program: CompiledProgram,
        lights: LightUniforms,
        widget: Widget,
        seed: int,
        captures: Captures,
        deadline: float,
    ) -> tuple[ExerciseResult, StudentRun]:
        """One exercise, with the light taken in the space decided for the submission (or, not yet
        decided, in each the program may pass it in, the better result deciding it), and the
        mistake named where points were lost."""
        states = self._states(exercise, lights, widget, seed)
        best: tuple[ExerciseResult, StudentRun] | None = None
        decided = captures.light_space
        for space in [decided[0]] if decided else _spaces(lights, widget, program.source):
            run = StudentRun(program, lights, space, captures)
            checks, left_out = run_checks(self.reference, exercise, states, run, widget, deadline)
            result = exercise_result(exercise, checks, left_out)
            if best is None or result.score > best[0].score:
                best = (result, run)
            if result.score >= result.max_score:
                break
        assert best is not None
        result, run = best
        if lights.position is not None:
            if captures.light_space is None:
                captures.light_space = (
                    run.space,
                    Message("detected from exercise {number}'s outputs", number=exercise.number),
                )
            space, why = captures.light_space
            result.light_position_space = Message("{space} ({why})", space=space, why=why)
        if result.score < result.max_score:
            started = time.perf_counter()
            result = diagnose(self.reference, exercise, run, result, states, deadline)
            captures.diagnosis_s += time.perf_counter() - started
        return result, run


def _stated_space(lights: LightUniforms, widget: Widget, source: str) -> tuple[LightSpace, str] | None:
    """The space the light's position uniform arrives in, where the submission says it: the
    widget values, else the uniform's name or comment; None where the outputs must decide."""
    if lights.position is None:
        return None
    if widget.light_position_space is not None:
        return widget.light_position_space, N_("stated in the widget values")  # type: ignore[return-value]
    return space_hint(source, lights.position)  # type: ignore[return-value]


def _spaces(lights: LightUniforms, widget: Widget, source: str) -> list[LightSpace]:
    """The spaces the program may pass the light's position in: the one the submission states,
    else both where there is a light uniform to pass."""
    stated = _stated_space(lights, widget, source)
    if stated is not None:
        return [stated[0]]
    return ["SCA"] if lights.position is None else ["SCA", "SCO"]
