"""What a grading process does and what its caller answers when it fails, shared by the worker
pool (`pool`) and the one-shot child (`oneshot`): start a worker, run a job, and the reports of a
job whose process ran out of time, died or hit a fault of the grader's own. Imports neither pebble
nor GL, so that a one-shot grading pays for neither before it needs GL."""

from __future__ import annotations

import logging
import os
import resource
from typing import Any

from grader.grading.compile import stopped_report
from grader.grading.exercises import load_exercises, select
from grader.grading.job import GradeJob
from grader.i18n import Message
from grader.report.records import STATUS_ERROR, STATUS_TIMEOUT, Finding, Report
from grader.settings import Settings
from grader.submission.widget import parse_widget

logger = logging.getLogger(__name__)

# Time a worker gets past the grading's own deadline before it is killed: the deadline is
# checked between draws, so only a draw that never returns needs the kill.
KILL_GRACE_S = 5.0


def start_worker(settings: Settings) -> Any:
    """Readies this process to grade untrusted sources (its memory limit, Mesa's shader cache)
    and returns its Grader, whose GL context is made on first use."""
    from grader.grading.grader import Grader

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
    return Grader(settings)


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


def grader_fault(settings: Settings, job: GradeJob, exc: BaseException) -> Report:
    """The answer for a job the grader itself failed on (a bug, not the student's doing)."""
    logger.error("the grader failed on %s", job.source.name, exc_info=exc)  # the worker's traceback too
    error = f"{type(exc).__name__}: {exc}"
    return failure_report(
        settings,
        job,
        STATUS_ERROR,
        Message(
            "The grader failed on this submission ({error}). It was not graded; please report this.",
            error=error,
        ),
    )


def killed_report(settings: Settings, job: GradeJob) -> Report:
    """The answer for a job whose worker was killed at the time limit."""
    return failure_report(
        settings,
        job,
        STATUS_TIMEOUT,
        Message(
            "Grading stopped at the time limit ({limit:g} s): a draw never finished. "
            "Look for a loop that never ends.",
            limit=settings.time_limit_s,
        ),
    )


def died_report(settings: Settings, job: GradeJob, exitcode: int | None) -> Report:
    """The answer for a job whose worker ended while running it (`exitcode` as multiprocessing
    gives it: a signal's negative number)."""
    if (stopped := stopped_report(settings, job, exitcode)) is not None:
        return stopped  # the worker ended itself while compiling: a compile error
    return failure_report(
        settings,
        job,
        STATUS_ERROR,
        Message(
            "The grading worker died (exit code {code}) while running this shader, e.g. the "
            "driver crashed or memory ran out. The shader was not graded.",
            code=str(exitcode),
        ),
    )
