"""What the data files in scenes/ may say (the scene, each exercise, the known mistakes), checked
when they are loaded (pydantic): an unknown key, a value of the wrong type, a range that cannot
be sampled, a key that is not K or L, a concept that does not exist. Each is a SceneError naming
the file, the key and the fix, never ignored."""

from __future__ import annotations

from typing import Annotated, Any, Literal, TypeVar

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from grader.errors import SceneError
from grader.explain.knobs import CONCEPTS

CHECK_KINDS = ("capture", "image", "floor_wall_material", "keys", "light_uniforms")
SAMPLE_SELECTORS = ("all", "lit", "diffuse", "specular", "shadow", "backlit")
LIGHT_CLEARANCE = 1.3
"""A variant's light keeps this far from the origin, off the figure (|p| < ~1)."""


def _range(bounds: tuple[float, float]) -> tuple[float, float]:
    if not bounds[0] <= bounds[1]:
        raise ValueError(f"the range {list(bounds)} is empty: write [low, high] with low <= high")
    return bounds


def _light_box(box: tuple[Range, Range, Range]) -> tuple[Range, Range, Range]:
    corner = sum(max(abs(low), abs(high)) ** 2 for low, high in box) ** 0.5
    if corner <= LIGHT_CLEARANCE * 1.05:
        raise ValueError(f"no light position in this box is {LIGHT_CLEARANCE} away from the figure: widen it")
    return box


def _positive(bounds: tuple[float, float]) -> tuple[float, float]:
    if not bounds[0] > 0:
        raise ValueError("a scale must be above 0")
    return bounds


def _not_negative(bounds: tuple[float, float]) -> tuple[float, float]:
    if not bounds[0] >= 0:
        raise ValueError("a shininess cannot be negative")
    return bounds


def _presses(keys: str) -> str:
    if not keys or set(keys) - {"K", "L"}:
        raise ValueError("presses are the letters K and L, e.g. 'KKKLL'")
    return keys


Range = Annotated[tuple[float, float], AfterValidator(_range)]
Vec3 = tuple[float, float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


class HostSpec(_Strict):
    light_position: Vec3 | None = None
    light_color: Vec3 | None = None
    ambient_light: Vec3 | None = None
    figure_specular: bool = True
    floor_wall_material: Literal["default", "widget"] = "default"
    default_key_step: Annotated[float, Field(gt=0)] = 0.1


class VariantSpec(_Strict):
    name: str
    count: Annotated[int, Field(ge=1)] | None = None
    angle_y: Range | None = None
    angle_x: Range | None = None
    rotate: Range | None = None
    scale: Annotated[Range, AfterValidator(_positive)] | None = None
    model_ambient: Range | None = None
    model_specular: Range | None = None
    model_shininess: Annotated[Range, AfterValidator(_not_negative)] | None = None
    light_position: Annotated[tuple[Range, Range, Range], AfterValidator(_light_box)] | None = None
    light_color: Range | None = None
    ambient_light: Range | None = None
    presses: Annotated[str, AfterValidator(_presses)] | None = None
    capture_every: Annotated[int, Field(ge=1)] | None = None


class CheckSpec(_Strict):
    name: str
    title: str | None = None
    points: Annotated[float, Field(ge=0)] = 1.0
    kind: Literal[CHECK_KINDS] = "capture"  # type: ignore[valid-type]
    variants: list[str] = ["default"]
    objects: list[Literal["figure", "floor", "wall"]] = ["figure", "floor", "wall"]
    where: Literal[SAMPLE_SELECTORS] = "all"  # type: ignore[valid-type]
    quantity: Literal["color", "position"] = "color"
    message: str = ""
    owns: list[Literal[CONCEPTS]] = []  # type: ignore[valid-type]


class ExerciseSpec(_Strict):
    number: Annotated[int, Field(ge=1)]
    title: str
    reference: str
    summary: str = ""
    host: HostSpec = HostSpec()
    variant: list[VariantSpec] = [VariantSpec(name="default")]
    check: list[CheckSpec] = []


class MaterialSpec(_Strict):
    amb: Vec3
    diff: Vec3
    spec: Vec3
    shin: Annotated[float, Field(ge=0)]


class QuadSpec(_Strict):
    vertices: Annotated[list[Vec3], Field(min_length=3)]
    normal: Vec3


class FloorWallSpec(_Strict):
    material: MaterialSpec
    reference_plastic: MaterialSpec
    floor: QuadSpec
    wall: QuadSpec


class CameraSpec(_Strict):
    radius: Annotated[float, Field(gt=0)]
    fov_degrees: Annotated[float, Field(gt=0, lt=180)]
    aspect: Annotated[float, Field(gt=0)]
    clear_color: Vec3


class LightSpec(_Strict):
    position: Vec3
    color: Vec3
    ambient: Vec3


class InterfaceSpec(_Strict):
    attributes: dict[str, Annotated[int, Field(ge=1, le=4)]]
    normal_matrix_names: list[str]
    light_position_names: list[str]
    light_color_names: list[str]
    ambient_light_names: list[str]


class ModelSpec(_Strict):
    path: str


class SceneSpec(_Strict):
    model: ModelSpec
    camera: CameraSpec
    light: LightSpec
    floor_wall: FloorWallSpec
    interface: InterfaceSpec


class MistakeSpec(_Strict):
    id: str
    title: str
    message: str = ""
    replace: list[tuple[str, str]] = []
    source: str | None = None


class MistakesSpec(_Strict):
    mistake: list[MistakeSpec] = []


Spec = TypeVar("Spec", bound=BaseModel)


def validated(data: dict[str, Any], where: str, spec: type[Spec] = ExerciseSpec) -> Spec:  # type: ignore[assignment]
    """A data file's content, checked against its spec (an exercise's by default); a SceneError
    says what is wrong, where, and the fix."""
    try:
        return spec.model_validate(data)
    except ValidationError as error:
        problems = []
        for problem in error.errors():
            key = ".".join(_key(data, problem["loc"]))
            fix = (
                "remove it or check its spelling"
                if problem["type"] == "extra_forbidden"
                else problem["msg"].removeprefix("Value error, ")
            )
            problems.append(f"{key}: {fix}")
        raise SceneError(f"{where}: " + "; ".join(problems)) from None


def _key(data: Any, loc: tuple[Any, ...]) -> list[str]:
    """A location as a teacher reads it: check[2] is written as the check's name."""
    out: list[str] = []
    node = data
    for part in loc:
        if isinstance(part, int) and isinstance(node, list):
            item = node[part] if part < len(node) else None
            name = (item.get("name") or item.get("id")) if isinstance(item, dict) else None
            out[-1] = f"{out[-1]} {name!r}" if name else f"{out[-1]}[{part}]"
            node = item
        else:
            out.append(str(part))
            node = node.get(part) if isinstance(node, dict) else None
    return out
