"""The values a student set on the C++ side (MyGLWidget), given as JSON; every key optional.

{"floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100},
 "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]},
 "uniform_names": {"light_position": "posFocus", "light_color": "colorFocus",
                   "ambient_light": "llumAmbient"},
 "light_position_space": "SCA"}
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grader.engine.model import Material
from grader.engine.scene import Vec3
from grader.errors import InvalidWidget

WIDGET_FILE = "widget.json"
"""Where a submission keeps its widget values."""
_KEYS = {"floor_wall_material", "key_moves", "uniform_names", "light_position_space"}
_ROLES = ("light_position", "light_color", "ambient_light")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")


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


def _number(value: Any, where: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidWidget(f"{where} must be a number, got {json.dumps(value)}")
    if not low <= value <= high:
        raise InvalidWidget(f"{where} must be between {low:g} and {high:g}, got {value:g}")
    return float(value)


def _vector(value: Any, where: str, low: float, high: float) -> Vec3:
    if not isinstance(value, list) or len(value) != 3:
        raise InvalidWidget(f"{where} must be a list of 3 numbers, got {json.dumps(value)}")
    x, y, z = (_number(v, f"{where}[{i}]", low, high) for i, v in enumerate(value))
    return (x, y, z)


def _table(value: Any, where: str, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InvalidWidget(f"{where} must be an object, got {json.dumps(value)}")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise InvalidWidget(f"unknown key {unknown[0]!r} in {where}; allowed: {', '.join(sorted(allowed))}")
    return value


def parse_widget(data: Any) -> Widget:
    """Validates widget values (already decoded from JSON); raises InvalidWidget saying why."""
    if data is None:
        return Widget()
    top = _table(data, "the widget values", _KEYS)
    material = None
    if "floor_wall_material" in top:
        raw = _table(top["floor_wall_material"], "floor_wall_material", {"amb", "diff", "spec", "shin"})
        missing = [k for k in ("amb", "diff", "spec", "shin") if k not in raw]
        if missing:
            raise InvalidWidget(f"floor_wall_material is missing {', '.join(missing)}")
        material = Material(
            name="student floor/wall",
            amb=_vector(raw["amb"], "floor_wall_material.amb", 0.0, 1.0),
            diff=_vector(raw["diff"], "floor_wall_material.diff", 0.0, 1.0),
            spec=_vector(raw["spec"], "floor_wall_material.spec", 0.0, 1.0),
            shin=_number(raw["shin"], "floor_wall_material.shin", 0.0, 10000.0),
        )
    moves = None
    if "key_moves" in top:
        raw = _table(top["key_moves"], "key_moves", {"K", "L"})
        moves = {k: _vector(v, f"key_moves.{k}", -10.0, 10.0) for k, v in raw.items()}
    names: dict[str, str] = {}
    if "uniform_names" in top:
        raw = _table(top["uniform_names"], "uniform_names", set(_ROLES))
        for role, name in raw.items():
            if not isinstance(name, str) or not _IDENTIFIER.match(name):
                raise InvalidWidget(f"uniform_names.{role} must be a GLSL identifier, got {json.dumps(name)}")
            names[role] = name
    space = top.get("light_position_space")
    if space is not None and space not in ("SCA", "SCO"):
        raise InvalidWidget(f'light_position_space must be "SCA" or "SCO", got {json.dumps(space)}')
    return Widget(material, moves, names, space)


def load_widget_text(text: str) -> Widget:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidWidget(
            f"the widget values are not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})"
        ) from None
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
