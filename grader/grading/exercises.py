"""Exercises as data: scenes/exercises/exN.toml says what the program sets for exercise N, the
variants it is graded under, and its checks with their points and messages.

Variants the student cannot predict are drawn from ranges in the file with a generator seeded by
the course's seed and the variant's content, so the same seed always gives the same host states
(and exercises with the same variant, as 2 and 3 have, share their draws).
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from grader.engine.model import Material
from grader.engine.scene import HostState, Scene, Vec3
from grader.errors import SceneError, UnknownExercise
from grader.report.records import CheckResult, ExerciseResult

CHECK_KINDS = ("capture", "image", "floor_wall_material", "keys", "light_uniforms")
SAMPLE_SELECTORS = ("all", "lit", "diffuse", "specular", "shadow", "backlit")


@dataclass(frozen=True)
class Check:
    name: str
    title: str
    points: float
    kind: str
    variants: tuple[str, ...]
    objects: tuple[str, ...]
    where: str
    quantity: str  # "color" or "position"
    message: str


@dataclass(frozen=True)
class Exercise:
    number: int
    title: str
    summary: str
    reference: Path
    host: dict[str, Any]
    variants: tuple[dict[str, Any], ...]
    checks: tuple[Check, ...]

    @property
    def max_score(self) -> float:
        return sum(c.points for c in self.checks)

    def ungraded(self, message: str, status: str) -> ExerciseResult:
        """The result of an exercise that could not be graded: every check at 0, saying why."""
        checks = [CheckResult(c.name, c.title, 0.0, c.points, False, message) for c in self.checks]
        return ExerciseResult(self.number, self.title, 0.0, self.max_score, checks, status=status)

    @cached_property
    def reference_source(self) -> str:
        return self.reference.read_text(encoding="utf-8")


def _check(raw: dict[str, Any], where: str) -> Check:
    try:
        check = Check(
            name=str(raw["name"]),
            title=str(raw.get("title", raw["name"])),
            points=float(raw.get("points", 1.0)),
            kind=str(raw.get("kind", "capture")),
            variants=tuple(raw.get("variants", ["default"])),
            objects=tuple(raw.get("objects", ["figure", "floor", "wall"])),
            where=str(raw.get("where", "all")),
            quantity=str(raw.get("quantity", "color")),
            message=str(raw.get("message", "")),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneError(f"{where}: a check needs at least a name ({exc})") from exc
    if check.kind not in CHECK_KINDS:
        raise SceneError(f"{where}: check {check.name!r} has unknown kind {check.kind!r}")
    if check.where not in SAMPLE_SELECTORS:
        raise SceneError(f"{where}: check {check.name!r} has unknown 'where' {check.where!r}")
    if check.quantity not in ("color", "position"):
        raise SceneError(f"{where}: check {check.name!r} has unknown quantity {check.quantity!r}")
    return check


def load_exercise(path: Path, reference_dir: Path) -> Exercise:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        exercise = Exercise(
            number=int(data["number"]),
            title=str(data["title"]),
            summary=str(data.get("summary", "")),
            reference=reference_dir / str(data["reference"]),
            host=dict(data.get("host", {})),
            variants=tuple(data.get("variant", [{"name": "default"}])),
            checks=tuple(_check(c, str(path)) for c in data.get("check", [])),
        )
    except (OSError, KeyError, TypeError, ValueError, tomllib.TOMLDecodeError) as exc:
        raise SceneError(f"{path}: {exc}") from exc
    if not exercise.reference.is_file():
        raise SceneError(f"{path}: reference shader {exercise.reference} not found")
    names = {v.get("name") for v in exercise.variants}
    for check in exercise.checks:
        missing = [v for v in check.variants if v not in names]
        if missing and check.kind in ("capture", "image"):
            raise SceneError(f"{path}: check {check.name!r} names unknown variants {missing}")
    return exercise


def load_exercises(scenes_dir: Path, reference_dir: Path) -> dict[int, Exercise]:
    exercises = {}
    for path in sorted((scenes_dir / "exercises").glob("*.toml")):
        exercise = load_exercise(path, reference_dir)
        if exercise.number in exercises:
            raise SceneError(f"{path}: exercise {exercise.number} is defined twice")
        exercises[exercise.number] = exercise
    if not exercises:
        raise SceneError(f"no exercises in {scenes_dir / 'exercises'}")
    return exercises


def select(exercises: dict[int, Exercise], numbers: list[int] | None) -> list[Exercise]:
    if not numbers:
        return [exercises[n] for n in sorted(exercises)]
    unknown = [n for n in numbers if n not in exercises]
    if unknown:
        known = ", ".join(str(n) for n in sorted(exercises))
        raise UnknownExercise(f"unknown exercise {unknown[0]}; the exercises are {known}")
    return [exercises[n] for n in dict.fromkeys(numbers)]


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
            where = ", ".join(f"{c:.2f}" for c in light)
            starts.append((f"{name}: after {count} presses, light at ({where})", {"light_position": light}))
    return starts
