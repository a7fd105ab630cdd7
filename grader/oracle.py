"""The independent reference model: the lab's lighting formula in float64 numpy.

It is fed the same scene data as the GL programs, read on its own: its matrices are worked out
here and its vertex attributes read by `grader.oracle_inputs` from the model file and the scene's
numbers, not taken from the code that feeds GL. It keeps the ambient, diffuse and specular
terms apart, so that each check can look where its subject matters, and it measures how much each
sample's colour moves under tiny perturbations of its inputs, so that each sample gets the slack
it needs (or is left out when it sits on a branch of the formula).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from grader import oracle_inputs
from grader.engine.scene import HostState, Scene
from grader.i18n import N_

if TYPE_CHECKING:  # _compare imports this module
    from grader.grading.compare import Selection

# Perturbation of unit vectors and relative perturbation of the shininess used to measure
# sensitivity: ~100x the float32 differences seen between correct rewrites (~1e-6).
PERTURBATION = 1e-4


@dataclass(frozen=True)
class Lighting:
    """Reference values for one object in one host state, per sample vertex (`Scene.samples`)."""

    ambient: np.ndarray  # (n, 3)
    diffuse: np.ndarray  # (n, 3)
    specular: np.ndarray  # (n, 3)
    n_dot_l: np.ndarray  # (n,)
    unguarded_specular: np.ndarray  # (n,) the specular term's size were its dot(N, L) guard gone
    r_dot_v: np.ndarray  # (n,) dot(R, V), the base of pow()
    shininess: np.ndarray  # (n,)
    normal_length: np.ndarray  # (n,) |NormalMatrix * normal| before normalizing
    light_distance: np.ndarray  # (n,) |posFocus - vertex| in SCO
    model_view_det: float  # det(mat3(view * TG)); 0 makes inverse() undefined
    position: np.ndarray  # (n, 4) clip coordinates
    sensitivity: np.ndarray  # (n,) largest colour change under the perturbations
    weight: np.ndarray  # (n,) how many drawn vertices each sample stands for
    selections: dict[str, Selection] = field(default_factory=dict, compare=False, repr=False)
    """Per sample selector, its `Selection` (of _compare), kept because the same reference
    lighting is compared with every submission."""

    @property
    def color(self) -> np.ndarray:
        return self.ambient + self.diffuse + self.specular

    def part(self, rows: slice) -> Lighting:
        """The lighting of some of the samples (the floor's or the wall's of the room's)."""
        values = {
            f.name: getattr(self, f.name)[rows]
            for f in fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }
        return replace(self, selections={}, **values)


def undefined_causes(lighting: Lighting, index: np.ndarray) -> list[str]:
    """What GLSL leaves undefined at these samples, in the construct's words, most common first
    (counting the drawn vertices each stands for).
    Used to explain a student's NaN or Inf, which drivers produce differently."""
    if len(index) == 0:
        return []
    causes = {
        N_("inverse() of a singular matrix (the model is scaled by 0)"): np.full(
            len(index), abs(lighting.model_view_det) < 1e-12
        ),
        N_("normalize() of a zero-length normal"): lighting.normal_length[index] < 1e-12,
        N_("normalize() of a zero vector: the light sits on the vertex"): lighting.light_distance[index]
        < 1e-7,
        N_(
            "pow() of a negative base: dot(R, V) < 0 here, and pow(dot(R, V), matshin) is undefined "
            "for a negative base (llvmpipe gives NaN); return no specular term when dot(R, V) < 0"
        ): (lighting.r_dot_v[index] < 0),
        N_("pow(0, 0): dot(R, V) = 0 with matshin = 0"): (lighting.r_dot_v[index] == 0)
        & (lighting.shininess[index] == 0),
    }
    weight = lighting.weight[index]
    counts = {text: int(weight[mask].sum()) for text, mask in causes.items()}
    half = int(weight.sum()) // 2
    return [text for text, count in sorted(counts.items(), key=lambda kv: -kv[1]) if count > half]


# dot(N, L) or dot(R, V) this close to 0: the sample sits on a branch of the formula.
ON_BRANCH = 1e-6


def branch_slack(lighting: Lighting) -> np.ndarray:
    """How far float32 may stray from this model at each sample: where dot(N, L) or dot(R, V)
    sits on 0 within ON_BRANCH, a shader and the model can take different sides of a guard, by
    as much as the sample's sensitivity; elsewhere, nothing."""
    on_branch = (np.abs(lighting.n_dot_l) < ON_BRANCH) | (np.abs(lighting.r_dot_v) < ON_BRANCH)
    return np.where(on_branch, lighting.sensitivity, 0.0)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of 3-vectors. Written out, it sums in the order np.sum does, and is
    several times faster than a reduction over an axis of 3."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _length(v: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(v, v))


def _normalize(v: np.ndarray) -> np.ndarray:
    length = _length(v)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / length


def phong_terms(
    n: np.ndarray,
    l: np.ndarray,  # noqa: E741 - the handout's name
    v: np.ndarray,
    matamb: np.ndarray,
    matdiff: np.ndarray,
    matspec: np.ndarray,
    matshin: np.ndarray,
    light_color: np.ndarray,
    ambient_light: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ambient(), Difus() and Especular() of the handout, vectorised over the leading axes (one
    row per sample, or a stack of such); vectors are unit length."""
    ambient = np.broadcast_to(ambient_light * matamb, n.shape)
    ndl = _dot(n, l)
    diffuse = np.where((ndl > 0)[..., None], light_color * matdiff * ndl[..., None], 0.0)
    r = 2.0 * ndl[..., None] * n - l
    rdv = _dot(r, v)
    lit = (ndl >= 0) & (matshin != 0) & (rdv >= 0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        shine = np.where(lit, np.power(np.where(lit, rdv, 1.0), matshin), 0.0)
    specular = matspec * light_color * shine[..., None]
    return ambient, diffuse, specular


def _rotation(degrees: float, axis: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """The 4x4 rotation by `degrees` about `axis` (right-handed, as glm.rotate), by Rodrigues."""
    x, y, z = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out = np.eye(4)
    out[:3, :3] = np.eye(3) + s * k + (1.0 - c) * (k @ k)
    return out


def _translation(offset: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = offset
    return out


def view_matrix(radius: float, angle_x: float, angle_y: float) -> np.ndarray:
    """The skeleton's camera: translate(0, 0, -2R) * rotate(angle_x, X) * rotate(-angle_y, Y)."""
    return (
        _translation(np.array([0.0, 0.0, -2.0 * radius]))
        @ _rotation(angle_x, (1.0, 0.0, 0.0))
        @ _rotation(-angle_y, (0.0, 1.0, 0.0))
    )


def proj_matrix(fov_degrees: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL's perspective projection (gluPerspective, glm.perspective)."""
    f = 1.0 / np.tan(np.radians(fov_degrees) / 2.0)
    out = np.zeros((4, 4))
    out[0, 0], out[1, 1] = f / aspect, f
    out[2, 2], out[2, 3] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    out[3, 2] = -1.0
    return out


def model_matrix(positions: np.ndarray, state: HostState, obj: str) -> np.ndarray:
    """TG: the floor and the wall stay put; the figure is scaled to 2 units tall about its
    bounding box's centre, then scaled and rotated as the state's variant says."""
    if obj != "figure":
        return np.eye(4)
    low, high = positions.min(axis=0).astype(np.float64), positions.max(axis=0).astype(np.float64)
    base = np.diag([*[2.0 / (high[1] - low[1])] * 3, 1.0]) @ _translation(-(low + high) / 2.0)
    extra = np.diag([*state.model_scale, 1.0])
    if state.model_rotation is not None:
        extra = _rotation(*state.model_rotation) @ extra
    return extra @ base


def camera(scene: Scene, state: HostState, obj: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """view, TG and proj of one draw, worked out here from the scene's numbers (not from the
    code that feeds GL, so that the two check each other)."""
    view = view_matrix(scene.radius, state.angle_x, state.angle_y)
    proj = proj_matrix(scene.fov_degrees, scene.aspect, scene.radius, 3.0 * scene.radius)
    positions = oracle_inputs.figure(scene.model_path).positions.astype(np.float32)  # as uploaded
    return view, model_matrix(positions, state, obj), proj


def evaluate(scene: Scene, state: HostState, obj: str) -> Lighting:
    """The reference lighting of `obj` (figure, floor, wall or the room they make) in `state`,
    in float64."""
    arrays = oracle_inputs.attributes(scene, state, obj)
    view, tg, proj = camera(scene, state, obj)
    model_view = view @ tg
    vertices = np.c_[arrays["vertex"], np.ones(len(arrays["vertex"]))]
    vert_sco = vertices @ model_view.T
    det = float(np.linalg.det(model_view[:3, :3]))
    normal_matrix = np.linalg.pinv(model_view[:3, :3].T) if det == 0 else np.linalg.inv(model_view[:3, :3].T)
    transformed = arrays["normal"] @ normal_matrix.T
    n = _normalize(transformed)
    light_sco = view @ np.array([*state.light_position, 1.0])
    to_light = light_sco[:3] - vert_sco[:, :3]
    l = _normalize(to_light)  # noqa: E741
    v = _normalize(-vert_sco[:, :3])
    shin = arrays["matshin"]
    materials = (arrays["matamb"], arrays["matdiff"], arrays["matspec"])
    lights = (np.array(state.light_color), np.array(state.ambient_light))

    def terms(n_: np.ndarray, l_: np.ndarray, v_: np.ndarray, s_: np.ndarray) -> tuple[np.ndarray, ...]:
        return phong_terms(n_, l_, v_, *materials, s_, *lights)

    ambient, diffuse, specular = terms(n, l, v, shin)
    rdv = _dot(2.0 * _dot(n, l)[:, None] * n - l, v)
    with np.errstate(invalid="ignore", over="ignore"):
        unguarded = (
            np.where((rdv > 0) & (shin != 0), np.power(np.clip(rdv, 0, 1), shin), 0.0)[:, None]
            * arrays["matspec"]
            * lights[0]
        )
    color = ambient + diffuse + specular
    # Each of N, L and V moved along each axis both ways (a stack of 6 against the others
    # unmoved, by broadcasting), then the shininess scaled both ways.
    steps = np.concatenate([np.eye(3), -np.eye(3)])[:, None, :] * PERTURBATION  # (6, 1, 3)
    scaled = np.stack([shin * (1.0 - PERTURBATION), shin * (1.0 + PERTURBATION)])
    sensitivity = np.zeros(len(color))
    for moved in (
        (_normalize(n + steps), l, v, shin),
        (n, _normalize(l + steps), v, shin),
        (n, l, _normalize(v + steps), shin),
        (n, l, v, scaled),
    ):
        ambient_, diffuse_, specular_ = terms(*moved)
        difference = np.abs(ambient_ + diffuse_ + specular_ - color)
        change = np.maximum(np.maximum(difference[..., 0], difference[..., 1]), difference[..., 2])
        sensitivity = np.maximum(sensitivity, np.nan_to_num(change, nan=np.inf).max(axis=0))
    # Where GLSL leaves the formula undefined (a zero-length normal, the light on the vertex, a
    # singular model matrix) there is nothing to judge: such samples are left out.
    scale = 1.0 + _length(vert_sco[:, :3])
    # And where a shader without the matshin == 0 guard meets pow(0, 0) (dot(R, V) clamped to
    # 0 with max()), which drivers evaluate as they like: judging there would grade by luck.
    pow_zero_zero = (shin == 0) & (arrays["matspec"].max(axis=1) > 0) & (_dot(n, l) >= 0) & (rdv <= 0)
    undefined = (
        (_length(transformed) < 1e-12)
        | (_length(to_light) < 1e-5 * scale)
        | (abs(det) < 1e-12)
        | ~np.isfinite(color).all(axis=1)
        | pow_zero_zero
    )
    sensitivity[undefined] = np.inf
    return Lighting(
        ambient=ambient,
        diffuse=diffuse,
        specular=specular,
        n_dot_l=_dot(n, l),
        unguarded_specular=np.nan_to_num(unguarded).max(axis=1),
        r_dot_v=rdv,
        shininess=shin,
        normal_length=_length(transformed),
        light_distance=_length(to_light),
        model_view_det=det,
        position=vertices @ (proj @ model_view).T,
        sensitivity=sensitivity,
        weight=scene.weights(obj),
    )
