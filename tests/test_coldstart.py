"""The bench's cold-start rows: the naive grader they compare with grades for real, and each row
puts its command against it (the times themselves are the bench's, not a test's)."""

from __future__ import annotations

import subprocess
import sys

from conftest import REFERENCES
from grader.selfcheck.coldstart import NAIVE_GRADER, cold_rows


def _naive(student: str, reference: str) -> str:
    command = [sys.executable, "-c", NAIVE_GRADER, str(REFERENCES / student), str(REFERENCES / reference)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_the_naive_grader_tells_the_reference_from_another_exercise():
    assert _naive("ex2.vert", "ex2.vert").startswith("score 10 ")
    assert _naive("ex1.vert", "ex2.vert").startswith("score 0 ")


def test_each_cold_row_is_against_the_naive_grader_or_the_class_floor():
    measured = {"cold_naive_one_image_s": 0.25, "cold_naive_one_image_kb": 128 * 1024}
    for key in ("one_exercise", "all_six", "first_request", "service_start", "daemon_start"):
        measured[f"cold_{key}_s"] = 0.5
    measured |= {"cold_resident_one_exercise_s": 0.05, "cold_resident_all_six_s": 0.1}
    measured |= {"cold_one_exercise_kb": 160 * 1024, "cold_class_s": 1.08, "cold_class_floor_s": 0.54}
    rows = cold_rows(measured)
    assert len(rows) == 11 and "| 250 ms = 1.00x the naive grader, 128 MB peak |" in rows[0]
    assert "| 500 ms = 2.00x the naive grader, 160 MB peak | <= 0.8x naive (0.5x) |" in rows[1]
    assert "after `grader daemon start`" in rows[3] and "| 50 ms = 0.20x the naive grader |" in rows[3]
    assert "1080 ms = 2.00x the floor (540 ms" in rows[-1]
