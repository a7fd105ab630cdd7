"""Plays the skeleton program (as changed by the exercises) for one shader: which value goes to
each active uniform and attribute, for one object in one host state."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pyglm import glm

from grader.engine.protocol import Draw, Interface
from grader.engine.roles import assign_roles
from grader.engine.scene import HostState, Scene

LightSpace = Literal["SCA", "SCO"]


@dataclass(frozen=True)
class LightUniforms:
    """Which of the shader's uniforms the program sets, and as what (`grader.engine.roles`):
    the light's position, colour and ambient, the matrices and the normal matrices."""

    position: str | None
    color: str | None
    ambient: str | None
    proj: str | None = "proj"
    view: str | None = "view"
    model: str | None = "TG"
    normal_matrices: tuple[str, ...] = ()
    roles: tuple[tuple[str, str, str], ...] = ()
    """(uniform, role, why) for every uniform given a role."""


def find_light_uniforms(
    interface: Interface, scene: Scene, given: dict[str, str] | None = None
) -> LightUniforms:
    """The role of each of the shader's uniforms, as the student's program sets them: the
    widget's names first, then the skeleton's and the names students use."""
    return lights_from_roles(assign_roles(interface, scene.names, given))


def lights_from_roles(roles: Mapping[str, tuple[str, str]]) -> LightUniforms:
    """The uniforms the program sets, from each uniform's (role, why)."""
    by_role: dict[str, list[str]] = {}
    for name, (role, _) in roles.items():
        by_role.setdefault(role, []).append(name)

    def one(role: str) -> str | None:
        return by_role.get(role, [None])[0]

    return LightUniforms(
        position=one("light_position"),
        color=one("light_color"),
        ambient=one("ambient_light"),
        proj=one("proj"),
        view=one("view"),
        model=one("model"),
        normal_matrices=tuple(by_role.get("normal_matrix", ())),
        roles=tuple((name, role, why) for name, (role, why) in roles.items()),
    )


def make_draw(
    interface: Interface,
    scene: Scene,
    state: HostState,
    obj: str,
    lights: LightUniforms,
    light_space: LightSpace = "SCA",
    distinct: bool = False,
) -> Draw:
    """The uniforms and attributes the program sets for `obj`, restricted to what is active;
    with `distinct`, of its sample vertices only (for a capture; an image needs every one)."""
    view = state.view(scene)
    tg = state.tg(scene, obj)
    uniforms: dict[str, np.ndarray] = {}
    active = interface.uniforms

    def put(name: str | None, value: object) -> None:
        # Only a uniform declared as the program declares it (a mat4 TG, a vec3 posFocus) is
        # set; one of another type or an array stays unset and is reported as such.
        if name is None or name not in active or interface.uniform_arrays.get(name, 1) != 1:
            return
        data = np.frombuffer(value.to_bytes(), dtype=np.float32)  # type: ignore[attr-defined]
        if data.size == active[name]:
            uniforms[name] = data

    put(lights.proj, scene.proj())
    put(lights.view, view)
    put(lights.model, tg)
    for name in lights.normal_matrices:
        if active.get(name) == 9:
            put(name, glm.inverseTranspose(glm.mat3(view * tg)))
        elif active.get(name) == 16:
            put(name, glm.inverseTranspose(view * tg))
    position = state.light_position if light_space == "SCA" else state.light_position_sco(scene)
    for name, value in (
        (lights.position, position),
        (lights.color, state.light_color),
        (lights.ambient, state.ambient_light),
    ):
        if name is not None:
            vec = glm.vec4(*value, 1.0) if active[name] == 4 else glm.vec3(*value)
            put(name, vec)
    arrays = scene.attributes(state, obj, distinct)
    attributes = {k: v for k, v in arrays.items() if k in interface.attributes}
    return Draw(attributes=attributes, uniforms=uniforms, vertex_count=int(arrays["vertex"].shape[0]))
