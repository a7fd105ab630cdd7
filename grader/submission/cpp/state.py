"""What the reader knows at one point of the program: the widget's members, the globals, the
current function's locals and the GL state the lab uses (uniform values, bound buffers, their
data, attribute pointers). Where the program takes a path the reader cannot decide, it follows
each and `join`s them: a value the paths agree on is kept, any other becomes Unknown with the
reason, so that nothing is read by luck.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field

from grader.submission.cpp.syntax import Where
from grader.submission.cpp.values import Unknown, Value, at_of, same, stamped


@dataclass
class State:
    members: dict[str, Value] = field(default_factory=dict)
    globals: dict[str, Value] = field(default_factory=dict)
    scopes: list[dict[str, Value]] = field(default_factory=list)
    gl: dict[Hashable, Value] = field(default_factory=dict)
    """("uniform", name), ("sent", name), ("buffer", id), ("attrib", vao, name), "vao", ..."""

    def copy(self) -> State:
        return State(dict(self.members), dict(self.globals), [dict(s) for s in self.scopes], dict(self.gl))

    def become(self, other: State) -> None:
        """Takes `other`'s contents (callers keep a reference to this object)."""
        self.members, self.globals, self.scopes, self.gl = (
            other.members,
            other.globals,
            other.scopes,
            other.gl,
        )

    def truncate(self, depth: int) -> State:
        """This state with its block scopes cut back to `depth` (after a jump out of them)."""
        del self.scopes[depth:]
        return self


@dataclass
class Flow:
    """Where the paths that leave a statement early go: the function's returns, and the
    enclosing loop's or switch's breaks and continues (None outside one)."""

    returns: list[tuple[State, Value]]
    breaks: list[State] | None = None
    continues: list[State] | None = None


def place(where: Where) -> str:
    """`MyGLWidget.cpp:120`, or `MyGLWidget.cpp:120-124`."""
    file, first, last = where
    return f"{file}:{first}" if first == last else f"{file}:{first}-{last}"


def join_values(values: Sequence[Value], why: str) -> Value:
    """The one value all paths give (its places merged), or Unknown(why)."""
    first = values[0]
    if isinstance(first, Unknown):
        return first
    for other in values[1:]:
        if isinstance(other, Unknown):
            return other
        if not same(first, other):
            return Unknown(why)
        first = stamped(first, at_of(other))
    return first


def _join_dicts(dicts: Sequence[dict[Hashable, Value]], why: str) -> dict[Hashable, Value]:
    keys = dict.fromkeys(k for d in dicts for k in d)
    out: dict[Hashable, Value] = {}
    for key in keys:
        values = [d.get(key) for d in dicts]
        if any(v is None for v in values):
            out[key] = Unknown(why)  # set on some paths only
        else:
            out[key] = join_values(values, why)  # type: ignore[arg-type]
    return out


def join(states: Sequence[State], why: str) -> State:
    """The state after paths the reader cannot choose between."""
    if len(states) == 1:
        return states[0]
    depth = min(len(s.scopes) for s in states)
    return State(
        _join_dicts([s.members for s in states], why),  # type: ignore[arg-type]
        _join_dicts([s.globals for s in states], why),  # type: ignore[arg-type]
        [_join_dicts([s.scopes[i] for s in states], why) for i in range(depth)],  # type: ignore[misc]
        _join_dicts([s.gl for s in states], why),
    )
