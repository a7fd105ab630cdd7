"""Source in: uploads that cannot be shaders, and compile/link errors explained in the
student's line numbers and in plain words."""

from __future__ import annotations

import pytest

from conftest import grade_text, reference
from grader import InvalidSubmission, decode_source


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"", "empty"),
        (b"   \n\t\n", "empty"),
        (b"\x7fELF\x02\x01\x01\x00\x00\x00", "binary"),
        ("#version 330 core\n// caf\u00e9\n".encode("latin-1"), "UTF-8"),
        (b"x" * (256 * 1024 + 1), "limit"),
    ],
)
def test_uploads_that_cannot_be_shaders_are_refused(data, words):
    with pytest.raises(InvalidSubmission, match=words):
        decode_source(data, "upload.vert")


def test_utf8_with_bom_and_crlf_is_accepted():
    source = decode_source(b"\xef\xbb\xbf#version 330 core\r\nvoid main() {}\r\n")
    assert source.text.startswith("#version") and "\r" not in source.text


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
