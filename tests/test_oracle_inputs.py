"""The reference model's own reading of what is shaded (grader/oracle_inputs.py): a small OBJ
worked out by hand (a fan of a quad, negative indices, a material the MTL lacks), the lab's
scene read alike by it and by the code that feeds GL, and the oracle needing nothing of the
latter."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from grader import oracle, oracle_inputs
from grader.engine.model import Material
from grader.engine.scene import HostState, Scene

pytestmark = pytest.mark.usefixtures("no_gl")

OBJ = """mtllib two.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vn 0 0 1
vn 0 0 -1
usemtl red
f 1//1 2//1 3//1 4//1
usemtl nowhere
f -1//-1 -2//-1 -3//-1
"""
MTL = """newmtl red
Ka 0.1 0 0
Kd 0.9 0 0
Ks 1 1 1
Ns 50
"""


def test_a_quad_is_a_fan_and_an_undefined_material_is_grey(tmp_path: Path) -> None:
    (tmp_path / "two.obj").write_text(OBJ)
    (tmp_path / "two.mtl").write_text(MTL)
    figure = oracle_inputs.figure(tmp_path / "two.obj")
    # (1, 2, 3), (1, 3, 4), then (4, 3, 2) by counting back from the end.
    a, b, c, d = [0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]
    corners = [a, b, c, a, c, d, d, c, b]
    assert figure.positions.tolist() == corners
    assert figure.normals.tolist() == [[0, 0, 1]] * 6 + [[0, 0, -1]] * 3
    assert figure.material.tolist() == [0] * 6 + [1] * 3
    assert figure.diffuse.tolist() == [[0.9, 0, 0], [0.5, 0.5, 0.5]]
    assert figure.shininess.tolist() == [50.0, 0.0]


def _states(scene: Scene) -> list[HostState]:
    plastic = scene.reference_plastic
    materials = len(scene.figure.materials)
    return [
        HostState(floor_wall_material=scene.default_floor_material),
        HostState(floor_wall_material=plastic, figure_specular=False),
        HostState(
            floor_wall_material=Material("shiny", (0.1, 0.2, 0.3), (0.4, 0.5, 0.6), (0.7, 0.8, 0.9), 7.0),
            model_ambient=((0.3, 0.2, 0.1),) * materials,
            model_specular=((0.5, 0.5, 0.5),) * materials,
            model_shininess=(3.0,) * materials,
        ),
    ]


@pytest.mark.parametrize("obj", ["figure", "floor", "wall", "room"])
def test_the_oracle_reads_what_gl_is_fed(scene: Scene, obj: str) -> None:
    """Two readings of the model file and the scene's numbers give the same arrays: a mistake
    in either would show here (and as a disagreement of the reference shaders with the oracle)."""
    drawn = "room" if obj in ("floor", "wall") else obj
    for state in _states(scene):
        own = oracle_inputs.attributes(scene, state, obj)
        fed = scene.attributes(state, drawn, distinct=True)
        rows = scene.part(obj)[1] if drawn == "room" and obj != "room" else slice(None)
        assert set(own) == set(fed)
        for name, array in own.items():
            expected = fed[name][rows].astype(np.float64).reshape(array.shape)
            assert np.array_equal(array, expected), (obj, name, state.label)


def test_the_oracle_needs_nothing_of_the_code_that_feeds_gl(scene: Scene, monkeypatch) -> None:
    state = _states(scene)[2]
    expected = oracle.evaluate(scene, state, "figure").color
    fresh = replace(scene)  # its caches start empty

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the oracle read the arrays GL is fed")

    monkeypatch.setattr(Scene, "attributes", refuse)
    monkeypatch.setattr(HostState, "attributes", refuse)
    assert np.array_equal(oracle.evaluate(fresh, state, "figure").color, expected)
    assert np.isfinite(oracle.evaluate(fresh, state, "room").color).all()
