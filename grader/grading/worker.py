"""What a grading process does and what its caller answers when it fails, shared by the worker
pool (`pool`), the one-shot child (`oneshot`) and a batch's fork pool (`forkpool`): start a
worker, run a job, the reports of a job whose process ran out of time, died or hit a fault of the
grader's own, and where workers may come from (a fork of this process, the fork server). Imports
neither pebble nor GL, so that a one-shot grading pays for neither before it needs GL."""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import os
import resource
import signal
import sys
import threading
from typing import Any

from grader.grading.compile import stopped_report
from grader.grading.exercises import load_exercises, select
from grader.grading.job import GradeJob
from grader.grading.store import cache_dir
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
    and returns its Grader, whose GL context is made on first use, with the user's cache of the
    reference side (`store`)."""
    from grader.grading.grader import Grader

    if settings.worker_memory_mb:
        # A shader that makes the driver allocate without end fails here, not the machine.
        limit = settings.worker_memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    cache = cache_dir()
    if cache is not None and "MESA_SHADER_CACHE_DIR" not in os.environ:
        # The user's cache, never the package's folder (site-packages when installed); none
        # where it cannot be written.
        try:
            os.makedirs(cache / "mesa", exist_ok=True)
            if os.access(cache / "mesa", os.W_OK | os.X_OK):
                os.environ["MESA_SHADER_CACHE_DIR"] = str(cache / "mesa")
        except OSError:
            pass
    return Grader(settings, cache=cache)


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


def worker_context() -> Any:
    """Where workers come from: forked by multiprocessing's fork server, a process started
    afresh (so with no GL context and no threads of this one) that has imported the grader once,
    so that each worker, and each replacement after a timeout or a crash, starts in milliseconds
    instead of importing the grader again (~0.6 s on 2 cores); spawned where there is none."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["grader.grading.pool", "grader.grading.forkpool"])
    return context


def start_fork_server() -> None:
    """Starts the fork server now, so that it imports the grader while this process goes on
    with its own start (the service's stack)."""
    if worker_context().get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def fork_is_safe() -> bool:
    """Whether this process may fork workers: no other Python thread (a fork copies none, and a
    lock one held stays held in the child) and no GL context (moderngl not even imported: a
    context made before a fork hangs the children, moderngl issue #414)."""
    return threading.active_count() == 1 and "moderngl" not in sys.modules


def die_with(parent: int) -> None:
    """Ends this child when its parent ends: a command killed by its caller (a CI job's timeout)
    must not leave a draw that never returns running for ever. Linux only."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:  # it ended before the prctl
            os._exit(1)


_PR_SET_PDEATHSIG = 1
