"""The benchmark's machinery on a small scale (the real run is `grader bench`)."""

from __future__ import annotations

from dataclasses import replace

from grader import Settings
from grader.selfcheck.bench import errors, load_cases, plot, run_configurations


def test_bench_measures_time_and_error(tmp_path):
    cases = [
        c for c in load_cases() if c.name in ("correct/ex2_max_dot.vert", "mistakes/lambert_for_phong.vert")
    ]
    truth, cheap = run_configurations(
        [
            ("truth", Settings(image_size=128, variant_scale=1.0)),
            ("cheap", replace(Settings(), image_size=32, variant_scale=0.34)),
        ],
        cases,
        passes=2,
    )
    assert (truth.label, cheap.label) == ("truth", "cheap") and cheap.settings.image_size == 32
    assert truth.seconds_per_submission > 0 and set(truth.reports) == {c.name for c in cases}
    assert errors(truth, truth) == {
        "mean_score_error": 0.0,
        "max_score_error": 0.0,
        "exercise_verdicts_flipped": 0.0,
        "check_verdicts_flipped": 0.0,
    }
    measured = errors(cheap, truth)
    assert 0.0 <= measured["exercise_verdicts_flipped"] <= 1.0
    plot([{"label": "cheap", "ms": 1000 * cheap.seconds_per_submission, **measured}], tmp_path / "bench.png")
    assert (tmp_path / "bench.png").read_bytes()[:4] == b"\x89PNG"


def test_a_quick_bench_has_correct_shaders_and_mistakes():
    """`grader bench --quick` takes a dozen shaders spread over the corpus: its diagnosis rows
    need some that lose points (the first dozen are all correct)."""
    quick = load_cases(12)
    assert len(quick) == 12 == len({c.name for c in quick})
    assert any(c.name.startswith("correct/") for c in quick)
    assert any(c.name.startswith("mistakes/") for c in quick)
