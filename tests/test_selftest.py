"""`grader selftest`: its verdicts, its golden images, its JUnit XML, and the whole run on this
machine's driver (the project's CI runs it here)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import xmlschema

from conftest import ROOT
from grader import Grader, Report, Settings
from grader.grading.mistakes import Mistake
from grader.report.records import CheckResult, CompileResult, ExerciseResult, MistakeMatch
from grader.selfcheck.selftest import (
    DEFAULT_GOLDENS,
    EQUIVALENT,
    FAIL,
    KNOWN_GAP,
    PASS,
    SKIPPED,
    UPDATED,
    compare_golden,
    judge_mistake,
    load_known_gaps,
    run_selftest,
)

SCHEMA = xmlschema.XMLSchema(ROOT / "tests" / "schemas" / "junit.xsd")
JENKINS = xmlschema.XMLSchema(ROOT / "tests" / "schemas" / "jenkins-junit.xsd")
MISTAKE = Mistake("ambient_missing", "The ambient term is missing", "", (), None)


def picture(seed: int = 0) -> np.ndarray:
    """A render-like picture: flat regions with an edge."""
    image = np.zeros((64, 64, 3), dtype=np.uint8)
    image[:, :] = (140, 180, 250)
    image[20:50, 10:40] = (30, 40, 200)
    return image


def test_golden_within_llvmpipe_variation_passes():
    golden = picture()
    noisy = golden.astype(np.int16) + np.random.default_rng(1).integers(-1, 2, golden.shape)
    outcome, message, details = compare_golden(noisy.astype(np.uint8), golden)
    assert outcome == PASS and details["max_difference"] == 1, message


def test_golden_with_a_changed_region_fails():
    golden = picture()
    changed = golden.copy()
    changed[20:30, 10:20] = (200, 40, 30)
    outcome, message, _ = compare_golden(changed, golden)
    assert outcome == FAIL and "differ" in message


def test_golden_a_little_off_everywhere_fails():
    """Within the grading's 8/255 but a driver that is 4/255 off everywhere is not llvmpipe."""
    golden = picture()
    outcome, _, details = compare_golden((golden.astype(np.int16) + 4).astype(np.uint8), golden)
    assert outcome == FAIL and details["mismatch"] == 0.0


def test_golden_of_another_size_fails():
    assert compare_golden(picture()[:32], picture())[0] == FAIL


def report_with(score: float, status: str = "graded", named: str | None = None) -> Report:
    check = CheckResult("c", "c", score, 10.0, score == 10.0, "")
    mistake = MistakeMatch(named, named, "", 1.0) if named else None
    exercise = ExerciseResult(6, "Keys", score, 10.0, [check], mistake=mistake, status=status)
    return Report(score, 10.0, status, CompileResult(ok=status == "graded", log="0:3(1): error"), [exercise])


@pytest.mark.parametrize(
    ("score", "status", "gap", "outcome"),
    [
        (9.0, "graded", None, PASS),  # a tenth lost: enough
        (10.0, "graded", None, EQUIVALENT),
        (9.41, "graded", None, FAIL),
        (9.41, "graded", "exercise 6 has no ambient variant", KNOWN_GAP),
        (0.0, "compile_error", None, FAIL),  # a built-in mistake must compile
    ],
)
def test_mistake_verdicts(score, status, gap, outcome):
    got, message, _ = judge_mistake(report_with(score, status, "ambient_missing"), MISTAKE, gap)
    assert got == outcome, message


def test_a_listed_gap_that_is_caught_asks_to_be_removed():
    outcome, message, _ = judge_mistake(report_with(5.0), MISTAKE, "old reason")
    assert outcome == PASS and "remove it" in message


def test_known_gaps_file_loads():
    gaps = load_known_gaps(DEFAULT_GOLDENS / "known_gaps.toml")
    assert all(isinstance(n, int) and reason for (n, _), reason in gaps.items())


@pytest.fixture
def goldens(tmp_path):
    folder = tmp_path / "golden"
    shutil.copytree(DEFAULT_GOLDENS, folder)
    return folder


def _by_kind(selftest) -> dict[str, list]:
    found: dict[str, list] = {}
    for result in selftest.results:
        found.setdefault(result.kind, []).append(result)
    return found


def test_exercise_1_holds_on_this_driver(grader, goldens):
    seen = []
    selftest = run_selftest(grader, exercises=[1], goldens=goldens, on_result=seen.append)
    assert seen == selftest.results
    assert selftest.ok, "\n".join(r.line() for r in selftest.results if not r.ok)
    kinds = _by_kind(selftest)
    assert [r.outcome for r in kinds["reference"]] == [PASS]
    assert [r.outcome for r in kinds["golden"]] == [PASS]
    assert kinds["oracle"][0].details["max_error"] < 1e-4
    assert len(kinds["mistake"]) == sum(
        m.source_for(grader.exercises[1]) is not None for m in grader.mistakes
    )
    assert "selftest OK" in selftest.summary()
    root = ET.fromstring(selftest.to_junit())
    SCHEMA.validate(selftest.to_junit())
    JENKINS.validate(selftest.to_junit())
    assert [s.get("name") for s in root.findall("testsuite")] == ["selftest: Exercise 1"]
    assert int(root.get("tests")) == len(selftest.results) and root.get("failures") == "0"


def test_a_golden_that_differs_fails_and_updating_rewrites_it(grader, goldens):
    from PIL import Image

    with Image.open(goldens / "ex1.png") as stored:
        pixels = np.asarray(stored.convert("RGB")).copy()
    pixels[100:140, 100:140] = (255, 0, 0)
    Image.fromarray(pixels).save(goldens / "ex1.png")
    failed = run_selftest(grader, exercises=[1], goldens=goldens)
    golden = _by_kind(failed)["golden"][0]
    assert golden.outcome == FAIL and not failed.ok and "selftest FAILED" in failed.summary()
    ET.fromstring(failed.to_junit()).find(".//failure")
    updated = run_selftest(grader, exercises=[1], goldens=goldens, update_goldens=True)
    assert _by_kind(updated)["golden"][0].outcome == UPDATED
    assert run_selftest(grader, exercises=[1], goldens=goldens).ok


def test_goldens_of_another_image_size_are_skipped(grader, goldens):
    manifest = goldens / "goldens.json"
    manifest.write_text(manifest.read_text().replace('"image_size": 256', '"image_size": 512'))
    selftest = run_selftest(grader, exercises=[4], goldens=goldens)
    assert _by_kind(selftest)["golden"][0].outcome == SKIPPED


def selftest_cli(*args: str) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "grader.cli", "selftest", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=400, cwd=ROOT)


def test_selftest_exit_status_1_names_what_fails(goldens):
    (goldens / "ex2.png").unlink()
    result = selftest_cli("-e", "2", "--quiet", "--goldens", str(goldens))
    assert result.returncode == 1, result.stdout + result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0].startswith("driver: ") and "GL_RENDERER" not in lines[0]
    assert all(line.startswith(("FAIL", "gap")) for line in lines[2:-1]), "--quiet prints only failures"
    assert any("ex2.png is missing" in line for line in lines)
    assert lines[-1].startswith("selftest FAILED: ")


@pytest.mark.slow
def test_selftest_passes_on_this_installation(tmp_path):
    """The whole selftest, as CI runs it: every reference, mistake, golden and oracle check."""
    junit = tmp_path / "selftest.xml"
    result = selftest_cli("--junit", str(junit))
    lines = result.stdout.strip().splitlines()
    failing = [line for line in lines if line.startswith("FAIL")]
    assert result.returncode == 0, "\n".join([*failing, *lines[-1:], result.stderr[-2000:]])
    assert lines[0].startswith("driver: ") and lines[1].startswith("seed: ")
    assert lines[-1].startswith("selftest OK: ")
    SCHEMA.validate(str(junit))
    JENKINS.validate(str(junit))
    root = ET.parse(junit).getroot()
    suites = [s.get("name") for s in root.findall("testsuite")]
    assert suites == [f"selftest: Exercise {n}" for n in range(1, 7)] + ["selftest: All exercises"]
    assert root.get("failures") == "0" and root.get("errors") == "0"
    assert int(root.get("tests")) == len(lines) - 3


def test_a_mistake_made_equivalent_by_deleting_a_variant_fails(tmp_path, goldens):
    """Without exercise 1's rotated, non-uniformly scaled model, mat3(view * TG) on the normal
    scores full marks; the probe tells it from the reference, so the selftest fails it rather
    than calling it equivalent."""
    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "scenes", scenes)
    path = scenes / "exercises" / "ex1.toml"
    text = path.read_text(encoding="utf-8")
    model = '[[variant]]\nname = "model"\ncount = 4\nrotate = [30.0, 150.0]\nscale = [0.35, 1.9]\n'
    assert model in text
    text = text.replace(model, "").replace('variants = ["model"]', 'variants = ["camera"]')
    path.write_text(
        text.replace('variants = ["default", "camera", "model"]', 'variants = ["default", "camera"]')
    )
    with Grader(Settings(scenes_dir=scenes)) as grader:
        selftest = run_selftest(grader, exercises=[1], goldens=goldens)
    results = {r.name: r for r in selftest.results if r.kind == "mistake"}
    assert results["no_normal_matrix"].outcome == FAIL and not selftest.ok
    assert "full marks, but not equivalent" in results["no_normal_matrix"].message
