"""The capture stage (grader/grading/capture.py) on the numpy fake engine: each draw made once and
shared, NaN draws recorded, differences cached, and a draw far too slow stopping the grading (on
a clock of the test's, so no test waits), without EGL."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import grader.grading.capture as capture
from conftest import assert_no_gl
from grader import Settings
from grader.engine.fake import FakeEngine, FakeProgram
from grader.engine.host import LightSpace, find_light_uniforms
from grader.engine.model import Material
from grader.engine.protocol import Draw
from grader.engine.scene import HostState, Scene
from grader.errors import GradingTimeout
from grader.grading.capture import Captures, StudentRun, differences, student_outputs, too_slow
from grader.grading.reference import ReferenceSide

SETTINGS = Settings(image_size=64)
FOREVER = float("inf")


pytestmark = pytest.mark.usefixtures("no_gl")


@pytest.fixture(scope="module")
def lab() -> FakeEngine:
    return FakeEngine.for_lab(SETTINGS)


class Clock:
    """Wall and CPU time that move only when the test says: what capture.py reads as `time`."""

    def __init__(self) -> None:
        self.wall = 100.0
        self.cpu = 10.0

    def perf_counter(self) -> float:
        return self.wall

    def thread_time(self) -> float:
        return self.cpu


class Counting:
    """An engine that draws with the fake and counts the student's captures by source; with a
    clock, each capture takes the (wall, CPU) seconds given, in turn (the last one repeats)."""

    def __init__(
        self, inner: FakeEngine, clock: Clock | None = None, takes: Sequence[tuple[float, float]] = ()
    ) -> None:
        self.inner = inner
        self.clock = clock
        self.takes = list(takes)
        self.drawn: list[tuple[str, int]] = []  # (source, vertex count) of each capture

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def capture(self, program: FakeProgram, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
        self.drawn.append((program.source, draw.vertex_count))
        if self.clock is not None:
            wall, cpu = self.takes.pop(0) if len(self.takes) > 1 else self.takes[0]
            self.clock.wall += wall
            self.clock.cpu += cpu
        return self.inner.capture(program, draw)


def side(scene: Scene, engine: Any, settings: Settings = SETTINGS) -> ReferenceSide:
    return ReferenceSide(settings, scene, lambda: engine)


def run_of(
    engine: Any, scene: Scene, source: str, space: LightSpace = "SCA", captures: Captures | None = None
):
    program = engine.compile(source)
    lights = find_light_uniforms(program.interface, scene)
    # The draws counted here are the captures'; the one whole draw of Patricio a submission
    # makes to compare a vertex's copies is counted in test_each_draw_is_captured_once_and_shared.
    return StudentRun(program, lights, space, captures or Captures(keep_images=False, copies_checked=True))


def base(scene: Scene, **changes: Any) -> HostState:
    return replace(HostState(floor_wall_material=scene.default_floor_material), **changes)


def test_no_test_here_can_make_a_gl_context() -> None:
    assert_no_gl()


def test_each_draw_is_captured_once_and_shared(scene) -> None:
    """Floor and wall are one draw; a state that differs only in what a draw does not depend on
    (its label, the room's material for Patricio, Patricio's materials for the room) shares it."""
    engine = Counting(FakeEngine(64))
    ref = side(scene, engine)
    run = run_of(engine, scene, "fake: ex2", captures=Captures(keep_images=False))
    state = base(scene)
    outputs = {obj: student_outputs(ref, run, state, obj, FOREVER) for obj in ("figure", "floor", "wall")}
    samples = len(scene.samples("figure").rows)
    # The submission's first draw of Patricio is drawn whole too (it tells whether copies shade alike).
    assert engine.drawn == [
        ("fake: ex2", samples),
        ("fake: ex2", scene.figure.vertex_count),
        ("fake: ex2", 12),
    ]
    assert outputs["figure"][0].shape == (samples, 3) and outputs["figure"][1].shape == (samples, 4)
    assert [len(outputs[o][0]) for o in ("floor", "wall")] == [
        len(scene.floor_positions),
        len(scene.wall_positions),
    ]

    plastic = Material("plastic", (0.0, 0.0, 0.2), (0.0, 0.0, 0.8), (1.0, 1.0, 1.0), 100.0)
    same_figure = replace(state, label="camera 1", variant="camera", floor_wall_material=plastic)
    same_room = replace(state, label="shiny 1", model_shininess=(5.0,) * len(scene.figure.materials))
    for obj in ("figure", "floor", "wall"):
        student_outputs(ref, run, state, obj, FOREVER)
    student_outputs(ref, run, same_figure, "figure", FOREVER)
    student_outputs(ref, run, same_room, "wall", FOREVER)
    assert len(engine.drawn) == 3
    room = student_outputs(ref, run, same_figure, "floor", FOREVER)  # another material: drawn again
    student_outputs(ref, run, same_room, "figure", FOREVER)  # another shininess: drawn again
    assert engine.drawn[3:] == [("fake: ex2", 12), ("fake: ex2", samples)]
    assert not np.array_equal(room[0], outputs["floor"][0])


def test_the_light_space_is_a_draw_of_its_own_only_where_the_light_is_a_uniform(scene) -> None:
    engine = Counting(FakeEngine(64))
    ref = side(scene, engine)
    state = base(scene, angle_y=40.0)
    for source, draws in (("fake: ex2", 1), ("fake: ex5", 2)):
        shared = Captures(keep_images=False, copies_checked=True)
        sca = student_outputs(ref, run_of(engine, scene, source, "SCA", shared), state, "figure", FOREVER)
        sco = student_outputs(ref, run_of(engine, scene, source, "SCO", shared), state, "figure", FOREVER)
        assert [s for s, _ in engine.drawn].count(source) == draws
        # A uniform light taken in SCO is another light: the outputs differ.
        assert np.array_equal(sca[0], sco[0]) == (draws == 1)


def test_draws_with_nan_or_inf_are_recorded(scene) -> None:
    """fcolor is NaN where dot(N, L) < 0: some of Patricio's vertices; none of the room's, lit
    from the front and above."""
    engine = FakeEngine(64)
    ref = side(scene, engine)
    run = run_of(engine, scene, "fake: ex2 nan=on")
    state = base(scene, label="camera 3")
    colors, _ = student_outputs(ref, run, state, "figure", FOREVER)
    student_outputs(ref, run, state, "floor", FOREVER)
    student_outputs(ref, run, state, "wall", FOREVER)
    assert run.non_finite == {("figure", "camera 3"): state}
    (finite,) = [found[2] for found in run.captures.outputs.values() if len(found[2]) == len(colors)]
    assert np.array_equal(finite, np.isfinite(colors).all(axis=1)) and 0 < finite.sum() < len(finite)
    clean = run_of(engine, scene, "fake: ex2")
    student_outputs(ref, clean, state, "figure", FOREVER)
    assert clean.non_finite == {}


def test_differences_are_computed_once_per_draw(scene, ex2, lab) -> None:
    """Once per (state, object): the floor's and the wall's, from the room's one capture. Ambient
    missing shows on the room (Patricio's materials have no ambient)."""
    engine = Counting(lab)
    ref = side(scene, engine)
    state = base(scene)
    wrong = run_of(engine, scene, "fake: ex2 ambient=off")
    found = differences(ref, ex2, wrong, state, "floor", FOREVER)
    assert differences(ref, ex2, wrong, replace(state, label="again"), "floor", FOREVER) is found
    wall = differences(ref, ex2, wrong, state, "wall", FOREVER)
    assert wall is not found and len(wrong.captures.differences) == 2
    # The room drawn once by the student's program and once by the reference's.
    assert engine.drawn == [("fake: ex2 ambient=off", 12), (ex2.reference_source, 12)]
    assert found.positions_agree and not found.colors_equal and found.color_error.min() > 0
    assert np.array_equal(found.student[0], student_outputs(ref, wrong, state, "floor", FOREVER)[0])
    assert np.array_equal(found.reference[0], ref.outputs(ex2.reference_source, state, "floor")[0])
    assert np.allclose(
        found.reference[0] - found.student[0], np.multiply(state.ambient_light, (0.2, 0.0, 0.2))
    )
    right = run_of(engine, scene, ex2.reference_source)
    same = differences(ref, ex2, right, state, "floor", FOREVER)
    assert same.colors_equal and same.positions_agree and not same.color_error.any()


@pytest.mark.parametrize(
    ("wall", "cpu", "slow"),
    [
        (0.2, 0.06, True),
        (0.2, 0.04, False),  # held up by the machine: the thread was mostly idle
        (0.09, 0.09, False),  # under the limit
        (0.1, 0.1, False),  # at the limit is not over it
    ],
)
def test_too_slow_needs_both_the_wall_and_the_cpu_time_over_the_limit(scene, wall, cpu, slow) -> None:
    ref = side(scene, FakeEngine(64), replace(SETTINGS, slow_draw_s=0.1))
    assert too_slow(ref, wall, cpu) is slow


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> Clock:
    """capture.py's clock, moved by the engine's captures alone."""
    found = Clock()
    monkeypatch.setattr(
        capture, "time", SimpleNamespace(perf_counter=found.perf_counter, thread_time=found.thread_time)
    )
    return found


def test_a_draw_too_slow_stops_the_grading_naming_the_references_time(scene, clock) -> None:
    engine = Counting(FakeEngine(64), clock, [(0.5, 0.5)])
    ref = side(scene, engine)
    ref.fastest_figure_s = 0.0015
    run = run_of(engine, scene, "fake: ex2")
    with pytest.raises(GradingTimeout) as stop:
        student_outputs(ref, run, base(scene), "figure", FOREVER)
    assert str(stop.value) == (
        "Grading stopped: one draw of the scene took 0.50 s, where the reference takes 1.5 ms. "
        "Look for a loop that never ends or runs very many times."
    )
    assert len(engine.drawn) == 2  # the first draw of a program is tried again before stopping
    assert run.captures.outputs == {}


def test_the_first_draw_slowed_by_the_drivers_compile_is_tried_again(scene, clock) -> None:
    engine = Counting(FakeEngine(64), clock, [(0.5, 0.5), (0.002, 0.002)])
    ref = side(scene, engine)
    run = run_of(engine, scene, "fake: ex2")
    student_outputs(ref, run, base(scene), "figure", FOREVER)
    assert len(engine.drawn) == 2 and run.captures.fastest_figure_s == pytest.approx(0.002)
    student_outputs(ref, run, base(scene, angle_y=10.0), "figure", FOREVER)
    assert len(engine.drawn) == 3 and run.captures.fastest_figure_s == pytest.approx(0.002)


def test_a_later_slow_draw_is_tried_again_and_stops_without_the_references_time(scene, clock) -> None:
    engine = Counting(FakeEngine(64), clock, [(0.001, 0.001), (0.3, 0.3), (0.3, 0.3)])
    ref = side(scene, engine)
    assert ref.fastest_figure_s == FOREVER  # the reference has drawn nothing
    run = run_of(engine, scene, "fake: ex2")
    student_outputs(ref, run, base(scene), "figure", FOREVER)
    with pytest.raises(
        GradingTimeout, match=r"took 0\.30 s, where the reference takes well under a millisecond"
    ):
        student_outputs(ref, run, base(scene), "floor", FOREVER)
    assert len(engine.drawn) == 3  # slow twice: a loop, not the driver compiling a new variant


def test_a_later_draw_slowed_once_by_the_driver_goes_on(scene, clock) -> None:
    engine = Counting(FakeEngine(64), clock, [(0.001, 0.001), (0.3, 0.3), (0.001, 0.001)])
    ref = side(scene, engine)
    run = run_of(engine, scene, "fake: ex2")
    student_outputs(ref, run, base(scene), "figure", FOREVER)
    student_outputs(ref, run, base(scene), "floor", FOREVER)
    assert len(engine.drawn) == 3 and len(run.captures.outputs) == 2


def test_a_draw_held_up_by_the_machine_does_not_stop_the_grading(scene, clock) -> None:
    engine = Counting(FakeEngine(64), clock, [(0.5, 0.01)])
    ref = side(scene, engine)
    run = run_of(engine, scene, "fake: ex2")
    student_outputs(ref, run, base(scene), "figure", FOREVER)
    assert len(engine.drawn) == 1 and run.captures.fastest_figure_s == pytest.approx(0.5)


def test_the_room_is_not_held_against_patricios_time(scene, clock) -> None:
    engine = Counting(FakeEngine(64), clock, [(0.004, 0.004)])
    ref = side(scene, engine)
    run = run_of(engine, scene, "fake: ex2")
    student_outputs(ref, run, base(scene), "wall", FOREVER)
    assert run.captures.fastest_figure_s == FOREVER
    student_outputs(ref, run, base(scene), "figure", FOREVER)
    assert run.captures.fastest_figure_s == pytest.approx(0.004)


def test_past_the_deadline_nothing_more_is_drawn(scene, clock) -> None:
    engine = Counting(FakeEngine(64), clock, [(0.001, 0.001)])
    ref = side(scene, engine)
    run = run_of(engine, scene, "fake: ex2")
    student_outputs(ref, run, base(scene), "figure", deadline=clock.wall + 1)
    with pytest.raises(GradingTimeout) as stop:
        student_outputs(ref, run, base(scene), "room", deadline=clock.wall - 1)
    assert str(stop.value) == "" and len(engine.drawn) == 1
    student_outputs(ref, run, base(scene), "figure", deadline=clock.wall - 1)  # drawn already: no new draw
    assert len(engine.drawn) == 1
