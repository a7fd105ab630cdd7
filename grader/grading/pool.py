"""Runners: where gradings run. `WorkerPool` grades in worker processes, never in the caller's:
each worker makes its own EGL context after it starts (a context must never exist before a
fork), keeps a warm Grader across jobs, and is killed and replaced when a job runs past its
wall-clock limit or crashes. `LocalRunner` grades in this process, for trusted code (the
selftest's references) and tests.

pebble's pool stays in an error state once an idle worker dies, a worker fails as it starts or
one of its threads dies: a watchdog thread rebuilds it and answers each job past its deadline;
while workers keep failing as they start, jobs are answered at once, saying why (`status()`)."""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from collections import deque
from concurrent.futures import Future, InvalidStateError
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from contextlib import suppress
from dataclasses import dataclass
from typing import Any, Protocol

from pebble import ProcessExpired, ProcessPool

from grader.cpus import process_cpus
from grader.grading.compile import bound_compiles_here
from grader.grading.exercises import load_exercises
from grader.grading.job import GradeJob
from grader.grading.worker import (
    KILL_GRACE_S,
    died_report,
    failure_report,
    grade_job,
    grader_fault,
    killed_report,
    start_worker,
    worker_context,
)
from grader.report.records import STATUS_ERROR, Report
from grader.settings import Settings
from grader.submission.source import Source
from grader.submission.widget import Widget

logger = logging.getLogger(__name__)

DEADLINE_MARGIN_S = 15.0
"""Time a job handed to a worker gets past its limit and kill grace (a new worker's start
included) before the pool answers it itself: pebble should have stopped it long before."""
START_FAILURES = 3
"""Failed worker starts in a row after which the pool answers jobs at once, saying why."""
RETRY_S = (1.0, 60.0)
START_S = 60.0
"""Time a new pool's workers get to start (fork, EGL, warming) before it counts as failed."""
"""The first and the longest wait before a pool whose workers cannot start is tried again."""
_TICK_S = 0.2
_LATE = "No answer came from the grading worker within {:g} s, so this shader was not graded. Send it again."
_BROKE_TWICE = "The worker pool broke each time it graded this shader, so it was not graded. Send it again."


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


def _start_worker(settings: Settings) -> None:
    global _grader, _settings
    _settings = settings
    _grader = start_worker(settings)


def _init_worker(settings: Settings, events: Any, generation: int) -> None:
    """pebble's initializer: starts the worker, telling the pool on `events` (a pipe, where a small
    message is one atomic write) that it starts, then that it is ready or why it failed."""
    _tell(events, generation, "start")
    try:
        _start_worker(settings)
    except BaseException as exc:
        why = "out of memory" if isinstance(exc, MemoryError) else f"{type(exc).__name__}: {exc}"[:240]
        if settings.worker_memory_mb:  # under a limit: a failure may be the limit's doing
            why += f", under GRADER_WORKER_MEMORY_MB={settings.worker_memory_mb}"
        _tell(events, generation, "failed", why)
        raise
    _tell(events, generation, "ready")


def _tell(events: Any, generation: int, kind: str, reason: str = "") -> None:
    with suppress(Exception):  # out of memory, say: the pool sees the worker gone instead
        events.send((generation, os.getpid(), kind, reason[:300]))


def _run_job(job: GradeJob) -> Report:
    global _grader
    bound_compiles_here()  # a compile past its bounds ends this worker (see report_of)
    if _grader is None:  # the last job failed: start again with a fresh context
        _start_worker(_settings)
    assert _grader is not None
    try:
        return grade_job(_grader, job)
    except Exception:
        # A grader or driver fault: its GL state cannot be trusted, so the context goes.
        _grader.close()
        _grader = None
        raise


class PoolFault(Exception):
    """Why the pool, not a worker, answered a job: no worker starts, no answer, the pool stops."""


def report_of(settings: Settings, job: GradeJob, future: Any) -> Report:
    """The report of a WorkerPool's job; a timeout, a dead worker or a fault of the pool's is a
    report too, never an exception."""
    try:
        return future.result()
    except FutureTimeout:
        return killed_report(settings, job)
    except ProcessExpired as exc:
        return died_report(settings, job, exc.exitcode)
    except PoolFault as exc:
        return failure_report(settings, job, STATUS_ERROR, str(exc))
    except Exception as exc:  # a fault of the grader's own; the worker starts afresh
        return grader_fault(settings, job, exc)


@dataclass(frozen=True)
class PoolHealth:
    """Whether a worker can take a job now, and if not, why."""

    ok: bool
    reason: str = ""


@dataclass(eq=False)
class _Job:
    job: GradeJob
    future: Future[Any]
    client: str | None
    attempts: int = 0
    inner: Any = None  # pebble's future, while pebble has the job
    deadline: float = 0.0


WARMING = "\0warming"
"""The queue's line of warm-up jobs (`WorkerPool(warm=True)`): no client is named so."""


def warm_up_jobs(settings: Settings) -> list[GradeJob]:
    """The jobs that compute the reference side of every exercise in a worker (what
    `Grader.warm` grades), as jobs, so that a worker takes students' jobs between them."""
    from grader.engine.scene import Scene

    scene = Scene.load(settings.scenes_dir, settings.model_path)
    widget = Widget(floor_wall_material=scene.reference_plastic).to_json()
    exercises = load_exercises(settings.scenes_dir, settings.reference_dir)
    return [GradeJob(Source(e.reference_source, f"ex{n}.vert"), (n,), widget) for n, e in exercises.items()]


class _FairQueue:
    """The jobs waiting for a worker, in one line per client, taken in turns: one client's many
    jobs do not hold back another client's one. A job cancelled while it waits is dropped."""

    def __init__(self) -> None:
        self._lines: dict[str | None, deque[_Job]] = {}

    def __len__(self) -> int:
        return sum(len(line) for line in self._lines.values())

    def put(self, item: _Job, first: bool = False) -> None:
        line = self._lines.setdefault(item.client, deque())
        (line.appendleft if first else line.append)(item)

    def take(self) -> _Job | None:
        """The next job in turn not cancelled, now marked running (no longer cancellable); a
        warm-up job only when no other waits."""
        while self._lines:
            client = next((c for c in self._lines if c != WARMING), WARMING)
            line = self._lines.pop(client)
            item = line.popleft()
            if line:
                self._lines[client] = line  # to the back of the turn
            if item.future.running() or item.future.set_running_or_notify_cancel():
                return item
        return None

    def items(self) -> list[_Job]:
        return [item for line in self._lines.values() for item in line]

    def drain(self) -> list[_Job]:
        items = self.items()
        self._lines.clear()
        return items


def _answer(item: _Job, exc: BaseException | None = None, value: Any = None) -> None:
    with suppress(InvalidStateError):  # cancelled while it waited
        item.future.set_exception(exc) if exc is not None else item.future.set_result(value)


def _gone(pid: int) -> bool:
    """Whether a process has ended (a zombie, not yet reaped by pebble, counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as stat:
            return stat.read().rsplit(")", 1)[-1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True
    except (OSError, IndexError):  # unreadable: not known to have ended
        return False


def _processes(pool: ProcessPool) -> list[Any]:
    """The pool's worker processes (pebble keeps them in its manager; none if that changes)."""
    try:
        return list(tuple(pool._pool_manager.worker_manager.workers.values()))
    except (AttributeError, RuntimeError):  # pebble changed, or the dict changed as it was read
        return []


def _stop_pebble(pool: ProcessPool, wait_s: float = 2.0) -> None:
    """Stops a pebble pool in 2 `wait_s` at most: SIGTERM, SIGKILL, and a join let go if it hangs."""
    workers = _processes(pool)
    pool.stop()  # sets its state: it cannot fail
    for worker in workers:
        with suppress(Exception):
            worker.terminate()

    def join() -> None:
        with suppress(Exception):
            pool.join()

    joiner = threading.Thread(target=join, name="pebble-join", daemon=True)
    joiner.start()
    joiner.join(wait_s)
    for worker in workers:
        with suppress(Exception):
            if worker.is_alive():
                worker.kill()
    joiner.join(wait_s)


class WorkerPool:
    """A pool of warm grading workers. `jobs` workers (default: one per core), each replaced
    after `max_tasks` jobs, a timeout or a crash; the pool is rebuilt when it breaks. Jobs wait
    here, in turns per client; pebble gets one per worker, so a job cancelled meanwhile never runs."""

    def __init__(
        self,
        settings: Settings,
        jobs: int | None = None,
        max_tasks: int = 1000,
        kill_grace_s: float = KILL_GRACE_S,
        warm: bool = False,
        margin_s: float = DEADLINE_MARGIN_S,
        start_failures: int = START_FAILURES,
    ) -> None:
        """`warm`: each worker, once it has started, computes the reference side of every
        exercise, an exercise a job, while no student's job waits and, with several workers, one
        stays free for the next student's (worth it for a service; a batch computes what its
        students need as they need it). `margin_s`, `start_failures`: see
        DEADLINE_MARGIN_S and START_FAILURES. `settings` is read again at each rebuild."""
        self.settings = settings
        self.kill_grace_s, self.margin_s = kill_grace_s, margin_s
        self.workers = jobs or process_cpus()
        self._max_tasks, self._start_failures = max_tasks, start_failures
        self._warm_jobs = warm_up_jobs(settings) if warm else []
        self._context = worker_context()
        self._events, self._events_in = self._context.Pipe(duplex=False)
        self._lock = threading.RLock()
        self._queue = _FairQueue()
        self._running: set[_Job] = set()  # handed to pebble
        self._pool: ProcessPool | None = None
        self._starting: set[int] = set()  # this pool's workers that said they start
        self._ready = self._failed_here = 0  # this pool's workers that started, or failed to
        self._failures, self._failure = 0, ""  # worker starts failed in a row (across pools), and why
        self._down = ""  # while set, no worker can start: jobs are answered at once
        self._retry_at, self._backoff = 0.0, RETRY_S[0]
        self._generation, self._closed = 0, False
        with self._lock:
            self._build()
        self._watchdog = threading.Thread(target=self._watch, name="pool-watchdog", daemon=True)
        self._watchdog.start()

    @property
    def deadline_s(self) -> float:  # from when a started worker could take the job
        return self.settings.time_limit_s + self.kill_grace_s + self.margin_s

    def submit(self, job: GradeJob, client: str | None = None) -> Future[Any]:
        """Queues a job in `client`'s line (lines take turns); answered by a worker, or by the
        pool (late, or no worker starts). Cancelling the future before a worker takes it drops it."""
        item = _Job(job, Future(), client)
        with self._lock:
            if not self._closed and not self._down:
                self._queue.put(item)
                self._pump()
                return item.future
            fault = self._fault()
        _answer(item, fault)
        return item.future

    def result(self, job: GradeJob, future: Any) -> Report:  # never raises: see report_of
        return report_of(self.settings, job, future)

    def grade(self, job: GradeJob) -> Report:
        return self.result(job, self.submit(job))

    def status(self) -> PoolHealth:
        """Whether a worker can take a job now (cheap: no job is sent), and if not, why. A pool
        found broken is rebuilt at once rather than at the watchdog's next round."""
        with self._lock:
            if self._pool is not None and not self._pool.active:
                self._check()
            if self._closed:
                return PoolHealth(False, "the worker pool is stopped")
            if self._down:
                wait = f"next try in {max(0.0, self._retry_at - time.monotonic()):.0f} s"
                return PoolHealth(False, f"no grading worker can start ({self._down}); {wait}")
            if self._pool is None or not self._pool.active:
                return PoolHealth(False, "the worker pool broke and is being rebuilt")
            return PoolHealth(True)

    def worker_pids(self) -> list[int]:
        """The pids of the current pool's worker processes."""
        with self._lock:
            pool = self._pool
        return [p.pid for p in _processes(pool) if p.pid is not None] if pool is not None else []

    def close(self) -> None:  # waits for the jobs given (each bounded by its deadline), then stops
        while not self._closed and any(i.client != WARMING for i in [*self._running, *self._queue.items()]):
            time.sleep(0.05)
        self.stop()

    def stop(self) -> None:
        """Stops now, in a few seconds at most: jobs waiting or running are answered as not
        graded, and the workers get SIGTERM and then SIGKILL."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            fault = self._fault()
            pool, self._pool = self._pool, None
            items = self._queue.drain() + list(self._running)
            self._running = set()
        for item in items:
            _answer(item, fault)
        if pool is not None:
            _stop_pebble(pool)
        self._watchdog.join(2 * _TICK_S + 1)
        self._events.close()
        self._events_in.close()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- under the lock ------------------------------------------------------------------

    def _fault(self) -> PoolFault:
        if self._closed:
            return PoolFault("The grader is stopping, so this shader was not graded. Send it again.")
        return PoolFault(
            f"No grading worker could start ({self._down}), so this shader was not graded. The "
            "grader keeps trying; send it again later."
        )

    def _build(self) -> None:
        self._generation += 1
        self._starting.clear()
        self._ready = self._failed_here = 0
        self._built_at = time.monotonic()
        self._pool = ProcessPool(
            max_workers=self.workers,
            max_tasks=self._max_tasks,
            initializer=_init_worker,
            initargs=(self.settings, self._events_in, self._generation),
            context=self._context,
        )
        try:
            _ = self._pool.active  # starts the workers now, not at the first job
        except Exception as exc:  # no processes or descriptors left, say: tried again later
            self._pool = None
            self._start_failed(f"no worker pool could be made ({type(exc).__name__}: {exc})")

    def _pump(self) -> None:
        """Hands waiting jobs to pebble while a worker is free."""
        limit = self.settings.time_limit_s + self.kill_grace_s
        while self._pool is not None and not self._down and len(self._running) < self.workers:
            item = self._queue.take()
            if item is None:
                return
            if item.client == WARMING and 1 < self.workers <= len(self._running) + 1:
                self._queue.put(item, first=True)  # one worker stays free for the next student
                return
            try:
                inner = self._pool.schedule(_run_job, args=(item.job,), timeout=limit)
            except RuntimeError:  # pebble's pool broke: the watchdog rebuilds it
                self._queue.put(item, first=True)
                return
            # Until a worker of this pool has started, the deadline waits (START_S bounds the start).
            item.inner, item.deadline = inner, time.monotonic() + self.deadline_s if self._ready else math.inf
            item.attempts += 1
            self._running.add(item)
            inner.add_done_callback(lambda done, item=item: self._finished(item, done))

    def _finished(self, item: _Job, inner: Any) -> None:
        """pebble answered a job (on its thread)."""
        with self._lock:
            if item.inner is not inner or item not in self._running or inner.cancelled():
                return  # answered already: past its deadline, or its pool was rebuilt
            self._running.discard(item)
            error = inner.exception()
            if isinstance(error, BrokenProcessPool) and not self._closed:
                # pebble's pool broke around it: again on the rebuilt pool (it never ran where
                # no worker had started), or answered by the pool
                if item.attempts < 2 or (not self._ready and item.attempts < 5):
                    item.inner = None
                    self._queue.put(item, first=True)
                    return
                error = PoolFault(_BROKE_TWICE)
            self._pump()
        _answer(item, error, None if error is not None else inner.result())

    def _watch(self) -> None:
        while not self._closed:
            try:
                wait = _TICK_S
                while self._events.poll(wait):
                    self._heard(self._events.recv())
                    wait = 0
                self._check()
            except Exception:
                logger.exception("the worker pool's watchdog failed; it goes on")
                time.sleep(_TICK_S)

    def _heard(self, message: tuple[int, int, str, str]) -> None:
        generation, pid, kind, reason = message
        with self._lock:
            if generation != self._generation:
                return  # a worker of a pool that was rebuilt
            if kind == "start":
                self._starting.add(pid)
            elif kind == "ready":
                self._starting.discard(pid)
                self._ready += 1
                for item in self._running:
                    item.deadline = min(item.deadline, time.monotonic() + self.deadline_s)
                self._failures, self._failure, self._down, self._backoff = 0, "", "", RETRY_S[0]
                for job in self._warm_jobs:  # nobody waits for them: their futures go unread
                    self._queue.put(_Job(job, Future(), WARMING))
                self._pump()
            else:
                self._failure = reason or "its initializer failed"
                if pid in self._starting:  # not yet counted as gone
                    self._starting.discard(pid)
                    self._start_failed(self._failure)

    def _check(self) -> None:
        """The watchdog's round: failed starts, a broken or stuck pool, late jobs, a due retry."""
        now = time.monotonic()
        with self._lock:
            if self._closed:
                return
            for pid in [pid for pid in self._starting if _gone(pid)]:
                self._starting.discard(pid)
                self._start_failed("a worker died as it started")
            if self._pool is None:
                if not self._down or now >= self._retry_at:
                    self._build()
                return
            if not self._pool.active:
                self._rebuild("the worker pool stopped working (a worker or one of its threads died)")
                return
            if not self._ready and now - self._built_at > START_S:
                self._rebuild(f"no worker started in {START_S:g} s")
                return
            late = [item for item in self._running if item.deadline < now]
            for item in late:
                self._running.discard(item)
                item.inner.cancel()  # pebble stops the worker if it still runs the job
                _answer(item, PoolFault(_LATE.format(self.deadline_s)))
            if late:  # pebble did not stop it in time: its pool cannot be trusted
                self._rebuild(f"a job had no answer within {self.deadline_s:g} s")

    def _start_failed(self, reason: str) -> None:
        self._failures += 1
        self._failed_here += 1
        self._failure = self._failure or reason
        logger.warning("a grading worker failed to start (%s)", reason)
        if self._failures >= self._start_failures and (not self._down or self._pool is not None):
            self._give_up()  # the first time, or a retry failed too

    def _give_up(self) -> None:
        """No worker can start: jobs are answered saying why; a new pool after a doubling wait."""
        self._down = self._failure or "its workers die as they start"
        logger.error("no grading worker can start (%s); next try in %g s", self._down, self._backoff)
        self._retry_at = time.monotonic() + self._backoff
        self._backoff = min(2 * self._backoff, RETRY_S[1])
        fault = self._fault()
        self._retire(fault)
        for item in self._queue.drain():
            _answer(item, fault)

    def _rebuild(self, why: str) -> None:
        logger.warning("rebuilding the worker pool: %s", why)
        if self._ready == 0 and self._failed_here == 0:
            self._start_failed(why)  # no worker of it ever started
        if self._pool is not None and not self._down:
            self._retire(None)
            self._build()
            self._pump()

    def _retire(self, fault: PoolFault | None) -> None:
        """Stops the pebble pool (on a thread); its jobs are answered with `fault`, or run again."""
        pool, self._pool = self._pool, None
        self._starting.clear()  # stopped now, not failed
        if pool is not None:
            threading.Thread(target=_stop_pebble, args=(pool,), name="pebble-stop", daemon=True).start()
        for item in self._running:
            item.inner = None
            if fault is None and (item.attempts < 2 or (not self._ready and item.attempts < 5)):
                self._queue.put(item, first=True)
            else:
                _answer(item, fault or PoolFault(_BROKE_TWICE))
        self._running = set()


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
