"""The oracle's matrices (grader/oracle.py), worked out by hand here: the camera at angleY 30°,
angleX -20°; the skeleton's projection; a rotated, non-uniformly scaled TG. And the code that
feeds GL agrees with them, so each side checks the other."""

from __future__ import annotations

import numpy as np

from grader.engine.scene import HostState, mat_to_numpy
from grader.oracle import model_matrix, proj_matrix, view_matrix

C30, S30, C20, S20 = 0.8660254, 0.5, 0.9396926, 0.3420201
R = 1.7320508075688772


def test_the_view_matrix_at_angle_y_30_and_angle_x_minus_20() -> None:
    # rotate(-20°, X) * rotate(-30°, Y), then 2R back along Z.
    expected = np.array(
        [
            [C30, 0.0, -S30, 0.0],
            [S20 * S30, C20, S20 * C30, 0.0],
            [C20 * S30, -S20, C20 * C30, -2.0 * R],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    assert np.abs(view_matrix(R, -20.0, 30.0) - expected).max() < 1e-6


def test_the_projection_of_the_skeleton() -> None:
    f = 1.0 / np.tan(np.radians(30.0))  # fov 60°
    expected = np.array(
        [[f, 0, 0, 0], [0, f, 0, 0], [0, 0, -2.0, -3.0 * R], [0, 0, -1.0, 0]]  # near R, far 3R
    )
    assert np.abs(proj_matrix(60.0, 1.0, R, 3.0 * R) - expected).max() < 1e-9


def test_a_rotated_non_uniformly_scaled_tg(scene) -> None:
    """A model 4 units tall centred at (0, 2, 0): the base TG halves it and lowers it by 1;
    then scale (2, 1, 0.5) and rotate 90° about Y."""
    positions = np.array([[-1.0, 0.0, -1.0], [1.0, 4.0, 1.0]])
    state = HostState(
        model_rotation=(90.0, (0.0, 1.0, 0.0)),
        model_scale=(2.0, 1.0, 0.5),
        floor_wall_material=scene.default_floor_material,
    )
    expected = np.array([[0, 0, 0.25, 0], [0, 0.5, 0, -1.0], [-1.0, 0, 0, 0], [0, 0, 0, 1]])
    assert np.abs(model_matrix(positions, state, "figure") - expected).max() < 1e-9
    assert np.array_equal(model_matrix(positions, state, "room"), np.eye(4))


def test_the_code_that_feeds_gl_agrees(scene) -> None:
    state = HostState(
        angle_x=-20.0,
        angle_y=30.0,
        model_rotation=(40.0, (1.0, 2.0, 0.5)),
        model_scale=(0.4, 1.7, 1.1),
        floor_wall_material=scene.default_floor_material,
    )
    assert np.abs(view_matrix(scene.radius, -20.0, 30.0) - mat_to_numpy(state.view(scene))).max() < 1e-6
    tg = model_matrix(scene.figure.positions, state, "figure")
    assert np.abs(tg - mat_to_numpy(state.tg(scene, "figure"))).max() < 1e-5
    proj = proj_matrix(scene.fov_degrees, scene.aspect, scene.radius, 3.0 * scene.radius)
    assert np.abs(proj - mat_to_numpy(scene.proj())).max() < 1e-6
