"""Comparisons of captured outputs (pure numpy): which samples a check looks at, the slack each
sample gets, and the position-tolerant image compare."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grader.oracle import Lighting
from grader.settings import IMAGE_COMPARES

# One 8-bit step is 1/255; correct rewrites differ from the reference by ~2e-5 on llvmpipe.
BASE_TOLERANCE = 1.5 / 255
# Slack per unit of sensitivity (colour change under the oracle's perturbations).
SENSITIVITY_FACTOR = 3.0
# A sample whose colour moves more than this under the perturbations sits on a branch of the
# formula (or under a very high shininess): it cannot be judged and is left out.
UNSTABLE = 0.02
POSITION_TOLERANCE = 1e-4
# Fraction of a check's samples that must agree for the check to pass.
PASS_FRACTION = 0.998
# Image compare: a pixel matches if a pixel within 1 px in the other image is within this.
PIXEL_THRESHOLD = 8
IMAGE_PASS_FRACTION = 0.995


def sample_mask(where: str, lighting: Lighting) -> np.ndarray:
    """Samples where a check's subject matters, from the reference's separate terms."""
    if where == "all":
        return np.ones(len(lighting.n_dot_l), dtype=bool)
    if where == "lit":
        return lighting.n_dot_l > 0.1
    if where == "diffuse":
        return lighting.diffuse.max(axis=1) > 0.05
    if where == "specular":
        return lighting.specular.max(axis=1) > 0.02
    if where == "shadow":
        return lighting.n_dot_l < -0.05
    if where == "backlit":
        # Where only the dot(N, L) < 0 guard keeps a highlight away.
        return (lighting.n_dot_l < -0.05) & (lighting.unguarded_specular > 0.02)
    raise ValueError(f"unknown sample selector {where!r}")


def stable_mask(lighting: Lighting) -> np.ndarray:
    return lighting.sensitivity <= UNSTABLE


def color_tolerance(lighting: Lighting) -> np.ndarray:
    return BASE_TOLERANCE + SENSITIVITY_FACTOR * lighting.sensitivity


@dataclass(frozen=True)
class SampleCompare:
    """Per-sample verdicts for one object in one state."""

    ok: np.ndarray  # (k,) bool, over the selected samples
    error: np.ndarray  # (k,) float, inf where the student wrote NaN/Inf
    index: np.ndarray  # (k,) vertex indices of the selected samples
    left_out: int  # drawn vertices selected but too unstable to judge


@dataclass(frozen=True, eq=False)
class Selection:
    """The samples a check judges in one draw, kept with the lighting they come from."""

    index: np.ndarray  # (k,) the samples, selected and stable
    tolerance: np.ndarray  # (k,) float32, each one's slack
    left_out: int  # drawn vertices selected but too unstable to judge
    weight: int  # drawn vertices the judged samples stand for


def full_tolerance(lighting: Lighting) -> np.ndarray:
    """Every vertex's tolerance, kept with the lighting it comes from."""
    found = lighting.selections.get("*")
    if found is None:
        index = np.arange(len(lighting.sensitivity))
        found = Selection(index, color_tolerance(lighting).astype(np.float32), 0, int(lighting.weight.sum()))
        lighting.selections["*"] = found
    return found.tolerance


def selection(lighting: Lighting, where: str) -> Selection:
    """The samples a check judges (selected and stable), their tolerance, and how many drawn
    vertices were left out as unstable."""
    found = lighting.selections.get(where)
    if found is None:
        selected = sample_mask(where, lighting)
        stable = stable_mask(lighting)
        index = np.flatnonzero(selected & stable)
        tolerance = color_tolerance(lighting)[index].astype(np.float32)
        left_out = int(lighting.weight[selected & ~stable].sum())
        found = Selection(index, tolerance, left_out, int(lighting.weight[index].sum()))
        lighting.selections[where] = found
    return found


def _color_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # The framebuffer is UNORM: what lies outside [0, 1] is never seen, so a shader that clamps
    # its colour is as right as one that does not.
    return np.abs(np.clip(a, 0, 1) - np.clip(b, 0, 1)).max(axis=1)


def color_errors(student: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per vertex, the largest channel difference as seen on screen; inf where NaN."""
    difference = np.abs(student - reference)
    if difference.size and float(difference.max()) <= BASE_TOLERANCE / 2:
        # The usual case for a correct shader, decided by one reduction (NaN fails it).
        return np.zeros(len(difference), dtype=np.float32)
    return np.nan_to_num(_color_error(student, reference), nan=np.inf)


def colors_agree(a: np.ndarray, b: np.ndarray, tolerance: np.ndarray) -> np.ndarray:
    """Per row, whether two sets of colours agree within `tolerance` (NaN never agrees)."""
    return _color_error(a, b) <= tolerance


def compare_colors(
    student: np.ndarray, reference: np.ndarray, lighting: Lighting, where: str
) -> SampleCompare:
    chosen = selection(lighting, where)
    index, left_out = chosen.index, chosen.left_out
    error = _color_error(student[index], reference[index])
    ok = error <= chosen.tolerance  # NaN compares False
    if not ok.all():
        error = np.nan_to_num(error, nan=np.inf)
    return SampleCompare(ok, error, index, left_out)


def compare_positions(student: np.ndarray, reference: np.ndarray) -> SampleCompare:
    difference = np.abs(student - reference)
    largest = float(difference.max()) if difference.size else 0.0
    if largest <= POSITION_TOLERANCE:  # the usual case, decided by one reduction (NaN fails it)
        zeros = np.zeros(len(difference), dtype=np.float32)
        return SampleCompare(np.ones(len(difference), dtype=bool), zeros, np.arange(len(difference)), 0)
    error = difference.max(axis=1)
    ok = error <= POSITION_TOLERANCE * (1.0 + np.abs(reference[:, 3]))
    if not ok.all():
        error = np.nan_to_num(error, nan=np.inf)
    return SampleCompare(ok, error, np.arange(len(error)), 0)


def partial_credit(points: float, ok_fraction: float, pass_fraction: float = PASS_FRACTION) -> float:
    """Full points when the check passes; otherwise at most half, in proportion to what agrees,
    so that any failed check costs at least half its points."""
    if ok_fraction >= pass_fraction:
        return points
    return round(points * 0.5 * ok_fraction, 2)


def _neighbourhood_range(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel minimum and maximum over each pixel's 3x3 neighbourhood (separable, uint8)."""
    padded = np.pad(image, ((1, 1), (1, 1), (0, 0)), mode="edge")
    low = np.minimum(np.minimum(padded[:-2], padded[1:-1]), padded[2:])
    high = np.maximum(np.maximum(padded[:-2], padded[1:-1]), padded[2:])
    low = np.minimum(np.minimum(low[:, :-2], low[:, 1:-1]), low[:, 2:])
    high = np.maximum(np.maximum(high[:, :-2], high[:, 1:-1]), high[:, 2:])
    return low, high


def _outside_neighbourhood(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pixels of a whose colour lies outside the range of b's 3x3 neighbourhood, widened by
    PIXEL_THRESHOLD, in some channel."""
    low, high = _neighbourhood_range(b)
    a16 = a.astype(np.int16)
    outside = (a16 < low.astype(np.int16) - PIXEL_THRESHOLD) | (a16 > high.astype(np.int16) + PIXEL_THRESHOLD)
    # Or-ing the channels is much faster than any() along a last axis of 3.
    return outside[..., 0] | outside[..., 1] | outside[..., 2]


@dataclass(frozen=True)
class ImageCompare:
    mismatch_fraction: float
    mask: np.ndarray  # (h, w) bool: pixels that fail in either direction

    @property
    def ok_fraction(self) -> float:
        return 1.0 - self.mismatch_fraction


def compare_images(student: np.ndarray, reference: np.ndarray, method: str = "tolerant") -> ImageCompare:
    """Compares two renders.

    tolerant: position-tolerant, both ways, after the Khronos CTS's threshold and position
    deviation compare: a pixel fails if its colour is outside the per-channel range of the other
    image's 3x3 neighbourhood, widened by PIXEL_THRESHOLD.
    exact: a pixel fails if any channel differs by more than PIXEL_THRESHOLD.
    mean: one course grader's score, 1 - clip(10 * mean |difference| / 255); the mask shows the
    pixels past PIXEL_THRESHOLD."""
    if np.array_equal(student, reference):  # a correct shader renders the reference's pixels
        return ImageCompare(0.0, np.zeros(student.shape[:2], dtype=bool))
    if method == "tolerant":
        mask = _outside_neighbourhood(student, reference) | _outside_neighbourhood(reference, student)
        return ImageCompare(float(mask.mean()), mask)
    difference = np.abs(student.astype(np.int16) - reference.astype(np.int16))
    mask = difference.max(axis=2) > PIXEL_THRESHOLD
    if method == "exact":
        return ImageCompare(float(mask.mean()), mask)
    if method == "mean":
        return ImageCompare(float(np.clip(10 * difference.mean() / 255, 0, 1)), mask)
    raise ValueError(f"unknown image compare {method!r}; use one of {', '.join(IMAGE_COMPARES)}")


def difference_image(student: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """What the student sees: the reference, greyed, with mismatching pixels in red."""
    grey = reference.astype(np.float32).mean(axis=2, keepdims=True)
    out = np.repeat(grey * 0.35 + 90, 3, axis=2)
    strength = np.abs(student.astype(np.int16) - reference.astype(np.int16)).max(axis=2)
    red = np.clip(120 + strength, 0, 255)
    out[mask] = np.stack([red[mask], np.zeros_like(red[mask]), np.zeros_like(red[mask])], axis=1)
    return out.astype(np.uint8)
