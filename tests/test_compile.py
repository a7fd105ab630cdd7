"""The compile stage (grader/grading/compile.py): build errors explained in the student's line
numbers and in plain words, the interface's findings, and which uniforms the program sets.

Most tests build ShaderBuildError logs (as Mesa and NVIDIA write them) and Interface values by
hand and need no GL; they may not make a context. The tests that take the session's `grader`
fixture compile real GLSL on EGL, so that the logs above stay the driver's."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from conftest import assert_no_gl, grade_text, reference, refusing_gl
from grader.engine.host import find_light_uniforms
from grader.engine.protocol import Interface, ShaderBuildError
from grader.engine.scene import ShaderNames
from grader.grading.compile import explain_build_error, interface_findings, set_uniforms

# What the skeleton program provides, as scenes/scene.toml says (fewer light names).
NAMES = ShaderNames(
    attributes={"vertex": 3, "normal": 3, "matamb": 3, "matdiff": 3, "matspec": 3, "matshin": 1},
    normal_matrix=("NormalMatrix", "normalMatrix"),
    light_position=("posFocus",),
    light_color=("colorFocus", "colFocus"),
    ambient_light=("llumAmbient",),
)
SOURCE = (
    "#version 330 core\nin vec3 vertex;\nout vec3 fcolor;\nvoid main() {\n    gl_Position = vec4(x);\n}\n"
)
MATRICES = {"proj": 16, "view": 16, "TG": 16}


@pytest.fixture(autouse=True)
def no_gl(request: pytest.FixtureRequest) -> Iterator[None]:
    """A test that does not take the GL `grader` runs without EGL: asking for a context fails."""
    if "grader" in request.fixturenames:
        yield
        return
    with refusing_gl():
        yield


def interface(attributes: dict[str, int], uniforms: dict[str, int] | None = None, **types: str) -> Interface:
    """An interface as the driver reports it: float attributes unless `types` says otherwise."""
    uniforms = dict(MATRICES if uniforms is None else uniforms)
    return Interface(
        attributes=attributes,
        attribute_types={name: types.get(name, "f") for name in attributes},
        uniforms=uniforms,
        uniform_arrays=dict.fromkeys(uniforms, 1),
    )


@dataclass(frozen=True)
class Program:
    """A built program as grading sees it (a CompiledProgram)."""

    interface: Interface
    source: str = ""
    key: str = "test"


def kinds(findings) -> list[str]:
    return [f.kind for f in findings]


def test_no_test_here_but_the_gl_ones_can_make_a_gl_context() -> None:
    assert_no_gl()


# Build errors, from logs written by hand.


def test_a_build_error_keeps_the_students_line_and_its_text() -> None:
    error = ShaderBuildError("compile", "0:5(24): error: `x' undeclared\n0:5(19): warning: unused")
    result = explain_build_error(SOURCE, error)
    assert not result.ok and result.log == error.log
    assert result.errors == [
        {"line": 5, "message": "error: `x' undeclared", "text": "gl_Position = vec4(x);"},
        {"line": 5, "message": "warning: unused", "text": "gl_Position = vec4(x);"},
    ]
    assert result.explanation == ""  # nothing the lab's students are told about in words


def test_nvidia_logs_and_lines_past_the_end_are_kept_without_text() -> None:
    log = (
        '0(2) : error C1008: undefined variable "vertx"\n0(99) : error C0000: syntax error\n'
        "error: link failed"
    )
    result = explain_build_error(SOURCE, ShaderBuildError("link", log))
    assert result.errors == [
        {"line": 2, "message": 'error C1008: undefined variable "vertx"', "text": "in vec3 vertex;"},
        {"line": 99, "message": "error C0000: syntax error", "text": ""},
        {"line": None, "message": "error: link failed", "text": ""},
    ]


def test_a_missing_version_line_is_explained_whatever_the_log() -> None:
    body = SOURCE.replace("#version 330 core\n", "")
    log = (
        "0:1(1): error: `in' qualifier in declaration of `vertex' only valid for function parameters "
        "in GLSL 1.10"
    )
    explanation = explain_build_error(body, ShaderBuildError("compile", log)).explanation
    assert "no '#version 330 core' line" in explanation and "GLSL 1.10" in explanation
    assert (
        "#version 330 core" not in explain_build_error(SOURCE, ShaderBuildError("compile", log)).explanation
    )


def test_another_version_is_explained_where_the_log_speaks_of_versions() -> None:
    text = SOURCE.replace("#version 330 core", "#version 310 es")
    log = (
        "0:1(10): error: GLSL 3.10 ES is not supported. Supported versions are: 1.10, 1.20, 3.30 and 1.00 ES"
    )
    explanation = explain_build_error(text, ShaderBuildError("compile", log)).explanation
    assert explanation == "The shader asks for '#version 310'; the lab's shaders are '#version 330 core'."
    other = ShaderBuildError("compile", "0:5(24): error: `x' undeclared")
    assert explain_build_error(text, other).explanation == ""


def test_a_retyped_fcolor_is_explained() -> None:
    log = (
        "error: vertex shader output `fcolor' declared as type `vec4', but fragment shader input "
        "declared as type `vec3'"
    )
    explanation = explain_build_error(SOURCE, ShaderBuildError("link", log)).explanation
    assert "'fcolor' has the wrong type" in explanation and "out vec3 fcolor;" in explanation


@pytest.mark.parametrize(
    "log",
    [
        "error: Transform feedback varying fcolor undeclared.",
        "error: fragment shader input `fcolor' has no matching output in the previous stage",
    ],
)
def test_a_missing_fcolor_is_explained(log: str) -> None:
    explanation = explain_build_error(SOURCE, ShaderBuildError("link", log)).explanation
    assert explanation.startswith("The vertex shader has no 'out vec3 fcolor'")


def test_a_missing_gl_position_is_explained() -> None:
    log = "error: Transform feedback varying gl_Position undeclared."
    explanation = explain_build_error(SOURCE, ShaderBuildError("link", log)).explanation
    assert explanation == "The shader must write gl_Position = proj * view * TG * vec4(vertex, 1.0)."


# Interface findings, from interfaces written by hand.


def test_the_skeletons_interface_has_no_findings() -> None:
    found = interface(
        dict(NAMES.attributes) | {"gl_VertexID": 1}, {**MATRICES, "posFocus": 3}, gl_VertexID="i"
    )
    assert interface_findings(found, NAMES, {"proj", "view", "TG", "posFocus"}) == []


def test_an_unknown_attribute_is_found_with_the_name_it_may_mean() -> None:
    findings = interface_findings(interface({"vertex": 3, "normals": 3, "brillo": 1}), NAMES, set(MATRICES))
    assert kinds(findings) == ["unknown_attribute", "unknown_attribute"]
    normals, brillo = (f.message for f in findings)
    assert normals.startswith("The shader reads the attribute 'normals', which the program does not provide")
    assert "vertex, normal, matamb, matdiff, matspec, matshin" in normals
    assert normals.endswith("Did you mean 'normal'?")
    assert "'brillo'" in brillo and "Did you mean" not in brillo


@pytest.mark.parametrize(
    ("attributes", "types", "wanted"),
    [
        ({"vertex": 3, "matshin": 3}, {}, "in float matshin;"),
        ({"vertex": 3, "normal": 4}, {}, "in vec3 normal;"),
        ({"vertex": 3, "normal": 3}, {"normal": "i"}, "in vec3 normal;"),  # an ivec3
    ],
)
def test_an_attribute_of_another_type_is_found(attributes, types, wanted) -> None:
    findings = interface_findings(interface(attributes, **types), NAMES, set(MATRICES))
    assert kinds(findings) == ["attribute_type"] and f"declared '{wanted}'" in findings[0].message


def test_a_shader_that_never_reads_vertex_is_told_to() -> None:
    findings = interface_findings(interface({"normal": 3}), NAMES, set(MATRICES))
    assert kinds(findings) == ["unused_attribute"] and "vec4(vertex, 1.0)" in findings[0].message


def test_each_uniform_the_program_does_not_set_is_found_by_name() -> None:
    uniforms = {**MATRICES, "brillo": 1, "posFocus": 3, "alpha": 1}
    findings = interface_findings(
        interface({"vertex": 3}, uniforms), NAMES, {"proj", "view", "TG", "posFocus"}
    )
    assert kinds(findings) == ["unset_uniform", "unset_uniform"]
    assert ["'alpha'" in findings[0].message, "'brillo'" in findings[1].message] == [True, True]
    assert "it stays 0" in findings[0].message and "uniform_names" in findings[0].message


# Which uniforms the program sets.


def test_set_uniforms_are_the_matrices_and_the_light_by_name_and_type(scene) -> None:
    uniforms = {**MATRICES, "NormalMatrix": 9, "posFocus": 3, "colFocus": 4, "llumAmbient": 3, "brillo": 1}
    program = Program(interface({"vertex": 3}, uniforms))
    lights = find_light_uniforms(program.interface, scene)
    assert set_uniforms(program, lights) == {
        "proj",
        "view",
        "TG",
        "NormalMatrix",
        "posFocus",
        "colFocus",
        "llumAmbient",
    }
    # A uniform the program does not hold (brillo means nothing to it) is not set.
    assert "brillo" not in set_uniforms(program, lights)


def test_a_uniform_of_another_type_or_an_array_is_not_set(scene) -> None:
    uniforms = {"proj": 16, "view": 9, "TG": 16, "normalMatrix": 16, "NormalMatrix": 3, "posFocus": 1}
    found = interface({"vertex": 3}, uniforms)
    arrays = Interface(
        found.attributes, found.attribute_types, found.uniforms, {**found.uniform_arrays, "TG": 2}
    )
    lights = find_light_uniforms(arrays, scene)
    # view as a mat3, NormalMatrix as a vec3, posFocus as a float, TG an array of two.
    assert set_uniforms(Program(arrays), lights) == {"proj", "normalMatrix"}
    findings = interface_findings(arrays, NAMES, set_uniforms(Program(arrays), lights))
    assert {f.message.split("'")[1] for f in findings} == {"view", "TG", "NormalMatrix", "posFocus"}


# Real GLSL on EGL (the session's GL grader): the driver's own logs and interfaces.


def test_compile_error_keeps_students_line_numbers(grader):
    lines = reference(2).splitlines()
    target = next(i for i, line in enumerate(lines) if "vec3 V = normalize" in line)
    lines[target] = lines[target].replace(";", "")  # a missing semicolon
    report = grade_text(grader, "\n".join(lines), [2])
    assert report.status == "compile_error" and report.score == 0
    first = report.compile.errors[0]
    # Mesa reports a missing ';' on the next statement's line.
    assert first["line"] in (target + 1, target + 2)
    assert first["text"] == lines[first["line"] - 1].strip()
    assert "syntax error" in first["message"]
    assert all(c.message for e in report.exercises for c in e.checks)


def test_missing_version_is_explained(grader):
    body = "\n".join(line for line in reference(1).splitlines() if not line.startswith("#version"))
    report = grade_text(grader, body, [1])
    assert report.status == "compile_error"
    assert "#version 330 core" in report.compile.explanation


def test_missing_fcolor_is_explained(grader):
    text = reference(1).replace("out vec3 fcolor;", "out vec3 color;").replace("fcolor =", "color =")
    report = grade_text(grader, text, [1])
    assert report.status == "compile_error"
    assert "out vec3 fcolor" in report.compile.explanation


def test_retyped_fcolor_is_explained(grader):
    text = (
        reference(1)
        .replace("out vec3 fcolor;", "out vec4 fcolor;")
        .replace(
            "fcolor = Ambient() + Difus(NormSCO, L, colorFocus);",
            "fcolor = vec4(Ambient() + Difus(NormSCO, L, colorFocus), 1.0);",
        )
    )
    report = grade_text(grader, text, [1])
    assert report.status == "compile_error"
    assert "wrong type" in report.compile.explanation and "vec3" in report.compile.explanation


def test_renamed_attribute_is_explained_and_graded(grader):
    text = reference(1).replace("in vec3 normal;", "in vec3 normals;").replace("* normal)", "* normals)")
    report = grade_text(grader, text, [1])
    assert report.status == "graded" and report.score < 10
    messages = [f.message for f in report.findings if f.kind == "unknown_attribute"]
    assert messages and "'normals'" in messages[0] and "Did you mean 'normal'" in messages[0]


def test_unknown_uniform_is_reported(grader):
    text = (
        reference(1)
        .replace("uniform mat4 TG;", "uniform mat4 TG;\nuniform float brillo;")
        .replace("fcolor = Ambient()", "fcolor = brillo + Ambient()")
    )
    report = grade_text(grader, text, [1])
    assert any(f.kind == "unset_uniform" and "'brillo'" in f.message for f in report.findings)


def test_a_uniform_of_another_type_is_reported_not_a_crash(grader):
    text = (
        reference(1)
        .replace("uniform mat4 TG;", "uniform mat3 TG;")
        .replace("view * TG * vec4(vertex, 1.0)", "view * vec4(TG * vertex, 1.0)")
        .replace("mat3(view * TG)", "mat3(view) * TG")
    )
    report = grade_text(grader, text, [1])
    assert report.status == "graded" and report.score < 10
    assert any(f.kind == "unset_uniform" and "'TG'" in f.message for f in report.findings)


def test_vec4_vertex_reads_w_1_as_the_program_uploads_it(grader):
    text = reference(1).replace("in vec3 vertex;", "in vec4 vertex;").replace("vec4(vertex, 1.0)", "vertex")
    report = grade_text(grader, text, [1])
    assert report.status == "graded"
    assert report.score == 10
