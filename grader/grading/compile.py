"""The compile stage: the student's source built into a program on the engine, and what the
compiler, the linker and the program's interface say, in plain words with the student's line
numbers; and which of the shader's uniforms the program sets.

A compile bomb (compile_guard.py) is refused before the driver sees it (`check_expansion`, a
compile error in the student's words), and in a grading worker the driver's compile is bounded
for what the estimate misses (`bounded_compile`): past COMPILE_LIMIT_S, or crashing (past
COMPILE_MEMORY_MB, say), the worker ends with an exit status of its own, which the pool turns
into the job's compile error (`stopped_report`). No Python thread can watch the compile:
moderngl holds the GIL for all of it. So the signals' handler is the C library's `_exit` itself
(on an alternate stack), and the timer is the kernel's (setitimer)."""

from __future__ import annotations

import ctypes
import difflib
import os
import re
import resource
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from grader.engine.host import LightUniforms
from grader.engine.protocol import CompiledProgram, Interface, ShaderBuildError
from grader.engine.scene import ShaderNames
from grader.grading.compile_guard import ARRAY_VALUES_LIMIT, REAL_TERMS, SIZE_CAP, Growth, estimate
from grader.grading.exercises import load_exercises, select
from grader.i18n import N_, Joined, Message
from grader.report.records import STATUS_COMPILE_ERROR, CompileResult, Finding, Report

_VERSION = re.compile(r"^\s*#\s*version\s+(\d+)", re.MULTILINE)


def explain_build_error(source: str, error: ShaderBuildError) -> CompileResult:
    """A compile or link failure with the compiler's words, the student's line numbers and
    their lines, and a sentence in plain words for the interface mistakes students make. A
    shader the compile guard kept from the driver (too long to compile) has its own words."""
    if isinstance(error, CompileTooLong):
        return error.result
    lines = source.splitlines()
    errors = []
    for message in error.messages:
        text = lines[message.line - 1].strip() if message.line and 0 < message.line <= len(lines) else ""
        errors.append({"line": message.line, "message": message.text, "text": text})
    return CompileResult(ok=False, log=error.log, explanation=_explain(source, error.log), errors=errors)


def _explain(source: str, log: str) -> str:
    version = _VERSION.search(source)
    if version is None:
        return N_(
            "The shader has no '#version 330 core' line. It must be the first line: without it "
            "the compiler reads the shader as GLSL 1.10, where 'in' and 'out' do not exist."
        )
    if version.group(1) != "330" and "version" in log.lower():
        return Message(
            "The shader asks for '#version {version}'; the lab's shaders are '#version 330 core'.",
            version=version.group(1),
        )
    if "fcolor" in log and "declared as type" in log:
        return N_(
            "'fcolor' has the wrong type. The fragment shader reads 'in vec3 fcolor', so the "
            "vertex shader must declare 'out vec3 fcolor;'."
        )
    if "varying fcolor undeclared" in log or ("fcolor" in log and "no matching output" in log):
        return N_(
            "The vertex shader has no 'out vec3 fcolor'. The fragment shader reads 'in vec3 "
            "fcolor', so declare 'out vec3 fcolor;' and write the vertex's colour to it."
        )
    if "gl_Position" in log:
        return N_("The shader must write gl_Position = proj * view * TG * vec4(vertex, 1.0).")
    return ""


def interface_findings(interface: Interface, names: ShaderNames, set_uniforms: set[str]) -> list[Finding]:
    """What the shader reads that the program does not provide, in the lab's words."""
    findings = []
    provided = names.attributes
    for name, dim in interface.attributes.items():
        if name.startswith("gl_"):
            continue
        if name not in provided:
            close = difflib.get_close_matches(name, list(provided), n=1)
            text = Message(
                "The shader reads the attribute '{name}', which the program does not provide (it "
                "stays 0). The program provides: {provided}.",
                name=name,
                provided=", ".join(provided),
            )
            if close:
                text = Joined(" ", (text, Message("Did you mean '{name}'?", name=close[0])))
            findings.append(Finding("unknown_attribute", text))
        elif dim != provided[name] or interface.attribute_types.get(name) != "f":
            expected = "float" if provided[name] == 1 else f"vec{provided[name]}"
            findings.append(
                Finding(
                    "attribute_type",
                    Message(
                        "The attribute '{name}' must be declared 'in {type} {name};' as in the skeleton.",
                        name=name,
                        type=expected,
                    ),
                )
            )
    if "vertex" not in interface.attributes:
        findings.append(
            Finding(
                "unused_attribute",
                N_(
                    "The shader never reads the attribute 'vertex': gl_Position must be "
                    "proj * view * TG * vec4(vertex, 1.0)."
                ),
            )
        )
    for name in sorted(set(interface.uniforms) - set_uniforms):
        findings.append(
            Finding(
                "unset_uniform",
                Message(
                    "The uniform '{name}' is not one the program sets (or not with the type it has), "
                    "so it stays 0. The program sets mat4 proj, view and TG, mat3 NormalMatrix, and the "
                    "light uniforms as vec3 (posFocus, colorFocus or colFocus, llumAmbient, or names "
                    "that say as much: posFoc, focus.pos, luzAmbiente...); give other names in the "
                    "widget's uniform_names.",
                    name=name,
                ),
            )
        )
    return findings


def set_uniforms(program: CompiledProgram, lights: LightUniforms) -> set[str]:
    """The shader's uniforms the program sets: those given a role (each of the type it needs)."""
    interface = program.interface
    return {name for name, _, _ in lights.roles if interface.uniform_arrays.get(name, 1) == 1}


# ---------------------------------------------------------------------------------------------
# Compile bombs

COMPILE_LIMIT_S = 5.0
"""Wall-clock seconds the driver may take to compile and link one student shader in a worker
(the lab's take ~15 ms). Wall-clock, as the job's own time limit is: a compile is CPU-bound, and
only a machine slowed 300-fold would stop a real shader."""
COMPILE_MEMORY_MB = 1024
"""Address space one compile may add to the worker's, within the worker's own limit
(GRADER_WORKER_MEMORY_MB): a real shader adds under 60 MB, the bombs gigabytes."""
COMPILE_TIMEOUT_EXIT = int(signal.SIGALRM)
"""The worker's exit status when its compile ran past COMPILE_LIMIT_S (the signal's number)."""
COMPILE_CRASH_EXITS = frozenset(
    int(s) for s in (signal.SIGSEGV, signal.SIGBUS, signal.SIGABRT, signal.SIGFPE)
)
"""The worker's exit statuses when it crashed while compiling: out of COMPILE_MEMORY_MB, or a
driver bug (a crash elsewhere is the signal's negative number, as multiprocessing reports it)."""
_SIGNALS = (signal.SIGALRM, *sorted(COMPILE_CRASH_EXITS))

_HINT = N_(
    "Look for what makes it big once expanded: a function that calls another several times "
    "(keep the result in a variable instead), a #define that repeats another macro, or a long "
    "list of values (compute them instead)."
)
NOT_COMPILED = N_("The shader does not compile; nothing was graded.")


class CompileTooLong(ShaderBuildError):
    """The shader would take the driver too long to compile, so it is not given to the driver;
    `result` says why in the student's words."""

    def __init__(self, result: CompileResult) -> None:
        super().__init__("compile", result.explanation)
        self.result = result


def _about(n: int, more: bool = False) -> str:
    """'about 21,000,000' (two significant digits), or 'more than 50,000' where the expansion
    was stopped at n."""
    if n >= SIZE_CAP:
        return N_("more than a million billion")
    if more:
        unit = 10 ** max(0, len(str(n - 1)) - 2)
        return Message("more than {n:,}", n=(n - 1) // unit * unit)
    return Message("about {n:,}", n=n if n < 10_000 else round(n, 2 - len(str(n))))


def _times(n: int) -> str:
    return {1: N_("once"), 2: N_("twice")}.get(n) or Message("{n:,} times", n=n)


def _links(growth: Growth, verb: str) -> str:
    """'f19 calls f18 twice, f18 calls f17 twice, f17 calls f16 twice, and so on'."""
    shown = [c for c in growth.chain if c[2] > 1] or list(growth.chain)
    link = N_("{user} calls {used} {times}") if verb == "calls" else N_("{user} uses {used} {times}")
    text = Joined(", ", (Message(link, user=user, used=used, times=_times(t)) for user, used, t in shown[:3]))
    return Message("{links}, and so on", links=text) if len(shown) > 3 else text


def describe(growth: Growth) -> str:
    """What expands, how much and how, in one sentence of the student's words."""
    if growth.what == "functions":
        return Message(
            "The compiler replaces every function call with the function's body, and its {count} "
            "functions then expand to {about} terms (names, numbers and symbols), because {links}.",
            count=growth.count,
            about=_about(growth.size),
            links=_links(growth, "calls"),
        )
    if growth.what == "macros":
        how = _links(growth, "uses") or Message("{name} is used many times", name=growth.name)
        return Message(
            "Its #define macros expand to {about} terms (names, numbers and symbols) before the "
            "compiler reads them, because {how}.",
            about=_about(growth.size, growth.more),
            how=how,
        )
    if growth.what == "arrays":
        arrays = (
            N_(
                "Its array lists {size:,} values, and the compiler's time grows with the square of "
                "that number: {limit:,} take it half a second, 20,000 minutes."
            )
            if growth.count == 1
            else N_(
                "Its {count} arrays list {size:,} values, and the compiler's time grows with the square "
                "of that number: {limit:,} take it half a second, 20,000 minutes."
            )
        )
        return Message(arrays, count=growth.count, size=growth.size, limit=ARRAY_VALUES_LIMIT)
    return Message(
        "Line {line} chains {size:,} operations in one expression, and the compiler crashes on "
        "expressions past about 15,000 deep.",
        line=growth.line,
        size=growth.size,
    )


def _advice(growth: Growth) -> str:
    return {
        "functions": N_(
            "Call each function once and keep its result in a variable instead of calling it again."
        ),
        "macros": N_("Use a variable or a function instead of a macro that repeats another macro."),
        "arrays": Message(
            "Compute the values instead of listing them (at most {limit:,} in all).", limit=ARRAY_VALUES_LIMIT
        ),
        "nesting": N_("Split it into several statements that add to a variable."),
    }[growth.what]


def expansion_error(source: str) -> CompileResult | None:
    """The compile error of a source that would take the driver too long to compile (or crash
    it); None when it is within the bounds."""
    found = estimate(source)
    growth = found.past_bounds() if found is not None else None
    if growth is None:
        return None
    if growth.what == "nesting":
        opening = N_("This shader is nested too deeply to compile")
        real = N_("The lab's shaders chain under 20.")
    else:
        opening = N_("This shader takes too long to compile")
        real = (
            N_("The lab's shaders list no array values.")
            if growth.what == "arrays"
            else Message("The lab's shaders expand to under {terms:,} terms.", terms=REAL_TERMS)
        )
    explanation = Message(
        "{opening}: {description!l} {real} {advice}",
        opening=opening,
        description=describe(growth),
        real=real,
        advice=_advice(growth),
    )
    size = _about(growth.size, growth.more)
    short = {
        "functions": Message(
            "too long to compile: {name} expands to {size} terms once its calls are inlined",
            name=growth.name,
            size=size,
        ),
        "macros": Message("too long to compile: its macros expand to {size} terms", size=size),
        "arrays": Message("too long to compile: {size:,} array values", size=growth.size),
        "nesting": Message(
            "too deeply nested to compile: {size:,} operations in one expression", size=growth.size
        ),
    }[growth.what]
    lines = source.splitlines()
    text = lines[growth.line - 1].strip() if 0 < growth.line <= len(lines) else ""
    error = {"line": growth.line or None, "message": short, "text": text}
    return CompileResult(ok=False, explanation=explanation, errors=[error])


def check_expansion(source: str) -> None:
    """Raises CompileTooLong when `source` would take the driver too long to compile."""
    result = expansion_error(source)
    if result is not None:
        raise CompileTooLong(result)


# ---------------------------------------------------------------------------------------------
# The bound of the driver's compile, in a grading worker

_enabled = False
_SA_ONSTACK = 0x08000000
_SS_DISABLE = 2
_ALT_STACK_BYTES = 64 * 1024


class _SigAction(ctypes.Structure):
    """struct sigaction of Linux's C libraries (glibc and musl, x86-64 and aarch64)."""

    _fields_ = [
        ("handler", ctypes.c_void_p),
        ("mask", ctypes.c_ulong * (128 // ctypes.sizeof(ctypes.c_ulong))),
        ("flags", ctypes.c_int),
        ("restorer", ctypes.c_void_p),
    ]


class _Stack(ctypes.Structure):
    """stack_t, for sigaltstack."""

    _fields_ = [("sp", ctypes.c_void_p), ("flags", ctypes.c_int), ("size", ctypes.c_size_t)]


class _Handlers:
    """The C library's `_exit` as the handler of the signals that end a compile: async-signal-
    safe, and called with the signal's number, the worker's exit status then. It runs on an
    alternate stack, so that a compile that overflows its stack ends the same way."""

    def __init__(self) -> None:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.sigaction.argtypes = (ctypes.c_int, ctypes.POINTER(_SigAction), ctypes.POINTER(_SigAction))
        libc.sigaltstack.argtypes = (ctypes.POINTER(_Stack), ctypes.POINTER(_Stack))
        self.libc = libc
        self.action = _SigAction(handler=ctypes.cast(libc._exit, ctypes.c_void_p).value, flags=_SA_ONSTACK)
        self.stacks: dict[int, Any] = {}  # per thread, kept for the process's life

    def install(self) -> list[tuple[int, _SigAction]]:
        """Installs `_exit` for the compile signals; returns the actions to put back."""
        thread = threading.get_ident()
        if thread not in self.stacks:
            current = _Stack()
            self.libc.sigaltstack(None, ctypes.byref(current))
            memory = None
            if current.flags & _SS_DISABLE:  # none yet (faulthandler's, say, is kept)
                memory = ctypes.create_string_buffer(_ALT_STACK_BYTES)
                stack = _Stack(ctypes.cast(memory, ctypes.c_void_p).value, 0, _ALT_STACK_BYTES)
                self.libc.sigaltstack(ctypes.byref(stack), None)
            self.stacks[thread] = memory
        saved = []
        for number in _SIGNALS:
            previous = _SigAction()
            self.libc.sigaction(number, ctypes.byref(self.action), ctypes.byref(previous))
            saved.append((number, previous))
        return saved

    def restore(self, saved: list[tuple[int, _SigAction]]) -> None:
        for number, previous in saved:
            self.libc.sigaction(number, ctypes.byref(previous), None)


_handlers: _Handlers | None = None


def bound_compiles_here() -> None:
    """Bounds the compiles of this process from now on (`bounded_compile`): a grading worker's,
    which the pool replaces when it ends; never a process that must not end (a service, a test).
    Linux only (elsewhere `bounded_compile` does nothing)."""
    global _enabled, _handlers
    if sys.platform.startswith("linux") and _handlers is None:
        _handlers = _Handlers()
    _enabled = _handlers is not None


def _address_space() -> int:
    """This process's address space in bytes (what RLIMIT_AS bounds); 0 where unknown."""
    try:
        with open("/proc/self/statm", "rb") as statm:
            return int(statm.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


@contextmanager
def bounded_compile() -> Iterator[None]:
    """Bounds the driver's compile in the block, in a process that called `bound_compiles_here`:
    past COMPILE_LIMIT_S the process exits with COMPILE_TIMEOUT_EXIT, and a crash (past
    COMPILE_MEMORY_MB, say) with the signal's number. Elsewhere it does nothing. ~30 µs, no thread."""
    if not _enabled or _handlers is None:
        yield
        return
    saved = _handlers.install()
    limits = resource.getrlimit(resource.RLIMIT_AS)
    used = _address_space()
    if used:
        room = used + COMPILE_MEMORY_MB * 1024 * 1024
        soft = room if limits[0] == resource.RLIM_INFINITY else min(room, limits[0])
        resource.setrlimit(resource.RLIMIT_AS, (soft, limits[1]))
    signal.setitimer(signal.ITIMER_REAL, COMPILE_LIMIT_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        if used:
            resource.setrlimit(resource.RLIMIT_AS, limits)
        _handlers.restore(saved)


def stopped_report(settings: Any, job: Any, exitcode: int | None) -> Report | None:
    """The report of a job whose worker ended while compiling it (`bounded_compile`), from the
    worker's exit status; None for any other end. `settings`: Settings, `job`: GradeJob."""
    if exitcode == COMPILE_TIMEOUT_EXIT:
        stopped = Message(
            "This shader takes too long to compile: the driver was still compiling it after {limit:g} s "
            "(the lab's shaders compile in under 0.1 s), so it was stopped.",
            limit=COMPILE_LIMIT_S,
        )
    elif exitcode in COMPILE_CRASH_EXITS:
        stopped = Message(
            "This shader could not be compiled: the compiler crashed while compiling it, most likely "
            "because it needed more than {memory:,} MB of memory.",
            memory=COMPILE_MEMORY_MB,
        )
    else:
        return None
    found = estimate(job.source.text)
    grown = max(
        (g for g in (found.growth if found else ()) if g.what in ("macros", "functions")),
        key=lambda g: g.size,
        default=None,
    )
    parts = [stopped, describe(grown)] if grown is not None and grown.size > 10 * REAL_TERMS else [stopped]
    explanation = Joined(" ", (*parts, _HINT))
    exercises = load_exercises(settings.scenes_dir, settings.reference_dir)
    chosen = select(exercises, list(job.exercises) or None)
    return Report.failed(
        [e.ungraded(NOT_COMPILED, STATUS_COMPILE_ERROR) for e in chosen],
        STATUS_COMPILE_ERROR,
        compile=CompileResult(ok=False, explanation=explanation),
        seed=settings.seed if job.seed is None else job.seed,
    )
