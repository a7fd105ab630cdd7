"""Host states: the program's side of each exercise, and the variants it is graded under.

Variants the student cannot predict are drawn from ranges in the exercise's file with a
generator seeded by the course's seed and the variant's content, so the same seed always gives
the same host states (and exercises with the same variant, as 2 and 3 have, share their draws).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from typing import Any

import numpy as np

from grader.engine.model import Material
from grader.engine.scene import HostState, Scene, Vec3
from grader.grading.exercises import Exercise
from grader.i18n import Message, Point


def _rng(seed: int, spec: dict[str, Any]) -> np.random.Generator:
    """Seeded by the variant's content, so that exercises with the same variant (2 and 3 share
    their cameras) get the same states and share their captures."""
    content = json.dumps(spec, sort_keys=True)
    digest = hashlib.sha256(f"{seed}:{content}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def _uniform(rng: np.random.Generator, bounds: Any) -> float:
    low, high = bounds
    return float(rng.uniform(float(low), float(high)))


def _colour(rng: np.random.Generator, bounds: Any) -> Vec3:
    return (_uniform(rng, bounds), _uniform(rng, bounds), _uniform(rng, bounds))


def base_state(exercise: Exercise, scene: Scene, floor_wall: Material | None) -> HostState:
    """The program's state for the exercise before any variant: the skeleton as changed by
    exercises 1..N."""
    host = exercise.host
    if host.get("floor_wall_material", "default") == "widget":
        material = floor_wall or scene.reference_plastic
    else:
        material = scene.default_floor_material
    return HostState(
        figure_specular=bool(host.get("figure_specular", True)),
        floor_wall_material=material,
        light_position=tuple(host.get("light_position", scene.light_position)),  # type: ignore[arg-type]
        light_color=tuple(host.get("light_color", scene.light_color)),  # type: ignore[arg-type]
        ambient_light=tuple(host.get("ambient_light", scene.ambient_light)),  # type: ignore[arg-type]
    )


def variant_states(
    exercise: Exercise,
    scene: Scene,
    seed: int,
    floor_wall: Material | None = None,
    key_moves: dict[str, Vec3] | None = None,
    scale: float = 1.0,
) -> list[HostState]:
    """Every host state exercise `exercise` is graded under, in file order; `scale` multiplies
    how many states each variant draws (at least one)."""
    base = base_state(exercise, scene, floor_wall)
    materials = len(scene.figure.materials)
    states: list[HostState] = []
    for spec in exercise.variants:
        name = str(spec["name"])
        rng = _rng(seed, spec)
        if "presses" in spec:
            starts = _key_presses(spec, base, key_moves or {}, exercise, name, scale)
        else:
            # A variant without a count is one fixed state, whatever the scale.
            count = max(1, round(int(spec["count"]) * scale)) if "count" in spec else 1
            starts = [(f"{name} {i + 1}" if "count" in spec else name, {}) for i in range(count)]
        for label, changes in starts:
            changes = {"variant": name, "label": label, **changes, **_drawn(spec, rng, materials)}
            states.append(replace(base, **changes))
    return states


def _drawn(spec: dict[str, Any], rng: np.random.Generator, materials: int) -> dict[str, Any]:
    """The host state fields a variant draws from its ranges."""
    changes: dict[str, Any] = {}
    if "angle_y" in spec:
        changes["angle_y"] = _uniform(rng, spec["angle_y"])
    if "angle_x" in spec:
        changes["angle_x"] = _uniform(rng, spec["angle_x"])
    if "rotate" in spec:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        changes["model_rotation"] = (_uniform(rng, spec["rotate"]), tuple(axis.tolist()))
    if "scale" in spec:
        changes["model_scale"] = _colour(rng, spec["scale"])
    if "model_ambient" in spec:
        changes["model_ambient"] = tuple(_colour(rng, spec["model_ambient"]) for _ in range(materials))
    if "model_specular" in spec:
        levels = [_uniform(rng, spec["model_specular"]) for _ in range(materials)]
        changes["model_specular"] = tuple((s, s, s) for s in levels)
    if "model_shininess" in spec:
        changes["model_shininess"] = tuple(_uniform(rng, spec["model_shininess"]) for _ in range(materials))
    if "light_position" in spec:
        changes["light_position"] = _light_position(rng, spec["light_position"])
    if "light_color" in spec:
        changes["light_color"] = _colour(rng, spec["light_color"])
    if "ambient_light" in spec:
        changes["ambient_light"] = _colour(rng, spec["ambient_light"])
    return changes


def _light_position(rng: np.random.Generator, bounds: Any) -> Vec3:
    """A light position in the box `bounds`, away from the figure (which fills |p| < ~1)."""
    while True:
        p = tuple(_uniform(rng, b) for b in bounds)
        if np.linalg.norm(p) > 1.3:
            return p  # type: ignore[return-value]


def _key_presses(
    spec: dict[str, Any],
    base: HostState,
    key_moves: dict[str, Vec3],
    exercise: Exercise,
    name: str,
    scale: float,
) -> list[tuple[str, dict[str, Any]]]:
    """Plays the key presses from the base light position: a light position every
    `capture_every` presses."""
    step = float(exercise.host.get("default_key_step", 0.1))
    moves = {"K": key_moves.get("K", (-step, 0.0, 0.0)), "L": key_moves.get("L", (step, 0.0, 0.0))}
    every = max(1, round(int(spec.get("capture_every", 1)) / scale))
    position = np.array(base.light_position, dtype=np.float64)
    starts = []
    for count, key in enumerate(str(spec["presses"]), 1):
        position = position + np.array(moves[key])
        if count % every == 0:
            light = tuple(float(np.float32(c)) for c in position)
            label = Message(
                "{variant}: after {count} presses, light at {light:.2f}",
                variant=name,
                count=count,
                light=Point(light),
            )
            starts.append((label, {"light_position": light}))
    return starts
