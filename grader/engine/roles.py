"""What the student's program sets in each of the shader's uniforms, as that program would: the
role of every active uniform (the matrices, the normal matrix, the light's position, colour and
ambient), from its type and its name, in the words the course uses in Catalan, Spanish and
English (posFoc, colFocus, llumAmbient, luzAmbiente, lightPos, focus.pos, matNormal, PM, VM...),
or as the widget's uniform_names give it; and where a light's name or comment says it arrives in
SCO already."""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping

from grader.engine.protocol import Interface
from grader.engine.scene import ShaderNames
from grader.i18n import N_, Message

ROLE_WORDS = {
    "light_position": N_("the light's position"),
    "light_color": N_("the light's colour"),
    "ambient_light": N_("the ambient light"),
    "proj": N_("the projection matrix"),
    "view": N_("the view matrix"),
    "model": N_("the model matrix TG"),
    "normal_matrix": N_("the normal matrix"),
}
SKELETON = {"proj": "proj", "view": "view", "model": "TG"}

LIGHT = {"focus", "foc", "focu", "focos", "llum", "llums", "luz", "luces", "light", "lights", "lum", "lamp"}
POSITION = {"pos", "posicio", "posicion", "position", "loc", "lloc"}
COLOR = {"col", "color", "colour", "colors"}
AMBIENT = {"amb", "ambient", "ambiental", "ambiente"}
NORMAL = {"normal", "norm", "nm", "normals"}
MATRICES = {
    "proj": {"proj", "projection", "projeccio", "projeccion", "pm"},
    "view": {"view", "vm", "vista", "camera"},
    "model": {"tg", "model", "mm", "transform"},
}
SINGLE_LETTERS = {"p": "proj", "v": "view", "m": "model"}
SCO_WORDS = {"sco", "eye", "camera", "obs"}
ROLE_SIZES = {
    "light_position": (3, 4),
    "light_color": (3, 4),
    "ambient_light": (3, 4),
    "normal_matrix": (9, 16),
    "proj": (16,),
    "view": (16,),
    "model": (16,),
}
"""The components of the uniforms the program can set in each role (a vec3 or vec4 light...)."""
MAX_ROLE_CHOICES = 48
"""Ways of setting the uniforms no name decides that the outputs may choose among; past it (four
anonymous mat4s and three vec3s), those uniforms stay unset and the report says so."""


def tokens(name: str) -> list[str]:
    """The words of a uniform's GLSL path: focus.posSCO -> focus, pos, sco."""
    words = []
    for part in re.split(r"[^A-Za-z]+", name):
        words += [w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+", part)]
    return words


def role_by_name(name: str, components: int) -> str | None:
    """The role a uniform's type and name suggest, or None."""
    words = set(tokens(name))
    if components in (3, 4):
        if words & AMBIENT:
            return "ambient_light"
        if words & LIGHT and words & COLOR:
            return "light_color"
        if words & LIGHT:
            return "light_position"  # a light's vec3 with no colour word is where it is
        return None
    if components == 9:
        return "normal_matrix" if words & NORMAL else None
    if components == 16:
        if words & NORMAL:
            return "normal_matrix"
        for role, names in MATRICES.items():
            if words & names:
                return role
        return SINGLE_LETTERS.get(name.lower())
    return None


def assign_roles(
    interface: Interface, names: ShaderNames, given: Mapping[str, str] | None = None
) -> dict[str, tuple[str, str]]:
    """uniform -> (role, why) for each active uniform the program sets. The widget's names come
    first, then the skeleton's and the scene's lists, then what a name says; a role two
    uniforms claim by name goes to the first in the shader's order, and the other stays unset."""
    given = dict(given or {})
    usable = {n: c for n, c in interface.uniforms.items() if interface.uniform_arrays.get(n, 1) == 1}
    lowered = {n.lower(): n for n in usable}
    found: dict[str, tuple[str, str]] = {}
    taken: set[str] = set()

    def claim(name: str | None, role: str, why: str, sizes: tuple[int, ...]) -> None:
        if name is None:
            return
        name = name if name in usable else lowered.get(name.lower(), name)
        if name in usable and usable[name] in sizes and name not in found and role not in taken:
            found[name] = (role, why)
            if role != "normal_matrix":  # a mat3 and a mat4 normal matrix may both be set
                taken.add(role)

    light_roles = {"light_position": names.light_position, "light_color": names.light_color}
    light_roles["ambient_light"] = names.ambient_light
    for role, name in given.items():
        claim(name, role, N_("named in the widget's uniform_names"), ROLE_SIZES.get(role, (3, 4)))
    # The program sets what the widget (or its C++) names, and nothing else in that role.
    taken |= set(given)
    for role, name in SKELETON.items():
        claim(name, role, N_("the skeleton's name"), (16,))
    for name in names.normal_matrix:
        claim(name, "normal_matrix", N_("the skeleton's name"), (9, 16))
    for role, spellings in light_roles.items():
        for name in spellings:
            claim(name, role, N_("a name the course uses"), (3, 4))
    for name, components in usable.items():
        role = role_by_name(name, components)
        if role is not None:
            claim(name, role, N_("what its name says"), ROLE_SIZES[role])
    return found


def role_choices(
    interface: Interface, found: Mapping[str, tuple[str, str]], given: Mapping[str, str] | None = None
) -> list[dict[str, str]]:
    """Each way the program could set the active uniforms no name gave a role, in the roles no
    name (nor the widget) took: uniform -> role, each role once. The first way leaves them all
    unset; it is the only one where nothing is left to decide or the ways are too many to try."""
    taken = {role for role, _ in found.values()} | set(given or {})
    free = [role for role in ROLE_SIZES if role not in taken]
    open_names, options = [], []
    for name, components in interface.uniforms.items():
        if name in found or interface.uniform_arrays.get(name, 1) != 1:
            continue
        fits = [role for role in free if components in ROLE_SIZES[role]]
        if fits:
            open_names.append(name)
            options.append([None, *fits])
    choices: list[dict[str, str]] = [{}]
    for combination in itertools.product(*options):
        roles = [role for role in combination if role is not None]
        if roles and len(set(roles)) == len(roles):
            choices.append({n: r for n, r in zip(open_names, combination, strict=True) if r is not None})
            if len(choices) > MAX_ROLE_CHOICES:
                return [{}]
    return choices


def space_hint(source: str, name: str | None) -> tuple[str, str] | None:
    """The space the light's position uniform arrives in, and why, where its name or the
    comment on its declaration says it ("// in SCA", "posFocusSCO"); None where neither does."""
    if name is None:
        return None
    if set(tokens(name)) & SCO_WORDS:
        return "SCO", Message("its name {name} says SCO", name=repr(name))
    last = name.rsplit(".", 1)[-1]
    declared = re.search(rf"\b{re.escape(last)}\s*;[^\n]*//([^\n]*)", source)
    if declared is None:
        return None
    says = [space for space in ("SCO", "SCA") if re.search(rf"\b{space}\b", declared.group(1), re.IGNORECASE)]
    if len(says) != 1:
        return None
    return says[0], Message("the comment on {name} says {space}", name=repr(name), space=says[0])
