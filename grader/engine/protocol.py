"""The seam between grading and OpenGL: the small protocol the stages above GL depend on, and the
plain data both implementations share (the real one in gl.py, the numpy fake in fake.py).

Nothing here needs moderngl, so grading logic can be exercised without an EGL context.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar, runtime_checkable

import numpy as np

# What a capture returns per vertex, in this order: the colour and the clip-space position.
VARYINGS = ("fcolor", "gl_Position")

# Mesa writes "0:12(5): error: ...", NVIDIA "0(12) : error C1008: ...".
_LOG_LINE = re.compile(r"^\s*\d+[:(](?P<line>\d+)\)?(?:\((?P<col>\d+)\))?\s*:\s*(?P<text>.*)$")


@dataclass(frozen=True)
class CompilerMessage:
    """One line of a compiler log: the student's line number where the driver gives one."""

    line: int | None
    text: str


class ShaderBuildError(Exception):
    """The student's shader did not compile or link: a result, carried up to the report."""

    def __init__(self, stage: str, log: str) -> None:
        super().__init__(log)
        self.stage = stage  # "compile" or "link"
        self.log = log

    @property
    def messages(self) -> list[CompilerMessage]:
        found = []
        for raw in self.log.splitlines():
            match = _LOG_LINE.match(raw)
            if match:
                found.append(CompilerMessage(int(match["line"]), match["text"].strip()))
            elif raw.strip().startswith("error"):
                found.append(CompilerMessage(None, raw.strip()))
        return found


@dataclass(frozen=True)
class Interface:
    """What a linked program reads: active attributes and uniforms, by name."""

    attributes: Mapping[str, int]  # name -> number of components
    attribute_types: Mapping[str, str]  # name -> moderngl shape ('f', 'i', 'd', 'u')
    uniforms: Mapping[str, int]  # name -> number of float components (3 vec3, 9 mat3, 16 mat4)
    uniform_arrays: Mapping[str, int]  # name -> array length


@dataclass(frozen=True)
class Draw:
    """One object drawn with one program: its per-vertex arrays and its uniforms."""

    attributes: Mapping[str, np.ndarray]  # name -> (n, k) float32
    uniforms: Mapping[str, np.ndarray]  # name -> float32 components (matrices column-major, as glm)
    vertex_count: int


@runtime_checkable
class CompiledProgram(Protocol):
    """What grading reads of a built program: its text, a stable key for caches, what it reads."""

    @property
    def source(self) -> str: ...

    @property
    def key(self) -> str: ...

    @property
    def interface(self) -> Interface: ...


P = TypeVar("P", bound=CompiledProgram)


@runtime_checkable
class Engine(Protocol[P]):
    """Builds programs and runs them on draws. Generic in its program type, because each engine
    takes back only the programs it built (GLContext: Engine[Program]); a caller that holds any
    engine uses Engine[Any]."""

    @property
    def info(self) -> dict[str, str]:
        """The driver's GL_RENDERER, GL_VERSION and GL_VENDOR, for the report."""
        ...

    def compile(self, source: str) -> P:
        """The program of `source`, built once per distinct source; raises ShaderBuildError."""
        ...

    def capture(self, program: P, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
        """What the vertex shader writes for every vertex: fcolor (n, 3) and gl_Position (n, 4),
        float32."""
        ...

    def render(self, program: P, draws: Sequence[Draw], clear_color: Sequence[float]) -> np.ndarray:
        """The draws with depth test as a (size, size, 3) uint8 RGB image, top row first."""
        ...

    def forget(self, program: P) -> None:
        """Drops a program that will not be used again (a student's, after grading)."""
        ...

    def release(self) -> None:
        """Frees everything the engine holds; it is not used afterwards."""
        ...
