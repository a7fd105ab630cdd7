"""Plays the skeleton program (as changed by the exercises) for one shader: which value goes to
each active uniform and attribute, for one object in one host state."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pyglm import glm

from grader.engine.protocol import Draw, Interface
from grader.engine.scene import HostState, Scene

LightSpace = Literal["SCA", "SCO"]


@dataclass(frozen=True)
class LightUniforms:
    """Which of the shader's uniforms hold the light, found by name."""

    position: str | None
    color: str | None
    ambient: str | None


def find_light_uniforms(
    interface: Interface, scene: Scene, given: dict[str, str] | None = None
) -> LightUniforms:
    """The shader's active uniforms for the light's position, colour and the ambient light: the
    names the student gave first, then the names students use."""
    given = given or {}

    def pick(role: str, names: tuple[str, ...]) -> str | None:
        candidates = ([given[role]] if role in given else []) + list(names)

        def usable(name: str) -> bool:
            return interface.uniforms.get(name) in (3, 4) and interface.uniform_arrays.get(name, 1) == 1

        for name in candidates:
            if usable(name):
                return name
        lowered = {n.lower(): n for n in interface.uniforms}
        for name in candidates:
            found = lowered.get(name.lower())
            if found is not None and usable(found):
                return found
        return None

    names = scene.names
    return LightUniforms(
        position=pick("light_position", names.light_position),
        color=pick("light_color", names.light_color),
        ambient=pick("ambient_light", names.ambient_light),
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

    put("proj", scene.proj())
    put("view", view)
    put("TG", tg)
    for name in scene.names.normal_matrix:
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
