"""Images of a report as PNG files: the student's render, the reference's and the difference."""

from __future__ import annotations

import base64
import hashlib
import io
from collections.abc import Mapping
from pathlib import Path

import numpy as np


def to_png(pixels: np.ndarray) -> bytes:
    from PIL import Image  # only where pictures are asked for: a plain grading needs no PIL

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


def picture_urls(images: Mapping[str, np.ndarray], known: dict[bytes, str] | None = None) -> dict[str, str]:
    """A report's pictures as PNG data URLs, by name: a student's page carries its pictures.
    `known` keeps the URLs made so far by the pixels' digest: in a class most pictures repeat
    (the reference, and every correct student's render and difference), and encoding is the
    slow part."""
    urls = {}
    for name, pixels in sorted(images.items()):
        digest = hashlib.blake2b(pixels.tobytes(), digest_size=16).digest() + repr(pixels.shape).encode()
        url = known.get(digest) if known is not None else None
        if url is None:
            url = "data:image/png;base64," + base64.b64encode(to_png(pixels)).decode("ascii")
            if known is not None and len(known) < _KNOWN_PICTURES:
                known[digest] = url
        urls[name] = url
    return urls


_KNOWN_PICTURES = 1000
"""At most this many URLs are kept (~15 MB): a class of many different mistakes goes on without."""
