"""Expressions, declarations and assignments of the widget's code, on `values`: what a
statement computes and where it stores it (a local, a member of the widget, a global, a vector's
lane, an array's item). Calls go through `calls`; statements are `machine`'s."""

from __future__ import annotations

import math
import zlib
from abc import ABC, abstractmethod

from grader.i18n import N_, Message
from grader.submission.cpp import calls
from grader.submission.cpp.program import Program
from grader.submission.cpp.state import State, join_values, place
from grader.submission.cpp.syntax import (
    Assign,
    Binary,
    Braces,
    Call,
    Cast,
    Decl,
    Declarator,
    Expr,
    Index,
    Member,
    Name,
    Opaque,
    Postfix,
    Str,
    Ternary,
    Unary,
    Where,
)
from grader.submission.cpp.syntax import Num as NumLit
from grader.submission.cpp.units import Function
from grader.submission.cpp.values import (
    COMPONENTS,
    Arr,
    Mat,
    Num,
    Text,
    Unknown,
    Value,
    Vec,
    arithmetic,
    converted,
    describe,
    kind_of,
    truth,
    vector,
)

MAX_STEPS = 200_000
MAX_ARRAY = 4096


class TooComplex(Exception):
    """The program is too long or too deep to follow within the budget."""


class Evaluator(ABC):
    """What a statement's expressions do; `Machine` adds the statements and calls."""

    def __init__(self, program: Program, widget: str, steps: int = MAX_STEPS) -> None:
        self.program = program
        self.widget = widget
        self.chain = program.chain(widget)
        self.member_types = program.member_types(widget)
        self.missing = {b for b in program.external_bases(widget) if not b.startswith("Q")}
        """Base classes named but not in the files read (Qt's are known to set nothing of ours)."""
        self.local_types: dict[str, str] = {}
        self.steps = steps
        self.depth = 0

    def tick(self) -> None:
        self.steps -= 1
        if self.steps < 0:
            raise TooComplex(N_("the program takes too many steps to follow"))

    @abstractmethod
    def invoke(
        self,
        functions: list[Function],
        args: list[Value],
        exprs: tuple[Expr, ...],
        state: State,
        where: Where,
    ) -> Value:
        """Calls one of the project's functions (see `Machine`)."""

    def undecided(self, test: Value, where: Where) -> str:
        if not isinstance(test, Unknown):
            return Message(
                "it depends on a condition at {where} that cannot be evaluated", where=place(where)
            )
        why = test.why
        if len(why) > 158:  # reasons nest; the first is enough to find the place
            why = why[:155] + "..."
        return Message(
            "it depends on a condition at {where} that cannot be evaluated: {why}",
            where=place(where),
            why=why,
        )

    # -- declarations and assignments --------------------------------------------------------

    def declare(self, decl: Decl, state: State, scope: dict[str, Value]) -> None:
        where = decl.where
        for d in decl.names:
            self.local_types[d.name] = decl.type + ("[]" if d.array else "")
            value = self.initial(decl.type, d, state, where)
            scope[d.name] = Mat(d.name) if value == Mat() else value

    def initial(self, type_name: str, d: Declarator, state: State, where: Where) -> Value:
        """The value a declaration gives `d`."""
        kind = kind_of(type_name)
        if d.array:
            return self._array(type_name, d, state, where)
        if d.args is not None:
            args = [self.eval(a, state, where) for a in d.args]
            return self.construct(type_name, args, where)
        if d.init is None:
            return _unset(d.name, kind)
        if isinstance(d.init, Braces):
            items = [self.eval(a, state, where) for a in d.init.items]
            return self.construct(type_name, items, where) if kind != "other" else Arr(tuple(items))
        return converted(self.eval(d.init, state, where), type_name)

    def construct(self, type_name: str, args: list[Value], where: Where) -> Value:
        """`Type(args)`: a glm vector, a number, or a std::vector / QVector of n copies."""
        kind = kind_of(type_name)
        here = frozenset({where})
        if kind.startswith("vec"):
            return vector(int(kind[3]), args, here)
        if kind in ("int", "float", "bool"):
            return converted(args[0], type_name) if args else Num(0.0, kind != "float", here)
        if kind == "mat":
            return Mat()
        if type_name.split("<")[0].endswith(("vector", "QVector")) and len(args) == 2:
            count = args[0]
            if isinstance(count, Num) and 0 <= count.x <= MAX_ARRAY:
                return Arr((args[1],) * int(count.x))
        return (
            Unknown(Message("a {type} object", type=type_name)) if type_name else Unknown(N_("a C++ object"))
        )

    def _array(self, type_name: str, d: Declarator, state: State, where: Where) -> Value:
        size = None if d.size is None else self.eval(d.size, state, where)
        items: list[Value] = []
        if isinstance(d.init, Braces):
            items = [converted(self.eval(a, state, where), type_name) for a in d.init.items]
        elif d.init is not None:
            return Unknown(Message("{name} is set from an expression that cannot be followed", name=d.name))
        if size is None:
            return Arr(tuple(items))
        if not isinstance(size, Num) or not 0 <= size.x <= MAX_ARRAY:
            return Unknown(Message("{name} has a size that cannot be told", name=d.name))
        zero = (
            self.construct(type_name, [], where) if d.init is not None else _unset(d.name, kind_of(type_name))
        )
        return Arr(tuple(items[: int(size.x)]) + (zero,) * max(0, int(size.x) - len(items)))

    def store(self, name: str, value: Value, state: State) -> None:
        """`name = value`, in the innermost scope that has it, else the widget's members."""
        if value == Mat():
            value = Mat(name)  # a new matrix takes its variable's name: `view * pos` is told apart
        for scope in reversed(state.scopes):
            if name in scope:
                scope[name] = converted(value, self.local_types.get(name, ""))
                return
        if name in self.member_types or name in state.members or name not in state.globals:
            state.members[name] = converted(value, self.member_types.get(name, ""))
        else:
            state.globals[name] = value

    def assign(self, target: Expr, value: Value, state: State, where: Where) -> None:
        """Stores `value` where `target` names: a variable, a vector's lane, an array item."""
        if isinstance(target, Name):
            self.store(target.last, value, state)
        elif isinstance(target, Member) and _is_this(target.obj):
            self.store(target.name, value, state)
        elif isinstance(target, Member) and target.name in COMPONENTS:
            whole = self.eval(target.obj, state, where)
            self.assign(target.obj, _with_lane(whole, COMPONENTS[target.name], value), state, where)
        elif isinstance(target, Index):
            whole = self.eval(target.obj, state, where)
            index = self.eval(target.index, state, where)
            self.assign(target.obj, _with_item(whole, index, value), state, where)
        elif isinstance(target, Unary) and target.op == "*":
            self.assign(target.operand, value, state, where)

    # -- expressions -------------------------------------------------------------------------

    def eval(self, expr: Expr, state: State, where: Where) -> Value:
        """The value of `expr`, its side effects made on `state`."""
        self.tick()
        here = frozenset({where})
        if isinstance(expr, NumLit):
            return Num(expr.value, expr.integer, here)
        if isinstance(expr, Str):
            return Text(expr.text)
        if isinstance(expr, Name):
            return self.lookup(expr, state)
        if isinstance(expr, Call):
            return calls.call(self, expr, state, where)
        if isinstance(expr, Member):
            return self._member(expr, state, where)
        if isinstance(expr, Index):
            whole, index = self.eval(expr.obj, state, where), self.eval(expr.index, state, where)
            return _item(whole, index)
        if isinstance(expr, Assign):
            return self._assign(expr, state, where)
        if isinstance(expr, Unary | Postfix):
            return self._unary(expr, state, where)
        if isinstance(expr, Binary):
            return self._binary(expr, state, where)
        if isinstance(expr, Ternary):
            test = truth(self.eval(expr.test, state, where))
            if test is not None:
                return self.eval(expr.then if test else expr.other, state, where)
            options = [self.eval(expr.then, state, where), self.eval(expr.other, state, where)]
            return join_values(options, self.undecided(Unknown("?:"), where))
        if isinstance(expr, Braces):
            return Arr(tuple(self.eval(item, state, where) for item in expr.items))
        if isinstance(expr, Cast):
            return converted(self.eval(expr.operand, state, where), expr.type)
        assert isinstance(expr, Opaque)
        return Unknown(Message("{what} at {where} is not followed", what=expr.why, where=place(where)))

    def lookup(self, name: Name, state: State) -> Value:
        parts = name.parts
        if parts[0] == "Qt" and parts[-1].startswith("Key_"):
            return Num(float(key_code(parts[-1][4:])), True)
        if parts == ("M_PI",):
            return Num(math.pi)
        last = name.last
        for scope in (*reversed(state.scopes), state.members, state.globals):
            if last in scope:
                return scope[last]
        if last in self.program.ambiguous_macros:
            return Unknown(self.program.ambiguous_macros[last])
        if last in self.member_types:
            return Unknown(Message("{name} is never set", name=last))
        if len(parts) > 1 or last.startswith("GL_"):
            return Text("::".join(parts))  # a library's constant, passed on as a symbol
        return Unknown(Message("{name} is not defined in the files read", name=last))

    def _member(self, expr: Member, state: State, where: Where) -> Value:
        if _is_this(expr.obj):
            return self.lookup(Name((expr.name,)), state)
        whole = self.eval(expr.obj, state, where)
        if expr.name in COMPONENTS:
            return _item(whole, Num(float(COMPONENTS[expr.name]), True))
        return (
            whole
            if isinstance(whole, Unknown)
            else Unknown(Message("{object}.{name} is not followed", object=describe(whole), name=expr.name))
        )

    def _assign(self, expr: Assign, state: State, where: Where) -> Value:
        value = self.eval(expr.value, state, where)
        if expr.op != "=":
            old = self.eval(expr.target, state, where)
            value = arithmetic(expr.op[:-1], old, value, frozenset({where}))
        self.assign(expr.target, value, state, where)
        return value

    def _unary(self, expr: Unary | Postfix, state: State, where: Where) -> Value:
        op = expr.op
        if op == "&" or op == "*":
            return self.eval(expr.operand, state, where)
        old = self.eval(expr.operand, state, where)
        here = frozenset({where})
        if op in ("++", "--"):
            new = arithmetic(op[0], old, Num(1.0, True), here)
            self.assign(expr.operand, new, state, where)
            return new if isinstance(expr, Unary) else old
        if op == "-":
            return arithmetic("*", Num(-1.0, True), old, here)
        if op == "!":
            holds = truth(old)
            return Unknown(N_("a negated unknown")) if holds is None else Num(float(not holds), True, here)
        return old if op == "+" else Unknown(Message("the operator {op} is not followed", op=op))

    def _binary(self, expr: Binary, state: State, where: Where) -> Value:
        left = self.eval(expr.left, state, where)
        if expr.op in ("&&", "||"):
            first = truth(left)
            if first is not None and first == (expr.op == "||"):
                return Num(float(first), True)  # short-circuited: the right side is not run
            right = self.eval(expr.right, state, where)
            second = truth(right)
            if first is None and second != (expr.op == "||"):  # unknown && true, unknown || false
                second = None
            if second is None:
                cause = left if first is None else right
                return (
                    cause
                    if isinstance(cause, Unknown)
                    else Unknown(Message("{value} as a condition", value=describe(cause)))
                )
            return Num(float(second), True)
        right = self.eval(expr.right, state, where)
        return arithmetic(expr.op, left, right, frozenset({where}))


def key_code(name: str) -> int:
    """Qt's code of `Qt::Key_<name>`: a letter or digit is its upper-case character; other keys
    get distinct codes above Qt's letters."""
    if len(name) == 1:
        return ord(name.upper())
    return 0x01000000 + (zlib.crc32(name.encode()) & 0xFFFFF)


def _is_this(expr: Expr) -> bool:
    return isinstance(expr, Name) and expr.parts == ("this",)


def _unset(name: str, kind: str) -> Value:
    if kind.startswith("vec"):
        return Vec((math.nan,) * int(kind[3]))  # lanes set one by one later are read then
    return Unknown(Message("{name} is never set", name=name))


def _item(whole: Value, index: Value) -> Value:
    if isinstance(whole, Unknown):
        return whole
    if not isinstance(index, Num) or index.x != int(index.x):
        return index if isinstance(index, Unknown) else Unknown(N_("an index that cannot be told"))
    i = int(index.x)
    if isinstance(whole, Arr) and 0 <= i < len(whole.items):
        return whole.items[i]
    if isinstance(whole, Vec) and 0 <= i < len(whole.xs):
        lane = whole.xs[i]
        return (
            Unknown(N_("a vector lane that is never set")) if math.isnan(lane) else Num(lane, False, whole.at)
        )
    return Unknown(Message("item {index} of {value}", index=i, value=describe(whole)))


def _with_item(whole: Value, index: Value, value: Value) -> Value:
    if isinstance(whole, Vec):
        return _with_lane(whole, index.x if isinstance(index, Num) else -1, value)
    if not isinstance(whole, Arr) or not isinstance(index, Num) or not 0 <= index.x < len(whole.items):
        return (
            whole
            if isinstance(whole, Unknown)
            else Unknown(N_("an item set at an index that cannot be told"))
        )
    items = list(whole.items)
    items[int(index.x)] = value
    return Arr(tuple(items))


def _with_lane(whole: Value, lane: float, value: Value) -> Value:
    if not isinstance(whole, Vec) or not 0 <= lane < len(whole.xs) or lane != int(lane):
        return (
            whole
            if isinstance(whole, Unknown)
            else Unknown(Message("a lane of {value}", value=describe(whole)))
        )
    if not isinstance(value, Num):
        return (
            value
            if isinstance(value, Unknown)
            else Unknown(Message("a lane set to {value}", value=describe(value)))
        )
    xs = list(whole.xs)
    xs[int(lane)] = value.x
    return Vec(tuple(xs), whole.at | value.at)
