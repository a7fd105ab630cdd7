"""The exercises and their checks as plain data, for `grader exercises` and GET /exercises."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from grader.grading.exercises import load_exercises, select
from grader.settings import Settings


def catalog(settings: Settings, numbers: Sequence[int] | None = None) -> list[dict[str, Any]]:
    """Each exercise's number, title, summary, points and checks; raises UnknownExercise."""
    chosen = select(load_exercises(settings.scenes_dir, settings.reference_dir), list(numbers or ()) or None)
    return [
        {
            "exercise": e.number,
            "title": e.title,
            "summary": e.summary,
            "max_score": e.max_score,
            "checks": [{"name": c.name, "title": c.title, "points": c.points} for c in e.checks],
        }
        for e in chosen
    ]
