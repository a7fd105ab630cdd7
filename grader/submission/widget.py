"""The values a student set on the C++ side (MyGLWidget), given as JSON; every key optional.
uniform_names gives the uniform the program sets in each role (light_position, light_color,
ambient_light, normal_matrix, proj, view, model), as GLSL names it (a struct's member, an array's).

{"floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100},
 "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]},
 "uniform_names": {"light_position": "focus.pos", "light_color": "focus.col",
                   "ambient_light": "llumAmbient", "normal_matrix": "matNormal"},
 "light_position_space": "SCA"}
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, Strict, StringConstraints, ValidationError

from grader.engine.model import Material
from grader.engine.scene import Vec3
from grader.errors import InvalidWidget

WIDGET_FILE = "widget.json"
"""Where a submission keeps its widget values."""


@dataclass(frozen=True)
class Widget:
    floor_wall_material: Material | None = None
    key_moves: dict[str, Vec3] | None = None
    uniform_names: dict[str, str] = field(default_factory=dict)
    light_position_space: str | None = None  # "SCA", "SCO" or None (detect)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.floor_wall_material is not None:
            m = self.floor_wall_material
            out["floor_wall_material"] = {
                "amb": list(m.amb),
                "diff": list(m.diff),
                "spec": list(m.spec),
                "shin": m.shin,
            }
        if self.key_moves is not None:
            out["key_moves"] = {k: list(v) for k, v in self.key_moves.items()}
        if self.uniform_names:
            out["uniform_names"] = dict(self.uniform_names)
        if self.light_position_space is not None:
            out["light_position_space"] = self.light_position_space
        return out


def _number(low: float, high: float) -> Any:
    """A JSON number (not true, "1", NaN or Infinity) from `low` to `high`; the range is checked
    first, so that a 400-digit integer is compared rather than overflowed."""

    def check(value: Any) -> Any:
        if type(value) in (int, float) and value == value and not low <= value <= high:  # (NaN != NaN)
            raise ValueError(f"must be between {low:g} and {high:g}")
        return value

    return Annotated[float, Strict(), Field(allow_inf_nan=False), BeforeValidator(check)]


def _three(value: Any) -> Any:  # before the numbers are checked, as [1, 2]'s fault is its length
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ValueError("must be a list of 3 numbers")
    return value


Colour = Annotated[tuple[_number(0, 1), _number(0, 1), _number(0, 1)], BeforeValidator(_three)]
Move = Annotated[tuple[_number(-10, 10), _number(-10, 10), _number(-10, 10)], BeforeValidator(_three)]
_NAME = r"[A-Za-z_][A-Za-z0-9_]{0,63}(\[[0-9]{1,3}\])?"
UniformPath = Annotated[str, StringConstraints(strict=True, pattern=rf"^{_NAME}(\.{_NAME}){{0,3}}$")]
"""A uniform as GLSL names it: posFocus, a struct's member focus.pos, an array's lights[0].pos."""


class _Values(BaseModel):  # a key left out is None; an explicit null is checked (and refused)
    model_config = ConfigDict(extra="forbid", frozen=True)


class MaterialValues(_Values):
    amb: Colour
    diff: Colour
    spec: Colour
    shin: _number(0, 10000)


class KeyMoves(_Values):
    K: Move = None
    L: Move = None


class UniformNames(_Values):
    light_position: UniformPath = None
    light_color: UniformPath = None
    ambient_light: UniformPath = None
    normal_matrix: UniformPath = None
    proj: UniformPath = None
    view: UniformPath = None
    model: UniformPath = None


class WidgetValues(_Values):
    floor_wall_material: MaterialValues = None
    key_moves: KeyMoves = None
    uniform_names: UniformNames = None
    light_position_space: Literal["SCA", "SCO"] | None = None


WIDGET_KEYS = tuple(WidgetValues.model_fields)
"""The widget values' keys, in the order reports write them."""


_MUST_BE = {
    **dict.fromkeys(("float_type", "finite_number"), "must be a number"),
    **dict.fromkeys(
        ("string_type", "string_pattern_mismatch"),
        "must be a uniform name as GLSL writes it (posFocus, focus.pos, lights[0].pos)",
    ),
    "model_type": "must be an object",
}
_RANK = {"extra_forbidden": 0, "missing": 1}


def _shown(value: Any) -> str:
    """`value` as JSON, cut short (a hostile one can be huge, or nested 5,000 deep)."""
    try:
        text = json.dumps(value)
    except (RecursionError, ValueError, TypeError):
        return "a value too deep or too long to show"
    return text if len(text) <= 40 else text[:36] + "..."


def _where(loc: Any) -> str:
    text = "".join(f"[{part}]" if isinstance(part, int) else f".{part}" for part in loc).lstrip(".")
    return text or "the widget values"


def _invalid(exc: ValidationError) -> InvalidWidget:
    """The first error in one line: unknown keys, then missing ones, then the others; outer first."""
    errors = exc.errors(include_url=False)
    first = min(errors, key=lambda e: (_RANK.get(e["type"], 2), len(e["loc"])))
    kind, loc, parent = first["type"], first["loc"], first["loc"][:-1]
    if kind == "extra_forbidden":
        model: Any = WidgetValues
        for part in parent:
            model = model.model_fields[part].annotation
        allowed = ", ".join(sorted(model.model_fields))
        return InvalidWidget(f"unknown key {loc[-1]!r} in {_where(parent)}; allowed: {allowed}")
    if kind == "missing":
        missing = [str(e["loc"][-1]) for e in errors if e["type"] == "missing" and e["loc"][:-1] == parent]
        return InvalidWidget(f"{_where(parent)} is missing {', '.join(missing)}")
    # Else our checks' words, or pydantic's ("Input should be 'SCA' or 'SCO'") with JSON's quotes.
    what = _MUST_BE.get(kind) or str(first.get("ctx", {}).get("error") or first["msg"])
    what = what.replace("Input should be", "must be").replace("'", '"')
    return InvalidWidget(f"{_where(loc)} {what}, got {_shown(first['input'])}")


def parse_widget(data: Any) -> Widget:
    """Validates widget values (already decoded from JSON); raises InvalidWidget saying why."""
    if data is None:
        return Widget()
    try:
        values = WidgetValues.model_validate(data)
    except ValidationError as exc:
        raise _invalid(exc) from None
    m, moves, names = values.floor_wall_material, values.key_moves, values.uniform_names
    material = None if m is None else Material("student floor/wall", m.amb, m.diff, m.spec, m.shin)
    return Widget(  # the keys in the order given, which the reports' JSON keeps
        material,
        None if moves is None else {key: getattr(moves, key) for key in data["key_moves"]},
        {} if names is None else {role: getattr(names, role) for role in data["uniform_names"]},
        values.light_position_space,
    )


def load_widget_text(text: str) -> Widget:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidWidget(
            f"the widget values are not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})"
        ) from None
    except RecursionError:
        raise InvalidWidget("the widget values are nested too deeply") from None
    except ValueError:  # an integer of thousands of digits
        raise InvalidWidget("the widget values hold a number with too many digits") from None
    return parse_widget(data)


def load_widget_bytes(data: bytes, name: str = WIDGET_FILE) -> Widget:
    """Widget values from a file's bytes; raises InvalidWidget naming the file."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidWidget(f"{name} is not UTF-8 text") from None
    try:
        return load_widget_text(text)
    except InvalidWidget as exc:
        raise InvalidWidget(f"{name}: {exc}") from None


def load_widget_file(path: Path) -> Widget:
    """Widget values from a JSON file; raises InvalidWidget naming the file."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InvalidWidget(f"cannot read the widget file {path}: {exc}") from None
    return load_widget_bytes(data, str(path))
