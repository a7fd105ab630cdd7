"""The knobs of the lighting model that real students turn, simplest first: each is one mistake,
with the concept whose check pays for it (an exercise's TOML says which check owns each
concept), its name and what to tell the student. Some have a value fitted from the student's
outputs (where the light is, its colour, the exponent)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from grader.i18n import N_

CONCEPTS = (
    "position",
    "light_position",
    "light_space",
    "light_color",
    "normals",
    "ambient",
    "diffuse",
    "specular",
    "guards",
)
"""What a check can own. Every lab exercise names one owner for each (tests hold it)."""

Fitted = Literal["light_position", "light_color", "ambient_light", "shininess"]


@dataclass(frozen=True)
class Knob:
    id: str
    concept: str
    title: str
    message: str
    """What to do; a fitted knob's may say {value} and {expected}."""
    changes: dict[str, Any] = field(default_factory=dict)
    """The `Knobs` fields this mistake sets."""
    fitted: Fitted | None = None
    quantity: Literal["color", "position"] = "color"
    priced: bool = True
    """False where the knob means the exercise's work is missing, not one mistake in it: then
    every check keeps its own verdict and the knob only gives the name."""


def _knob(id: str, concept: str, title: str, message: str, **changes: Any) -> Knob:
    return Knob(id, concept, N_(title), N_(message), changes)


LIGHT = "light_space"
KNOBS: tuple[Knob, ...] = (
    # gl_Position
    Knob(
        "wrong_matrix_order",
        "position",
        N_("gl_Position = proj * TG * view * vertex: view and TG are swapped"),
        N_(
            "The vertex goes through TG (model to world), then view, then proj: gl_Position = proj * "
            "view * TG "
            "* vec4(vertex, 1.0)."
        ),
        {"position": "proj_tg_view"},
        quantity="position",
    ),
    Knob(
        "wrong_matrix_order",
        "position",
        N_("gl_Position = view * proj * TG * vertex: the matrices are in the wrong order"),
        N_("Matrices apply right to left: gl_Position = proj * view * TG * vec4(vertex, 1.0)."),
        {"position": "view_proj_tg"},
        quantity="position",
    ),
    Knob(
        "wrong_matrix_order",
        "position",
        N_("gl_Position = TG * view * proj * vertex: the matrices are in reverse order"),
        N_("Matrices apply right to left: gl_Position = proj * view * TG * vec4(vertex, 1.0)."),
        {"position": "tg_view_proj"},
        quantity="position",
    ),
    Knob(
        "position_without_proj",
        "position",
        N_("gl_Position = view * TG * vertex: proj is missing"),
        N_("gl_Position must be in clip space: gl_Position = proj * view * TG * vec4(vertex, 1.0)."),
        {"position": "view_tg"},
        quantity="position",
    ),
    Knob(
        "position_without_view",
        "position",
        N_("gl_Position = proj * TG * vertex: view is missing"),
        N_("The camera is view: gl_Position = proj * view * TG * vec4(vertex, 1.0)."),
        {"position": "proj_tg"},
        quantity="position",
    ),
    # Where the light is taken
    _knob(
        "light_not_in_sco",
        LIGHT,
        N_("The light moves with the camera: posFocus is not multiplied by view"),
        N_(
            "posFocus is given in SCA but used as if in SCO, so the light moves with the camera. Use (view * "
            "vec4(posFocus, 1.0)).xyz."
        ),
        light_matrix="none",
    ),
    _knob(
        "light_through_model",
        LIGHT,
        N_("The light moves with Patricio: posFocus is multiplied by view * TG"),
        N_("TG places Patricio, not the light: the light in SCO is (view * vec4(posFocus, 1.0)).xyz."),
        light_matrix="view_tg",
    ),
    _knob(
        "light_view_twice",
        LIGHT,
        N_("The light goes through view twice"),
        N_(
            "posFocus is multiplied by view once to reach SCO (and not at all if the program passes it "
            "already "
            "in SCO)."
        ),
        light_matrix="twice",
    ),
    _knob(
        "light_vector_object_space",
        LIGHT,
        N_("L = posFocus - vertex mixes spaces: the light in SCA, the vertex in object space"),
        N_(
            "Take both to SCO before subtracting: L = normalize(focusSCO.xyz - vertSCO.xyz), with vertSCO = "
            "view * TG * vec4(vertex, 1.0)."
        ),
        light_vector="object",
    ),
    _knob(
        "light_as_direction",
        LIGHT,
        N_("The light's position is used as a direction"),
        N_(
            "posFocus is a point: L goes from the vertex to it, L = normalize(focusSCO.xyz - "
            "vertSCO.xyz), not "
            "normalize(focusSCO.xyz)."
        ),
        light_vector="direction",
    ),
    # The normal
    _knob(
        "object_space_normal",
        "normals",
        N_("The normal is used in object space"),
        N_(
            "The normal from the model is in object space; lighting is computed in SCO. Transform it with "
            "NormalMatrix = inverse(transpose(mat3(view * TG))) and normalize it."
        ),
        normal="object",
    ),
    _knob(
        "no_normal_matrix",
        "normals",
        N_("The normal is transformed with mat3(view * TG), not NormalMatrix"),
        N_(
            "mat3(view * TG) bends normals when the model is scaled non-uniformly. Use NormalMatrix = "
            "inverse(transpose(mat3(view * TG))) on the normal, then normalize."
        ),
        normal="model_view",
    ),
    _knob(
        "normal_matrix_transposed",
        "normals",
        N_("The normal is transformed with transpose(mat3(view * TG)), not NormalMatrix"),
        N_(
            "transpose(M) (or normal * M) is not the inverse of the transpose once the model rotates or "
            "scales. Use NormalMatrix = inverse(transpose(mat3(view * TG))) * normal, then normalize."
        ),
        normal="transpose",
    ),
    _knob(
        "normal_row_vector",
        "normals",
        N_("normal * NormalMatrix: the normal is multiplied as a row vector"),
        N_(
            "normal * inverse(transpose(M)) is inverse(M) * normal, right only while the camera does not "
            "rotate. Write NormalMatrix * normal."
        ),
        normal="row_vector",
    ),
    _knob(
        "normal_in_world_space",
        "normals",
        N_("The normal is taken to SCA with TG only, while the rest is in SCO"),
        N_(
            "Lighting is computed in SCO: NormalMatrix = inverse(transpose(mat3(view * TG))), "
            "not of TG alone."
        ),
        normal="world",
    ),
    _knob(
        "normal_not_normalized",
        "normals",
        N_("The normal is not normalized"),
        N_(
            "TG scales the model, so NormalMatrix * normal is not unit length. Normalize the normal after "
            "transforming it."
        ),
        normalize_normal=False,
    ),
    # L and the diffuse term
    _knob(
        "light_vector_not_normalized",
        "diffuse",
        N_("L is not normalized"),
        N_("L = posFocusSCO - vertSCO must be normalized before dot(L, N)."),
        normalize_l=False,
    ),
    _knob(
        "light_vector_flipped",
        "diffuse",
        N_("L points from the light to the vertex"),
        N_("L goes from the vertex to the light: L = normalize(focusSCO.xyz - vertSCO.xyz)."),
        flip_l=True,
    ),
    _knob(
        "diffuse_not_clamped",
        "diffuse",
        N_("The diffuse term is not clamped"),
        N_(
            "Where dot(L, N) < 0 the light is behind the face: the diffuse term must be 0 there (if "
            "(dot(L, N) "
            "> 0) or max(0.0, dot(L, N)))."
        ),
        diffuse_guard=False,
    ),
    _knob(
        "materials_swapped",
        "diffuse",
        N_("matdiff and matspec are swapped"),
        N_("The diffuse term uses matdiff and the specular term uses matspec."),
        diffuse_material="matspec",
        specular_material="matdiff",
    ),
    _knob(
        "diffuse_with_matspec",
        "diffuse",
        N_("The diffuse term uses matspec instead of matdiff"),
        N_("The diffuse term is colFocus * matdiff * dot(L, N)."),
        diffuse_material="matspec",
    ),
    _knob(
        "diffuse_without_light_color",
        "diffuse",
        N_("The diffuse term leaves out the light's colour"),
        N_("The diffuse term is colFocus * matdiff * dot(L, N): multiply by the light's colour."),
        diffuse_light_color=False,
    ),
    # Ambient
    _knob(
        "ambient_missing",
        "ambient",
        N_("The ambient term is missing"),
        N_("Add Ambient() = llumAmbient * matamb to the colour."),
        ambient="none",
    ),
    _knob(
        "ambient_without_matamb",
        "ambient",
        N_("The ambient term ignores matamb"),
        N_("The ambient term is llumAmbient * matamb, not llumAmbient alone."),
        ambient="plain",
    ),
    _knob(
        "ambient_with_matdiff",
        "ambient",
        N_("The ambient term uses matdiff instead of matamb"),
        N_("The ambient term is llumAmbient * matamb."),
        ambient="matdiff",
    ),
    Knob(
        "untouched_skeleton",
        "diffuse",
        N_("The skeleton's shader, unchanged: fcolor = matdiff"),
        N_(
            "The shader still writes fcolor = matdiff. Compute the lighting: Ambient() + Difus() (+ "
            "Especular() from exercise 2)."
        ),
        {"lit": False},
        priced=False,
    ),
    # The specular term
    Knob(
        "lambert_for_phong",
        "specular",
        N_("No specular term (Lambert where Phong is asked)"),
        N_("Add Especular(): matspec * colFocus * pow(dot(R, V), matshin), added to ambient + diffuse."),
        {"specular": False},
        priced=False,
    ),
    _knob(
        "reflect_wrong_sign",
        "specular",
        N_("R = reflect(L, N): the sign of reflect's first argument is flipped"),
        N_(
            "reflect(I, N) reflects the incident direction, which goes from the light to the vertex: R = "
            "reflect(-L, N)."
        ),
        reflect="L,N",
    ),
    _knob(
        "reflect_arguments_swapped",
        "specular",
        N_("R = reflect(N, L): reflect's arguments are swapped"),
        N_("reflect(I, N) reflects I about the normal N: R = reflect(-L, N)."),
        reflect="N,L",
    ),
    _knob(
        "view_vector_flipped",
        "specular",
        N_("V points away from the camera"),
        N_("The camera is at the origin of SCO, so V = normalize(-vertSCO.xyz)."),
        view_vector="flipped",
    ),
    _knob(
        "view_vector_not_normalized",
        "specular",
        N_("V is not normalized"),
        N_("V = normalize(-vertSCO.xyz): dot(R, V) must be a cosine."),
        normalize_v=False,
    ),
    _knob(
        "view_vector_to_world_origin",
        "specular",
        N_("V points to the world's origin, not to the camera"),
        N_("The camera is at the origin of SCO: V = normalize(-vertSCO.xyz)."),
        view_vector="world_origin",
    ),
    _knob(
        "blinn_phong",
        "specular",
        N_("Blinn-Phong's half vector instead of Phong's reflected vector"),
        N_(
            "The lab's specular term is Phong's: pow(dot(R, V), matshin) with R = reflect(-L, N), not "
            "pow(dot(N, H), matshin)."
        ),
        blinn=True,
    ),
    _knob(
        "specular_with_matdiff",
        "specular",
        N_("The specular term uses matdiff instead of matspec"),
        N_("The specular term is matspec * colFocus * pow(dot(R, V), matshin)."),
        specular_material="matdiff",
    ),
    _knob(
        "specular_without_light_color",
        "specular",
        N_("The specular term leaves out the light's colour"),
        N_(
            "The specular term is matspec * colFocus * pow(dot(R, V), matshin): "
            "multiply by the light's colour."
        ),
        specular_light_color=False,
    ),
    # Guards
    _knob(
        "specular_without_guard",
        "guards",
        N_("The specular term has no dot(N, L) guard"),
        N_("Where dot(N, L) < 0 the light does not reach the face: return no specular term there."),
        specular_guard_nl=False,
    ),
    _knob(
        "specular_without_rv_guard",
        "guards",
        N_("The specular term has no dot(R, V) guard"),
        N_("pow(dot(R, V), matshin) is undefined for dot(R, V) < 0: return no specular term there."),
        specular_guard_rv=False,
    ),
    _knob(
        "specular_without_shininess_guard",
        "guards",
        N_("The specular term has no matshin == 0 guard"),
        N_(
            "A material with matshin = 0 has no highlight: return no specular term there (pow(x, 0) is 1, "
            "and pow(0, 0) is undefined in GLSL)."
        ),
        shininess_guard=False,
    ),
    # Fitted values
    Knob(
        "wrong_light_position",
        "light_position",
        N_("The light is at {value} in SCA"),
        N_("Your light is at {value} in SCA; {expected}."),
        fitted="light_position",
    ),
    Knob(
        "light_fixed_in_sco",
        LIGHT,
        N_("The light is fixed at {value} in SCO: it moves with the camera"),
        N_(
            "Your light sits at {value} in SCO, so it moves with the camera; {expected}, and is taken to SCO "
            "with view."
        ),
        {"light_matrix": "none"},
        fitted="light_position",
    ),
    Knob(
        "light_color_ignored",
        "light_color",
        N_("The light's colour is {value}"),
        N_("Your light's colour is {value}; {expected}."),
        fitted="light_color",
    ),
    Knob(
        "ambient_light_ignored",
        "ambient",
        N_("The ambient light is {value}"),
        N_("Your ambient light is {value}; {expected}."),
        fitted="ambient_light",
    ),
    Knob(
        "shininess_fixed",
        "specular",
        N_("pow(..., {value}): the exponent is fixed, not matshin"),
        N_("The exponent is the material's shininess: pow(dot(R, V), matshin)."),
        fitted="shininess",
    ),
)
