"""Source in: turning an upload into shader text, or saying in a sentence why it is none."""

from __future__ import annotations

from dataclasses import dataclass

from grader.errors import InvalidSubmission


@dataclass(frozen=True)
class Source:
    text: str
    name: str = "shader.vert"


def decode_source(data: bytes, name: str = "shader.vert", max_bytes: int = 256 * 1024) -> Source:
    """The shader text of an upload; raises InvalidSubmission for what cannot be a shader."""
    if len(data) > max_bytes:
        raise InvalidSubmission(
            f"{name} is larger than the limit of {max_bytes} bytes (a vertex shader is a few KB)"
        )
    if not data.strip():
        raise InvalidSubmission(f"{name} is empty")
    if b"\x00" in data:
        raise InvalidSubmission(f"{name} is a binary file, not GLSL source text")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InvalidSubmission(
            f"{name} is not UTF-8 text (bad byte at position {exc.start}); save it as UTF-8"
        ) from None
    return Source(text.replace("\r\n", "\n"), name)
