"""Images of a report as PNG files: the student's render, the reference's and the difference."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image


def to_png(pixels: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(pixels, "RGB").save(buffer, format="PNG", optimize=False)
    return buffer.getvalue()


def save_images(images: dict[str, np.ndarray], folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, pixels in sorted(images.items()):
        path = folder / f"{name}.png"
        path.write_bytes(to_png(pixels))
        written.append(path)
    return written
