"""Checks of what the student set on the C++ side (the widget values) and of the shader's
interface, which need no capture."""

from __future__ import annotations

from grader.engine.host import LightUniforms
from grader.engine.scene import Scene
from grader.grading.exercises import Check, Exercise
from grader.i18n import N_, Joined, Message
from grader.report.records import CheckResult
from grader.submission.widget import Widget

MISTAKE_TITLES = {
    "no_material": N_("No floor/wall material in the widget values"),
    "floor_not_shiny": N_("The floor/wall material has no highlight to speak of"),
    "spec_blue": N_("The floor/wall's specular colour is blue, not white"),
    "ambient_as_strong": N_("The floor/wall's ambient is as strong as its diffuse"),
    "not_blue": N_("The floor/wall material is not blue"),
    "no_key_moves": N_("No K/L key moves in the widget values"),
    "swapped_keys": N_("K and L are swapped"),
    "light_hardcoded": N_("The light's position is not a uniform"),
    "light_color_ignored": N_("The light's colour is not a uniform"),
}
"""What each mistake these checks name is called, as a mistake (a check's title says the goal)."""


def _json_like(**values: object) -> str:
    """A widget value as the report shows it (the old f-string's braces and lists)."""
    return (
        "{"
        + ", ".join(f'"{k}": {v:g}' if isinstance(v, float) else f'"{k}": {v}' for k, v in values.items())
        + "}"
    )


def _result(check: Check, passed_parts: list[bool], problems: list[str], mistake: str | None) -> CheckResult:
    fraction = sum(passed_parts) / len(passed_parts)
    score = round(check.points * fraction, 2)
    passed = all(passed_parts)
    message = "" if passed else Joined(" ", problems)
    details = {"mistake": mistake} if mistake and not passed else {}
    return CheckResult(check.name, check.title, score, check.points, passed, message, details)


def judge_floor_wall_material(check: Check, widget: Widget, scene: Scene) -> CheckResult:
    """Shiny blue plastic: clearly blue diffuse, white-ish specular strong enough for a
    highlight, a plastic's shininess, and ambient no brighter than diffuse."""
    material = widget.floor_wall_material
    if material is None:
        ref = scene.reference_plastic
        return CheckResult(
            check.name,
            check.title,
            0.0,
            check.points,
            False,
            Message(
                "No floor/wall material was given, so the rendering checks used a reference blue "
                "plastic. Submit the values you set in MyGLWidget as the widget's floor_wall_material, "
                "e.g. {example}.",
                example=_json_like(
                    amb=list(ref.amb), diff=list(ref.diff), spec=list(ref.spec), shin=ref.shin
                ),
            ),
            {"mistake": "no_material"},
        )
    r, g, b = material.diff
    blue = b >= 0.3 and b >= 2.0 * max(r, g)
    sr, sg, sb = material.spec
    strong = max(material.spec) >= 0.3
    white = strong and min(material.spec) >= 0.6 * max(material.spec)
    plastic = 8.0 <= material.shin <= 1000.0
    weak_ambient = max(material.amb) <= 0.5 * max(max(material.diff), 1e-6)
    problems = []
    if not blue:
        problems.append(
            Message(
                "The diffuse colour {diff} is not clearly blue: make blue dominate, e.g. (0, 0, 0.8).",
                diff=str(list(material.diff)),
            )
        )
    if not strong:
        problems.append(
            Message(
                "The specular colour {spec} is too weak to show a highlight: the floor is not shiny. "
                "A plastic's highlight is white: spec (1, 1, 1).",
                spec=str(list(material.spec)),
            )
        )
    elif not white:
        tinted = (
            N_(
                "The specular colour {spec} is blue; a plastic's highlight takes the light's colour, "
                "so spec should be white, e.g. (1, 1, 1)."
            )
            if sb > max(sr, sg)
            else N_(
                "The specular colour {spec} is tinted; a plastic's highlight takes the light's colour, "
                "so spec should be white, e.g. (1, 1, 1)."
            )
        )
        problems.append(Message(tinted, spec=str(list(material.spec))))
    if not plastic:
        problems.append(
            Message("A shininess of {shin:g} is not a plastic's: use something like 100.", shin=material.shin)
        )
    if not weak_ambient:
        problems.append(
            Message(
                "The ambient colour {amb} is as strong as the diffuse: ambient should be a small "
                "fraction of it, e.g. (0, 0, 0.2).",
                amb=str(list(material.amb)),
            )
        )
    mistake = None
    if not strong:
        mistake = "floor_not_shiny"
    elif not white and sb > max(sr, sg):
        mistake = "spec_blue"
    elif not weak_ambient:
        mistake = "ambient_as_strong"
    elif not blue:
        mistake = "not_blue"
    return _result(check, [blue, white, plastic, weak_ambient], problems, mistake)


def judge_keys(check: Check, widget: Widget, exercise: Exercise) -> CheckResult:
    """K moves the light towards X-, L towards X+, along X only, by a sensible step."""
    moves = widget.key_moves
    step = float(exercise.host.get("default_key_step", 0.1))
    if not moves or "K" not in moves or "L" not in moves:
        return CheckResult(
            check.name,
            check.title,
            0.0,
            check.points,
            False,
            Message(
                "No key moves were given, so the lighting checks used a step of {step:g}. Submit what "
                "K and L add to the light position in MyGLWidget as the widget's key_moves, e.g. "
                '{{"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}.',
                step=step,
            ),
            {"mistake": "no_key_moves"},
        )
    k, l_move = moves["K"], moves["L"]
    swapped = k[0] > 0 and l_move[0] < 0
    k_ok = k[0] < 0
    l_ok = l_move[0] > 0
    along_x = all(abs(c) < 1e-9 for c in (*k[1:], *l_move[1:]))
    sizes = [abs(k[0]), abs(l_move[0])]
    sensible = all(0.01 <= s <= 1.0 for s in sizes)
    problems = []
    if swapped:
        problems.append(N_("K and L are swapped: K must move the light towards X- and L towards X+."))
    else:
        if not k_ok:
            problems.append(
                Message(
                    "K moves the light by {move}: it must move it towards X- (negative x).", move=str(list(k))
                )
            )
        if not l_ok:
            problems.append(
                Message(
                    "L moves the light by {move}: it must move it towards X+ (positive x).",
                    move=str(list(l_move)),
                )
            )
    if not along_x:
        problems.append(N_("The keys must move the light along X only (y and z stay as they are)."))
    if not sensible:
        problems.append(
            N_("A step of between 0.01 and 1 per key press lets the light pass in front of Patricio.")
        )
    mistake = "swapped_keys" if swapped else None
    return _result(check, [k_ok, l_ok, along_x, sensible], problems, mistake)


def judge_light_uniforms(check: Check, lights: LightUniforms) -> CheckResult:
    problems = []
    if lights.position is None:
        problems.append(
            N_(
                "No active light-position uniform: declare 'uniform vec3 posFocus;' and use it (a "
                "declared but unused uniform is removed by the compiler)."
            )
        )
    if lights.color is None:
        problems.append(N_("No active light-colour uniform: declare 'uniform vec3 colorFocus;' and use it."))
    mistake = "light_hardcoded" if lights.position is None else "light_color_ignored"
    return _result(check, [lights.position is not None, lights.color is not None], problems, mistake)
