"""The OBJ reader mirrors the skeleton's Model class; the project's figure has the lab's
counts and materials."""

from __future__ import annotations

import numpy as np
import pytest

from grader import SceneError
from grader.engine.model import read_obj
from grader.engine.scene import Scene

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


def test_fan_triangulation_and_normal_indices(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl A\nKa 0 0 0\nKd 0.1 0.2 0.3\nKs 0.5 0.5 0.5\nNs 50\n")
    (tmp_path / "m.obj").write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 -1\n"
        "usemtl A\nf 1//1 2//1 3//1 4//1\nusemtl B\nf -4//-1 -2//-1 -3//-1\n"
    )
    model = read_obj(tmp_path / "m.obj")
    assert model.vertex_count == 9  # a quad (2 triangles) + a triangle
    np.testing.assert_array_equal(
        model.positions[:6], [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]]
    )
    assert model.normals[-1].tolist() == [0, 0, -1]
    arrays = model.material_arrays()
    assert arrays["matdiff"][0].tolist() == pytest.approx([0.1, 0.2, 0.3])
    assert arrays["matshin"][0] == 50
    assert model.materials[1].name == "default"  # B is in no .mtl


@pytest.mark.parametrize(
    "text", ["v 0 0 0\nf 1 2 3\n", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "v 0 0\n", ""]
)
def test_broken_obj_is_a_scene_error(tmp_path, text):
    (tmp_path / "bad.obj").write_text(text)
    with pytest.raises(SceneError):
        read_obj(tmp_path / "bad.obj")


def test_project_figure_matches_the_lab():
    scene = Scene.load(ROOT / "scenes")
    figure = scene.figure
    assert 8700 <= figure.vertex_count <= 9300
    materials = {m.name: m for m in figure.materials}
    assert set(materials) == {"Skin", "Pants", "Mouth", "Brows", "Eyes", "Pupils"}
    assert materials["Skin"].diff == pytest.approx((0.79, 0.43, 0.35))
    assert all(m.amb == (0, 0, 0) for m in materials.values())
    shiny = {name for name, m in materials.items() if max(m.spec) > 0}
    assert shiny == {"Eyes", "Pupils"} and materials["Eyes"].shin == pytest.approx(92.16)
    lengths = np.linalg.norm(figure.normals, axis=1)
    np.testing.assert_allclose(lengths, 1.0, atol=1e-5)


def test_figure_script_reproduces_the_committed_model(tmp_path):
    import runpy
    import sys

    out = tmp_path / "model"
    argv = sys.argv
    sys.argv = ["make_figure.py", "--out", str(out)]
    try:
        runpy.run_path(str(ROOT / "scripts" / "make_figure.py"), run_name="__main__")
    finally:
        sys.argv = argv
    for name in ("figure.obj", "figure.mtl"):
        assert (out / name).read_bytes() == (ROOT / "scenes" / "model" / name).read_bytes()


def test_the_samples_are_the_distinct_vertices_and_count_for_every_drawn_one():
    scene = Scene.load(ROOT / "scenes")
    figure = scene.figure
    samples = scene.samples("figure")
    assert samples.weight.sum() == figure.vertex_count
    assert len(samples.rows) < figure.vertex_count / 3  # each corner is shared by several triangles
    assert np.all(np.diff(samples.rows) > 0)  # first occurrences, in drawn order
    # Every drawn vertex has the inputs of exactly one sample.
    key = np.c_[figure.positions, figure.normals, figure.material_index]
    distinct = {tuple(row) for row in key[samples.rows]}
    assert len(distinct) == len(samples.rows)
    assert {tuple(row) for row in key} == distinct
    room = scene.samples("room")
    assert room.weight.tolist() == [1] * (len(scene.floor_positions) + len(scene.wall_positions))
    assert scene.drawn_row("figure", 3) == samples.rows[3] and scene.drawn_row("wall", 3) == 3
