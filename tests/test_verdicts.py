"""The llvmpipe verdicts the GPU check compares with (docs/verdicts-llvmpipe.json, made by
scripts/verdicts.py) are this grader's own: a change that moves a verdict must remake the
baseline, or a later run on NVIDIA's EGL would blame the driver for it."""

from __future__ import annotations

import subprocess
import sys

from conftest import ROOT


def test_the_gpu_checks_baseline_is_todays_verdicts() -> None:
    command = [sys.executable, "scripts/verdicts.py", "--compare", "docs/verdicts-llvmpipe.json"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert result.stdout.strip().endswith("0 differ")
