"""Calls, as the reader follows them: the project's own methods (virtual from the most derived
class, `Base::f()` from the base) and helpers, the key event's `key()`, glm / std / Qt helpers
of numbers, and the GL calls that carry the lab's values to the shader:

- glGetUniformLocation / glGetAttribLocation name a location; glUniform* set a uniform's value;
- glGenVertexArrays / glGenBuffers, glBindVertexArray / glBindBuffer, glBufferData and
  glVertexAttribPointer say which array feeds which attribute of which vertex array (so the
  floor's material is read where the program really uploads it).

Any other call returns Unknown; what it is passed by address becomes Unknown too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from grader.i18n import N_, Message
from grader.submission.cpp.state import State, place
from grader.submission.cpp.syntax import BUILTIN_TYPES, Call, Cast, Expr, Index, Member, Name, Unary, Where
from grader.submission.cpp.syntax import Num as NumLit
from grader.submission.cpp.units import Function
from grader.submission.cpp.values import (
    Arr,
    Event,
    Loc,
    Mat,
    Num,
    Text,
    Unknown,
    Value,
    Vec,
    builtin,
    converted,
    describe,
    flat,
    vector,
)

if TYPE_CHECKING:
    from grader.submission.cpp.evaluate import Evaluator as Machine

ARRAY_BUFFER = "GL_ARRAY_BUFFER"
_MAX_GENERATED = 64


def call(m: Machine, expr: Call, state: State, where: Where) -> Value:
    func = expr.func
    if isinstance(func, Member) and isinstance(func.obj, Name) and func.obj.parts == ("this",):
        func = Name((func.name,))
    if isinstance(func, Name):
        return _named(m, func, expr.args, state, where)
    if isinstance(func, Member):
        return _method(m, func, expr.args, state, where)
    m.eval(func, state, where)
    _arguments(m, expr.args, state, where)
    return Unknown(Message("a call at {where} that cannot be followed", where=place(where)))


def resolve(m: Machine, name: str, start: str | None, count: int) -> list[Function]:
    """The definitions a call runs: from `start`'s class up (None: the most derived), or the
    free functions of that name; those taking `count` arguments where there are several."""
    chain = m.chain
    classes = chain[chain.index(start) :] if start in chain else ([start] if start else chain)
    found = next((m.program.methods[(c, name)] for c in classes if (c, name) in m.program.methods), None)
    if found is None and start is None:
        found = m.program.functions.get(name)
    if not found:
        return []
    return [f for f in found if len(f.params) == count] or found


def _named(m: Machine, func: Name, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    last = func.last
    if last in _GL:
        return _GL[last](m, exprs, state, where)
    owner = func.parts[-2] if len(func.parts) > 1 else None
    if owner is None or owner in m.chain:
        functions = resolve(m, last, owner, len(exprs))
        if functions:
            return m.invoke(functions, _arguments(m, exprs, state, where), exprs, state, where)
    args = _arguments(m, exprs, state, where)
    if owner is not None and owner in m.missing:
        # A method of a base class whose sources are not here may set anything it has.
        why = Message("{owner}::{name}() is not in the files read", owner=owner, name=last)
        state.members = dict.fromkeys(state.members, Unknown(why))
        uniforms = [k for k in state.gl if isinstance(k, tuple) and k[0] == "uniform"]
        state.gl.update((k, Unknown(why)) for k in uniforms)
        return Unknown(why)
    if last in BUILTIN_TYPES and len(args) == 1:  # float(x), int(x)
        return converted(args[0], last)
    found = builtin(last, args, frozenset({where}))
    if found is not None:
        return found
    for expr in exprs:  # what an unknown function is passed by address, it may write
        if isinstance(expr, Unary) and expr.op == "&":
            m.assign(
                expr.operand,
                Unknown(Message("set by {name}() at {where}", name=last, where=place(where))),
                state,
                where,
            )
    return Unknown(Message("{name}() at {where} is not followed", name=last, where=place(where)))


def _method(m: Machine, func: Member, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    if func.name in _GL:  # through a QOpenGLFunctions pointer
        return _GL[func.name](m, exprs, state, where)
    obj = m.eval(func.obj, state, where)
    args = _arguments(m, exprs, state, where)
    name = func.name
    if isinstance(obj, Event) and name == "key":
        return Num(float(obj.key), True)
    if isinstance(obj, Event) and name == "text" and chr(obj.key).isalnum():
        return Text(chr(obj.key).lower())
    if isinstance(obj, Arr):
        if name in ("data", "constData"):
            return obj
        if name in ("size", "count", "length"):
            return Num(float(len(obj.items)), True)
        if name in ("push_back", "append", "emplace_back") and len(args) == 1:
            m.assign(func.obj, Arr((*obj.items, args[0])), state, where)
            return Unknown(N_("returns nothing"))
    if isinstance(obj, Unknown):
        return obj
    return Unknown(
        Message(
            "{object}.{name}() at {where} is not followed",
            object=describe(obj),
            name=name,
            where=place(where),
        )
    )


def _arguments(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> list[Value]:
    """The arguments' values; a .vert file named in a call is a shader the program loads."""
    args = [m.eval(e, state, where) for e in exprs]
    for arg in args:
        if isinstance(arg, Text) and arg.s.lower().endswith(".vert"):
            state.gl[("shader", arg.s)] = Num(1.0, True, frozenset({where}))
    return args


def pointee(m: Machine, expr: Expr, state: State, where: Where) -> Value:
    """What a pointer argument points at, whole: `&pos[0]`, `&pos.x`, `glm::value_ptr(pos)`,
    `&View[0][0]` and an array's name all give the vector, matrix or array."""
    if isinstance(expr, Cast):
        expr = expr.operand
    if isinstance(expr, Call) and isinstance(expr.func, Name) and expr.func.last == "value_ptr" and expr.args:
        expr = expr.args[0]
    elif isinstance(expr, Unary) and expr.op == "&":
        expr = expr.operand
        while (isinstance(expr, Index) and isinstance(expr.index, NumLit) and expr.index.value == 0) or (
            isinstance(expr, Member) and expr.name in ("x", "r")
        ):
            expr = expr.obj
    return m.eval(expr, state, where)


def _arg(m: Machine, exprs: tuple[Expr, ...], i: int, state: State, where: Where) -> Value:
    if i >= len(exprs):
        return Unknown(Message("a GL call at {where} lacks an argument", where=place(where)))
    return m.eval(exprs[i], state, where)


def _location(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where, kind: str) -> Value:
    _arg(m, exprs, 0, state, where)
    label = _arg(m, exprs, 1, state, where)
    if isinstance(label, Text):
        return Loc(kind, label.s, frozenset({where}))
    return Unknown(
        Message("the {kind} name asked for at {where} cannot be told", kind=kind, where=place(where))
    )


def set_uniform(loc: Value, value: Value, state: State, where: Where) -> None:
    if isinstance(loc, Loc) and loc.kind == "uniform":
        state.gl[("uniform", loc.name)] = value
        state.gl[("sent", loc.name)] = Loc("uniform", loc.name, loc.at | {where})  # located and sent
        return
    if isinstance(loc, Unknown):
        why = Message(
            "a uniform is set at {where} through a location that cannot be told ({why})",
            where=place(where),
            why=loc.why,
        )
    else:
        why = Message(
            "a uniform is set at {where} through a location that cannot be told", where=place(where)
        )
    for key in [k for k in state.gl if isinstance(k, tuple) and k[0] == "uniform"]:
        state.gl[key] = Unknown(why)
    state.gl[("uniform", "?")] = Unknown(why)


GLCall = Callable[["Machine", tuple[Expr, ...], State, Where], Value]


def _uniform(lanes: int, by_pointer: bool, matrix: bool = False) -> GLCall:
    """glUniform*: a value (a vector kept whole, even one a matrix moved to SCO) for the
    uniform at the location given."""

    def run(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
        loc = _arg(m, exprs, 0, state, where)
        if by_pointer:
            for i in range(1, 3 if matrix else 2):
                _arg(m, exprs, i, state, where)
            value = pointee(m, exprs[3 if matrix else 2], state, where) if len(exprs) > 2 else Unknown("")
            if isinstance(value, Arr):  # `float pos[3]`
                numbers = flat(value)
                value = numbers if isinstance(numbers, Unknown) else Vec(tuple(numbers[:lanes]))
            if matrix and not isinstance(value, Mat | Unknown):
                value = Unknown(Message("the matrix sent at {where} cannot be told", where=place(where)))
        else:
            args = [_arg(m, exprs, i, state, where) for i in range(1, lanes + 1)]
            value = args[0] if lanes == 1 else vector(lanes, args, frozenset({where}))
        set_uniform(loc, value, state, where)
        return Unknown(N_("returns nothing"))

    return run


def _generate(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    """glGenBuffers(n, &vbo) / glGenBuffers(n, vbos): fresh names stored where it says."""
    count = _arg(m, exprs, 0, state, where)
    n = int(count.x) if isinstance(count, Num) and 0 < count.x <= _MAX_GENERATED else 1

    def fresh() -> Num:
        last = state.gl.get("next_id")
        number = (last.x if isinstance(last, Num) else 0.0) + 1
        state.gl["next_id"] = Num(number, True)
        return Num(number, True)

    target = exprs[1] if len(exprs) > 1 else None
    if isinstance(target, Unary) and target.op == "&":
        target = target.operand
        if n == 1:
            m.assign(target, fresh(), state, where)
            return Unknown(N_("returns nothing"))
        if isinstance(target, Index):
            target = target.obj
    if target is not None:
        names = m.eval(target, state, where)
        if isinstance(names, Arr) and len(names.items) >= n:
            m.assign(target, Arr(tuple(fresh() for _ in range(n)) + names.items[n:]), state, where)
        else:
            m.assign(
                target,
                Unknown(
                    Message("names made at {where} into {target}", where=place(where), target=describe(names))
                ),
                state,
                where,
            )
    return Unknown(N_("returns nothing"))


def _bind_array(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    state.gl["vao"] = _arg(m, exprs, 0, state, where)
    return Unknown(N_("returns nothing"))


def _bind_buffer(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    target, buffer = _arg(m, exprs, 0, state, where), _arg(m, exprs, 1, state, where)
    if isinstance(target, Text) and target.s == ARRAY_BUFFER:
        state.gl["array_buffer"] = buffer
    return Unknown(N_("returns nothing"))


def _buffer_data(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    target = _arg(m, exprs, 0, state, where)
    _arg(m, exprs, 1, state, where)
    data = pointee(m, exprs[2], state, where) if len(exprs) > 2 else Unknown("")
    if isinstance(target, Text) and target.s == ARRAY_BUFFER:
        buffer = state.gl.get("array_buffer")
        key = buffer.x if isinstance(buffer, Num) else "?"
        state.gl[("buffer", key)] = (
            data if key != "?" else Unknown(Message("a buffer filled at {where}", where=place(where)))
        )
    return Unknown(N_("returns nothing"))


def _attribute(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    """glVertexAttribPointer: the attribute now reads the bound buffer, `size` floats a vertex."""
    index = _arg(m, exprs, 0, state, where)
    size = _arg(m, exprs, 1, state, where)
    for i in range(2, len(exprs)):
        _arg(m, exprs, i, state, where)
    if isinstance(index, Loc) and index.kind == "attrib":
        name = index.name
    elif isinstance(index, Num) and isinstance(bound := state.gl.get(("bind", index.x)), Text):
        name = bound.s
    else:
        name = f"#{describe(index)}"
    vao, buffer = state.gl.get("vao"), state.gl.get("array_buffer")
    key = vao.x if isinstance(vao, Num) else "?"
    if isinstance(buffer, Num) and isinstance(size, Num) and key != "?":
        state.gl[("attrib", key, name)] = Arr((buffer, size))
    else:
        state.gl[("attrib", key, name)] = Unknown(
            Message("the buffer of {name} set at {where} cannot be told", name=name, where=place(where))
        )
    return Unknown(N_("returns nothing"))


def _bind_attribute(m: Machine, exprs: tuple[Expr, ...], state: State, where: Where) -> Value:
    _arg(m, exprs, 0, state, where)
    index, label = _arg(m, exprs, 1, state, where), _arg(m, exprs, 2, state, where)
    if isinstance(index, Num) and isinstance(label, Text):
        state.gl[("bind", index.x)] = Text(label.s)
    return Unknown(N_("returns nothing"))


_GL: dict[str, GLCall] = {
    "glGetUniformLocation": lambda m, e, s, w: _location(m, e, s, w, "uniform"),
    "glGetAttribLocation": lambda m, e, s, w: _location(m, e, s, w, "attrib"),
    "glBindAttribLocation": _bind_attribute,
    "glUniform1f": _uniform(1, False),
    "glUniform1i": _uniform(1, False),
    "glUniform3f": _uniform(3, False),
    "glUniform4f": _uniform(4, False),
    "glUniform3fv": _uniform(3, True),
    "glUniform4fv": _uniform(4, True),
    "glUniformMatrix3fv": _uniform(9, True, matrix=True),
    "glUniformMatrix4fv": _uniform(16, True, matrix=True),
    "glGenVertexArrays": _generate,
    "glGenBuffers": _generate,
    "glBindVertexArray": _bind_array,
    "glBindBuffer": _bind_buffer,
    "glBufferData": _buffer_data,
    "glVertexAttribPointer": _attribute,
}
