"""One grading, as a record that crosses into a worker process, and the key that tells two
gradings apart: the same key gives the same report, so a class's copies are graded once."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from grader.submission.source import Source


def grading_key(
    text: str, exercises: Sequence[int], widget: Mapping[str, Any], seed: int | None
) -> tuple[str, tuple[int, ...], str, int | None]:
    """What a report depends on besides the settings: the source, the exercises, the widget
    values and the seed. The one de-duplication key of the grader, in a worker and in a class."""
    return (
        hashlib.sha256(text.encode("utf-8")).hexdigest(),
        tuple(exercises),
        json.dumps(dict(widget), sort_keys=True),
        seed,
    )


@dataclass(frozen=True)
class GradeJob:
    """Everything one grading needs, in picklable form. Empty `exercises`: all of them."""

    source: Source
    exercises: tuple[int, ...] = ()
    widget: dict[str, Any] = field(default_factory=dict)
    seed: int | None = None
    images: bool = False

    @property
    def key(self) -> tuple[Any, ...]:
        """Jobs with equal keys get equal reports (pictures are asked for per job)."""
        return (*grading_key(self.source.text, self.exercises, self.widget, self.seed), self.images)
