"""The scene the skeleton program draws, and the host state one draw of it depends on.

Matrices are computed the way the C++ program computes them, with glm (PyGLM) in float32.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from pyglm import glm

from grader.engine.model import Material, Model, read_obj
from grader.errors import SceneError
from grader.i18n import Joined, Message, Point
from grader.schemas import SceneSpec, validated

Vec3 = tuple[float, float, float]
OBJECTS = ("figure", "floor", "wall")
# What is drawn: the floor and the wall share their TG and material, so they are one draw.
DRAWN = ("figure", "room")


@dataclass(frozen=True)
class Samples:
    """The vertices of one drawn object that are shaded, captured and compared: its distinct
    ones. A vertex shader's outputs depend on its inputs alone, so a corner that several of
    Patricio's triangles share (each drawn vertex is one triangle corner) is shaded once, and
    counts for as many drawn vertices as it stands for."""

    rows: np.ndarray  # (k,) the drawn row of each distinct vertex, its first, in drawn order
    weight: np.ndarray  # (k,) int, how many drawn vertices it stands for
    of_row: np.ndarray  # (n,) the sample each drawn vertex is a copy of

    def __post_init__(self) -> None:
        for array in (self.rows, self.weight, self.of_row):
            array.flags.writeable = False  # shared by every capture and Lighting

    @classmethod
    def distinct(cls, *columns: np.ndarray) -> Samples:
        """The distinct rows of the given per-vertex columns, compared bit for bit."""
        raw = np.hstack(
            [np.ascontiguousarray(c, dtype=np.float32).reshape(len(c), -1).view(np.uint32) for c in columns]
        )
        _, first, inverse, counts = np.unique(
            raw, axis=0, return_index=True, return_inverse=True, return_counts=True
        )
        order = np.argsort(first)
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        return cls(rows=first[order], weight=counts[order], of_row=rank[inverse.reshape(-1)])

    @classmethod
    def every(cls, count: int) -> Samples:
        rows = np.arange(count)
        return cls(rows=rows, weight=np.ones(count, dtype=np.int64), of_row=rows.copy())


def material_from(table: dict[str, Any], name: str) -> Material:
    try:
        return Material(
            name=name,
            amb=_vec3(table["amb"]),
            diff=_vec3(table["diff"]),
            spec=_vec3(table["spec"]),
            shin=float(table["shin"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneError(f"material {name!r}: needs amb, diff, spec (3 numbers) and shin") from exc


def _vec3(value: Any) -> Vec3:
    x, y, z = (float(v) for v in value)
    return (x, y, z)


@dataclass(frozen=True)
class ShaderNames:
    """The names under which the program sets each thing, as students spell them."""

    attributes: dict[str, int]
    normal_matrix: tuple[str, ...]
    light_position: tuple[str, ...]
    light_color: tuple[str, ...]
    ambient_light: tuple[str, ...]


@dataclass(frozen=True)
class Scene:
    """Patricio (or the project's figure), the floor and the wall, the camera and the light."""

    figure: Model
    floor_positions: np.ndarray
    floor_normal: Vec3
    wall_positions: np.ndarray
    wall_normal: Vec3
    default_floor_material: Material
    reference_plastic: Material
    light_position: Vec3
    light_color: Vec3
    ambient_light: Vec3
    radius: float
    fov_degrees: float
    aspect: float
    clear_color: Vec3
    names: ShaderNames
    model_path: Path
    # Caches of what the fields above give; not init fields, so a scene made by replace() starts
    # them empty.
    _attributes: dict[tuple[object, ...], dict[str, np.ndarray]] = field(
        default_factory=dict, init=False, compare=False, repr=False
    )
    _samples: dict[str, Samples] = field(default_factory=dict, init=False, compare=False, repr=False)

    @classmethod
    def load(
        cls, scenes_dir: Path, model_path: Path | None = None, read_model: Callable[[Path], Model] = read_obj
    ) -> Scene:
        """The scene of `scenes_dir`/scene.toml, with `model_path`'s model if given; `read_model`
        reads the OBJ (`store.stored_model` keeps what it read on disk)."""
        path = scenes_dir / "scene.toml"
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
            validated(data, str(path), SceneSpec)
            model_file = model_path or (scenes_dir / data["model"]["path"])
            camera, light, fw, names = data["camera"], data["light"], data["floor_wall"], data["interface"]
            return cls(
                figure=read_model(Path(model_file)),
                floor_positions=np.array(fw["floor"]["vertices"], dtype=np.float32),
                floor_normal=_vec3(fw["floor"]["normal"]),
                wall_positions=np.array(fw["wall"]["vertices"], dtype=np.float32),
                wall_normal=_vec3(fw["wall"]["normal"]),
                default_floor_material=material_from(fw["material"], "floor/wall default"),
                reference_plastic=material_from(fw["reference_plastic"], "blue plastic"),
                light_position=_vec3(light["position"]),
                light_color=_vec3(light["color"]),
                ambient_light=_vec3(light["ambient"]),
                radius=float(camera["radius"]),
                fov_degrees=float(camera["fov_degrees"]),
                aspect=float(camera["aspect"]),
                clear_color=_vec3(camera["clear_color"]),
                names=ShaderNames(
                    attributes=dict(names["attributes"]),
                    normal_matrix=tuple(names["normal_matrix_names"]),
                    light_position=tuple(names["light_position_names"]),
                    light_color=tuple(names["light_color_names"]),
                    ambient_light=tuple(names["ambient_light_names"]),
                ),
                model_path=Path(model_file),
            )
        except (OSError, KeyError, TypeError, ValueError, tomllib.TOMLDecodeError) as exc:
            raise SceneError(f"{path}: {exc}") from exc

    @cached_property
    def base_tg(self) -> glm.mat4:
        """The skeleton's TG: scale to 2 units tall, centred at the origin (feet at y = -1)."""
        low = self.figure.positions.min(axis=0).astype(np.float64)
        high = self.figure.positions.max(axis=0).astype(np.float64)
        centre = (low + high) / 2
        if not high[1] > low[1]:
            raise SceneError(f"{self.model_path}: the model has no height, so TG cannot scale it")
        scale = 2.0 / float(high[1] - low[1])
        tg = glm.scale(glm.mat4(1.0), glm.vec3(scale))
        return glm.translate(tg, -glm.vec3(*centre))

    def part(self, obj: str) -> tuple[str, slice]:
        """The draw an object is part of, and its rows in that draw's outputs."""
        if obj == "figure":
            return "figure", slice(None)
        floor = len(self.floor_positions)
        if obj == "floor":
            return "room", slice(0, floor)
        if obj == "wall":
            return "room", slice(floor, floor + len(self.wall_positions))
        return obj, slice(None)

    def samples(self, obj: str) -> Samples:
        """The sample vertices of a drawn object: Patricio's distinct vertices (position, normal
        and material), every vertex of the floor and the wall (12 in all)."""
        found = self._samples.get(obj)
        if found is None:
            if obj == "figure":
                figure = self.figure
                found = Samples.distinct(figure.positions, figure.normals, figure.material_index)
            elif obj == "room":
                found = Samples.every(len(self.floor_positions) + len(self.wall_positions))
            else:
                raise ValueError(f"{obj!r} is not drawn on its own; its draw is {self.part(obj)[0]!r}")
            self._samples[obj] = found
        return found

    def weights(self, obj: str) -> np.ndarray:
        """How many drawn vertices each sample of `obj` (figure, floor or wall) stands for."""
        drawn, rows = self.part(obj)
        return self.samples(drawn).weight[rows]

    def drawn_row(self, obj: str, sample: int) -> int:
        """The drawn vertex (row of the arrays the program uploads) a sample of `obj` stands for."""
        if obj == "figure":
            return int(self.samples("figure").rows[sample])
        return sample

    def attributes(self, state: HostState, obj: str, distinct: bool = False) -> dict[str, np.ndarray]:
        """`state.attributes(self, obj)`, made once per distinct material setting: the same
        read-only arrays come back, so the GL side uploads each once. With `distinct`, only the
        rows of Patricio's sample vertices (the floor and the wall keep all theirs)."""
        if obj == "figure":
            key: tuple[object, ...] = (
                obj,
                state.figure_specular,
                state.model_ambient,
                state.model_specular,
                state.model_shininess,
            )
        else:
            key = (obj, state.figure_specular, state.floor_wall_material)
        distinct = distinct and obj == "figure"
        found = self._attributes.get((distinct, key))
        if found is None:
            if len(self._attributes) > 256:
                self._attributes.clear()
            if distinct:
                rows = self.samples(obj).rows
                found = {name: array[rows] for name, array in self.attributes(state, obj).items()}
            else:
                found = state.attributes(self, obj)
            for array in found.values():
                array.flags.writeable = False
            self._attributes[(distinct, key)] = found
        return found

    def proj(self) -> glm.mat4:
        return glm.perspective(glm.radians(self.fov_degrees), self.aspect, self.radius, 3.0 * self.radius)


@dataclass(frozen=True, kw_only=True)
class HostState:
    """Everything the program sets for one draw of the scene: camera, model transform,
    materials and light. Exercises derive their variants as host states."""

    label: str = "default"
    variant: str = "default"
    angle_y: float = 0.0
    angle_x: float = 0.0
    model_rotation: tuple[float, Vec3] | None = None  # (degrees, axis)
    model_scale: Vec3 = (1.0, 1.0, 1.0)
    figure_specular: bool = True
    model_ambient: tuple[Vec3, ...] | None = None  # per figure material
    model_specular: tuple[Vec3, ...] | None = None
    model_shininess: tuple[float, ...] | None = None
    floor_wall_material: Material
    light_position: Vec3 = (1.0, 1.0, 1.0)  # always in SCA
    light_color: Vec3 = (0.8, 0.8, 0.8)
    ambient_light: Vec3 = (0.2, 0.2, 0.2)

    def __hash__(self) -> int:
        # States key every cache of a grading, thousands of lookups each: hashed once.
        found = self.__dict__.get("_hash")
        if found is None:
            found = hash(tuple(getattr(self, f.name) for f in fields(self)))
            self.__dict__["_hash"] = found
        return found

    def __getstate__(self) -> dict[str, Any]:
        # A string's hash differs from one process to the next: a pickled state hashes anew.
        return {k: v for k, v in self.__dict__.items() if k != "_hash"}

    def view(self, scene: Scene) -> glm.mat4:
        view = glm.translate(glm.mat4(1.0), glm.vec3(0.0, 0.0, -2.0 * scene.radius))
        view = glm.rotate(view, glm.radians(self.angle_x), glm.vec3(1.0, 0.0, 0.0))
        return glm.rotate(view, -glm.radians(self.angle_y), glm.vec3(0.0, 1.0, 0.0))

    def tg(self, scene: Scene, obj: str) -> glm.mat4:
        if obj != "figure":
            return glm.mat4(1.0)
        extra = glm.mat4(1.0)
        if self.model_rotation is not None:
            angle, axis = self.model_rotation
            extra = glm.rotate(extra, glm.radians(angle), glm.normalize(glm.vec3(*axis)))
        extra = glm.scale(extra, glm.vec3(*self.model_scale))
        return extra * scene.base_tg

    def attributes(self, scene: Scene, obj: str) -> dict[str, np.ndarray]:
        """Per-vertex arrays the program uploads for `obj` (float32, one row per vertex)."""
        if obj == "figure":
            model = scene.figure
            arrays = model.material_arrays()
            index = model.material_index
            if self.model_ambient is not None:
                arrays["matamb"] = np.array(self.model_ambient, dtype=np.float32)[index]
            if self.model_specular is not None:
                arrays["matspec"] = np.array(self.model_specular, dtype=np.float32)[index]
            if self.model_shininess is not None:
                arrays["matshin"] = np.array(self.model_shininess, dtype=np.float32)[index]
            if not self.figure_specular:
                arrays["matspec"] = np.zeros_like(arrays["matspec"])
            arrays["vertex"] = model.positions
            arrays["normal"] = model.normals
        elif obj == "room":
            parts = [self.attributes(scene, "floor"), self.attributes(scene, "wall")]
            arrays = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
        else:
            positions = scene.floor_positions if obj == "floor" else scene.wall_positions
            normal = scene.floor_normal if obj == "floor" else scene.wall_normal
            n = positions.shape[0]
            m = self.floor_wall_material
            spec = m.spec if self.figure_specular else (0.0, 0.0, 0.0)
            arrays = {
                "vertex": positions,
                "normal": np.tile(np.array(normal, dtype=np.float32), (n, 1)),
                "matamb": np.tile(np.array(m.amb, dtype=np.float32), (n, 1)),
                "matdiff": np.tile(np.array(m.diff, dtype=np.float32), (n, 1)),
                "matspec": np.tile(np.array(spec, dtype=np.float32), (n, 1)),
                "matshin": np.full(n, m.shin, dtype=np.float32),
            }
        arrays["matshin"] = arrays["matshin"].reshape(-1, 1)
        return arrays

    def light_position_sco(self, scene: Scene) -> Vec3:
        p = self.view(scene) * glm.vec4(*self.light_position, 1.0)
        return (p.x, p.y, p.z)

    def describe(self) -> str:
        """The state in a report's words (the variant's label stays its name)."""
        parts = [self.label]
        if self.angle_y or self.angle_x:
            parts.append(Message("camera angleY {y:.0f}°, angleX {x:.0f}°", y=self.angle_y, x=self.angle_x))
        if self.model_rotation is not None:
            parts.append(Message("model rotated {angle:.0f}°", angle=self.model_rotation[0]))
        if self.model_scale != (1.0, 1.0, 1.0):
            parts.append(Message("scale {scale:.2f}", scale=Point(self.model_scale)))
        return Joined("; ", parts)


def mat_to_numpy(m: glm.mat4 | glm.mat3) -> np.ndarray:
    """glm matrix as a numpy array in mathematical layout (row i, column j)."""
    return np.array(m, dtype=np.float64)
