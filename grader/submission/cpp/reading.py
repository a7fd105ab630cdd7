"""What a lab program sets on the C++ side, read by running its widget as Qt would: built
(members' initial values, constructors base first), `initializeGL`, `paintGL`, then presses of
K and of L, each followed by `paintGL` as `update()` asks. Read from the GL calls it makes:

- the floor/wall material: the arrays uploaded to the matamb/matdiff/matspec/matshin
  attributes of the vertex array whose vertex positions are the program's own numbers (the
  figure's come from the model file);
- the light: the uniforms it sets and their names (posFocus, colFocus, scoLlum, ...), the
  first position and colour, whether the position is sent as is (SCA) or times the view
  matrix (SCO);
- K and L: how one press changes the position sent to the shader, and whether later presses
  stop changing it (a clamped light).

Each value comes with where it was computed. What cannot be read comes with why, and with
whether the program could not be followed (`failed`) or simply does not do it (no K/L).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from grader.errors import said
from grader.i18n import N_, Joined, Message
from grader.submission.cpp.calls import resolve
from grader.submission.cpp.evaluate import TooComplex, key_code
from grader.submission.cpp.machine import Machine
from grader.submission.cpp.program import Program
from grader.submission.cpp.state import State
from grader.submission.cpp.values import (
    NOWHERE,
    Arr,
    At,
    Event,
    Loc,
    Mat,
    Moved,
    Num,
    Unknown,
    Value,
    Vec,
    at_of,
    describe,
    flat,
    kind_of,
    same,
)

MATERIAL_ATTRIBUTES = {"amb": "matamb", "diff": "matdiff", "spec": "matspec", "shin": "matshin"}
VERTEX_ATTRIBUTE = "vertex"
ROLES = ("light_position", "light_color", "ambient_light")
PRESSES = 30
"""Presses of each key played, to see whether the light stops (exercise 6 plays up to 40)."""
_VIEW_NAMES = ("view", "vm", "viewmatrix", "matview")
_ALL = ("floor_wall_material", "key_moves", "uniform_names")
_TOLERANCE = 1e-9


@dataclass
class Reading:
    values: dict[str, Any] = field(default_factory=dict)
    """Widget values, as widget.json writes them, and the light's first position and colour."""
    read_from: dict[str, str] = field(default_factory=dict)
    unread: dict[str, str] = field(default_factory=dict)
    failed: set[str] = field(default_factory=set)
    """Keys of `unread` that the program sets but that could not be followed."""
    notes: list[str] = field(default_factory=list)
    """What a teacher should know of the values read (a clamped light, a position not re-sent)."""
    shaders: tuple[str, ...] = ()
    """The .vert files the program loads, as it names them."""

    def fail(self, key: str, why: str) -> None:
        self.unread[key] = why
        self.failed.add(key)


def read(program: Program) -> Reading:
    reading = Reading()
    if program.problems:  # a file of the program unread: what it sets is unknown
        for key in _ALL:
            reading.fail(key, program.problems[0])
        return reading
    widget = program.widget()
    if widget is None:
        for key in _ALL:
            reading.fail(key, N_("no widget class with initializeGL, paintGL or keyPressEvent was found"))
        return reading
    machine = Machine(program, widget)
    try:
        start = _started(machine)
    except TooComplex as exc:
        for key in _ALL:
            reading.fail(key, said(exc))
        return reading
    reading.shaders = tuple(sorted(k[1] for k in start.gl if isinstance(k, tuple) and k[0] == "shader"))
    _material(start, reading, sorted(machine.missing))
    presses = {key: _presses(machine, start, key) for key in "KL"}
    roles = _roles(start, presses, reading)
    _light(start, roles, reading)
    _keys(presses, roles.get("light_position"), reading)
    return reading


def _started(machine: Machine) -> State:
    """The widget built, initialised and painted once."""
    state = State()
    program = machine.program
    for decl in program.globals:
        machine.declare(decl, state, state.globals)
    for cls in reversed(machine.chain):
        for decl in program.classes[cls].fields if cls in program.classes else ():
            machine.declare(decl, state, state.members)
        machine.local_types = {}
        constructors = program.methods.get((cls, cls), [])
        if not constructors:
            continue
        ctor = next((c for c in constructors if len(c.params) == 1), constructors[0])
        args: list[Value] = [Unknown(N_("the parent widget"))] * len(ctor.params)
        state.scopes = [machine.bind(ctor, args)]
        for name, exprs in ctor.inits:  # `: step(0.1f)`; the base classes are built already
            if name not in machine.chain and name not in program.external_bases(machine.widget):
                values = [machine.eval(e, state, ctor.where) for e in exprs]
                kind = machine.member_types.get(name, "")
                plain = len(values) == 1 and kind_of(kind) == "other"
                value = values[0] if plain else machine.construct(kind, values, ctor.where)
                machine.store(name, value, state)
        state.scopes = []
        machine.invoke([ctor], args, (), state, ctor.where)
    for method in ("initializeGL", "paintGL"):
        _call(machine, method, [], state)
    return state


def _call(machine: Machine, method: str, args: list[Value], state: State) -> bool:
    functions = resolve(machine, method, None, len(args))
    if functions:
        machine.invoke(functions, args, (), state, functions[0].where)
    return bool(functions)


def _presses(machine: Machine, start: State, key: str) -> list[State] | Unknown | str:
    """The states after 0, 1, 2, ... presses of `key` (fewer when the budget runs out); why
    none could be followed (Unknown), or why the program has none (str)."""
    states = [start]
    for _ in range(PRESSES):
        after = states[-1].copy()
        try:
            if not _call(machine, "keyPressEvent", [Event(key_code(key))], after):
                return N_("the program has no keyPressEvent")
            _call(machine, "paintGL", [], after)
        except TooComplex as exc:
            if len(states) == 1:
                return Unknown(said(exc))
            break
        states.append(after)
    return states


def _changed(before: State, after: State) -> list[str]:
    """The members, globals and uniforms a key press changed."""
    names = []
    for mine, theirs in ((before.members, after.members), (before.globals, after.globals)):
        names += [n for n in dict.fromkeys([*mine, *theirs]) if not _same(mine.get(n), theirs.get(n))]
    for key in dict.fromkeys([*before.gl, *after.gl]):
        uniform = isinstance(key, tuple) and key[0] == "uniform"
        if uniform and not _same(before.gl.get(key), after.gl.get(key)):
            names.append(Message("uniform {name}", name=key[1]))  # type: ignore[index]
    return names


def _same(a: Value | None, b: Value | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and same(a, b))


def guess_role(name: str) -> str | None:
    """The role a uniform's name gives it: llumAmbient, posFocus / scoLlum, colFocus."""
    low = name.lower()
    if "amb" in low:
        return "ambient_light"
    if "pos" in low or "sco" in low:
        return "light_position"
    if "col" in low:
        return "light_color"
    return None


_ROLE_WORDS = {
    "light_position": N_("the light position"),
    "light_color": N_("the light color"),
    "ambient_light": N_("the ambient light"),
}
"""A role as a note names it (the words of its key)."""


def _roles(start: State, presses: dict[str, Any], reading: Reading) -> dict[str, str]:
    """The light's uniforms by role: by their names, and the position as the one K or L moves."""
    uniforms = {
        k[1]: v
        for k, v in start.gl.items()
        if isinstance(k, tuple) and k[0] == "uniform" and k[1] != "?" and not isinstance(v, Mat | Num)
    }
    moved = {
        name
        for states in presses.values()
        if isinstance(states, list) and len(states) > 1
        for name in uniforms
        if not _same(states[0].gl.get(("uniform", name)), states[1].gl.get(("uniform", name)))
    }
    by_role: dict[str, list[str]] = {}
    for name in sorted(uniforms):
        role = "light_position" if name in moved else guess_role(name)
        if role is not None:
            by_role.setdefault(role, []).append(name)
        else:
            reading.notes.append(
                Message(
                    "whether the uniform {name} is the light's position, colour or ambient cannot be told",
                    name=name,
                )
            )
    chosen: dict[str, str] = {}
    for role, names in by_role.items():
        if len(names) == 1:
            chosen[role] = names[0]
        else:
            reading.notes.append(
                Message("{role} could be any of {names}", role=_ROLE_WORDS[role], names=", ".join(names))
            )
    if not chosen:
        lost = start.gl.get(("uniform", "?"))
        if isinstance(lost, Unknown):
            reading.fail("uniform_names", lost.why)
        else:
            reading.unread["uniform_names"] = N_(
                "the program sets no light uniform (posFocus, colorFocus, ...)"
            )
        return chosen
    reading.values["uniform_names"] = {r: chosen[r] for r in ROLES if r in chosen}
    sent = [start.gl.get(("sent", name)) for name in chosen.values()]
    where: At = frozenset().union(*(s.at for s in sent if isinstance(s, Loc)))
    reading.read_from["uniform_names"] = places(where)
    return chosen


def _light(start: State, roles: dict[str, str], reading: Reading) -> None:
    """The light's first position (and the space it is sent in) and colour."""
    name = roles.get("light_position")
    if name is None:
        for key in ("light_position", "light_position_space"):
            reading.unread[key] = N_("the program sets no light position uniform")
    else:
        value = start.gl[("uniform", name)]
        position = value.vec if isinstance(value, Moved) else value
        sent = start.gl.get(("sent", name))
        if isinstance(value, Moved):
            if value.mat.name is not None and value.mat.name in _views(start):
                reading.values["light_position_space"] = "SCO"
                reading.read_from["light_position_space"] = places(value.at)
            else:
                why = Message(
                    "{name} is sent times {matrix}, not the view matrix the program sends",
                    name=name,
                    matrix=describe(value.mat),
                )
                reading.fail("light_position_space", why)
        elif isinstance(value, Vec) and isinstance(sent, Loc):
            reading.values["light_position_space"] = "SCA"  # sent as it is: the shader must move it
            reading.read_from["light_position_space"] = places(sent.at)
        _vector(reading, "light_position", position, name)
    colour = roles.get("light_color")
    if colour is None:
        reading.unread["light_color"] = N_("the program sets no light colour uniform")
    else:
        _vector(reading, "light_color", start.gl[("uniform", colour)], colour)


def _views(state: State) -> set[str]:
    """The variables the program sends as the view matrix."""
    names = {
        v.name
        for k, v in state.gl.items()
        if isinstance(k, tuple) and k[0] == "uniform" and isinstance(v, Mat) and k[1].lower() in _VIEW_NAMES
    }
    return {n for n in names if n is not None} | {n for n in _VIEW_NAMES if not names}


def _vector(reading: Reading, key: str, value: Value, name: str) -> None:
    lanes = _lanes(value, name)
    if isinstance(lanes, Unknown):
        reading.fail(key, lanes.why)
        if key == "light_position":
            reading.fail("light_position_space", lanes.why)
        return
    reading.values[key] = list(lanes)
    reading.read_from[key] = places(at_of(value))


def _lanes(value: Value, name: str) -> tuple[float, float, float] | Unknown:
    if isinstance(value, Moved):
        value = value.vec
    if isinstance(value, Unknown):
        return value
    if not isinstance(value, Vec) or len(value.xs) < 3:
        return Unknown(Message("{name} is set to {value}, not a vector", name=name, value=describe(value)))
    if any(math.isnan(x) for x in value.xs[:3]):
        return Unknown(Message("{name} is sent with a lane that is never set", name=name))
    if not all(math.isfinite(x) for x in value.xs[:3]):
        return Unknown(Message("{name} is sent with a number too large", name=name))
    return (value.xs[0], value.xs[1], value.xs[2])


def _keys(presses: dict[str, Any], position: str | None, reading: Reading) -> None:
    """What one press of K and of L adds to the light's position, as the shader gets it."""
    moves: dict[str, tuple[float, ...]] = {}
    where: dict[str, str] = {}
    idle = []
    for key in "KL":
        states = presses[key]
        if isinstance(states, Unknown):
            reading.fail("key_moves", states.why)
            return
        if isinstance(states, str):
            reading.unread["key_moves"] = states
            return
        changed = _changed(states[0], states[1]) if len(states) > 1 else []
        if not changed:
            idle.append(key)
            continue
        if position is None:
            what = Joined(", ", changed[:3])
            reading.unread["key_moves"] = Message(
                "{key} changes {what} but the program sends no light position", key=key, what=what
            )
            return
        lights = [_lanes(s.gl.get(("uniform", position), Unknown("")), position) for s in states]
        if isinstance(lights[0], Unknown) or isinstance(lights[1], Unknown):
            why = lights[0].why if isinstance(lights[0], Unknown) else lights[1].why  # type: ignore[union-attr]
            reading.fail("key_moves", Message("after {key}: {why}", key=key, why=why))
            return
        moves[key] = _minus(lights[1], lights[0])
        value = states[1].gl[("uniform", position)]
        before = at_of(states[0].gl[("uniform", position)])
        where[key] = places(at_of(value) - before) or places(at_of(value))
        if not any(moves[key]):
            reading.notes.append(
                Message(
                    "{key} changes {what} but the {uniform} the shader gets stays {value}: send it again "
                    "after the change, or in paintGL",
                    key=key,
                    what=Joined(", ", changed[:3]),
                    uniform=position,
                    value=_shown(lights[0]),
                )
            )
        _stops(key, lights, moves[key], reading)
    if len(idle) == 2:
        reading.unread["key_moves"] = N_(
            "pressing K or L changes nothing (no case for Qt::Key_K or Qt::Key_L)"
        )
        return
    if all(not any(m) for m in moves.values()):
        reading.unread["key_moves"] = Message(
            "K and L never change the {uniform} sent to the shader", uniform=position
        )
        return
    for key in idle:
        moves[key] = (0.0, 0.0, 0.0)
        reading.notes.append(Message("pressing {key} changes nothing", key=key))
    reading.values["key_moves"] = {k: list(moves[k]) for k in "KL"}
    reading.read_from["key_moves"] = "; ".join(f"{k}: {where[k]}" for k in "KL" if k in where)


def _stops(key: str, lights: list[Any], first: tuple[float, ...], reading: Reading) -> None:
    """A note when later presses move the light differently (it is clamped, or wraps)."""
    for i in range(1, len(lights) - 1):
        now, after = lights[i], lights[i + 1]
        if isinstance(now, Unknown) or isinstance(after, Unknown):
            reading.notes.append(
                Message(
                    "after {count} presses of {key} the light position cannot be followed", count=i, key=key
                )
            )
            return
        step = _minus(after, now)
        if any(abs(a - b) > _TOLERANCE for a, b in zip(step, first, strict=True)):
            reading.notes.append(
                Message(
                    "from press {count} of {key} on, the light moves by {move} instead of {first} (it is at "
                    "{now}: the program limits it)",
                    count=i + 1,
                    key=key,
                    move=_shown(step),
                    first=_shown(first),
                    now=_shown(now),
                )
            )
            return


def _minus(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(round(x - y, 9) + 0.0 for x, y in zip(a, b, strict=True))


def _shown(v: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _material(state: State, reading: Reading, missing: list[str]) -> None:
    """The floor and wall's material: what feeds the material attributes of the vertex arrays
    whose positions are the program's own numbers."""
    attribs = {k: v for k, v in state.gl.items() if isinstance(k, tuple) and k[0] == "attrib"}
    found: list[tuple[dict[str, Any], At]] = []
    reasons: list[str] = []
    for vao in sorted({k[1] for k in attribs if k[1] != "?"}):
        if isinstance(_data(state, attribs.get(("attrib", vao, VERTEX_ATTRIBUTE))), str):
            continue  # the figure's vertex array: its numbers come from the model file
        material, at, why = _vertex_material(state, attribs, vao)
        if why is not None:
            reasons.append(why)
        else:
            found.append((material, at))
    materials = [m for m, _ in found]
    if found and all(m == materials[0] for m in materials):
        reading.values["floor_wall_material"] = materials[0]
        reading.read_from["floor_wall_material"] = places(frozenset().union(*(a for _, a in found)))
    elif found:
        why = Message(
            "the program's vertex arrays have different materials: {materials}", materials=str(materials)
        )
        reading.fail("floor_wall_material", why)
    elif reasons:
        reading.fail("floor_wall_material", reasons[0])
    else:
        lost = [v.why for k, v in attribs.items() if k[1] == "?" and isinstance(v, Unknown)]
        why = _no_floor(lost[0] if lost else None, " and ".join(missing))
        reading.fail("floor_wall_material", why)


def _no_floor(cause: str | None, missing: str) -> str:
    """Why no vertex array of the floor was found: what was lost, the files that are missing."""
    if cause is not None and missing:
        return Message(
            "no vertex array of the floor (its own positions and a material) was found ({cause}); "
            "{files} is not in the files read",
            cause=cause,
            files=missing,
        )
    if cause is not None:
        return Message(
            "no vertex array of the floor (its own positions and a material) was found ({cause})", cause=cause
        )
    if missing:
        return Message(
            "no vertex array of the floor (its own positions and a material) was found; {files} is not in "
            "the files read",
            files=missing,
        )
    return N_("no vertex array of the floor (its own positions and a material) was found")


def _vertex_material(
    state: State, attribs: dict[Any, Value], vao: Any
) -> tuple[dict[str, Any], At, str | None]:
    material: dict[str, Any] = {}
    at = NOWHERE
    for key, attribute in MATERIAL_ATTRIBUTES.items():
        data = _data(state, attribs.get(("attrib", vao, attribute)))
        if isinstance(data, str):
            return material, at, Message("{attribute}: {why}", attribute=attribute, why=data)
        rows, where = data
        distinct = list(dict.fromkeys(rows))
        if len(distinct) > 1:
            return (
                material,
                at,
                Message(
                    "the floor and wall vertices get different {attribute}: {first} and {second}",
                    attribute=attribute,
                    first=_shown(distinct[0]),
                    second=_shown(distinct[1]),
                ),
            )
        row = distinct[0]
        material[key] = row[0] if key == "shin" else list(row)
        at = at | where
    return material, at, None


def _data(state: State, entry: Value | None) -> tuple[list[tuple[float, ...]], At] | str:
    """The vertices of an attribute (`size` numbers each), or why they cannot be read."""
    if entry is None:
        return N_("not set")
    if not isinstance(entry, Arr):
        return entry.why if isinstance(entry, Unknown) else N_("not set")
    buffer, size = entry.items
    data = state.gl.get(("buffer", buffer.x)) if isinstance(buffer, Num) else None
    if data is None or not isinstance(size, Num) or size.x < 1:
        return N_("its buffer is never filled")
    numbers = flat(data)
    if isinstance(numbers, Unknown):
        return numbers.why
    n = int(size.x)
    if any(math.isnan(x) for x in numbers):
        return N_("it is fed a vector that is never set")
    if not numbers or len(numbers) % n:
        return Message("its {count} numbers are not whole vertices of {size}", count=len(numbers), size=n)
    return [tuple(numbers[i : i + n]) for i in range(0, len(numbers), n)], at_of(data)


def places(at: At) -> str:
    """Where values came from: `MyGLWidget.cpp:45-48, 52; BL3GLWidget.cpp:80`."""
    lines: dict[str, set[int]] = {}
    for file, first, last in at:
        lines.setdefault(file, set()).update(range(first, last + 1))
    parts = []
    for file in sorted(lines):
        numbers = sorted(lines[file])
        spans: list[list[int]] = []
        for n in numbers:
            if spans and n == spans[-1][1] + 1:
                spans[-1][1] = n
            else:
                spans.append([n, n])
        shown = [f"{a}" if a == b else f"{a}-{b}" for a, b in spans]
        parts.append(f"{file}:{', '.join(shown[:6])}{', ...' if len(shown) > 6 else ''}")
    return "; ".join(parts)
