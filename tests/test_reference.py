"""The reference side (grader/grading/reference.py): canonical states that let draws which do
not depend on a difference share one capture, the bounded LRU cache, and a ReferenceSide on the
numpy fake engine that compiles, captures and lights each thing once and hands it back after.
No EGL."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

import grader.grading.reference as reference
from grader import Settings
from grader.engine.fake import FakeEngine
from grader.engine.model import Material
from grader.engine.scene import HostState, Scene
from grader.grading.exercises import Exercise
from grader.grading.reference import LRU, ReferenceSide, canonical
from grader.oracle import Lighting
from grader.submission.widget import Widget

SETTINGS = Settings(image_size=32)
RED = Material("red", (0.2, 0, 0), (0.8, 0, 0), (1, 1, 1), 50.0)

pytestmark = pytest.mark.usefixtures("no_gl")


class Counting:
    """The fake engine, counting what it is asked to compile and capture."""

    def __init__(self, engine: FakeEngine) -> None:
        self.inner = engine
        self.compiled = 0
        self.captured: list[int] = []  # the vertex count of each captured draw

    def compile(self, source: str) -> Any:
        self.compiled += 1
        return self.inner.compile(source)

    def capture(self, program: Any, draw: Any) -> tuple[np.ndarray, np.ndarray]:
        self.captured.append(draw.vertex_count)
        return self.inner.capture(program, draw)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


@pytest.fixture
def engine() -> Counting:
    return Counting(FakeEngine.for_lab(SETTINGS))


@pytest.fixture
def side(engine: Counting, scene: Scene) -> ReferenceSide:
    return ReferenceSide(SETTINGS, scene, lambda: engine)


def a_state(scene: Scene) -> HostState:
    return HostState(floor_wall_material=scene.default_floor_material, angle_y=20.0, angle_x=-10.0)


def test_canonical_keeps_only_what_an_objects_draw_uses(scene: Scene) -> None:
    state = a_state(scene)
    relabelled = replace(state, label="camera 3", variant="camera")
    other_floor = replace(state, floor_wall_material=RED)
    other_model = replace(state, model_rotation=(45.0, (0.0, 1.0, 0.0)), model_scale=(1.0, 2.0, 1.0))
    for obj in ("figure", "room"):
        assert canonical(relabelled, obj) == canonical(state, obj)
    # Patricio's draw ignores the floor's material; the room's ignores Patricio's transform.
    assert canonical(other_floor, "figure") == canonical(state, "figure")
    assert canonical(other_floor, "room") != canonical(state, "room")
    assert canonical(other_model, "room") == canonical(state, "room")
    assert canonical(other_model, "figure") != canonical(state, "figure")
    # Both see the camera and the light.
    for obj in ("figure", "room"):
        assert canonical(replace(state, angle_y=21.0), obj) != canonical(state, obj)
        assert canonical(replace(state, light_position=(2.0, 1.0, 1.0)), obj) != canonical(state, obj)


def test_the_lru_makes_each_key_once_and_evicts_the_least_recently_used(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(reference, "CACHE_ENTRIES", 3)
    cache = LRU()
    made: list[str] = []

    def make(key: str) -> Any:
        return lambda: made.append(key) or f"value of {key}"

    for key in "abc":
        assert cache.get_or_make(key, make(key)) == f"value of {key}"
    assert cache.get_or_make("a", make("a")) == "value of a"  # kept, and now the most recent
    assert made == ["a", "b", "c"]
    cache.get_or_make("d", make("d"))
    assert list(cache) == ["c", "a", "d"]  # b, the least recently used, went
    cache.get_or_make("b", make("b"))
    assert made == ["a", "b", "c", "d", "b"]
    assert len(cache) == 3


def test_programs_and_states_are_made_once_and_handed_back(
    side: ReferenceSide, engine: Counting, ex2: Exercise
) -> None:
    program, lights = side.program(ex2.reference_source)
    assert side.program(ex2.reference_source)[0] is program
    assert engine.compiled == 1
    assert side.is_pinned(program)
    assert lights.position is None  # exercise 2's reference hard-codes its light (the fake says so)
    states = side.states(ex2, Widget(), SETTINGS.seed)
    assert side.states(ex2, Widget(), SETTINGS.seed) is states
    assert side.states(ex2, Widget(), SETTINGS.seed + 1) != states


def test_outputs_are_captured_once_per_canonical_draw(
    side: ReferenceSide, engine: Counting, scene: Scene, ex2: Exercise
) -> None:
    state = a_state(scene)
    colours, positions = side.outputs(ex2.reference_source, state, "figure")
    assert len(engine.captured) == 1
    again, _ = side.outputs(
        ex2.reference_source, replace(state, floor_wall_material=RED, label="x"), "figure"
    )
    assert len(engine.captured) == 1  # the floor's material is no part of Patricio's draw
    np.testing.assert_array_equal(again, colours)
    assert np.shares_memory(again, colours)  # the cached capture itself, not a copy
    assert colours.shape == (engine.captured[0], 3) and positions.shape == (engine.captured[0], 4)
    assert side.fastest_figure_s < float("inf")


def test_the_floor_and_the_wall_are_rows_of_one_room_capture(
    side: ReferenceSide, engine: Counting, scene: Scene, ex2: Exercise
) -> None:
    state = a_state(scene)
    floor, floor_positions = side.outputs(ex2.reference_source, state, "floor")
    wall, _ = side.outputs(ex2.reference_source, state, "wall")
    assert len(engine.captured) == 1  # one draw of the room
    assert side.fastest_figure_s == float("inf")  # only Patricio's draw is timed
    room = engine.captured[0]
    assert len(floor) + len(wall) == room
    assert len(floor) == len(scene.floor_positions) and len(wall) == len(scene.wall_positions)
    assert floor_positions.shape == (len(floor), 4)
    # Another model transform draws the same room.
    side.outputs(ex2.reference_source, replace(state, model_scale=(2.0, 1.0, 1.0)), "wall")
    assert len(engine.captured) == 1


def test_lighting_is_evaluated_once_per_draw_and_the_floor_is_part_of_the_rooms(
    side: ReferenceSide, scene: Scene, monkeypatch: pytest.MonkeyPatch
) -> None:
    evaluated: list[str] = []
    real = reference.evaluate

    def counting(scene: Scene, state: HostState, obj: str) -> Lighting:
        evaluated.append(obj)
        return real(scene, state, obj)

    monkeypatch.setattr(reference, "evaluate", counting)
    state = a_state(scene)
    floor = side.lighting(state, "floor")
    wall = side.lighting(state, "wall")
    assert side.lighting(state, "floor") is floor
    assert side.lighting(replace(state, label="again"), "wall") is wall
    assert evaluated == ["room"]
    figure = side.lighting(state, "figure")
    assert side.lighting(replace(state, floor_wall_material=RED), "figure") is figure
    assert evaluated == ["room", "figure"]
