"""The one-shot runner: the gradings of one command (`grader grade`, Gradescope's run_autograder)
in a child forked from this process, which has made no GL context, so the child starts in
milliseconds with everything imported, where a worker pool's worker comes from a fork server
that imports the grader first. The child is killed when a job runs past its limit, and a child
that dies is answered as a worker pool answers it: a timeout or an error, never a grade. Jobs
after one that ended the child go to a new child. Several jobs (a folder's six exercises) go to
two children at once where there are two cores (`ForkPool`)."""

from __future__ import annotations

import logging
import os
import signal
import sys
import time
from concurrent.futures import Future
from dataclasses import dataclass
from multiprocessing.connection import Connection, Pipe
from typing import Any

from grader.cpus import process_cpus
from grader.grading.compile import bound_compiles_here
from grader.grading.job import GradeJob
from grader.grading.worker import (
    KILL_GRACE_S,
    die_with,
    died_report,
    grade_job,
    grader_fault,
    killed_report,
    start_worker,
)
from grader.report.records import Report
from grader.settings import Settings


@dataclass(eq=False)
class _Pending:
    job: GradeJob
    future: Future[Report]


class ForkRunner:
    """A Runner that grades its jobs, when the first result is asked for, in forked children.
    Only for a process with no GL context and no other Python threads (a fork copies neither
    safely; numpy's OpenBLAS re-makes its own): the command line's, before it grades."""

    def __init__(
        self, settings: Settings, kill_grace_s: float = KILL_GRACE_S, children: int | None = None
    ) -> None:
        """`children`: how many at most grade several jobs at once (default: two where this
        process may use two cores; more were not measured)."""
        self.settings = settings
        self.kill_grace_s = kill_grace_s
        self.children = children or min(2, process_cpus())
        self._pending: list[_Pending] = []

    def submit(self, job: GradeJob) -> Future[Report]:
        future: Future[Report] = Future()
        self._pending.append(_Pending(job, future))
        return future

    def result(self, job: GradeJob, future: Future[Any]) -> Report:  # never raises
        while not future.done() and self._pending:
            if len(self._pending) > 1 and self.children > 1:
                self._run_children()
            else:
                self._run_child()
        return future.result()

    def _run_children(self) -> None:
        """Grades the pending jobs in children forked at once: a folder's six exercises in
        ~0.39 s instead of ~0.48 s on two quiet cores (~40 ms slower with one core busy)."""
        from grader.grading.forkpool import ForkPool

        pending, self._pending = self._pending, []
        with ForkPool(self.settings, min(self.children, len(pending)), self.kill_grace_s) as pool:
            asked = [(item, pool.submit(item.job)) for item in pending]
            for item, answer in asked:
                item.future.set_result(pool.result(item.job, answer))

    def _run_child(self) -> None:
        """Grades the pending jobs in one child, until they are done or one ends the child."""
        jobs = [item.job for item in self._pending]
        reading, writing = Pipe(duplex=False)
        sys.stdout.flush()  # else the child's copy of unwritten output is written twice
        sys.stderr.flush()
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # the child: never returns into the caller's code
            reading.close()
            _child(self.settings, jobs, writing, parent)
        writing.close()
        try:
            self._collect(reading, pid)
        finally:
            reading.close()
            _end(pid)

    def _collect(self, reading: Connection, pid: int) -> None:
        """Answers the pending jobs from the child's messages, each within its limit from when
        the one before was answered. The job running when the child ran out of time, died or
        failed is answered as such, and the child is done."""
        limit = self.settings.time_limit_s + self.kill_grace_s
        while self._pending:
            item = self._pending.pop(0)
            try:
                answer = reading.recv() if reading.poll(limit) else None
            except (EOFError, OSError):  # the child died
                item.future.set_result(died_report(self.settings, item.job, _end(pid)))
                return
            if isinstance(answer, Report):
                item.future.set_result(answer)
                continue
            if answer is None:
                os.kill(pid, signal.SIGKILL)
                item.future.set_result(killed_report(self.settings, item.job))
            else:  # a fault of the grader's own: the child ends, its GL state cannot be trusted
                item.future.set_result(grader_fault(self.settings, item.job, answer))
            return


def _child(settings: Settings, jobs: list[GradeJob], writing: Connection, parent: int) -> None:
    """The child's life: grade each job and send its report, or the grader's fault and stop;
    then exit without running the parent's exit handlers or flushing its buffers."""
    code = 0
    try:
        die_with(parent)
        bound_compiles_here()  # a compile past its bounds ends this child (see died_report)
        grader = start_worker(settings)
        for job in jobs:
            try:
                writing.send(grade_job(grader, job))
            except BrokenPipeError:
                raise
            except Exception as exc:
                try:
                    writing.send(exc)
                except Exception:  # an exception that does not pickle: its text
                    writing.send(RuntimeError(f"{type(exc).__name__}: {exc}"))
                break
    except BrokenPipeError:  # the command is gone (interrupted): there is no one to answer
        code = 1
    except Exception:
        logging.getLogger(__name__).exception("the grading child failed")
        code = 1  # the parent answers the job as a died worker's, with this status
    except BaseException:  # interrupted, say: as above, without a traceback
        code = 1
    finally:
        os._exit(code)


def _end(pid: int, wait_s: float = 2.0) -> int | None:
    """Reaps the child, killing it if it has not ended within `wait_s`, and returns its status
    as multiprocessing gives it (a signal's negative number); None if it was reaped already."""
    deadline = time.monotonic() + wait_s
    try:
        while not (ended := os.waitpid(pid, os.WNOHANG))[0]:
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                ended = os.waitpid(pid, 0)
                break
            time.sleep(0.005)
        return os.waitstatus_to_exitcode(ended[1])
    except ChildProcessError:
        return None
