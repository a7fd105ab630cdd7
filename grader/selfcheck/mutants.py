"""Mutation score: mutants derived automatically from each reference shader, graded like
students' shaders. A mutant that loses points is killed; one that survives is either equivalent
(its outputs equal the reference's wherever the exercise looks) — and then probes say why — or a
survivor, a hole in the exercise's variants.

    grader mutants [--exercise N] [--out docs/mutants.md]
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np

from grader.engine.scene import OBJECTS, HostState
from grader.grading.compare import compare_colors, compare_positions
from grader.grading.exercises import Exercise
from grader.grading.grader import Grader
from grader.submission.source import Source
from grader.submission.widget import Widget, parse_widget

# The widget values a correct student gives (the C++ side of exercises 3 and 6). No light space:
# mutants are graded as a student's shader is, and the references' "// in SCA" says it.
CORRECT_WIDGET = {
    "floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100},
    "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]},
}


@dataclass(frozen=True)
class Mutant:
    operator: str
    description: str
    source: str


@dataclass(frozen=True)
class MutantResult:
    exercise: int
    mutant: Mutant
    score: float
    max_score: float
    verdict: str  # "killed", "equivalent" or "survivor"
    reason: str = ""


def _main_body(source: str) -> tuple[int, int]:
    """Where the code lies that may be mutated: after the declarations."""
    start = source.index("out vec3 fcolor;")
    return start, len(source)


def _balanced(source: str, open_at: int) -> int:
    """Index just past the parenthesis that closes the one at `open_at`."""
    depth = 0
    for i in range(open_at, len(source)):
        depth += {"(": 1, ")": -1}.get(source[i], 0)
        if depth == 0:
            return i + 1
    raise ValueError("unbalanced parentheses")


def _each(pattern: str, source: str) -> Iterator[re.Match[str]]:
    start, end = _main_body(source)
    for match in re.finditer(pattern, source):
        if start <= match.start() < end:
            yield match


# Operators that replace one piece of text wherever it occurs after the declarations:
# (operator, description, pattern, replacement).
_REPLACEMENTS = (
    ("reflect_sign", "reflect(L, N) instead of reflect(-L, N)", r"reflect\(-", "reflect("),
    (
        "drop_view_on_light",
        "the light without view (used as if in SCO)",
        r"view \* vec4\(posFocus",
        "vec4(posFocus",
    ),
    (
        "normal_matrix",
        "mat3(view * TG) instead of NormalMatrix",
        r"inverse\(transpose\(mat3\(view \* TG\)\)\)",
        "mat3(view * TG)",
    ),
    ("drop_guard", "drop the matshin == 0 guard", r"\s*\|\|\s*\(matshin == 0\)", ""),
    ("drop_guard", "drop the dot(N, L) < 0 guard", r"\(dot\(NormSCO, L\) < 0\) \|\| ", ""),
    ("drop_guard", "drop the dot(R, V) < 0 guard", r"\n\s*if \(dot\(R, V\) < 0\)\n\s*return colRes;", ""),
    (
        "fix_exponent",
        "pow(dot(R, V), 10.0): a fixed exponent",
        r"pow\(dot\(R, V\), matshin\)",
        "pow(dot(R, V), 10.0)",
    ),
    ("drop_material", "llumAmbient alone as the ambient term", r"llumAmbient \* matamb", "llumAmbient"),
    ("negate_view", "V = normalize(vertSCO): its sign flipped", r"normalize\(-vertSCO", "normalize(vertSCO"),
)
_FLIPS = {">": "<", "<": ">", "==": "!="}


def derive_mutants(source: str) -> list[Mutant]:
    """One mutant per place each operator applies to."""
    mutants: list[Mutant] = []

    def add(operator: str, description: str, text: str) -> None:
        if text != source and all(m.source != text for m in mutants):
            mutants.append(Mutant(operator, description, text))

    def splice(match: re.Match[str], replacement: str) -> str:
        return source[: match.start()] + replacement + source[match.end() :]

    colour = re.search(r"fcolor = (.+);", source)
    if colour:
        terms = [t.strip() for t in _split_top_level(colour.group(1), "+")]
        for i, term in enumerate(terms):
            rest = " + ".join(t for j, t in enumerate(terms) if j != i) or "vec3(0)"
            add("drop_term", f"drop {term.split('(')[0]}() from fcolor", splice(colour, f"fcolor = {rest};"))
    for operator, description, pattern, replacement in _REPLACEMENTS:
        for match in _each(pattern, source):
            add(operator, description, splice(match, replacement))
    for match in _each(r"normalize\(", source):
        close = _balanced(source, match.end() - 1)
        inner = source[match.end() : close - 1]
        add(
            "drop_normalize",
            f"drop normalize({inner})",
            source[: match.start()] + f"({inner})" + source[close:],
        )
    for match in _each(r"(?<=[\s)])(==|<|>)(?=\s)", source):
        op = match.group(1)
        line = source[source.rfind("\n", 0, match.start()) + 1 : source.find("\n", match.end())].strip()
        add("flip_comparison", f"'{op}' flipped to '{_FLIPS[op]}' in: {line}", splice(match, _FLIPS[op]))
    start, _ = _main_body(source)
    body = source[start:]
    if "matspec" in body:
        swapped = body.replace("matspec", "\0").replace("matdiff", "matspec").replace("\0", "matdiff")
        add("swap_materials", "matspec and matdiff swapped", source[:start] + swapped)
    return mutants


def _split_top_level(expression: str, separator: str) -> list[str]:
    parts, depth, current = [], 0, ""
    for char in expression:
        depth += {"(": 1, ")": -1}.get(char, 0)
        if char == separator and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    parts.append(current)
    return parts


def _probes(exercise: Exercise, states: list[HostState], grader: Grader) -> list[tuple[str, list[HostState]]]:
    """Inputs the exercise's variants do not have, each named for the equivalence reasons."""
    n = len(grader.scene.figure.materials)
    rng = np.random.default_rng(0)
    base = states
    colours = tuple(tuple(rng.uniform(0.2, 0.9, 3).tolist()) for _ in range(n))
    return [
        (
            "a material with matspec != 0 and matshin = 0",
            [
                replace(
                    s, figure_specular=True, model_specular=((0.6, 0.6, 0.6),) * n, model_shininess=(0.0,) * n
                )
                for s in base
            ],
        ),
        (
            "a specular term in the scene",
            [
                replace(
                    s,
                    figure_specular=True,
                    model_specular=((0.6, 0.6, 0.6),) * n,
                    model_shininess=(20.0,) * n,
                )
                for s in base
            ],
        ),
        ("ambient on every material", [replace(s, model_ambient=colours) for s in base]),
        (
            "a rotated, non-uniformly scaled model",
            [replace(s, model_rotation=(70.0, (0.3, 0.8, 0.5)), model_scale=(1.7, 0.5, 1.2)) for s in base],
        ),
        (
            "another light colour and ambient light",
            [replace(s, light_color=(0.9, 0.4, 0.2), ambient_light=(0.3, 0.1, 0.4)) for s in base],
        ),
    ]


def _differs(grader: Grader, exercise: Exercise, source: str, states: list[HostState]) -> bool:
    """Whether `source` computes something other than the reference on `states`."""
    for state in states:
        for obj in OBJECTS:
            mine = grader.known_outputs(source, state, obj)
            theirs = grader.known_outputs(exercise.reference_source, state, obj)
            if not compare_positions(mine[1], theirs[1]).ok.all():
                return True
            if not compare_colors(mine[0], theirs[0], grader.lighting(state, obj), "all").ok.all():
                return True
    return False


def run_mutants(grader: Grader, numbers: list[int] | None = None) -> list[MutantResult]:
    widget: Widget = parse_widget(CORRECT_WIDGET)
    results = []
    for number in numbers or sorted(grader.exercises):
        exercise = grader.exercises[number]
        states = grader.states(exercise, widget, grader.settings.seed)
        for mutant in derive_mutants(exercise.reference_source):
            report = grader.grade(
                Source(mutant.source, f"ex{number}-{mutant.operator}.vert"), [number], widget
            )
            if report.status != "graded" or report.score < report.max_score:
                verdict, reason = "killed", ""
            elif _differs(grader, exercise, mutant.source, states):
                verdict, reason = "survivor", "differs from the reference, but no check loses points"
            else:
                verdict = "equivalent"
                reason = next(
                    (
                        f"differs only with {what}, which no variant of exercise {number} has"
                        for what, probe in _probes(exercise, states, grader)
                        if _differs(grader, exercise, mutant.source, probe)
                    ),
                    "computes the same as the reference on every input tried (the same function)",
                )
            results.append(MutantResult(number, mutant, report.score, report.max_score, verdict, reason))
    return results


def mutants_markdown(results: list[MutantResult], command: str) -> str:
    lines = [
        "# Mutation score",
        "",
        f"Produced by `{command}`.",
        "",
        "Mutants are derived automatically from each exercise's reference shader "
        "(`grader/selfcheck/mutants.py`) and graded like a student's shader, with the correct widget "
        "values. Killed: loses points. Equivalent: its outputs equal the reference's on every "
        "variant the exercise grades under (the reason comes from probing other inputs). "
        "Survivor: differs, yet loses no points (a hole in the variants).",
        "",
        "| exercise | mutants | killed | equivalent | survivors | killed / non-equivalent |",
        "|---|---|---|---|---|---|",
    ]
    for number in sorted({r.exercise for r in results}):
        mine = [r for r in results if r.exercise == number]
        killed = sum(r.verdict == "killed" for r in mine)
        equivalent = sum(r.verdict == "equivalent" for r in mine)
        survivors = sum(r.verdict == "survivor" for r in mine)
        lines.append(
            f"| {number} | {len(mine)} | {killed} | {equivalent} | {survivors} | "
            f"{killed} / {killed + survivors} |"
        )
    lines += [
        "",
        "## Every mutant",
        "",
        "| ex | operator | mutation | score | verdict | why |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        description = r.mutant.description.replace("|", "\\|")
        lines.append(
            f"| {r.exercise} | {r.mutant.operator} | {description} | "
            f"{r.score:g} / {r.max_score:g} | {r.verdict} | {r.reason} |"
        )
    return "\n".join(lines) + "\n"
