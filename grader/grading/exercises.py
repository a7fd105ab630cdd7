"""Exercises as data: scenes/exercises/exN.toml says what the program sets for exercise N, the
variants it is graded under (drawn in `grader.grading.variants`), and its checks with their
points and messages."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

from grader.errors import SceneError, UnknownExercise
from grader.report.records import CheckResult, ExerciseResult
from grader.schemas import validated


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
    owns: tuple[str, ...] = ()
    """The concepts (`grader.explain.knobs.CONCEPTS`) whose mistakes this check pays for when
    the diagnosis explains the outputs by them; the other checks are then judged by that model."""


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

    def owner(self, concept: str) -> Check | None:
        """The check that pays for a mistake of this concept, if any does."""
        return next((c for c in self.checks if concept in c.owns), None)

    def ungraded(self, message: str, status: str) -> ExerciseResult:
        """The result of an exercise that could not be graded: every check at 0, saying why."""
        checks = [CheckResult(c.name, c.title, 0.0, c.points, False, message) for c in self.checks]
        return ExerciseResult(self.number, self.title, 0.0, self.max_score, checks, status=status)

    @cached_property
    def reference_source(self) -> str:
        return self.reference.read_text(encoding="utf-8")


def load_exercise(path: Path, reference_dir: Path) -> Exercise:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: {exc}") from exc
    exercise = replace(_parsed(path, reference_dir, text))  # a copy: its reference read afresh
    if not exercise.reference.is_file():
        raise SceneError(f"{path}: reference shader {exercise.reference} not found")
    return exercise


@lru_cache(maxsize=64)
def _parsed(path: Path, reference_dir: Path, text: str) -> Exercise:
    """An exercise file's content, parsed and checked once per process: a one-shot grading's
    child, forked after the command planned the grading, finds it here."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: {exc}") from exc
    spec = validated(data, str(path))
    exercise = Exercise(
        number=spec.number,
        title=spec.title,
        summary=spec.summary,
        reference=reference_dir / spec.reference,
        host=dict(data.get("host", {})),
        variants=tuple(data.get("variant", [{"name": "default"}])),
        checks=tuple(
            Check(
                name=c.name,
                title=c.title or c.name,
                points=c.points,
                kind=c.kind,
                variants=tuple(c.variants),
                objects=tuple(c.objects),
                where=c.where,
                quantity=c.quantity,
                message=c.message,
                owns=tuple(c.owns),
            )
            for c in spec.check
        ),
    )
    owned = [concept for check in exercise.checks for concept in check.owns]
    twice = sorted({c for c in owned if owned.count(c) > 1})
    if twice:
        raise SceneError(f"{path}: concept {twice[0]!r} is owned by more than one check; give it to one")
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
