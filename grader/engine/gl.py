"""The one module that talks to OpenGL: a headless EGL context, compiling the student's vertex
shader with the lab's fixed fragment shader, transform feedback of what each vertex computes,
and rendering to an offscreen image.

Headless EGL has no default framebuffer, so an FBO is bound before every draw, transform
feedback included (without one, draws fail with GL_INVALID_FRAMEBUFFER_OPERATION and read back
zeros). moderngl objects are released explicitly; nothing relies on garbage collection.

GLContext satisfies grader.engine.protocol.Engine[Program]. The plain data it shares with the numpy
fake (Draw, Interface, ShaderBuildError, CompilerMessage, VARYINGS) lives in protocol.py and is
re-exported here for the modules that import it from gl.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Mapping, Sequence
from functools import wraps
from typing import Any, TypeVar

import moderngl
import numpy as np

from grader.engine.protocol import VARYINGS as VARYINGS
from grader.engine.protocol import CompilerMessage as CompilerMessage
from grader.engine.protocol import Draw as Draw
from grader.engine.protocol import Interface as Interface
from grader.engine.protocol import ShaderBuildError as ShaderBuildError
from grader.errors import GLError

FRAGMENT_SHADER = """#version 330 core
in vec3 fcolor;
out vec4 FragColor;
void main() {
    FragColor = vec4(fcolor, 1);
}
"""

_FLOATS_PER_VERTEX = 3 + 4


class Program:
    """A linked student or reference program and what it reads."""

    def __init__(self, source: str, program: moderngl.Program) -> None:
        self.source = source
        self.key = hashlib.blake2b(source.encode("utf-8"), digest_size=12).hexdigest()
        self._program = program
        attributes: dict[str, int] = {}
        attribute_types: dict[str, str] = {}
        uniforms: dict[str, int] = {}
        arrays: dict[str, int] = {}
        for name in program:
            member = program[name]
            if isinstance(member, moderngl.Attribute):
                attributes[name] = member.dimension
                attribute_types[name] = member.shape
            elif isinstance(member, moderngl.Uniform):
                uniforms[name] = member.dimension
                arrays[name] = member.array_length
        self.interface = Interface(attributes, attribute_types, uniforms, arrays)

    def set_uniforms(self, values: Mapping[str, np.ndarray]) -> None:
        for name, value in values.items():
            if name in self.interface.uniforms:
                member = self._program[name]
                assert isinstance(member, moderngl.Uniform)
                member.write(np.ascontiguousarray(value, dtype=np.float32).tobytes())

    @property
    def raw(self) -> moderngl.Program:
        return self._program

    def release(self) -> None:
        self._program.release()


class Geometry:
    """Vertex buffers, one per attribute array. Callers reuse the same (read-only) array objects
    for the same data, so an array is uploaded once and found again by identity; the cache holds
    the array itself, so its id cannot be reused while its buffer lives."""

    MAX_BUFFERS = 1024

    def __init__(self, ctx: moderngl.Context) -> None:
        self._ctx = ctx
        self._buffers: dict[int, tuple[np.ndarray, moderngl.Buffer]] = {}
        self._generation = 0

    def make_room(self, count: int) -> None:
        """Drops every buffer when `count` more would overflow the cache; call it before
        fetching the buffers of one draw, so that none of them is dropped midway."""
        if len(self._buffers) + count > self.MAX_BUFFERS:
            self.release()

    def buffer(self, array: np.ndarray) -> moderngl.Buffer:
        found = self._buffers.get(id(array))
        if found is None:
            data = np.ascontiguousarray(array, dtype=np.float32)
            found = (array, self._ctx.buffer(data.tobytes()))
            self._buffers[id(array)] = found
        return found[1]

    @property
    def generation(self) -> int:
        """Changes whenever buffers are dropped, so vertex arrays made from them are dropped too."""
        return self._generation

    def release(self) -> None:
        for _, buffer in self._buffers.values():
            buffer.release()
        self._buffers.clear()
        self._generation += 1


_F = TypeVar("_F", bound=Callable[..., Any])


def _current(method: _F) -> _F:
    """Makes this context current for the call: a process may hold several contexts."""

    @wraps(method)
    def wrapper(self: GLContext, *args: Any, **kwargs: Any) -> Any:
        with self._ctx:
            return method(self, *args, **kwargs)

    return wrapper  # type: ignore[return-value]


class GLContext:
    """A standalone EGL context with an offscreen framebuffer of `size` x `size`."""

    def __init__(self, size: int = 256, backend: str = "egl", samples: int = 0) -> None:
        # llvmpipe compiles every new shader with LLVM at its first draw (~45 ms, the floor of
        # grading a new source); without LLVM's optimisation passes it takes ~15 ms, and a draw
        # of the lab's shaders costs the same. Other drivers ignore the variable; set it to ""
        # to keep the passes.
        os.environ.setdefault("GALLIVM_PERF", "nopt")
        # llvmpipe's rasterizer threads cost more to wake than a 256 px image of a few thousand
        # triangles takes to draw (a grading on all six exercises: ~70 ms without them, ~85 ms
        # with), and the worker pool already keeps every core busy.
        os.environ.setdefault("LP_NUM_THREADS", "0")
        try:
            self._ctx = moderngl.create_standalone_context(require=330, backend=backend)
        except Exception as exc:  # moderngl raises plain Exception when EGL is missing
            raise GLError(
                f"could not create a headless OpenGL 3.3 context through EGL ({exc}); "
                "install Mesa's EGL and llvmpipe (libegl1 libegl-mesa0 libgl1-mesa-dri)"
            ) from exc
        self.size = size
        self._color = self._ctx.renderbuffer((size, size), 4)
        self._depth = self._ctx.depth_renderbuffer((size, size))
        self._fbo = self._ctx.framebuffer([self._color], self._depth)
        # With multisampling, images are drawn into a multisampled framebuffer and resolved
        # into the plain one, which is also the one bound for transform feedback.
        self._msaa: tuple[moderngl.Renderbuffer, moderngl.Renderbuffer, moderngl.Framebuffer] | None = None
        if samples:
            color = self._ctx.renderbuffer((size, size), 4, samples=samples)
            depth = self._ctx.depth_renderbuffer((size, size), samples=samples)
            self._msaa = (color, depth, self._ctx.framebuffer([color], depth))
        self._geometry = Geometry(self._ctx)
        self._programs: dict[str, Program] = {}
        self._vaos: dict[tuple[str, tuple[int, ...]], moderngl.VertexArray] = {}
        self._feedback: moderngl.Buffer | None = None  # reused by every capture
        self._vao_generation = self._geometry.generation
        self._fbo.use()
        info = self._ctx.info
        self._info = {k: str(info[k]) for k in ("GL_RENDERER", "GL_VERSION", "GL_VENDOR")}

    @property
    def info(self) -> dict[str, str]:
        return dict(self._info)

    @_current
    def compile(self, source: str) -> Program:
        """Compiles and links `source` with the lab's fragment shader, once per distinct source.

        Raises ShaderBuildError with the driver's log when the shader does not build.
        """
        found = self._programs.get(source)
        if found is not None:
            return found
        try:
            raw = self._ctx.program(
                vertex_shader=source, fragment_shader=FRAGMENT_SHADER, varyings=list(VARYINGS)
            )
        except moderngl.Error as exc:
            text = str(exc)
            stage = "link" if "Linker" in text else "compile"
            raise ShaderBuildError(stage, _strip_moderngl_banner(text)) from None
        try:
            self._check("linking the program")
        except GLError:
            raw.release()
            raise
        program = Program(source, raw)
        self._programs[source] = program
        return program

    @_current
    def forget(self, program: Program) -> None:
        """Releases a program that will not be used again (a student's, after grading)."""
        if self._programs.get(program.source) is program:
            del self._programs[program.source]
            self._drop_vertex_arrays(program.key)
            program.release()

    def _vertex_array(self, program: Program, draw: Draw) -> moderngl.VertexArray:
        """A vertex array binding only the attributes the program has active (binding an
        inactive one raises KeyError), kept for the next draw of the same arrays. The layout is
        the data's, as the C++ program uploads it (a `vec4 vertex` reads w = 1); an attribute
        declared with an integer type is left unbound."""
        self._geometry.make_room(len(draw.attributes))
        buffers = [
            (self._geometry.buffer(draw.attributes[name]), f"{draw.attributes[name].shape[1]}f", name)
            for name in program.interface.attributes
            if name in draw.attributes and program.interface.attribute_types.get(name) == "f"
        ]
        if self._vao_generation != self._geometry.generation or len(self._vaos) > 4096:
            self._drop_vertex_arrays()
        key = (program.key, tuple(id(b) for b, _, _ in buffers))
        vao = self._vaos.get(key)
        if vao is None:
            vao = self._ctx.vertex_array(program.raw, buffers, skip_errors=True)
            self._vaos[key] = vao
        return vao

    def _drop_vertex_arrays(self, program_key: str | None = None) -> None:
        for key in [k for k in self._vaos if program_key is None or k[0] == program_key]:
            self._vaos.pop(key).release()
        self._vao_generation = self._geometry.generation

    @_current
    def capture(self, program: Program, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
        """What the vertex shader writes for every vertex: fcolor (n, 3) and gl_Position (n, 4)."""
        program.set_uniforms(draw.uniforms)
        size = draw.vertex_count * _FLOATS_PER_VERTEX * 4
        if self._feedback is None or self._feedback.size < size:
            if self._feedback is not None:
                self._feedback.release()
            self._feedback = self._ctx.buffer(reserve=size)
        self._fbo.use()
        vao = self._vertex_array(program, draw)
        vao.transform(self._feedback, mode=moderngl.POINTS, vertices=draw.vertex_count)
        self._check("transform feedback")
        data = np.frombuffer(self._feedback.read(size), dtype=np.float32).reshape(-1, _FLOATS_PER_VERTEX)
        return data[:, :3], data[:, 3:]

    @_current
    def render(self, program: Program, draws: Sequence[Draw], clear_color: Sequence[float]) -> np.ndarray:
        """Draws `draws` with depth test into the offscreen framebuffer; returns (size, size, 3)
        uint8 RGB, top row first."""
        target = self._fbo if self._msaa is None else self._msaa[2]
        target.use()
        self._ctx.viewport = (0, 0, self.size, self.size)
        self._ctx.enable(moderngl.DEPTH_TEST)
        target.clear(*clear_color, 1.0, depth=1.0)
        for draw in draws:
            program.set_uniforms(draw.uniforms)
            self._vertex_array(program, draw).render(moderngl.TRIANGLES, vertices=draw.vertex_count)
        self._ctx.disable(moderngl.DEPTH_TEST)
        if self._msaa is not None:
            self._ctx.copy_framebuffer(self._fbo, self._msaa[2])
            self._fbo.use()
        self._check("rendering")
        pixels = np.frombuffer(self._fbo.read(components=3), dtype=np.uint8)
        return pixels.reshape(self.size, self.size, 3)[::-1].copy()

    def _check(self, doing: str) -> None:
        error = self._ctx.error
        if error != "GL_NO_ERROR":
            raise GLError(f"{error} while {doing}")

    def release(self) -> None:
        with self._ctx:
            self._drop_vertex_arrays()
            for program in self._programs.values():
                program.release()
            self._programs.clear()
            self._geometry.release()
            for resource in (self._fbo, self._color, self._depth, *(self._msaa or ())):
                resource.release()
            if self._feedback is not None:
                self._feedback.release()
        self._ctx.release()

    def __enter__(self) -> GLContext:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _strip_moderngl_banner(text: str) -> str:
    """Keeps the driver's own lines of moderngl's 'GLSL Compiler failed' message."""
    lines = [
        line
        for line in text.splitlines()
        if line.strip()
        and not set(line.strip()) <= {"="}
        and line.strip() not in ("GLSL Compiler failed", "GLSL Linker failed")
        and line.strip() not in ("vertex_shader", "fragment_shader", "Program")
    ]
    return "\n".join(lines)
