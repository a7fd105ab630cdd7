"""Settings of a grading run, read from the environment only at the edges (CLI, service)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from grader.errors import UsageError

PROJECT_ROOT = Path(__file__).resolve().parent.parent
"""The checkout this package runs from (its parent folder; site-packages when installed as a wheel)."""
PACKAGED_DATA = Path(__file__).resolve().parent / "_data"
"""Where a wheel carries the project's scenes/ and reference_shaders/ (setup.py copies them in)."""
DATA_ROOT = PACKAGED_DATA if (PACKAGED_DATA / "scenes").is_dir() else PROJECT_ROOT
"""The one place the data is read from: the wheel's copy when there is one, else the checkout's
top-level folders (an editable install, or PYTHONPATH=checkout as the Gradescope bundle runs)."""
DEFAULT_SCENES = DATA_ROOT / "scenes"
DEFAULT_REFERENCE_SHADERS = DATA_ROOT / "reference_shaders"
DEFAULT_SEED = 20261215
IMAGE_COMPARES = ("tolerant", "exact", "mean")


@dataclass(frozen=True, kw_only=True)
class Settings:
    """How a submission is graded. Every field has a default a course can override."""

    seed: int = DEFAULT_SEED
    """Seeds the variants the student cannot predict; the same seed gives the same report."""
    time_limit_s: float = 20.0
    """Wall-clock limit of one grading; past it the result is a timeout."""
    slow_draw_s: float = 0.1
    """A draw slower than this that also keeps the grading's thread busy for half as long (not a
    machine's pause) stops the grading as a timeout at once instead of at the time limit; the
    program's first draw, which pays the driver's compile, is tried twice. The reference's draw
    of Patricio takes ~0.15 ms on llvmpipe; a grading makes 20-150 of them."""
    max_source_bytes: int = 256 * 1024
    worker_memory_mb: int | None = 4096
    """Address-space limit of each grading worker (RLIMIT_AS); None for none."""
    image_size: int = 256
    """Side of the square images rendered for the image check and the difference picture."""
    msaa_samples: int = 0
    """Multisampling of the rendered images (0: off)."""
    variant_scale: float = 1.0
    """Scales how many states each variant draws (at least one each)."""
    image_checks: bool = True
    """False grades from the captured samples alone: image checks are skipped and each
    exercise's other checks are scaled to its full points."""
    image_compare: str = "tolerant"
    """How images are compared: "tolerant" (3x3 position-tolerant), "exact" (per pixel, with a
    threshold) or "mean" (mean absolute difference, as some course graders do)."""
    scenes_dir: Path = DEFAULT_SCENES
    reference_dir: Path = DEFAULT_REFERENCE_SHADERS
    model_path: Path | None = None
    """An OBJ to use instead of scenes/scene.toml's model (e.g. the course's Patricio.obj)."""

    def __post_init__(self) -> None:
        if self.image_compare not in IMAGE_COMPARES:
            raise UsageError(f"image_compare must be tolerant, exact or mean, not {self.image_compare!r}")
        if not 8 <= self.image_size <= 4096:
            raise UsageError(f"image_size must be between 8 and 4096, not {self.image_size}")
        if self.variant_scale <= 0:
            raise UsageError(f"variant_scale must be positive, not {self.variant_scale}")
        if self.time_limit_s <= 0:
            raise UsageError(f"the time limit must be positive, not {self.time_limit_s}")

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
        if "GRADER_WORKER_MEMORY_MB" in os.environ:
            values["worker_memory_mb"] = int(os.environ["GRADER_WORKER_MEMORY_MB"]) or None
        if "GRADER_IMAGE_SIZE" in os.environ:
            values["image_size"] = int(os.environ["GRADER_IMAGE_SIZE"])
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)  # type: ignore[arg-type]
