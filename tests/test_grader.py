"""Grading as a whole: determinism, NaN findings, time limits, the light's space, another model."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest

from conftest import FULL_WIDGET, REFERENCES, SHADERS, grade_file, grade_text, reference
from grader import Grader, Settings, decode_source
from grader.engine.scene import Samples


def test_same_input_same_seed_gives_byte_identical_json(grader):
    path = SHADERS / "mistakes" / "no_normal_matrix_mat3_mv.vert"
    first = grade_file(grader, path, None, FULL_WIDGET).to_json(timing=False)
    again = grade_file(grader, path, None, FULL_WIDGET).to_json(timing=False)
    assert first == again
    data = json.loads(first)
    assert {"score", "max_score", "compile", "exercises"} <= set(data)
    check = data["exercises"][0]["checks"][0]
    assert {"name", "score", "max_score", "passed", "message"} <= set(check)


def test_a_fresh_grader_gives_the_same_report(grader):
    path = SHADERS / "mistakes" / "reflect_wrong_sign.vert"
    first = grade_file(grader, path, [2]).to_json(timing=False)
    with Grader(Settings(time_limit_s=6.0)) as other:
        assert grade_file(other, path, [2]).to_json(timing=False) == first


def test_nan_output_is_named_with_where(grader):
    report = grade_file(grader, SHADERS / "mistakes" / "nan_output_pow_negative.vert", [2])
    found = [f for f in report.findings if f.kind == "non_finite"]
    assert found and "NaN" in found[0].message and "pow() of a negative base" in found[0].message
    assert "Patricio" in found[0].message or "floor" in found[0].message


def test_hard_coded_constant_colour_fails(grader):
    text = reference(5).replace(
        "fcolor = Ambient() + Difus(NormSCO, L, colorFocus) + Especular(NormSCO, L, vertSCO, colorFocus);",
        "fcolor = vec3(0.5, 0.3, 0.2);",
    )
    report = grade_text(grader, text, [1, 2, 5])
    assert all(e.score <= 3 for e in report.exercises)


def test_endless_loop_stops_at_the_time_limit():
    with Grader(Settings(time_limit_s=1.0, slow_draw_s=100.0)) as g:
        report = grade_file(g, SHADERS / "mistakes" / "endless_loop_accumulate.vert", [1, 2])
    assert report.status == "timeout" and report.score == 0
    assert report.timing["total"] < 6
    assert all(e.status == "timeout" for e in report.exercises)
    assert any("time limit" in f.message for f in report.findings)


def test_a_draw_far_too_slow_stops_grading_at_once(grader):
    report = grade_file(grader, SHADERS / "mistakes" / "endless_loop_accumulate.vert", [1, 2])
    assert report.status == "timeout" and report.score == 0
    assert report.timing["total"] < 2  # two capped draws (~0.3 s each), not the 6 s limit
    assert any("one draw of the scene took" in f.message for f in report.findings)


def test_light_space_is_detected_and_can_be_stated(grader):
    sco = SHADERS / "correct" / "ex5_pos_sco.vert"
    said = grade_file(grader, sco, [5])  # its comment says the light arrives in SCO
    assert said.score == 10
    assert said.exercises[0].light_position_space == "SCO (the comment on 'posFocus' says SCO)"
    silent = sco.read_text().split("\n")
    text = "\n".join(line.split("//")[0] if "uniform vec3 posFocus" in line else line for line in silent)
    detected = grade_text(grader, text, [5])
    assert detected.score == 10
    assert detected.exercises[0].light_position_space == "SCO (detected from exercise 5's outputs)"
    stated = grade_file(grader, sco, [5], {"light_position_space": "SCA"})
    assert stated.score < 9
    assert stated.exercises[0].light_position_space == "SCA (stated in the widget values)"


def test_uniform_names_from_the_widget(grader):
    """A name that says nothing gets its role from the outputs; the widget's name wins."""
    text = reference(5).replace("posFocus", "p0")
    by_outputs = grade_text(grader, text, [5])
    assert by_outputs.score == 10
    assert by_outputs.uniforms["p0"].startswith("the light's position (no name says")
    widget = {"uniform_names": {"light_position": "p0"}}
    named = grade_text(grader, text, [5], widget)
    assert named.score == 10 and named.uniforms["p0"].endswith("(named in the widget's uniform_names)")


def test_normal_matrix_uniform_is_set_per_object(grader):
    report = grade_file(grader, SHADERS / "correct" / "ex2_normalmatrix_uniform.vert", [1, 2])
    assert report.score == 20


def test_another_model_works_the_same(tmp_path):
    """A teacher's model (here a small sphere with two materials) instead of the figure."""
    import numpy as np

    lat, lon = 12, 16
    lines = ["mtllib ball.mtl"]
    for i in range(lat + 1):
        theta = np.pi * i / lat
        for j in range(lon):
            phi = 2 * np.pi * j / lon
            p = (np.sin(theta) * np.sin(phi), np.cos(theta), np.sin(theta) * np.cos(phi))
            lines.append("v {:.6f} {:.6f} {:.6f}".format(*p))
            lines.append("vn {:.6f} {:.6f} {:.6f}".format(*p))
    for i in range(lat):
        lines.append("usemtl Skin" if i < lat // 2 else "usemtl Eyes")
        for j in range(lon):
            a, b = i * lon + j + 1, i * lon + (j + 1) % lon + 1
            c, d = b + lon, a + lon
            lines.append(f"f {a}//{a} {d}//{d} {c}//{c} {b}//{b}")
    (tmp_path / "ball.obj").write_text("\n".join(lines) + "\n")
    (tmp_path / "ball.mtl").write_text(
        "newmtl Skin\nKa 0 0 0\nKd 0.79 0.43 0.35\nKs 0 0 0\nNs 0\n"
        "newmtl Eyes\nKa 0 0 0\nKd 0.8 0.8 0.8\nKs 0.5 0.5 0.5\nNs 92.16\n"
    )
    with Grader(Settings(model_path=tmp_path / "ball.obj")) as g:
        assert g.scene.figure.vertex_count == lat * lon * 6
        good = g.grade(decode_source((REFERENCES / "ex2.vert").read_bytes()), [1, 2])
        bad = g.grade(decode_source((SHADERS / "mistakes" / "lambert_for_phong.vert").read_bytes()), [2])
    assert good.score == 20
    assert bad.score <= 9


@pytest.mark.parametrize("number", [1, 2, 5])
def test_reports_say_what_to_fix_in_text(grader, number):
    from grader import to_text

    report = grade_file(grader, SHADERS / "mistakes" / "untouched_skeleton.vert", [number])
    text = to_text(report)
    assert "FAIL" in text and "Likely mistake: The skeleton's shader, unchanged" in text


def test_identical_submission_reuses_its_report(grader):
    path = SHADERS / "correct" / "ex2_max_dot.vert"
    first = grade_file(grader, path, [1, 2])
    again = grade_file(grader, path, [1, 2])
    assert again.timing.get("reused") == 1.0 and "reused" not in first.timing
    assert again.to_json(timing=False) == first.to_json(timing=False)
    other_seed = grader.grade(decode_source(path.read_bytes()), [1, 2], seed=first.seed + 1)
    assert "reused" not in other_seed.timing and other_seed.seed == first.seed + 1


@pytest.fixture(scope="module")
def every_vertex() -> Iterator[Grader]:
    """A grader that shades and compares every drawn vertex of Patricio, each counted once."""
    with Grader(Settings(time_limit_s=6.0)) as g:
        g.scene._samples["figure"] = Samples.every(g.scene.figure.vertex_count)
        yield g


@pytest.mark.parametrize(
    ("name", "exercises"),
    [
        ("mistakes/reflect_wrong_sign.vert", [2]),
        ("mistakes/no_normal_matrix_mat3_mv.vert", [2, 6]),
        ("mistakes/nan_output_pow_negative.vert", [2]),
        ("mistakes/light_not_in_sco_hardcoded.vert", [1, 2]),
        ("correct/ex6_final.vert", None),
    ],
)
def test_shading_the_distinct_vertices_grades_as_shading_every_one(grader, every_vertex, name, exercises):
    """Partial credit, sample counts, NaN findings, example vertices and the mistake named are
    the same as when all 9,084 drawn vertices are shaded and compared."""
    distinct = grade_file(grader, SHADERS / name, exercises, FULL_WIDGET)
    every = grade_file(every_vertex, SHADERS / name, exercises, FULL_WIDGET)
    assert len(grader.scene.samples("figure").rows) < grader.scene.figure.vertex_count / 3
    if name.startswith("mistakes/"):
        assert 0 < distinct.score < distinct.max_score
    # As JSON: a NaN the shader wrote is not equal to itself in a dict.
    assert distinct.to_json(timing=False) == every.to_json(timing=False)


def test_a_source_that_names_gl_vertexid_but_shades_by_attributes_grades_the_same(grader):
    text = reference(2)
    plain = grade_text(grader, text, [2])
    named = grade_text(grader, text + "\n// gl_VertexID\n", [2])
    assert plain.score == named.score == 10
    assert not [f for f in named.findings if f.kind == "vertex_id"]


def test_a_shader_that_reads_gl_vertexid_is_drawn_whole(grader):
    # Wrong past the first 2000 drawn vertices only: drawing the 1,624 distinct vertices alone
    # (ids 0 to 1623) would never see it.
    text = reference(1).replace("fcolor = ", "fcolor = (gl_VertexID >= 2000) ? vec3(1.0, 0.0, 0.0) : ", 1)
    assert text != reference(1)
    report = grade_text(grader, text, [1])
    assert report.status == "graded" and report.score < 8
    # The copies of a shared corner got different colours: said, since only first copies count.
    assert [f for f in report.findings if f.kind == "vertex_id"]
