"""The lighting model's knobs (grader/explain) on shaders of our own, graded through GL: each
mistake is named by the knob that reproduces it, with its value fitted, and costs only the check
that owns its concept; pairs are named together; what no knob explains gets no name. And the
model with no knob turned is the oracle."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import grade_text
from grader.explain.knobs import CONCEPTS, KNOBS
from grader.explain.model import Knobs, colors, positions, stack
from grader.grading.exercises import load_exercises
from grader.grading.mistakes import load_mistakes
from grader.oracle import evaluate
from grader.selfcheck.mutants import CORRECT_WIDGET
from grader.settings import Settings
from grader.submission.widget import Widget

# (the mistake named, or None; the exercise; replacements of the exercise's reference shader)
CASES = [
    (
        "ambient_light_ignored",
        1,
        [("vec3 llumAmbient = vec3(0.2, 0.2, 0.2);", "vec3 llumAmbient = vec3(0.35, 0.35, 0.35);")],
    ),
    (
        "specular_without_shininess_guard",
        2,
        [
            ("if ((dot(NormSCO, L) < 0) || (matshin == 0))", "if (dot(NormSCO, L) < 0)"),
            ("    if (dot(R, V) < 0)\n        return colRes;\n", ""),
            ("pow(dot(R, V), matshin)", "pow(max(dot(R, V), 0.0), matshin)"),
        ],
    ),
    ("specular_without_rv_guard", 2, [("    if (dot(R, V) < 0)\n        return colRes;\n", "")]),
    ("wrong_light_position", 2, [("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(1, 0, 1);")]),
    ("wrong_light_position", 2, [("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(0, 1, -1);")]),
    ("wrong_light_position", 2, [("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(1, 0, -1);")]),
    ("wrong_light_position", 1, [("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(-1, 0, 1);")]),
    ("wrong_light_position", 2, [("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(0, 0, 5);")]),
    ("shininess_fixed", 2, [("pow(dot(R, V), matshin)", "pow(dot(R, V), 92.16)")]),
    (
        "wrong_matrix_order",
        2,
        [("gl_Position = proj * vertSCO;", "gl_Position = proj * TG * view * vec4(vertex, 1.0);")],
    ),
    (
        "blinn_phong",
        2,
        [
            ("vec3 R = reflect(-L, NormSCO);", "vec3 R = NormSCO;"),
            ("vec3 V = normalize(-vertSCO.xyz);", "vec3 V = normalize(L + normalize(-vertSCO.xyz));"),
        ],
    ),
    ("specular_without_light_color", 2, [("return matspec * colFocus * shine;", "return matspec * shine;")]),
    (
        "light_through_model",
        2,
        [("vec4 focusSCO = view * vec4(posFocus, 1.0);", "vec4 focusSCO = view * TG * vec4(posFocus, 1.0);")],
    ),
    (
        "light_as_direction",
        1,
        [("vec3 L = normalize(focusSCO.xyz - vertSCO.xyz);", "vec3 L = normalize(focusSCO.xyz);")],
    ),
    (
        "light_vector_object_space",
        1,
        [("vec3 L = normalize(focusSCO.xyz - vertSCO.xyz);", "vec3 L = normalize(posFocus - vertex);")],
    ),
    (
        "light_view_twice",
        2,
        [
            (
                "vec4 focusSCO = view * vec4(posFocus, 1.0);",
                "vec4 focusSCO = view * view * vec4(posFocus, 1.0);",
            )
        ],
    ),
    (
        "normal_row_vector",
        2,
        [
            (
                "vec3 NormSCO = normalize(NormalMatrix * normal);",
                "vec3 NormSCO = normalize(normal * inverse(transpose(mat3(view * TG))));",
            )
        ],
    ),
    (
        "normal_in_world_space",
        2,
        [
            (
                "vec3 NormSCO = normalize(NormalMatrix * normal);",
                "vec3 NormSCO = normalize(inverse(transpose(mat3(TG))) * normal);",
            )
        ],
    ),
    (
        "light_vector_flipped",
        1,
        [
            (
                "vec3 L = normalize(focusSCO.xyz - vertSCO.xyz);",
                "vec3 L = normalize(vertSCO.xyz - focusSCO.xyz);",
            )
        ],
    ),
    (
        "diffuse_with_matspec",
        2,
        [
            (
                "colRes = colFocus * matdiff * dot(L, NormSCO);",
                "colRes = colFocus * matspec * dot(L, NormSCO);",
            )
        ],
    ),
    (
        "diffuse_without_light_color",
        2,
        [("colRes = colFocus * matdiff * dot(L, NormSCO);", "colRes = matdiff * dot(L, NormSCO);")],
    ),
    ("ambient_with_matdiff", 1, [("return llumAmbient * matamb;", "return llumAmbient * matdiff;")]),
    ("reflect_arguments_swapped", 2, [("vec3 R = reflect(-L, NormSCO);", "vec3 R = reflect(NormSCO, L);")]),
    ("view_vector_not_normalized", 2, [("vec3 V = normalize(-vertSCO.xyz);", "vec3 V = -vertSCO.xyz;")]),
    (
        "view_vector_to_world_origin",
        2,
        [
            (
                "vec3 V = normalize(-vertSCO.xyz);",
                "vec3 V = normalize((view * vec4(0, 0, 0, 1)).xyz - vertSCO.xyz);",
            )
        ],
    ),
    (
        "specular_with_matdiff",
        2,
        [("return matspec * colFocus * shine;", "return matdiff * colFocus * shine;")],
    ),
    (
        "materials_swapped",
        2,
        [
            (
                "colRes = colFocus * matdiff * dot(L, NormSCO);",
                "colRes = colFocus * matspec * dot(L, NormSCO);",
            ),
            ("return matspec * colFocus * shine;", "return matdiff * colFocus * shine;"),
        ],
    ),
    ("position_without_proj", 1, [("gl_Position = proj * vertSCO;", "gl_Position = vertSCO;")]),
    (
        "position_without_view",
        1,
        [("gl_Position = proj * vertSCO;", "gl_Position = proj * TG * vec4(vertex, 1.0);")],
    ),
    (
        "light_fixed_in_sco",
        2,
        [("vec4 focusSCO = view * vec4(posFocus, 1.0);", "vec4 focusSCO = vec4(0, 0, 2, 1);")],
    ),
    (
        "light_color_ignored",
        2,
        [("vec3 colorFocus = vec3(0.8, 0.8, 0.8);", "vec3 colorFocus = vec3(1.0, 1.0, 1.0);")],
    ),
    (
        "light_fixed_in_sco",
        2,
        [
            ("vec4 focusSCO = view * vec4(posFocus, 1.0);", "vec4 focusSCO = vec4(posFocus, 1.0);"),
            ("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(1, 0, 1);"),
        ],
    ),
    (
        "normal_not_normalized+light_vector_not_normalized",
        1,
        [
            ("vec3 NormSCO = normalize(NormalMatrix * normal);", "vec3 NormSCO = NormalMatrix * normal;"),
            ("vec3 L = normalize(focusSCO.xyz - vertSCO.xyz);", "vec3 L = focusSCO.xyz - vertSCO.xyz;"),
        ],
    ),
    (
        "blinn_phong+shininess_fixed",
        2,
        [
            ("vec3 R = reflect(-L, NormSCO);", "vec3 R = NormSCO;"),
            ("vec3 V = normalize(-vertSCO.xyz);", "vec3 V = normalize(L + normalize(-vertSCO.xyz));"),
            ("pow(dot(R, V), matshin)", "pow(dot(R, V), 40.0)"),
        ],
    ),
    (
        "ambient_missing+wrong_light_position",
        2,
        [
            ("return llumAmbient * matamb;", "return vec3(0);"),
            ("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(1, 0, 1);"),
        ],
    ),
    (None, 2, [("fcolor = Ambient()", "fcolor = sin(vertex * 7.0) * 0.5 + 0.5 + Ambient()")]),
    (
        None,
        2,
        [
            (
                "vec3 NormSCO = normalize(NormalMatrix * normal);",
                "vec3 NormSCO = normalize(NormalMatrix * normal * vec3(1.0, 0.5, 1.0));",
            )
        ],
    ),
]


def mistaken(exercise: int, replacements: list[tuple[str, str]], reference: str) -> str:
    for old, new in replacements:
        assert old in reference, old
        reference = reference.replace(old, new)
    return reference


@pytest.mark.parametrize(
    ("mistake", "number", "replacements"), CASES, ids=[f"ex{n}-{m}" for m, n, _ in CASES]
)
def test_each_knob_names_its_mistake_and_costs_its_owner_only(grader, mistake, number, replacements) -> None:
    exercise = grader.exercises[number]
    report = grade_text(grader, mistaken(number, replacements, exercise.reference_source), [number])
    result = report.exercises[0]
    assert result.score <= 0.9 * result.max_score  # every mistake costs at least a tenth
    if mistake is None:  # nothing named that would not explain the outputs, and that said plainly
        assert result.mistake is None or result.mistake.id in ("nan_output",)
        assert [f.exercise for f in report.findings if f.kind == "unexplained"] == [number]
        return
    assert not [f for f in report.findings if f.kind == "unexplained"]
    assert result.mistake is not None and result.mistake.id == mistake
    owners = {exercise.owner(k.concept).name for k in KNOBS if k.id in mistake.split("+")}
    lost = {c.name for c in result.checks if c.score < c.max_score}
    assert lost == owners == set(result.mistake.costs)
    assert result.score == pytest.approx(result.max_score - sum(result.mistake.costs.values()))


def test_a_fitted_light_is_told_where_it_is(grader) -> None:
    source = mistaken(
        2,
        [("vec3 posFocus = vec3(1, 1, 1);", "vec3 posFocus = vec3(0.5, 0.0, 1.5);")],
        grader.exercises[2].reference_source,
    )
    result = grade_text(grader, source, [2]).exercises[0]
    assert result.mistake is not None and result.mistake.fitted["wrong_light_position"] == pytest.approx(
        (0.5, 0.0, 1.5), abs=1e-3
    )
    assert (
        "Your light is at (0.50, 0.00, 1.50) in SCA; exercise 2 has it at (1.00, 1.00, 1.00) in SCA."
        == result.mistake.message
    )


def test_the_model_with_no_knob_turned_is_the_oracle(grader) -> None:
    for number in (1, 2, 5):
        states = grader.states(grader.exercises[number], Widget(), 7)
        draws = [(s, d) for s in states for d in ("figure", "room")]
        rows = stack(grader.scene, draws)
        want = np.concatenate([evaluate(grader.scene, s, d).color for s, d in draws])
        where = np.concatenate([evaluate(grader.scene, s, d).position for s, d in draws])
        assert np.abs(colors(rows, Knobs()) - want).max() < 1e-12
        assert np.abs(positions(rows, Knobs()) - where).max() < 1e-12


def test_every_exercise_prices_every_concept_at_a_tenth_or_more(grader) -> None:
    for exercise in grader.exercises.values():
        for concept in CONCEPTS:
            owner = exercise.owner(concept)
            assert owner is not None, (exercise.number, concept)
            assert owner.points >= 0.1 * exercise.max_score, (exercise.number, concept)
            assert owner.kind == "capture", (exercise.number, concept)


def library_cases() -> list[tuple[str, int, int]]:
    """(mistake id, its index in the library, exercise) for every known mistake of
    scenes/mistakes.toml and every exercise it applies to."""
    settings = Settings()
    mistakes = load_mistakes(settings.scenes_dir, settings.reference_dir)
    exercises = load_exercises(settings.scenes_dir, settings.reference_dir)
    return [
        (mistake.id, index, number)
        for index, mistake in enumerate(mistakes)
        for number, exercise in exercises.items()
        if mistake.source_for(exercise) is not None
    ]


@pytest.mark.parametrize(("mistake", "index", "number"), library_cases())
def test_the_known_mistakes_library_is_named_by_the_model(grader, mistake, index, number) -> None:
    """Each of the library's mistakes, where it costs points, is named for what it is."""
    exercise = grader.exercises[number]
    report = grade_text(grader, grader.mistakes[index].source_for(exercise), [number], CORRECT_WIDGET)
    result = report.exercises[0]
    if result.score == result.max_score:
        return  # equivalent under this exercise's variants: the selftest accounts for those
    assert result.mistake is not None, (mistake, number)
    assert mistake in {result.mistake.id, *result.mistake.alternatives}, (number, result.mistake.id)
