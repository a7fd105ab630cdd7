"""Exercises as data: scenes/exercises/exN.toml says what the program sets for exercise N, the
variants it is graded under (drawn in `grader.grading.variants`), and its checks with their
points and messages."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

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
