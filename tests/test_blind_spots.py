"""Mistakes that no variant used to show, each in a shader of our own that must now lose at least
a tenth of its exercise: ambient dropped only where the light reaches (exercise 2), an unclamped
diffuse term in exercise 4, a hard-coded light colour in exercise 6, and gl_VertexID spelled
through a macro, which the distinct-vertex shortcut would have hidden."""

from __future__ import annotations

import pytest

from conftest import grade_text

KEYS = {"key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}

CASES = [
    (
        "ambient only where the light does not reach",
        2,
        [
            (
                "fcolor = Ambient() + ",
                "fcolor = (dot(L, NormSCO) > 0.0 ? vec3(0.0) : Ambient()) + ",
            )
        ],
    ),
    ("diffuse not clamped", 4, [("if (dot(L, NormSCO) > 0)", "if (true)")]),
    ("light colour hard-coded", 6, [("uniform vec3 colorFocus;", "vec3 colorFocus = vec3(0.8, 0.8, 0.8);")]),
]


@pytest.mark.parametrize(("what", "number", "replacements"), CASES, ids=[c[0] for c in CASES])
def test_a_mistake_no_variant_showed_now_loses_a_tenth(grader, what, number, replacements) -> None:
    source = grader.exercises[number].reference_source
    for old, new in replacements:
        assert old in source
        source = source.replace(old, new)
    result = grade_text(grader, source, [number], KEYS).exercises[0]
    assert result.score <= 0.9 * result.max_score, what


def test_gl_vertex_id_spelled_by_a_macro_is_drawn_whole_and_said(grader) -> None:
    source = (
        grader.exercises[1]
        .reference_source.replace("out vec3 fcolor;", "out vec3 fcolor;\n#define GLUE(a, b) a##b")
        .replace("fcolor = ", "fcolor = (GLUE(gl_Vertex, ID) >= 2000) ? vec3(1.0, 0.0, 0.0) : ", 1)
    )
    assert "gl_VertexID" not in source
    report = grade_text(grader, source, [1])
    assert report.status == "graded" and report.score < report.max_score
    assert [f for f in report.findings if f.kind == "vertex_id"]


def test_a_correct_shader_is_drawn_whole_once_and_untouched(grader) -> None:
    report = grade_text(grader, grader.exercises[2].reference_source, [2])
    assert report.score == report.max_score and not report.findings
