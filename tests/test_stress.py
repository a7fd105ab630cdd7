"""Numerical stress: random scenes, cameras and lights; extreme but legal scales; shininess from
0 to 10,000; grazing lights and a light on a vertex; zero-length normals; geometry at the near
and far planes. The reference shaders write no NaN or Inf where the formula is defined, the
oracle agrees with them, and correct rewrites keep their verdicts.

Hypothesis runs derandomized, so CI sees the same cases every time."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import SHADERS, reference, scene_with_figure
from grader.engine.host import find_light_uniforms, make_draw
from grader.engine.model import Material
from grader.engine.scene import HostState
from grader.grading.compare import compare_colors
from grader.oracle import evaluate

N = 48
REWRITES = [
    "ex2_max_dot",
    "ex2_manual_reflect",
    "ex2_world_space",
    "ex2_length_div",
    "ex2_transpose_inverse",
    "ex2_inline_renamed",
    "ex2_normalmatrix_uniform",
]
STRESS = settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where the random figures are written as OBJ files."""
    return tmp_path_factory.mktemp("models")


@st.composite
def cases(draw: st.DrawFn) -> dict:
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-1, 1, (N, 3))
    normals = rng.normal(size=(N, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    if draw(st.booleans()):
        normals[: N // 8] = 0.0  # zero-length normals: the formula is undefined there
    shininess = draw(st.sampled_from(["low", "high", "zero", "mixed"]))
    shin = {
        "low": rng.uniform(0.5, 20, N),
        "high": rng.uniform(1000, 10000, N),
        "zero": np.zeros(N),
        "mixed": np.where(rng.random(N) < 0.3, 0.0, 10 ** rng.uniform(0, 4, N)),
    }[shininess]
    materials = tuple(
        Material(
            f"m{i}",
            tuple(rng.uniform(0, 0.5, 3)),
            tuple(rng.uniform(0, 1, 3)),
            tuple(rng.uniform(0, 1, 3)),
            float(shin[i]),
        )
        for i in range(N)
    )
    scale = tuple(float(10**s) for s in draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3)))
    light_kind = draw(st.sampled_from(["random", "grazing", "on_vertex"]))
    return {
        "positions": positions,
        "normals": normals,
        "materials": materials,
        "scale": scale,
        "light_kind": light_kind,
        "angle_y": draw(st.floats(-180, 180)),
        "angle_x": draw(st.floats(-89, 89)),
        "rng": rng,
    }


def _scene_and_state(grader, case, folder):
    # A material per face, as an OBJ gives them (every third one of the case's).
    scene = scene_with_figure(
        grader.scene, folder, case["positions"], case["normals"], case["materials"], range(0, N, 3)
    )
    state = HostState(
        angle_y=case["angle_y"],
        angle_x=case["angle_x"],
        model_scale=case["scale"],
        model_rotation=(33.0, (0.2, 0.9, 0.4)),
        floor_wall_material=scene.default_floor_material,
        light_color=tuple(case["rng"].uniform(0.2, 1, 3)),
        ambient_light=(0.2, 0.2, 0.2),
    )
    tg = np.array(state.tg(scene, "figure"), dtype=np.float64)
    world = np.c_[case["positions"], np.ones(N)] @ tg.T
    if case["light_kind"] == "on_vertex":
        light = world[1, :3]
    elif case["light_kind"] == "grazing":
        # In the tangent plane of vertex 2, so dot(N, L) is about 0 there.
        normal = np.linalg.inv(tg[:3, :3]).T @ case["normals"][2]
        normal /= np.linalg.norm(normal) or 1.0
        tangent = np.cross(normal, [0.3, 0.5, 0.8])
        light = world[2, :3] + 2.0 * tangent / (np.linalg.norm(tangent) or 1.0)
    else:
        light = case["rng"].uniform(-3, 3, 3)
    return scene, replace(state, light_position=tuple(float(c) for c in light))


def _capture(grader, scene, state, source):
    program = grader.gl.compile(source)
    lights = find_light_uniforms(program.interface, scene)
    draw = make_draw(program.interface, scene, state, "figure", lights, distinct=True)
    return grader.gl.capture(program, draw)


@STRESS
@given(case=cases())
def test_reference_is_finite_where_defined_and_agrees_with_the_oracle(grader, case, models):
    scene, state = _scene_and_state(grader, case, models)
    colors, positions = _capture(grader, scene, state, reference(5))
    lighting = evaluate(scene, state, "figure")
    defined = np.isfinite(lighting.sensitivity)
    assert np.isfinite(colors[defined]).all()
    assert np.isfinite(positions).all()
    stable = lighting.sensitivity <= 0.02
    error = np.abs(colors - lighting.color).max(axis=1)
    # float32 against float64: the slack grows with the sample's own sensitivity.
    assert (error[stable] <= 1e-4 + 3 * lighting.sensitivity[stable]).all()
    scale = 1.0 + np.abs(lighting.position[:, 3:])
    assert (np.abs(positions - lighting.position) / scale).max() < 1e-3


@STRESS
@given(case=cases(), name=st.sampled_from(REWRITES))
def test_correct_rewrites_keep_their_verdict(grader, case, name, models):
    scene, state = _scene_and_state(grader, case, models)
    state = replace(state, light_position=(1.0, 1.0, 1.0))  # these shaders hard-code the light
    theirs = _capture(grader, scene, state, reference(2))[0]
    mine = _capture(grader, scene, state, (SHADERS / "correct" / f"{name}.vert").read_text())[0]
    compared = compare_colors(mine, theirs, evaluate(scene, state, "figure"), "all")
    assert compared.ok.all(), (name, compared.error[~compared.ok])


def test_geometry_at_the_near_and_far_planes(grader, tmp_path):
    """Vertices exactly at zNear and zFar in SCO clip to z/w = -1 and +1."""
    r = grader.scene.radius
    # Two units tall and centred, so the TG recipe is the identity; the camera sits at z = 2R.
    positions = np.array([[0, 0, r], [0, 0, -r], [0, 1, 0], [0, -1, 0], [0, 1, 0], [0, -1, 0]])
    normals = np.tile([0.0, 0.0, 1.0], (6, 1))
    material = Material("m", (0.1, 0.1, 0.1), (0.5, 0.5, 0.5), (0.5, 0.5, 0.5), 50.0)
    scene = scene_with_figure(grader.scene, tmp_path, positions, normals, [material], [0, 0])
    state = HostState(floor_wall_material=scene.default_floor_material)
    colors, clip = _capture(grader, scene, state, reference(5))
    assert np.isfinite(colors).all() and np.isfinite(clip).all()
    np.testing.assert_allclose(clip[:2, 2] / clip[:2, 3], [-1.0, 1.0], atol=1e-5)
    lighting = evaluate(scene, state, "figure")
    np.testing.assert_allclose(colors, lighting.color, atol=1e-4)


def test_undefined_constructs_are_named(grader, tmp_path):
    """What GLSL leaves undefined is named from the formula's inputs at the student's NaNs."""
    from grader.oracle import undefined_causes

    positions = np.array([[0, -1, 0], [0, 1, 0], [0.5, 0, 0], [0.2, 0.3, 0], [0.2, 0.3, 0], [0.5, 0, 0]])
    normals = np.array([[0, 0, 0], [0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1]])
    material = Material("m", (0.1, 0.1, 0.1), (0.5, 0.5, 0.5), (0.5, 0.5, 0.5), 0.0)
    scene = scene_with_figure(grader.scene, tmp_path, positions, normals, [material], [0, 0])
    state = HostState(floor_wall_material=scene.default_floor_material)
    lighting = evaluate(scene, state, "figure")
    assert "zero-length normal" in undefined_causes(lighting, np.array([0]))[0]
    assert not np.isfinite(lighting.sensitivity[0])  # left out of grading
    flat = replace(state, model_scale=(1.0, 1.0, 0.0))
    assert "singular matrix" in undefined_causes(evaluate(scene, flat, "figure"), np.array([1, 2]))[0]
    behind = replace(state, light_position=(0.0, 0.0, -5.0))  # the light behind every face
    causes = undefined_causes(evaluate(scene, behind, "figure"), np.array([1, 2, 3]))
    assert causes and "pow() of a negative base" in causes[0]
