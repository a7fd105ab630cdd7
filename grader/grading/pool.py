"""Runners: where gradings run. `WorkerPool` grades in worker processes, never in the caller's:
each worker makes its own EGL context after it starts (a context must never exist before a
fork), keeps a warm Grader across jobs, and is killed and replaced when a job runs past its
wall-clock limit or crashes. `LocalRunner` grades in this process, for trusted code (the
selftest's references) and tests."""

from __future__ import annotations

import multiprocessing
import os
import resource
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, Protocol

from pebble import ProcessExpired, ProcessPool

from grader.grading.exercises import load_exercises, select
from grader.grading.job import GradeJob
from grader.report.records import STATUS_ERROR, STATUS_TIMEOUT, Finding, Report
from grader.settings import Settings
from grader.submission.widget import parse_widget

# Time a worker gets past the grading's own deadline before it is killed: the deadline is
# checked between draws, so only a draw that never returns needs the kill.
KILL_GRACE_S = 5.0


class Runner(Protocol):
    """What the submission path needs of a place to grade: a WorkerPool, a LocalRunner, or a
    fake in tests."""

    settings: Settings

    def submit(self, job: GradeJob) -> Future[Any]: ...

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        """The job's report, a timeout or a crashed worker included; never raises."""
        ...


_grader: Any = None
_settings: Any = None


def _start_worker(settings: Settings, warm: bool = True) -> None:
    global _grader, _settings
    from grader.grading.grader import Grader

    _settings = settings
    if settings.worker_memory_mb:
        # A shader that makes the driver allocate without end fails here, not the machine.
        limit = settings.worker_memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    if "MESA_SHADER_CACHE_DIR" not in os.environ:
        # The user's cache, never the package's folder (site-packages when installed); none
        # where it cannot be written.
        base = os.environ.get("XDG_CACHE_HOME", "")
        if not os.path.isabs(base):
            base = os.path.join(os.path.expanduser("~"), ".cache")
        cache = os.path.join(base, "grader", "mesa")
        try:
            if os.path.isabs(cache):
                os.makedirs(cache, exist_ok=True)
                if os.access(cache, os.W_OK | os.X_OK):
                    os.environ["MESA_SHADER_CACHE_DIR"] = cache
        except OSError:
            pass
    _grader = Grader(settings)
    if warm:
        _grader.warm()


def _run_job(job: GradeJob) -> Report:
    global _grader
    if _grader is None:  # the last job failed: start again with a fresh context
        _start_worker(_settings, warm=False)
    assert _grader is not None
    try:
        return grade_job(_grader, job)
    except Exception:
        # A grader or driver fault: its GL state cannot be trusted, so the context goes.
        _grader.close()
        _grader = None
        raise


def grade_job(grader: Any, job: GradeJob) -> Report:
    """Runs one job on a Grader."""
    return grader.grade(
        job.source, job.exercises or None, parse_widget(job.widget or None), job.seed, job.images
    )


def failure_report(settings: Settings, job: GradeJob, status: str, message: str) -> Report:
    """The answer for a job whose worker was killed or died: every exercise at 0, saying why."""
    exercises = select(
        load_exercises(settings.scenes_dir, settings.reference_dir), list(job.exercises) or None
    )
    return Report.failed(
        [e.ungraded(message, status) for e in exercises],
        status,
        findings=[Finding(status, message)],
        seed=settings.seed if job.seed is None else job.seed,
    )


def grader_fault(settings: Settings, job: GradeJob, exc: Exception) -> Report:
    """The answer for a job the grader itself failed on (a bug, not the student's doing)."""
    return failure_report(
        settings,
        job,
        STATUS_ERROR,
        f"The grader failed on this submission ({type(exc).__name__}: {exc}). It was not "
        "graded; please report this.",
    )


class WorkerPool:
    """A pool of warm grading workers. `jobs` workers (default: one per core), each replaced
    after `max_tasks` jobs, after a timeout, or after a crash."""

    def __init__(
        self,
        settings: Settings,
        jobs: int | None = None,
        max_tasks: int = 1000,
        kill_grace_s: float = KILL_GRACE_S,
        warm: bool = True,
    ) -> None:
        """`warm`: each worker computes the reference side of every exercise when it starts
        (worth it for a service or a batch, not for one grading)."""
        self.settings = settings
        self.kill_grace_s = kill_grace_s
        self._pool = ProcessPool(
            max_workers=jobs or os.cpu_count() or 1,
            max_tasks=max_tasks,
            initializer=_start_worker,
            initargs=(settings, warm),
            context=multiprocessing.get_context("spawn"),
        )

    def submit(self, job: GradeJob) -> Any:
        limit = self.settings.time_limit_s + self.kill_grace_s
        return self._pool.schedule(_run_job, args=(job,), timeout=limit)

    def result(self, job: GradeJob, future: Any) -> Report:
        """The job's report; a timeout or a crash becomes a report too, never an exception."""
        try:
            return future.result()
        except FutureTimeout:
            return failure_report(
                self.settings,
                job,
                STATUS_TIMEOUT,
                f"Grading stopped at the time limit ({self.settings.time_limit_s:g} s): a draw "
                "never finished. Look for a loop that never ends.",
            )
        except ProcessExpired as exc:
            return failure_report(
                self.settings,
                job,
                STATUS_ERROR,
                f"The grading worker died (exit code {exc.exitcode}) while running this shader, "
                "e.g. the driver crashed or memory ran out. The shader was not graded.",
            )
        except Exception as exc:  # a fault of the grader's own; the worker starts afresh
            return grader_fault(self.settings, job, exc)

    def grade(self, job: GradeJob) -> Report:
        return self.result(job, self.submit(job))

    def close(self) -> None:
        self._pool.close()
        self._pool.join()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self._pool.stop()
        self._pool.join()


class LocalRunner:
    """Grades in this process, on one warm Grader, with no process to kill a draw that never
    returns: for trusted sources (the selftest's references and known mistakes) and tests."""

    def __init__(self, grader: Any) -> None:
        self.grader = grader
        self.settings: Settings = grader.settings

    def submit(self, job: GradeJob) -> Future[Any]:
        future: Future[Any] = Future()
        try:
            future.set_result(grade_job(self.grader, job))
        except Exception as exc:
            future.set_exception(exc)
        return future

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        try:
            return future.result()
        except Exception as exc:
            return grader_fault(self.settings, job, exc)
