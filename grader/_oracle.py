"""The independent reference model: the lab's lighting formula in float64 numpy.

It is fed the same scene data as the GL programs and keeps the ambient, diffuse and specular
terms apart, so that each check can look where its subject matters, and it measures how much each
sample's colour moves under tiny perturbations of its inputs, so that each sample gets the slack
it needs (or is left out when it sits on a branch of the formula).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._scene import HostState, Scene, mat_to_numpy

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
    selections: dict[str, tuple[np.ndarray, np.ndarray, int]] = field(
        default_factory=dict, compare=False, repr=False
    )
    """Per sample selector: (judged vertex indices, their tolerance, samples left out), kept
    because the same reference lighting is compared with every submission."""

    @property
    def color(self) -> np.ndarray:
        return self.ambient + self.diffuse + self.specular


def undefined_causes(lighting: Lighting, index: np.ndarray) -> list[str]:
    """What GLSL leaves undefined at these samples, in the construct's words, most common first
    (counting the drawn vertices each stands for).
    Used to explain a student's NaN or Inf, which drivers produce differently."""
    if len(index) == 0:
        return []
    causes = {
        "inverse() of a singular matrix (the model is scaled by 0)": np.full(
            len(index), abs(lighting.model_view_det) < 1e-12
        ),
        "normalize() of a zero-length normal": lighting.normal_length[index] < 1e-12,
        "normalize() of a zero vector: the light sits on the vertex": lighting.light_distance[index] < 1e-7,
        "pow() of a negative base: dot(R, V) < 0 here, and pow(dot(R, V), matshin) is undefined "
        "for a negative base (llvmpipe gives NaN); return no specular term when dot(R, V) < 0": (
            lighting.r_dot_v[index] < 0
        ),
        "pow(0, 0): dot(R, V) = 0 with matshin = 0": (lighting.r_dot_v[index] == 0)
        & (lighting.shininess[index] == 0),
    }
    weight = lighting.weight[index]
    counts = {text: int(weight[mask].sum()) for text, mask in causes.items()}
    half = int(weight.sum()) // 2
    return [text for text, count in sorted(counts.items(), key=lambda kv: -kv[1]) if count > half]


def _normalize(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=-1, keepdims=True)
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
    """Ambient(), Difus() and Especular() of the handout, vectorised; vectors are unit length."""
    ambient = ambient_light * matamb
    ndl = np.sum(n * l, axis=-1)
    diffuse = np.where((ndl > 0)[:, None], light_color * matdiff * ndl[:, None], 0.0)
    r = 2.0 * ndl[:, None] * n - l
    rdv = np.sum(r * v, axis=-1)
    lit = (ndl >= 0) & (matshin != 0) & (rdv >= 0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        shine = np.where(lit, np.power(np.where(lit, rdv, 1.0), matshin), 0.0)
    specular = matspec * light_color * shine[:, None]
    return ambient, diffuse, specular


def evaluate(scene: Scene, state: HostState, obj: str) -> Lighting:
    """The reference lighting of `obj` (figure, floor or wall) in `state`, in float64."""
    arrays = {k: v.astype(np.float64) for k, v in scene.attributes(state, obj, distinct=True).items()}
    view = mat_to_numpy(state.view(scene))
    tg = mat_to_numpy(state.tg(scene, obj))
    proj = mat_to_numpy(scene.proj())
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
    shin = arrays["matshin"][:, 0]
    materials = (arrays["matamb"], arrays["matdiff"], arrays["matspec"])
    lights = (np.array(state.light_color), np.array(state.ambient_light))

    def terms(n_: np.ndarray, l_: np.ndarray, v_: np.ndarray, s_: np.ndarray) -> tuple[np.ndarray, ...]:
        return phong_terms(n_, l_, v_, *materials, s_, *lights)

    ambient, diffuse, specular = terms(n, l, v, shin)
    rdv = np.sum((2.0 * np.sum(n * l, axis=-1)[:, None] * n - l) * v, axis=-1)
    with np.errstate(invalid="ignore", over="ignore"):
        unguarded = (
            np.where((rdv > 0) & (shin != 0), np.power(np.clip(rdv, 0, 1), shin), 0.0)[:, None]
            * arrays["matspec"]
            * lights[0]
        )
    color = ambient + diffuse + specular
    sensitivity = np.zeros(len(color))
    for axis in range(3):
        for sign in (-1.0, 1.0):
            step = np.zeros(3)
            step[axis] = sign * PERTURBATION
            for perturbed in (
                terms(_normalize(n + step), l, v, shin),
                terms(n, _normalize(l + step), v, shin),
                terms(n, l, _normalize(v + step), shin),
            ):
                change = np.abs(sum(perturbed) - color).max(axis=1)
                sensitivity = np.maximum(sensitivity, np.nan_to_num(change, nan=np.inf))
    for factor in (1.0 - PERTURBATION, 1.0 + PERTURBATION):
        change = np.abs(sum(terms(n, l, v, shin * factor)) - color).max(axis=1)
        sensitivity = np.maximum(sensitivity, np.nan_to_num(change, nan=np.inf))
    # Where GLSL leaves the formula undefined (a zero-length normal, the light on the vertex, a
    # singular model matrix) there is nothing to judge: such samples are left out.
    scale = 1.0 + np.linalg.norm(vert_sco[:, :3], axis=1)
    undefined = (
        (np.linalg.norm(transformed, axis=1) < 1e-12)
        | (np.linalg.norm(to_light, axis=1) < 1e-5 * scale)
        | (abs(det) < 1e-12)
        | ~np.isfinite(color).all(axis=1)
    )
    sensitivity[undefined] = np.inf
    return Lighting(
        ambient=ambient,
        diffuse=diffuse,
        specular=specular,
        n_dot_l=np.sum(n * l, axis=-1),
        unguarded_specular=np.nan_to_num(unguarded).max(axis=1),
        r_dot_v=rdv,
        shininess=shin,
        normal_length=np.linalg.norm(transformed, axis=1),
        light_distance=np.linalg.norm(to_light, axis=1),
        model_view_det=det,
        position=vertices @ (proj @ model_view).T,
        sensitivity=sensitivity,
        weight=scene.weights(obj),
    )
