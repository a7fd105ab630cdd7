"""Source in: turning an upload into shader text, or saying in a sentence why it is none."""

from __future__ import annotations

from dataclasses import dataclass

from grader.errors import InvalidSubmission
from grader.i18n import Message


@dataclass(frozen=True)
class Source:
    text: str
    name: str = "shader.vert"


def decode_source(data: bytes, name: str = "shader.vert", max_bytes: int = 256 * 1024) -> Source:
    """The shader text of an upload; raises InvalidSubmission for what cannot be a shader."""
    if len(data) > max_bytes:
        raise InvalidSubmission(
            Message(
                "{name} is larger than the limit of {limit} bytes (a vertex shader is a few KB)",
                name=name,
                limit=str(max_bytes),
            )
        )
    if not data.strip():
        raise InvalidSubmission(Message("{name} is empty", name=name))
    if b"\x00" in data:
        raise InvalidSubmission(Message("{name} is a binary file, not GLSL source text", name=name))
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InvalidSubmission(
            Message(
                "{name} is not UTF-8 text (bad byte at position {position}); save it as UTF-8",
                name=name,
                position=str(exc.start),
            )
        ) from None
    return Source(text.replace("\r\n", "\n"), name)
