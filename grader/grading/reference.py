"""The reference side, computed once per process and shared by every submission: the reference
programs (and the selftest's known mistakes), their outputs and images per host state, the
oracle's lighting, and each exercise's host states. Bounded caches keep a long-lived worker's
memory in check."""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np

from grader.engine.host import LightSpace, LightUniforms, find_light_uniforms, make_draw
from grader.engine.model import Material
from grader.engine.protocol import CompiledProgram, Engine
from grader.engine.scene import DRAWN, HostState, Scene
from grader.grading.exercises import Exercise
from grader.grading.store import LightingStore
from grader.grading.variants import variant_states
from grader.oracle import Lighting, evaluate
from grader.settings import Settings
from grader.submission.widget import Widget

# Stands for "any floor/wall material" in the canonical state of Patricio's draw.
_ANY_MATERIAL = Material("any", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
# Entries of each cache (reference and known-mistake outputs, lighting, states, reports).
# Captures of Patricio are ~250 KB each, so the output cache can reach ~600 MB, within a
# worker's default address-space limit of 4 GB.
CACHE_ENTRIES = 2500


class LRU(OrderedDict[Hashable, Any]):
    """A small bounded cache for outputs shared across submissions."""

    def get_or_make(self, key: Hashable, make: Callable[[], Any]) -> Any:
        if key in self:
            self.move_to_end(key)
            return self[key]
        value = make()
        self[key] = value
        if len(self) > CACHE_ENTRIES:
            self.popitem(last=False)
        return value


@lru_cache(maxsize=8192)
def canonical(state: HostState, obj: str) -> HostState:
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


class ReferenceSide:
    """What every submission is compared with, computed on first use and kept."""

    def __init__(
        self,
        settings: Settings,
        scene: Scene,
        engine: Callable[[], Engine[Any]],
        store: LightingStore | None = None,
    ) -> None:
        self.settings = settings
        self.store = store
        self.scene = scene
        self._engine = engine
        self._pinned: dict[str, tuple[CompiledProgram, LightUniforms]] = {}
        self._outputs = LRU()
        self._lighting = LRU()
        self._states = LRU()
        self._kept = LRU()
        self.fastest_figure_s = float("inf")
        """The reference's fastest draw of Patricio: what a student's draw is held against."""

    @property
    def engine(self) -> Engine[Any]:
        return self._engine()

    def is_pinned(self, program: CompiledProgram) -> bool:
        return program.source in self._pinned

    def program(self, source: str) -> tuple[CompiledProgram, LightUniforms]:
        """A reference or known-mistake program, kept for the life of the process."""
        found = self._pinned.get(source)
        if found is None:
            program = self.engine.compile(source)
            found = (program, find_light_uniforms(program.interface, self.scene))
            self._pinned[source] = found
        return found

    def kept(self, key: Hashable, make: Callable[[], Any]) -> Any:
        """Anything else made from the reference side alone (the diagnosis' stacked scene
        data), made once per key."""
        return self._kept.get_or_make(key, make)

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
        whole = (canonical(state, drawn), drawn)
        if drawn == obj:
            return self._lighting.get_or_make(whole, lambda: self._evaluate(whole, state))
        return self._lighting.get_or_make(
            (whole[0], obj),
            lambda: self._lighting.get_or_make(whole, lambda: self._evaluate(whole, state)).part(rows),
        )

    def _evaluate(self, key: tuple[HostState, str], state: HostState) -> Lighting:
        """The oracle's lighting of a draw, from the disk cache where it has it."""
        if self.store is None:
            return evaluate(self.scene, state, key[1])
        found = self.store.load(key, key[1])
        if found is None:
            found = evaluate(self.scene, state, key[1])
            self.store.save(key, found)
        return found

    def outputs(self, source: str, state: HostState, obj: str) -> tuple[np.ndarray, np.ndarray]:
        """fcolor and gl_Position of a reference or known-mistake shader, computed once."""
        program, lights = self.program(source)
        drawn, rows = self.scene.part(obj)
        key = (program.key, canonical(state, drawn), drawn)

        def capture() -> tuple[np.ndarray, np.ndarray]:
            started = time.perf_counter()
            draw = make_draw(program.interface, self.scene, state, drawn, lights, distinct=True)
            out = self.engine.capture(program, draw)
            if drawn == "figure":
                self.fastest_figure_s = min(self.fastest_figure_s, time.perf_counter() - started)
            return out

        colors, positions = self._outputs.get_or_make(key, capture)
        return colors[rows], positions[rows]

    def image(self, exercise: Exercise, state: HostState) -> np.ndarray:
        """The reference's picture of the scene in `state`."""
        program, lights = self.program(exercise.reference_source)
        return self._outputs.get_or_make(
            ("image", program.key, replace(state, label="", variant="")),
            lambda: render(self.engine, self.scene, program, state, lights, "SCA"),
        )


def render(
    engine: Engine[Any],
    scene: Scene,
    program: CompiledProgram,
    state: HostState,
    lights: LightUniforms,
    space: LightSpace,
) -> np.ndarray:
    """A picture of the whole scene (figure, floor and wall) drawn by `program`."""
    draws = [make_draw(program.interface, scene, state, obj, lights, space) for obj in DRAWN]
    return engine.render(program, draws, scene.clear_color)
