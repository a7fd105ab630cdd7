"""Settings of a grading run, read from the environment only at the edges (CLI, service)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENES = PROJECT_ROOT / "scenes"
DEFAULT_REFERENCE_SHADERS = PROJECT_ROOT / "reference_shaders"
DEFAULT_SEED = 20261215


@dataclass(frozen=True, kw_only=True)
class Settings:
    """How a submission is graded. Every field has a default a course can override."""

    seed: int = DEFAULT_SEED
    """Seeds the variants the student cannot predict; the same seed gives the same report."""
    time_limit_s: float = 20.0
    """Wall-clock limit of one grading; past it the result is a timeout."""
    max_source_bytes: int = 256 * 1024
    image_size: int = 256
    """Side of the square images rendered for the image check and the difference picture."""
    scenes_dir: Path = DEFAULT_SCENES
    reference_dir: Path = DEFAULT_REFERENCE_SHADERS
    model_path: Path | None = None
    """An OBJ to use instead of scenes/scene.toml's model (e.g. the course's Patricio.obj)."""

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """Settings from GRADER_* environment variables; explicit overrides win."""
        values: dict[str, object] = {}
        if "GRADER_SEED" in os.environ:
            values["seed"] = int(os.environ["GRADER_SEED"])
        if "GRADER_TIME_LIMIT" in os.environ:
            values["time_limit_s"] = float(os.environ["GRADER_TIME_LIMIT"])
        if "GRADER_MODEL" in os.environ:
            values["model_path"] = Path(os.environ["GRADER_MODEL"])
        if "GRADER_IMAGE_SIZE" in os.environ:
            values["image_size"] = int(os.environ["GRADER_IMAGE_SIZE"])
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)  # type: ignore[arg-type]
