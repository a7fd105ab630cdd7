"""The values a lab program computes, as the reader follows it: numbers, glm vectors, arrays,
strings, uniform and attribute locations, matrices (kept opaque: only which variable holds one
matters, to tell the view matrix), a vector a matrix transformed, and `Unknown` with the
reason. Every number and vector carries the statements it was computed at (`at`), so that a
value read can say where it came from.

Operations never raise: what is not followed gives `Unknown`, whose reason names the place.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from grader.i18n import N_, Message
from grader.submission.cpp.syntax import Where

At = frozenset[Where]
NOWHERE: At = frozenset()


@dataclass(frozen=True, slots=True)
class Unknown:
    why: str


@dataclass(frozen=True, slots=True)
class Num:
    x: float
    integer: bool = False
    at: At = NOWHERE


@dataclass(frozen=True, slots=True)
class Vec:
    xs: tuple[float, ...]
    at: At = NOWHERE


@dataclass(frozen=True, slots=True)
class Text:
    """A string literal, or a symbol the program only passes around (GL_ARRAY_BUFFER)."""

    s: str


@dataclass(frozen=True, slots=True)
class Arr:
    items: tuple[Value, ...]


@dataclass(frozen=True, slots=True)
class Loc:
    """What glGetUniformLocation / glGetAttribLocation return: the name asked for."""

    kind: str  # "uniform" or "attrib"
    name: str
    at: At = NOWHERE


@dataclass(frozen=True, slots=True)
class Mat:
    """A matrix, opaque; `name` is the variable it was last stored in (View, VM, ...)."""

    name: str | None = None


@dataclass(frozen=True, slots=True)
class Moved:
    """`matrix * vector`: the vector kept, so that a light sent in SCO is still read in SCA."""

    mat: Mat
    vec: Vec
    at: At = NOWHERE
    """Where the matrix multiplied it."""


@dataclass(frozen=True, slots=True)
class Event:
    """The QKeyEvent of a key press the reader plays; `key` is Qt's code (`Qt::Key_K` is 'K')."""

    key: int


Value = Unknown | Num | Vec | Text | Arr | Loc | Mat | Moved | Event
COMPONENTS = {c: i for i, c in enumerate("xyzw")} | {c: i for i, c in enumerate("rgba")}


def same(a: Value, b: Value) -> bool:
    """Equal as values, wherever they were computed."""
    return strip(a) == strip(b)


def strip(v: Value) -> Value:
    if isinstance(v, Num | Vec | Loc):
        return replace(v, at=NOWHERE)
    if isinstance(v, Arr):
        return Arr(tuple(strip(i) for i in v.items))
    if isinstance(v, Moved):
        return Moved(v.mat, Vec(v.vec.xs))
    return v


def at_of(v: Value) -> At:
    if isinstance(v, Num | Vec | Loc):
        return v.at
    if isinstance(v, Moved):
        return v.vec.at
    if isinstance(v, Arr):
        return frozenset().union(*(at_of(i) for i in v.items))
    return NOWHERE


def stamped(v: Value, at: At) -> Value:
    """`v` computed also at `at`."""
    if isinstance(v, Num | Vec | Loc):
        return replace(v, at=v.at | at)
    if isinstance(v, Moved):
        return Moved(v.mat, stamped(v.vec, at), v.at)  # type: ignore[arg-type]
    return v


def flat(v: Value) -> list[float] | Unknown:
    """The floats of a number, vector or array of them (as a buffer would hold them)."""
    if isinstance(v, Num):
        return [v.x]
    if isinstance(v, Vec):
        return list(v.xs)
    if isinstance(v, Arr):
        out: list[float] = []
        for item in v.items:
            part = flat(item)
            if isinstance(part, Unknown):
                return part
            out.extend(part)
        return out
    return v if isinstance(v, Unknown) else Unknown(Message("not numbers: {value}", value=describe(v)))


def describe(v: Value) -> str:
    """A value in a few words, for a reason."""
    if isinstance(v, Num):
        return f"{v.x:g}"
    if isinstance(v, Vec):
        return "(" + ", ".join(f"{x:g}" for x in v.xs) + ")"
    if isinstance(v, Text):
        return repr(v.s)
    if isinstance(v, Mat):
        return Message("the matrix {name}", name=v.name) if v.name else N_("a matrix")
    if isinstance(v, Arr):
        return Message("an array of {count}", count=len(v.items))
    if isinstance(v, Loc):
        return Message("the location of {name}", name=v.name)
    return type(v).__name__.lower()


def _finite(x: float, at: At, integer: bool = False) -> Num | Unknown:
    if math.isnan(x):
        return Unknown(N_("a vector lane that is never set"))  # only unset lanes hold NaN
    if not math.isfinite(x):
        return Unknown(N_("a number too large"))
    return Num(float(int(x)) if integer else x, integer, at)


def arithmetic(op: str, a: Value, b: Value, at: At) -> Value:
    """`a op b` for + - * / % and comparisons, on numbers and vectors; matrix times vector is
    `Moved`. `at` is the statement's place."""
    if isinstance(a, Unknown):
        return a
    if isinstance(b, Unknown):
        return b
    where = at | at_of(a) | at_of(b)
    if isinstance(a, Num) and isinstance(b, Num):
        return _scalar(op, a, b, where)
    if isinstance(a, Mat) and op == "*":
        if isinstance(b, Vec):
            return Moved(a, Vec(b.xs, where), at)
        if isinstance(b, Mat | Num):
            return Mat()
    if isinstance(b, Mat) and isinstance(a, Num) and op == "*":
        return Mat()
    if isinstance(a, Text) and isinstance(b, Text) and op in ("==", "!="):
        return Num(float((a.s == b.s) == (op == "==")), True, where)
    if isinstance(a, Num | Vec) and isinstance(b, Num | Vec) and op in "+-*/":
        xs, ys = _lanes(a), _lanes(b)
        if len(xs) != len(ys):
            xs, ys = (xs * len(ys), ys) if len(xs) == 1 else (xs, ys * len(xs))
        if len(xs) != len(ys):
            return Unknown(
                Message(
                    "vectors of different sizes: {left} {op} {right}",
                    left=describe(a),
                    op=op,
                    right=describe(b),
                )
            )
        lanes = [_scalar(op, Num(x), Num(y), where) for x, y in zip(xs, ys, strict=True)]
        bad = next((lane for lane in lanes if isinstance(lane, Unknown)), None)
        return bad if bad is not None else Vec(tuple(lane.x for lane in lanes), where)  # type: ignore[union-attr]
    if isinstance(a, Num | Vec) and isinstance(b, Num | Vec) and op in ("==", "!="):
        return Num(float((_lanes(a) == _lanes(b)) == (op == "==")), True, where)
    return Unknown(Message("{left} {op} {right} is not followed", left=describe(a), op=op, right=describe(b)))


def _lanes(v: Num | Vec) -> list[float]:
    return [v.x] if isinstance(v, Num) else list(v.xs)


def _scalar(op: str, a: Num, b: Num, at: At) -> Value:
    integer = a.integer and b.integer
    x, y = a.x, b.x
    if op in ("/", "%") and y == 0:
        return Unknown(N_("a division by zero"))
    if op == "/" and integer:
        return _finite(math.trunc(x / y), at, True)
    if op == "%":
        return _finite(math.fmod(x, y), at, integer)
    compute: dict[str, Callable[[], float]] = {
        "+": lambda: x + y,
        "-": lambda: x - y,
        "*": lambda: x * y,
        "/": lambda: x / y,
        "<": lambda: float(x < y),
        ">": lambda: float(x > y),
        "<=": lambda: float(x <= y),
        ">=": lambda: float(x >= y),
        "==": lambda: float(x == y),
        "!=": lambda: float(x != y),
    }
    if op not in compute:
        return Unknown(Message("the operator {op} is not followed", op=op))
    comparison = op in ("<", ">", "<=", ">=", "==", "!=")
    return _finite(compute[op](), at, integer or comparison)


def truth(v: Value) -> bool | None:
    """Whether a condition holds; None when it cannot be told."""
    if isinstance(v, Num):
        return v.x != 0
    return None


def converted(v: Value, type_name: str) -> Value:
    """`v` stored in a variable of `type_name`: an int truncates, a float widens, a glm vector
    from one number fills every lane."""
    kind = kind_of(type_name)
    if isinstance(v, Num) and kind in ("int", "bool"):
        return Num(float(v.x != 0) if kind == "bool" else float(math.trunc(v.x)), True, v.at)
    if isinstance(v, Num) and kind == "float":
        return Num(v.x, False, v.at)
    if isinstance(v, Num) and kind.startswith("vec"):
        return Vec((v.x,) * int(kind[3]), v.at)
    if isinstance(v, Vec) and kind.startswith("vec") and len(v.xs) > int(kind[3]):
        return Vec(v.xs[: int(kind[3])], v.at)
    return v


def kind_of(type_name: str) -> str:
    """ "int", "bool", "float", "vec2".."vec4", "mat" or "other", from a declared type."""
    last = type_name.replace("glm::", "").split()[-1] if type_name.split() else ""
    if last in ("float", "double", "GLfloat", "GLdouble", "qreal"):
        return "float"
    if last == "bool" or last == "GLboolean":
        return "bool"
    if last in ("int", "short", "long", "unsigned", "signed", "char", "size_t", "uint") or last.startswith(
        "GL"
    ):
        return "int"
    if last in ("vec2", "vec3", "vec4"):
        return last
    if last.startswith("mat"):
        return "mat"
    return "other"


def vector(size: int, args: Sequence[Value], at: At) -> Value:
    """glm::vecN(...): from one number, from numbers and vectors (lanes in order), or a moved
    vector with w added (`glm::vec4(posFocus, 1.0)`) or dropped."""
    if not args:
        return Vec((0.0,) * size, at)
    moved = [a for a in args if isinstance(a, Moved)]
    if moved:
        if len(args) == 1 or (len(args) == 2 and args[0] is moved[0] and isinstance(args[1], Num)):
            inner = vector(size, [moved[0].vec, *args[1:]], at)
            return Moved(moved[0].mat, inner, moved[0].at) if isinstance(inner, Vec) else inner
        return Unknown(N_("a transformed vector mixed with others"))
    lanes: list[float] = []
    where = at
    for a in args:
        if isinstance(a, Unknown):
            return a
        if not isinstance(a, Num | Vec):
            return Unknown(Message("glm::vec{size} of {value}", size=str(size), value=describe(a)))
        lanes.extend(_lanes(a))
        where = where | a.at
    if len(lanes) == 1:
        lanes = lanes * size
    if len(lanes) < size:
        return Unknown(Message("glm::vec{size} of {count} numbers", size=str(size), count=len(lanes)))
    return Vec(tuple(lanes[:size]), where)


def builtin(name: str, args: Sequence[Value], at: At) -> Value | None:
    """A glm, std or Qt function of numbers and vectors (None: not one of them)."""
    if name in ("vec2", "vec3", "vec4"):
        return vector(int(name[3]), args, at)
    if name in _MATRICES:
        return Mat()
    if name in ("value_ptr", "QString", "QStringLiteral", "fromStdString") and len(args) == 1:
        return args[0]
    table = _LANEWISE.get(name)
    if table is None:
        return None
    arity, compute = table
    if len(args) != arity:
        return Unknown(Message("{name} with {count} arguments", name=name, count=len(args)))
    if name == "qBound":  # qBound(low, value, high)
        args = [args[1], args[0], args[2]]
    return _lanewise(name, compute, args, at)


def _lanewise(name: str, compute: Callable[..., float], args: Sequence[Value], at: At) -> Value:
    bad = next((a for a in args if not isinstance(a, Num | Vec)), None)
    if bad is not None:
        return (
            bad
            if isinstance(bad, Unknown)
            else Unknown(Message("{name} of {value}", name=name, value=describe(bad)))
        )
    numbers: list[Num | Vec] = list(args)  # type: ignore[arg-type]
    width = max(len(_lanes(a)) for a in numbers)
    lanes = [_lanes(a) * (width if len(_lanes(a)) == 1 else 1) for a in numbers]
    if any(len(lane) != width for lane in lanes):
        return Unknown(Message("{name} of vectors of different sizes", name=name))
    where = at.union(*(a.at for a in numbers))
    try:
        out = [float(compute(*column)) for column in zip(*lanes, strict=True)]
    except (ValueError, OverflowError, ZeroDivisionError):
        return Unknown(Message("{name} outside its domain", name=name))
    if not all(math.isfinite(x) for x in out):
        return Unknown(Message("{name} gives a number too large", name=name))
    integer = all(isinstance(a, Num) and a.integer for a in numbers) and name in ("min", "max", "abs")
    return Num(out[0], integer, where) if all(isinstance(a, Num) for a in numbers) else Vec(tuple(out), where)


def _clamp(x: float, low: float, high: float) -> float:
    return min(max(x, low), high)


_MATRICES = {
    "mat3", "mat4", "lookAt", "perspective", "ortho", "translate", "rotate", "scale", "inverse",
    "transpose", "inverseTranspose", "identity", "frustum", "QMatrix4x4",
}  # fmt: skip
_LANEWISE: dict[str, tuple[int, Callable[..., Any]]] = {
    "min": (2, min),
    "max": (2, max),
    "fmin": (2, min),
    "fmax": (2, max),
    "qMin": (2, min),
    "qMax": (2, max),
    "clamp": (3, _clamp),
    "qBound": (3, _clamp),
    "abs": (1, abs),
    "fabs": (1, abs),
    "qAbs": (1, abs),
    "sqrt": (1, math.sqrt),
    "pow": (2, math.pow),
    "radians": (1, math.radians),
    "mix": (3, lambda a, b, t: a + (b - a) * t),
}
