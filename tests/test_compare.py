"""The comparisons, on arrays alone (no GL)."""

from __future__ import annotations

import numpy as np

from grader.grading.compare import compare_colors, compare_images, difference_image, partial_credit
from grader.oracle import Lighting


def _lighting(n: int, sensitivity: float = 0.0) -> Lighting:
    zeros = np.zeros((n, 3))
    return Lighting(
        ambient=zeros,
        diffuse=np.full((n, 3), 0.5),
        specular=zeros,
        n_dot_l=np.full(n, 0.5),
        unguarded_specular=np.zeros(n),
        r_dot_v=np.full(n, 0.5),
        shininess=np.full(n, 10.0),
        normal_length=np.ones(n),
        light_distance=np.ones(n),
        model_view_det=1.0,
        position=np.zeros((n, 4)),
        sensitivity=np.full(n, sensitivity),
        weight=np.ones(n, dtype=np.int64),
    )


def test_colour_compare_uses_tolerance_and_flags_nan():
    reference = np.full((4, 3), 0.5, dtype=np.float32)
    student = reference.copy()
    student[1] += 2e-5  # a correct rewrite's rounding
    student[2] += 0.1  # a mistake
    student[3] = np.nan
    result = compare_colors(student, reference, _lighting(4), "all")
    assert result.ok.tolist() == [True, True, False, False]
    assert np.isinf(result.error[3])


def test_colour_compare_ignores_what_the_framebuffer_clamps():
    reference = np.array([[1.2, 0.5, -0.1]], dtype=np.float32)
    student = np.array([[1.0, 0.5, 0.0]], dtype=np.float32)
    assert compare_colors(student, reference, _lighting(1), "all").ok.all()


def test_unstable_samples_are_left_out():
    reference = np.zeros((3, 3), dtype=np.float32)
    result = compare_colors(reference + 0.5, reference, _lighting(3, sensitivity=0.5), "all")
    assert result.left_out == 3 and len(result.ok) == 0


def test_partial_credit_is_at_most_half_on_failure():
    assert partial_credit(2.0, 1.0) == 2.0
    assert partial_credit(2.0, 0.9) == 0.9
    assert partial_credit(2.0, 0.0) == 0.0


def test_image_compare_tolerates_a_one_pixel_shift_but_not_a_change():
    rng = np.random.default_rng(0)
    base = np.zeros((64, 64, 3), dtype=np.uint8)
    base[20:40, 20:40] = rng.integers(100, 110, size=(20, 20, 3))
    shifted = np.roll(base, 1, axis=1)
    assert compare_images(shifted, base).mismatch_fraction == 0.0
    changed = base.copy()
    changed[25:35, 25:35] = 250
    result = compare_images(changed, base)
    assert result.mismatch_fraction == result.mask.mean() > 0.02
    picture = difference_image(changed, base, result.mask)
    assert picture.shape == base.shape and (picture[30, 30] == [255, 0, 0]).all()
