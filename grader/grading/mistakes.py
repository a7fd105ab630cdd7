"""The library of known mistakes (scenes/mistakes.toml): shaders derived from each exercise's
reference, graded under the same variants as a student's, so that a failing student can be told
which mistake their outputs match."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from grader.errors import SceneError
from grader.grading.exercises import Exercise
from grader.schemas import MistakesSpec, validated


@dataclass(frozen=True)
class Mistake:
    id: str
    title: str
    message: str
    replacements: tuple[tuple[str, str], ...]
    source_file: Path | None

    def source_for(self, exercise: Exercise) -> str | None:
        """The mistaken shader for `exercise`, or None where the mistake does not apply."""
        if self.source_file is not None:
            return self.source_file.read_text(encoding="utf-8")
        source = exercise.reference_source
        for old, new in self.replacements:
            if old not in source:
                return None
            source = source.replace(old, new)
        return source


def load_mistakes(scenes_dir: Path, reference_dir: Path) -> tuple[Mistake, ...]:
    path = scenes_dir / "mistakes.toml"
    if not path.is_file():
        return ()
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        validated(data, str(path), MistakesSpec)
        mistakes = tuple(
            Mistake(
                id=str(m["id"]),
                title=str(m["title"]),
                message=str(m.get("message", "")),
                replacements=tuple((str(a), str(b)) for a, b in m.get("replace", [])),
                source_file=reference_dir / m["source"] if "source" in m else None,
            )
            for m in data.get("mistake", [])
        )
    except (OSError, KeyError, TypeError, ValueError, tomllib.TOMLDecodeError) as exc:
        raise SceneError(f"{path}: {exc}") from exc
    for mistake in mistakes:
        if not mistake.replacements and mistake.source_file is None:
            raise SceneError(f"{path}: mistake {mistake.id!r} needs 'replace' or 'source'")
    return mistakes
