"""What a grading process does and answers (grader/grading/worker.py): the reports of a job whose
worker was killed, died or hit a fault of the grader's own (every exercise asked for at 0, no
score counted where the grader failed, the reason said), and grade_job on a Grader over the numpy
fake engine. No EGL."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from conftest import FULL_WIDGET, reference
from grader import Grader, Settings
from grader.engine.fake import FakeEngine
from grader.grading.compile import COMPILE_TIMEOUT_EXIT
from grader.grading.exercises import Exercise
from grader.grading.job import GradeJob
from grader.grading.worker import (
    died_report,
    failure_report,
    grade_job,
    grader_fault,
    killed_report,
    start_worker,
)
from grader.report.records import STATUS_COMPILE_ERROR, STATUS_ERROR, STATUS_GRADED, STATUS_TIMEOUT, Report
from grader.submission.source import Source

SETTINGS = Settings(image_size=32, time_limit_s=7.5)
JOB = GradeJob(Source("void main() {}", "student.vert"), (2, 4))

pytestmark = pytest.mark.usefixtures("no_gl")


@pytest.fixture(scope="module")
def lab() -> Iterator[Grader]:
    with Grader(SETTINGS, FakeEngine.for_lab(SETTINGS)) as grader:
        yield grader


def assert_not_graded(report: Report, status: str, exercises: dict[int, Exercise], numbers: list[int]) -> str:
    """Every exercise asked for at 0 with `status`, the reason in every check and in a finding;
    returns the reason."""
    assert report.status == status
    assert report.score == 0.0
    assert [e.exercise for e in report.exercises] == numbers
    assert report.max_score == sum(exercises[n].max_score for n in numbers)
    assert all(e.status == status and e.score == 0.0 for e in report.exercises)
    ((finding),) = report.findings
    assert finding.kind == status
    assert all(c.message == finding.message and not c.passed for e in report.exercises for c in e.checks)
    return finding.message


def test_a_failure_report_puts_the_jobs_exercises_at_zero(exercises: dict[int, Exercise]) -> None:
    report = failure_report(SETTINGS, JOB, STATUS_TIMEOUT, "why it failed")
    assert assert_not_graded(report, STATUS_TIMEOUT, exercises, [2, 4]) == "why it failed"
    assert report.seed == SETTINGS.seed  # the job gave none
    everything = failure_report(SETTINGS, GradeJob(JOB.source, (), seed=77), STATUS_TIMEOUT, "why")
    assert [e.exercise for e in everything.exercises] == sorted(exercises)
    assert everything.seed == 77


def test_a_grader_fault_counts_no_score_and_names_the_exception(
    exercises: dict[int, Exercise], caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.ERROR, logger="grader.grading.worker"):
        report = grader_fault(SETTINGS, JOB, ZeroDivisionError("division by zero"))
    message = assert_not_graded(report, STATUS_ERROR, exercises, [2, 4])
    assert "ZeroDivisionError: division by zero" in message and "please report" in message
    data = report.to_dict()
    assert data["score"] is None and all(e["score"] is None for e in data["exercises"])
    (record,) = [r for r in caplog.records if r.name == "grader.grading.worker"]
    assert "student.vert" in record.getMessage() and record.exc_info is not None


def test_a_killed_worker_is_a_timeout_at_the_settings_limit(exercises: dict[int, Exercise]) -> None:
    message = assert_not_graded(killed_report(SETTINGS, JOB), STATUS_TIMEOUT, exercises, [2, 4])
    assert f"({SETTINGS.time_limit_s:g} s)" in message and "loop" in message
    # A timeout is a 0 the student earned, recorded as such (unlike the grader's own failure).
    assert killed_report(SETTINGS, JOB).to_dict()["score"] == 0.0


def test_a_worker_that_died_is_an_error_saying_its_exit_code(exercises: dict[int, Exercise]) -> None:
    message = assert_not_graded(died_report(SETTINGS, JOB, -9), STATUS_ERROR, exercises, [2, 4])
    assert "exit code -9" in message and "not graded" in message
    assert "exit code None" in died_report(SETTINGS, JOB, None).findings[0].message


def test_a_worker_that_ended_itself_while_compiling_is_a_compile_error() -> None:
    report = died_report(SETTINGS, JOB, COMPILE_TIMEOUT_EXIT)
    assert report.status == STATUS_COMPILE_ERROR
    assert not report.compile.ok and "too long to compile" in report.compile.explanation
    assert [e.exercise for e in report.exercises] == [2, 4] and report.score == 0.0


def test_grade_job_grades_the_jobs_exercises_with_its_widget_and_seed(lab: Grader) -> None:
    job = GradeJob(Source(reference(3), "ex3.vert"), (3,), FULL_WIDGET, seed=99)
    report = grade_job(lab, job)
    assert report.status == STATUS_GRADED
    assert [e.exercise for e in report.exercises] == [3]
    assert report.score == report.max_score
    assert report.seed == 99
    # Without the widget values the floor/wall material check has nothing to judge.
    bare = grade_job(lab, GradeJob(job.source, (3,)))
    material = next(c for c in bare.exercises[0].checks if c.name == "material")
    assert not material.passed and material.details == {"mistake": "no_material"}
    assert bare.seed == SETTINGS.seed


def test_start_worker_uses_the_users_cache_for_mesa_and_makes_no_context(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MESA_SHADER_CACHE_DIR", "recorded, so that the test's change is undone")
    monkeypatch.delenv("MESA_SHADER_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    settings = Settings(worker_memory_mb=0)  # no address-space limit on the test process
    with start_worker(settings) as grader:
        assert isinstance(grader, Grader) and grader.settings is settings
    cache = tmp_path / "grader" / "mesa"
    assert os.environ["MESA_SHADER_CACHE_DIR"] == str(cache) and cache.is_dir()
