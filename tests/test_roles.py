"""The roles of a shader's uniforms (grader/engine/roles.py), as the student's program sets them:
by type and by the names the course uses in Catalan, Spanish and English, struct members
included; the light's space decided once per submission and said with its reason; and shaders of
those conventions, graded through GL, get full marks with the roles in every report."""

from __future__ import annotations

import json
import re

import pytest

from conftest import grade_text
from grader.engine.protocol import Interface
from grader.engine.roles import assign_roles, role_by_name, space_hint, tokens
from grader.report.text import to_text

KEYS = {"key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}


@pytest.mark.parametrize(
    ("name", "components", "role"),
    [
        ("posFoc", 3, "light_position"),
        ("colFoc", 3, "light_color"),
        ("focus.pos", 3, "light_position"),
        ("lights[0].color", 3, "light_color"),
        ("posLuz", 3, "light_position"),
        ("luzAmbiente", 3, "ambient_light"),
        ("colorAmbient", 3, "ambient_light"),
        ("scoLlum", 4, "light_position"),
        ("matNormal", 9, "normal_matrix"),
        ("normalMatrix4", 16, "normal_matrix"),
        ("PM", 16, "proj"),
        ("VM", 16, "view"),
        ("modelMatrix", 16, "model"),
        ("M", 16, "model"),
        ("matNormal", 3, None),  # a vec3 is no matrix
        ("posFoc", 16, None),  # nor a mat4 a light
        ("offset", 3, None),
    ],
)
def test_a_uniforms_role_comes_from_its_type_and_name(name, components, role) -> None:
    assert role_by_name(name, components) == role


def test_tokens_split_paths_camel_case_and_capitals() -> None:
    assert tokens("focus.posSCO") == ["focus", "pos", "sco"]
    assert tokens("lights[1].colorLlum") == ["lights", "color", "llum"]
    assert tokens("NM") == ["nm"]


def test_the_widget_and_the_skeleton_come_before_what_a_name_says(scene) -> None:
    interface = Interface({}, {}, {"lightA": 3, "lightB": 3, "proj": 16, "myProj": 16, "arr": 3}, {"arr": 4})
    roles = assign_roles(interface, scene.names, {"light_color": "lightB"})
    assert roles["lightB"] == ("light_color", "named in the widget's uniform_names")
    assert roles["lightA"] == ("light_position", "what its name says")
    assert roles["proj"] == ("proj", "the skeleton's name")
    assert "myProj" not in roles and "arr" not in roles  # the role is taken; an array is never set


@pytest.mark.parametrize(
    ("source", "name", "hint"),
    [
        ("uniform vec3 posFocus;  // ja en SCO\n", "posFocus", ("SCO", "the comment on 'posFocus' says SCO")),
        ("uniform vec3 posFocus;  // in SCA\n", "posFocus", ("SCA", "the comment on 'posFocus' says SCA")),
        ("uniform vec3 posFocus;  // SCA, not SCO\n", "posFocus", None),
        ("uniform vec3 lightPosEye;\n", "lightPosEye", ("SCO", "its name 'lightPosEye' says SCO")),
        ("uniform vec3 posFocus;\n", "posFocus", None),
        ("uniform vec3 posFocus;\n", None, None),
    ],
)
def test_where_the_light_is_said_to_arrive(source, name, hint) -> None:
    assert space_hint(source, name) == hint


def rename(source: str, pairs: list[tuple[str, str]]) -> str:
    for old, new in pairs:
        source = re.sub(rf"\b{re.escape(old)}\b", new, source)
    return source


def conventions(ex5: str) -> dict[str, tuple[str, dict[str, str], str]]:
    """Exercise 5's reference in the conventions real students use: (source, roles expected of
    some uniforms, the light's space and why). Most say nothing of the light's space, so their
    outputs decide it."""
    commented = ex5
    ex5 = ex5.replace("uniform vec3 posFocus;  // in SCA", "uniform vec3 posFocus;")
    light_in_sco = "vec4 focusSCO = vec4(scoLlum, 1.0);"
    struct = "struct Focus { vec3 pos; vec3 col; };\nuniform Focus focus;"
    declared = "uniform vec3 colorFocus;\nuniform vec3 posFocus;"
    inline_nm = "mat3 NormalMatrix = inverse(transpose(mat3(view * TG)));"
    detected = "SCA (detected from exercise 5's outputs)"
    return {
        "posFoc and colFoc": (
            rename(ex5, [("posFocus", "posFoc"), ("colorFocus", "colFoc")]),
            {"posFoc": "the light's position", "colFoc": "the light's colour"},
            detected,
        ),
        "Spanish names": (
            rename(ex5, [("posFocus", "posLuz"), ("colorFocus", "colorLuz"), ("llumAmbient", "luzAmbiente")]),
            {"posLuz": "the light's position", "luzAmbiente": "the ambient light"},
            detected,
        ),
        "PM and VM": (
            rename(ex5, [("proj", "PM"), ("view", "VM")]),
            {"PM": "the projection matrix"},
            detected,
        ),
        "a struct": (
            ex5.replace(declared, struct)
            .replace("vec4(posFocus", "vec4(focus.pos")
            .replace("colorFocus", "focus.col"),
            {"focus.pos": "the light's position", "focus.col": "the light's colour"},
            detected,
        ),
        "matNormal": (
            ex5.replace("uniform mat4 TG;", "uniform mat4 TG;\nuniform mat3 matNormal;").replace(
                inline_nm, "mat3 NormalMatrix = matNormal;"
            ),
            {"matNormal": "the normal matrix"},
            detected,
        ),
        "scoLlum with NormalMatrix": (
            ex5.replace("uniform vec3 posFocus;", "uniform vec3 scoLlum;\nuniform mat3 NormalMatrix;")
            .replace("vec4 focusSCO = view * vec4(posFocus, 1.0);", light_in_sco)
            .replace(inline_nm, ""),
            {"scoLlum": "the light's position", "NormalMatrix": "the normal matrix"},
            "SCO (its name 'scoLlum' says SCO)",
        ),
        "a comment on the light": (
            commented,
            {"posFocus": "the light's position"},
            "SCA (the comment on 'posFocus' says SCA)",
        ),
    }


@pytest.mark.parametrize("convention", list(conventions("")))
def test_a_correct_shader_in_a_students_convention_gets_full_marks(grader, convention) -> None:
    source, roles, space = conventions(grader.exercises[5].reference_source)[convention]
    report = grade_text(grader, source, [5, 6], KEYS)
    assert report.status == "graded" and report.score == report.max_score, to_text(report)
    assert [e.light_position_space for e in report.exercises] == [space, space]
    for name, role in roles.items():
        assert report.uniforms[name].startswith(role)
    text = to_text(report)
    assert all(name in text.split("Uniforms set:")[1] for name in roles)
    assert set(json.loads(report.to_json())["uniforms"]) >= set(roles)


def test_the_light_space_is_decided_once_by_exercise_5(grader) -> None:
    """Graded on exercises 2 and 5, the uniform light's space comes from exercise 5 (graded
    first, listed in order) and holds for exercise 2."""
    source = grader.exercises[5].reference_source.replace("posFocus;  // in SCA", "posFocus;")
    report = grade_text(grader, source, [2, 5], KEYS)
    assert [e.exercise for e in report.exercises] == [2, 5]
    assert {e.light_position_space for e in report.exercises} == {"SCA (detected from exercise 5's outputs)"}
    stated = grade_text(grader, source, [5], {"light_position_space": "SCA"})
    assert stated.exercises[0].light_position_space == "SCA (stated in the widget values)"


def test_roles_no_name_decides_are_chosen_by_the_outputs(grader) -> None:
    """`uniform vec3 a, b, c;` for the light's position, colour and ambient: no name says which,
    so the program's way of setting them is the one that explains exercise 5's outputs (full
    marks), said with its reason in every report."""
    source = rename(
        grader.exercises[5].reference_source.replace("posFocus;  // in SCA", "posFocus;"),
        [("posFocus", "a"), ("colorFocus", "b"), ("llumAmbient", "c")],
    )
    report = grade_text(grader, source, [5, 6], KEYS)
    assert report.status == "graded" and report.score == report.max_score, to_text(report)
    expected = {"a": "the light's position", "b": "the light's colour", "c": "the ambient light"}
    for name, role in expected.items():
        assert report.uniforms[name].startswith(role) and "no name says" in report.uniforms[name]
    assert "unset_uniform" not in {f.kind for f in report.findings}
    assert set(json.loads(report.to_json())["uniforms"]) >= set(expected)


def test_a_uniform_is_given_a_role_only_where_it_explains_more(grader) -> None:
    """An anonymous vec3 that is no light (a tint the shader multiplies by) is left unset when no
    role makes the outputs agree better, and the report says it is not set."""
    source = grader.exercises[2].reference_source.replace(
        "out vec3 fcolor;", "uniform vec3 tint;\nout vec3 fcolor;"
    )
    source = source.replace("gl_Position =", "fcolor *= tint + vec3(1.0);\n    gl_Position =", 1)
    report = grade_text(grader, source, [2])
    assert "tint" not in report.uniforms
    assert "unset_uniform" in {f.kind for f in report.findings}


def test_the_upload_page_shows_each_uniforms_role_and_the_light_space(grader, tmp_path) -> None:
    """The HTML page says what the text and JSON say: each role with why, and the light's space."""
    from fastapi.testclient import TestClient

    from conftest import FakePool
    from grader.service import ServiceSettings, create_app

    source = rename(
        grader.exercises[5].reference_source.replace("posFocus;  // in SCA", "posFocus;"),
        [("posFocus", "a"), ("colorFocus", "b"), ("llumAmbient", "c")],
    )
    report = grade_text(grader, source, [5])
    pool = FakePool()
    pool._answer = lambda job: report  # type: ignore[method-assign]
    settings = ServiceSettings(data_dir=tmp_path, workers=1)
    with TestClient(create_app(settings, pool=pool)) as client:
        page = client.post("/", files={"shader": ("mine.vert", source.encode())}, data={"exercise": "5"})
    assert page.status_code == 200
    for name, why in report.uniforms.items():
        assert f"<code>{name}</code> = {why}".replace("'", "&#39;") in page.text
    assert "taken in SCA (detected from exercise 5&#39;s outputs)" in page.text


def test_the_widget_names_struct_members_and_the_normal_matrix(grader) -> None:
    """uniform_names takes a uniform's GLSL path (a struct's member) and the normal matrix's
    role: a shader whose names say nothing gets full marks with the roles the widget gives."""
    inline_nm = "mat3 NormalMatrix = inverse(transpose(mat3(view * TG)));"
    source = (
        grader.exercises[5]
        .reference_source.replace("posFocus;  // in SCA", "posFocus;")
        .replace(
            "uniform vec3 colorFocus;\nuniform vec3 posFocus;",
            "struct Spot { vec3 p; vec3 c; };\nuniform Spot spot;\nuniform mat3 q;",
        )
        .replace("vec4(posFocus", "vec4(spot.p")
        .replace("colorFocus", "spot.c")
        .replace(inline_nm, "mat3 NormalMatrix = q;")
    )
    names = {"light_position": "spot.p", "light_color": "spot.c", "normal_matrix": "q"}
    report = grade_text(grader, source, [5], {"uniform_names": names, "light_position_space": "SCA"})
    assert report.score == report.max_score, to_text(report)
    for name in names.values():
        assert report.uniforms[name].endswith("(named in the widget's uniform_names)")
