"""Grading in worker processes, never in the caller's: each worker makes its own EGL context
after it starts (a context must never exist before a fork), keeps a warm Grader across jobs, and
is killed and replaced when a job runs past its wall-clock limit or crashes."""

from __future__ import annotations

import multiprocessing
import os
import resource
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, field
from typing import Any

from pebble import ProcessExpired, ProcessPool

from grader.grading.exercises import load_exercises, select
from grader.report.records import STATUS_ERROR, STATUS_TIMEOUT, CompileResult, Finding, Report
from grader.settings import Settings
from grader.submission.source import Source
from grader.submission.widget import parse_widget

# Time a worker gets past the grading's own deadline before it is killed: the deadline is
# checked between draws, so only a draw that never returns needs the kill.
KILL_GRACE_S = 5.0


@dataclass(frozen=True)
class GradeJob:
    """Everything one grading needs, in picklable form."""

    source: Source
    exercises: tuple[int, ...] = ()
    widget: dict[str, Any] = field(default_factory=dict)
    seed: int | None = None
    images: bool = False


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
    cache = settings.scenes_dir.parent / ".cache" / "mesa"
    cache.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("MESA_SHADER_CACHE_DIR", str(cache))
    _grader = Grader(settings)
    if warm:
        _grader.warm()


def _run_job(job: GradeJob) -> Report:
    global _grader
    if _grader is None:  # the last job failed: start again with a fresh context
        _start_worker(_settings, warm=False)
    assert _grader is not None
    try:
        return _grader.grade(
            job.source, job.exercises or None, parse_widget(job.widget or None), job.seed, job.images
        )
    except Exception:
        # A grader or driver fault: its GL state cannot be trusted, so the context goes.
        _grader.close()
        _grader = None
        raise


def failure_report(settings: Settings, job: GradeJob, status: str, message: str) -> Report:
    """The answer for a job whose worker was killed or died: every exercise at 0, saying why."""
    exercises = select(
        load_exercises(settings.scenes_dir, settings.reference_dir), list(job.exercises) or None
    )
    results = [e.ungraded(message, status) for e in exercises]
    return Report(
        score=0.0,
        max_score=sum(e.max_score for e in exercises),
        status=status,
        compile=CompileResult(ok=True),
        exercises=results,
        findings=[Finding(status, message)],
        seed=settings.seed if job.seed is None else job.seed,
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
            return failure_report(
                self.settings,
                job,
                STATUS_ERROR,
                f"The grader failed on this submission ({type(exc).__name__}: {exc}). It was not "
                "graded; please report this.",
            )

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
