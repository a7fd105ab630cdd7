"""A batch's workers forked from the command itself: `grader batch` has imported the grader and
made no GL context, so a worker forked from it starts in milliseconds, where a worker pool's
worker, spawned or forked from a fork server that imports the grader first, costs ~0.5 s before
it grades. The workers are forked at once, before this process has any other thread (a fork
copies no thread, and a lock another thread held stays held in the child); a worker that runs past
the limit is killed and one that dies is answered as the worker pool answers it, a timeout or an
error, never a grade, and its replacement comes from the fork server, since by then this process
has threads."""

from __future__ import annotations

import gc
import itertools
import logging
import multiprocessing
import os
import threading
import time
from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from grader.cpus import process_cpus
from grader.grading.compile import bound_compiles_here
from grader.grading.job import GradeJob
from grader.grading.worker import (
    KILL_GRACE_S,
    die_with,
    died_report,
    failure_report,
    fork_is_safe,
    grade_job,
    grader_fault,
    killed_report,
    start_worker,
    worker_context,
)
from grader.report.records import STATUS_ERROR, Report
from grader.settings import Settings

logger = logging.getLogger(__name__)

_AFFINITY_WINDOW = 16
"""How far down the queue a worker looks for a job on exercises it has been given."""


@dataclass(eq=False)
class _Worker:
    process: Any  # a multiprocessing Process
    connection: Connection
    job: tuple[GradeJob, Future[Report]] | None = None
    deadline: float = field(default=float("inf"))
    exercises: set[int] = field(default_factory=set)
    """The exercises it has been given: their reference side is made in it, so it grades them
    for less than a worker that has not."""


class ForkPool:
    """A Runner of `workers` processes (default: one per core) for one command's many jobs, in
    the order they come. Make it before this process starts any thread; close it (or use it as a
    context manager) when done."""

    def __init__(
        self, settings: Settings, workers: int | None = None, kill_grace_s: float = KILL_GRACE_S
    ) -> None:
        self.settings = settings
        self.limit_s = settings.time_limit_s + kill_grace_s
        # Where forking is not safe, the workers come from the fork server too.
        context = multiprocessing.get_context("fork") if fork_is_safe() else worker_context()
        if context.get_start_method() == "fork":
            # What this process has made so far lives as long as it does: frozen, the workers'
            # collections do not write to its pages (each write a page copied), nor does the
            # collection at this process's exit walk it (~30 ms of a command's end).
            gc.freeze()
        self._workers = [self._start(context) for _ in range(workers or process_cpus())]
        self._queue: deque[tuple[GradeJob, Future[Report]]] = deque()
        self._lock = threading.Lock()
        self._wake_in, self._wake = multiprocessing.Pipe(duplex=False)
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="fork-pool", daemon=True)
        self._thread.start()

    def _start(self, context: Any) -> _Worker:
        mine, theirs = multiprocessing.Pipe()
        parent = os.getpid() if context.get_start_method() == "fork" else None
        process = context.Process(target=_serve, args=(self.settings, theirs, parent), daemon=True)
        process.start()
        theirs.close()
        return _Worker(process, mine)

    def submit(self, job: GradeJob) -> Future[Report]:
        future: Future[Report] = Future()
        with self._lock:
            self._queue.append((job, future))
        self._wake.send(None)
        return future

    def result(self, job: GradeJob, future: Future[Any]) -> Report:  # never raises: see _answer
        return future.result()

    def close(self) -> None:
        """Ends the workers (at once: whatever they run is not waited for) and the thread."""
        with self._lock:
            self._closed = True
        self._wake.send(None)
        self._thread.join(10)
        for worker in self._workers:  # all killed before any is waited for: they end together
            worker.process.kill()
        for worker in self._workers:
            worker.process.join(2)

    def __enter__(self) -> ForkPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _run(self) -> None:
        """The pool's thread: hands jobs to idle workers and answers each job from its worker's
        message, its death or its deadline. Should it fail, every job is answered with why."""
        try:
            while not self._closed:
                self._hand_out()
                self._collect()
        except Exception as exc:
            logger.exception("the fork pool failed")
            message = f"The worker pool failed ({type(exc).__name__}: {exc}); the shader was not graded."
            with self._lock:
                waiting, self._queue = list(self._queue), deque()
            for job, future in [*waiting, *(w.job for w in self._workers if w.job is not None)]:
                if not future.done():
                    future.set_result(failure_report(self.settings, job, STATUS_ERROR, message))

    def _hand_out(self) -> None:
        """Gives each idle worker the next job waiting."""
        with self._lock:
            idle = [w for w in self._workers if w.job is None]
            handed = [(w, self._next_for(w)) for w in idle[: len(self._queue)]]
        for worker, item in handed:
            try:
                worker.connection.send(item[0])
            except OSError:  # it died idle: the job goes to its replacement
                with self._lock:
                    self._queue.appendleft(item)
                self._replace(worker)
                continue
            worker.job, worker.deadline = item, time.monotonic() + self.limit_s
            worker.exercises.update(item[0].exercises)

    def _next_for(self, worker: _Worker) -> tuple[GradeJob, Future[Report]]:
        """The first job waiting on exercises `worker` has been given, among the next few, else
        the first: each worker then makes the reference side of fewer exercises (~15 ms each).
        A job on all exercises (none named) waits its turn. Call it holding the lock."""
        for i, item in enumerate(itertools.islice(self._queue, _AFFINITY_WINDOW)):
            if item[0].exercises and worker.exercises.issuperset(item[0].exercises):
                del self._queue[i]
                return item
        return self._queue.popleft()

    def _collect(self) -> None:
        """Waits for a message, a new job or the first deadline, and answers what it can."""
        busy = [w for w in self._workers if w.job is not None]
        now = time.monotonic()
        timeout = min([w.deadline - now for w in busy] or [60.0])
        ready = wait([self._wake_in, *(w.connection for w in busy)], max(0.0, timeout))
        while self._wake_in.poll():
            self._wake_in.recv()
        for worker in busy:
            if worker.connection in ready:
                self._heard(worker)
            elif worker.job is not None and time.monotonic() > worker.deadline:
                worker.process.kill()
                self._answer(worker, killed_report(self.settings, worker.job[0]))

    def _heard(self, worker: _Worker) -> None:
        assert worker.job is not None
        job = worker.job[0]
        try:
            answer = worker.connection.recv()
        except (EOFError, OSError):  # the worker died
            worker.process.join(5)
            self._answer(worker, died_report(self.settings, job, worker.process.exitcode))
            return
        if isinstance(answer, Report):
            worker.job[1].set_result(answer)
            worker.job, worker.deadline = None, float("inf")
        else:  # a fault of the grader's own: the worker ends, its GL state cannot be trusted
            self._answer(worker, grader_fault(self.settings, job, answer))

    def _answer(self, worker: _Worker, report: Report) -> None:
        """Answers the job of a worker that is gone (or going), and puts a new one in its place."""
        assert worker.job is not None
        worker.job[1].set_result(report)
        self._replace(worker)

    def _replace(self, worker: _Worker) -> None:
        worker.connection.close()
        worker.process.kill()
        worker.process.join(2)
        self._workers[self._workers.index(worker)] = self._start(worker_context())


def _serve(settings: Settings, connection: Connection, parent: int | None) -> None:
    """A worker's life: grade each job from `connection` and send its report, or the grader's
    fault and end. `parent`: the process to end with, when this one was forked from it."""
    if parent is not None:
        die_with(parent)
    bound_compiles_here()  # a compile past its bounds ends this worker (see died_report)
    grader = start_worker(settings)
    while True:
        try:
            job = connection.recv()
        except EOFError:  # the pool is gone
            return
        try:
            connection.send(grade_job(grader, job))
        except Exception as exc:  # the pool logs it with its traceback
            try:
                connection.send(exc)
            except Exception:  # an exception that does not pickle: its text
                connection.send(RuntimeError(f"{type(exc).__name__}: {exc}"))
            return
