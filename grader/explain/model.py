"""The lab's lighting as a family of models, in float64 numpy: the reference's formula with the
knobs students turn (where the light is and in which space it is taken, how the normal is
transformed, which vectors are normalized, reflect's arguments, the guards, which material and
colour feed each term, the shininess, Blinn-Phong, gl_Position's matrices). `Knobs()` is the
reference itself; tests hold it to `grader.oracle.evaluate`.

The model is evaluated over a `Stack`: the sample vertices of many draws (host states and
objects) side by side, one row each, so that a candidate mistake is judged on every captured
sample with a few array operations."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from grader import oracle_inputs
from grader.engine.scene import HostState, Scene
from grader.oracle import camera

Vec3 = tuple[float, float, float]
NormalTransform = Literal["normal_matrix", "model_view", "transpose", "row_vector", "object", "world"]
LightMatrix = Literal["view", "none", "view_tg", "twice"]
LightVector = Literal["sco", "object", "direction"]
ViewVector = Literal["eye", "flipped", "world_origin"]
Reflect = Literal["-L,N", "L,N", "N,L"]
Material = Literal["matamb", "matdiff", "matspec"]
AmbientTerm = Literal["matamb", "none", "plain", "matdiff"]
PositionOrder = Literal["proj_view_tg", "proj_tg_view", "view_proj_tg", "tg_view_proj", "view_tg", "proj_tg"]


@dataclass(frozen=True)
class Knobs:
    """One way of computing the lab's vertex colour and position; the defaults are the handout's."""

    light_position: Vec3 | None = None
    """A light fixed at this place whatever the program sets; None: the program's."""
    light_matrix: LightMatrix = "view"
    """What takes the light's position to SCO."""
    light_vector: LightVector = "sco"
    """L from the vertex to the light in SCO, from the raw vertex to the raw light, or the light's
    position used as a direction."""
    light_color: Vec3 | None = None
    """A light colour fixed whatever the program sets; None: the program's."""
    ambient_light: Vec3 | None = None
    """An ambient light fixed whatever the program sets; None: the program's."""
    diffuse_light_color: bool = True
    specular_light_color: bool = True
    normal: NormalTransform = "normal_matrix"
    normalize_normal: bool = True
    normalize_l: bool = True
    flip_l: bool = False
    view_vector: ViewVector = "eye"
    normalize_v: bool = True
    reflect: Reflect = "-L,N"
    diffuse_guard: bool = True
    specular_guard_nl: bool = True
    specular_guard_rv: bool = True
    shininess_guard: bool = True
    """No specular term where matshin == 0 (without it, pow(x, 0) is 1, and pow(0, 0) undefined)."""
    ambient: AmbientTerm = "matamb"
    diffuse_material: Material = "matdiff"
    specular_material: Material = "matspec"
    specular: bool = True
    shininess: float | None = None
    """A fixed exponent in place of matshin; None: matshin."""
    blinn: bool = False
    """pow(dot(N, H), shininess) with the half vector H = normalize(L + V)."""
    position: PositionOrder = "proj_view_tg"
    lit: bool = True
    """False: the skeleton's fcolor = matdiff, no lighting at all."""


# float32's largest value: past it the GPU's pow() is Inf (and 0 * Inf is NaN).
FLOAT32_MAX = float(np.finfo(np.float32).max)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _normalize(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.sqrt(_dot(v, v))[..., None]


def _apply(matrices: np.ndarray, group: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Each row's vector times its draw's matrix (matrices: (g, k, k), one per draw)."""
    return np.einsum("nij,nj->ni", matrices[group], vectors)


@dataclass
class Stack:
    """The sample vertices of several draws, one row each, with what the program sets for
    each draw (its matrices and light); derived arrays are kept as the knobs ask for them."""

    group: np.ndarray  # (n,) the draw each row belongs to
    vertex: np.ndarray  # (n, 3) object space
    normal: np.ndarray  # (n, 3) object space
    matamb: np.ndarray
    matdiff: np.ndarray
    matspec: np.ndarray
    matshin: np.ndarray  # (n,)
    views: np.ndarray  # (g, 4, 4)
    tgs: np.ndarray  # (g, 4, 4)
    proj: np.ndarray  # (4, 4)
    lights: np.ndarray  # (g, 3) the program's light, in SCA
    light_colors: np.ndarray  # (g, 3)
    ambient_lights: np.ndarray  # (g, 3)
    _kept: dict[object, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.group)

    def kept(self, key: object, make: object) -> np.ndarray:
        found = self._kept.get(key)
        if found is None:
            found = make()  # type: ignore[operator]
            self._kept[key] = found
        return found

    @property
    def vertex_h(self) -> np.ndarray:
        return self.kept("vertex_h", lambda: np.c_[self.vertex, np.ones(len(self.vertex))])

    @property
    def vertex_sco(self) -> np.ndarray:
        return self.kept(
            "vertex_sco", lambda: _apply(self.views @ self.tgs, self.group, self.vertex_h)[:, :3]
        )

    def normals(self, transform: NormalTransform) -> np.ndarray:
        def make() -> np.ndarray:
            model_view = (self.views @ self.tgs)[:, :3, :3]
            matrices = {
                "normal_matrix": lambda: np.linalg.inv(model_view).transpose(0, 2, 1),
                "model_view": lambda: model_view,
                "transpose": lambda: model_view.transpose(0, 2, 1),
                # normal * inverse(transpose(M)) is a row vector: it is inverse(M) * normal.
                "row_vector": lambda: np.linalg.inv(model_view),
                "object": lambda: np.broadcast_to(np.eye(3), model_view.shape),
                "world": lambda: np.linalg.inv(self.tgs[:, :3, :3]).transpose(0, 2, 1),
            }[transform]()
            return _apply(matrices, self.group, self.normal)

        return self.kept(("normal", transform), make)

    def subset(self, rows: np.ndarray) -> Stack:
        """Some of the rows, with the same draws."""
        return Stack(
            self.group[rows],
            self.vertex[rows],
            self.normal[rows],
            self.matamb[rows],
            self.matdiff[rows],
            self.matspec[rows],
            self.matshin[rows],
            self.views,
            self.tgs,
            self.proj,
            self.lights,
            self.light_colors,
            self.ambient_lights,
        )


def stack(scene: Scene, draws: list[tuple[HostState, str]]) -> Stack:
    """The sample vertices of each (state, drawn object) in turn, as the reference model reads
    them (`grader.oracle_inputs`: Patricio's distinct vertices, the room's all)."""
    parts = []
    for number, (state, drawn) in enumerate(draws):
        arrays = oracle_inputs.attributes(scene, state, drawn)
        parts.append((np.full(len(arrays["vertex"]), number), arrays))

    def rows(name: str) -> np.ndarray:
        return np.concatenate([arrays[name] for _, arrays in parts])

    return Stack(
        group=np.concatenate([g for g, _ in parts]),
        vertex=rows("vertex"),
        normal=rows("normal"),
        matamb=rows("matamb"),
        matdiff=rows("matdiff"),
        matspec=rows("matspec"),
        matshin=rows("matshin"),
        views=np.stack([camera(scene, s, d)[0] for s, d in draws]),
        tgs=np.stack([camera(scene, s, d)[1] for s, d in draws]),
        proj=camera(scene, *draws[0])[2],
        lights=np.array([s.light_position for s, _ in draws], dtype=np.float64),
        light_colors=np.array([s.light_color for s, _ in draws], dtype=np.float64),
        ambient_lights=np.array([s.ambient_light for s, _ in draws], dtype=np.float64),
    )


def _light_sco(rows: Stack, knobs: Knobs) -> np.ndarray:
    """Per draw, where the shader's light ends up in SCO (g, 3)."""
    world = (
        rows.lights
        if knobs.light_position is None
        else np.broadcast_to(knobs.light_position, rows.lights.shape)
    )
    world_h = np.c_[world, np.ones(len(world))]
    matrices = {
        "view": lambda: rows.views,
        "none": lambda: np.broadcast_to(np.eye(4), rows.views.shape),
        "view_tg": lambda: rows.views @ rows.tgs,
        "twice": lambda: rows.views @ rows.views,
    }[knobs.light_matrix]()
    return np.einsum("gij,gj->gi", matrices, world_h)[:, :3]


def _vectors(rows: Stack, knobs: Knobs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """N, L and V, as the knobs make them; kept on the stack unless a fitted light moves them,
    since most candidates turn a knob that leaves them as they are."""
    key = (
        knobs.normal,
        knobs.normalize_normal,
        knobs.light_matrix,
        knobs.light_vector,
        knobs.normalize_l,
        knobs.flip_l,
        knobs.view_vector,
        knobs.normalize_v,
    )
    if knobs.light_position is not None:
        return _make_vectors(rows, knobs)
    found = rows.kept(("vectors", key), lambda: np.stack(_make_vectors(rows, knobs)))
    return found[0], found[1], found[2]


def _make_vectors(rows: Stack, knobs: Knobs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = rows.normals(knobs.normal)
    if knobs.normalize_normal:
        n = _normalize(n)
    if knobs.light_vector == "sco":
        l = _light_sco(rows, knobs)[rows.group] - rows.vertex_sco  # noqa: E741 - the handout's name
    elif knobs.light_vector == "object":
        world = (
            rows.lights
            if knobs.light_position is None
            else np.broadcast_to(knobs.light_position, rows.lights.shape)
        )
        l = world[rows.group] - rows.vertex  # noqa: E741
    else:
        l = _light_sco(rows, knobs)[rows.group]  # noqa: E741
    if knobs.normalize_l:
        l = _normalize(l)  # noqa: E741
    if knobs.flip_l:
        l = -l  # noqa: E741
    if knobs.view_vector == "eye":
        v = -rows.vertex_sco
    elif knobs.view_vector == "flipped":
        v = rows.vertex_sco
    else:  # towards the world's origin, view * vec4(0, 0, 0, 1)
        v = rows.views[:, :3, 3][rows.group] - rows.vertex_sco
    if knobs.normalize_v:
        v = _normalize(v)
    return n, l, v


def colors(rows: Stack, knobs: Knobs) -> np.ndarray:
    """fcolor at every row (NaN where the knobs make the formula undefined)."""
    if not knobs.lit:
        return rows.matdiff
    n, l, v = _vectors(rows, knobs)  # noqa: E741 - the handout's names
    materials = {"matamb": rows.matamb, "matdiff": rows.matdiff, "matspec": rows.matspec}
    light = (
        rows.light_colors
        if knobs.light_color is None
        else np.broadcast_to(knobs.light_color, rows.light_colors.shape)
    )
    light = light[rows.group]
    ndl = _dot(n, l)
    diffuse = (light if knobs.diffuse_light_color else 1.0) * materials[knobs.diffuse_material] * ndl[:, None]
    if knobs.diffuse_guard:
        diffuse = np.where((ndl > 0)[:, None], diffuse, 0.0)
    ambient_light = (
        rows.ambient_lights
        if knobs.ambient_light is None
        else np.broadcast_to(knobs.ambient_light, rows.ambient_lights.shape)
    )[rows.group]
    ambient = {
        "matamb": lambda: ambient_light * rows.matamb,
        "none": lambda: np.zeros_like(ambient_light),
        "plain": lambda: ambient_light,
        "matdiff": lambda: ambient_light * rows.matdiff,
    }[knobs.ambient]()
    color = ambient + diffuse
    if knobs.specular:
        color = color + _specular(rows, knobs, n, l, v, ndl, light, materials[knobs.specular_material])
    return color


def _specular(
    rows: Stack,
    knobs: Knobs,
    n: np.ndarray,
    l: np.ndarray,  # noqa: E741
    v: np.ndarray,
    ndl: np.ndarray,
    light: np.ndarray,
    material: np.ndarray,
) -> np.ndarray:
    if knobs.blinn:
        base = _dot(n, _normalize(l + v))
    else:
        r = {
            "-L,N": lambda: 2.0 * ndl[:, None] * n - l,  # reflect(-L, N)
            "L,N": lambda: l - 2.0 * ndl[:, None] * n,
            "N,L": lambda: n - 2.0 * ndl[:, None] * l,
        }[knobs.reflect]()
        base = _dot(r, v)
    exponent = rows.matshin if knobs.shininess is None else np.full(len(rows), knobs.shininess)
    lit = rows.matshin != 0 if knobs.shininess_guard else np.ones(len(rows), dtype=bool)
    if knobs.specular_guard_nl:
        lit &= ndl >= 0
    if knobs.specular_guard_rv:
        lit &= base >= 0
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        shine = np.where(lit, np.power(np.abs(base), exponent), 0.0)
        shine = np.where(shine > FLOAT32_MAX, np.inf, shine)
    # pow() of a negative base, and pow(0, 0), are undefined in GLSL: nothing to judge there.
    shine = np.where(lit & ((base < 0) | ((base == 0) & (exponent == 0))), np.nan, shine)
    with np.errstate(invalid="ignore"):
        return material * (light if knobs.specular_light_color else 1.0) * shine[:, None]


def positions(rows: Stack, knobs: Knobs) -> np.ndarray:
    """gl_Position at every row."""
    views, tgs, proj = rows.views, rows.tgs, rows.proj
    matrices = {
        "proj_view_tg": lambda: proj @ views @ tgs,
        "proj_tg_view": lambda: proj @ tgs @ views,
        "view_proj_tg": lambda: views @ proj @ tgs,
        "tg_view_proj": lambda: tgs @ views @ proj,
        "view_tg": lambda: views @ tgs,
        "proj_tg": lambda: proj @ tgs,
    }[knobs.position]()
    return _apply(matrices, rows.group, rows.vertex_h)
