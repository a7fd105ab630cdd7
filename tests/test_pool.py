"""Worker processes: a draw that never returns is killed and answered; the pool goes on. And the
pool heals, with real worker processes: a worker killed idle or busy, a pool whose manager
thread died, a job pebble never stops, workers that cannot start; plus the queue's turns."""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import Future
from dataclasses import replace
from pathlib import Path

import pytest

from conftest import REFERENCES, reference
from grader import Settings, decode_source
from grader.grading.pool import GradeJob, WorkerPool, _FairQueue, _Job

# Two nested loops: even with llvmpipe's cap of 65,535 iterations per loop, one draw takes hours.
HANG = reference(1).replace(
    "fcolor = Ambient()",
    "float acc = 0.0;\n"
    "    for (int i = 0; i >= 0; i++) for (int j = 0; j >= 0; j++) acc += sin(acc + normal.x);\n"
    "    fcolor = vec3(acc) + Ambient()",
)
LOOPING = GradeJob(decode_source(HANG.encode()), (1,))
GOOD = GradeJob(decode_source((REFERENCES / "ex1.vert").read_bytes()), (1,))


def test_killed_worker_is_replaced_and_the_job_answered():
    settings = Settings(time_limit_s=2.0)
    with WorkerPool(settings, jobs=1, kill_grace_s=0.2) as pool:
        timed_out = pool.grade(LOOPING)
        after = pool.grade(GOOD)
    assert timed_out.status == "timeout" and timed_out.score == 0
    assert all(e.status == "timeout" and e.checks for e in timed_out.exercises)
    assert after.status == "graded"


def cpu_ticks(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def wait_until_busy(pool: WorkerPool) -> int:
    """The pid of the worker once it has spent 0.3 s of CPU inside a job."""
    deadline = time.monotonic() + 15
    while not pool.worker_pids():
        assert time.monotonic() < deadline
        time.sleep(0.02)
    (pid,) = pool.worker_pids()
    ticks = cpu_ticks(pid)
    while cpu_ticks(pid) - ticks < 30:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    return pid


@pytest.mark.slow
def test_a_worker_killed_idle_then_busy_is_replaced_and_the_pool_grades_on():
    # pebble alone would stay in error for good after the idle kill: every later job refused.
    # Draws of llvmpipe's capped loops end (in 0.3 s): only a slow_draw_s that high keeps the
    # job running until it is killed.
    with WorkerPool(Settings(time_limit_s=20.0, slow_draw_s=100.0), jobs=1, kill_grace_s=0.2) as pool:
        assert pool.grade(GOOD).status == "graded"
        (idle,) = pool.worker_pids()
        os.kill(idle, signal.SIGKILL)  # as the OOM killer would, between jobs
        after_idle = pool.grade(GOOD)
        assert pool.status().ok and idle not in pool.worker_pids()
        started = time.monotonic()
        looping = pool.submit(LOOPING)
        os.kill(wait_until_busy(pool), signal.SIGKILL)
        killed = pool.result(LOOPING, looping)
        answered_s = time.monotonic() - started
        after_busy = pool.grade(GOOD)
    assert after_idle.status == "graded" and after_busy.status == "graded"
    assert killed.status == "error" and "worker died (exit code -9)" in killed.findings[0].message
    assert answered_s < 10  # not its 20 s limit


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_a_pool_whose_manager_thread_died_is_rebuilt_and_the_job_in_flight_answered():
    def die() -> None:
        raise SystemExit("the manager thread dies")

    with WorkerPool(Settings(time_limit_s=2.0, slow_draw_s=100.0), jobs=1) as pool:
        assert pool.grade(GOOD).status == "graded"
        looping = pool.submit(LOOPING)
        before = wait_until_busy(pool)
        # pebble alone would never answer it: its manager is gone, its pool in error.
        pool._pool._pool_manager.update_status = die  # type: ignore[union-attr]
        report = pool.result(LOOPING, looping)
        assert pool.status().ok and before not in pool.worker_pids()
        after = pool.grade(GOOD)
    # Given once more to the new pool, where it was stopped at its limit.
    assert report.status == "timeout" and after.status == "graded"


@pytest.mark.slow
def test_a_job_no_worker_answers_is_answered_at_its_deadline_and_the_pool_rebuilt():
    with WorkerPool(Settings(time_limit_s=1.0), jobs=1, kill_grace_s=0.2, margin_s=1.0) as pool:
        assert pool.grade(GOOD).status == "graded"
        (frozen,) = pool.worker_pids()
        os.kill(frozen, signal.SIGSTOP)  # alive, but it never takes the job: pebble waits for ever
        started = time.monotonic()
        stuck = pool.grade(GOOD)
        waited = time.monotonic() - started
        after = pool.grade(GOOD)
        assert frozen not in pool.worker_pids()
    assert stuck.status == "error" and 2.0 < waited < 8
    assert "No answer came from the grading worker within 2.2 s" in stuck.findings[0].message
    assert after.status == "graded"


@pytest.mark.slow
def test_workers_that_cannot_start_answer_at_once_saying_why_and_the_pool_recovers():
    settings = Settings(worker_memory_mb=60)  # every worker fails as it starts
    with WorkerPool(settings, jobs=2) as pool:
        started = time.monotonic()
        first = pool.grade(GOOD)
        first_s = time.monotonic() - started
        health = pool.status()
        started = time.monotonic()
        again = pool.grade(GOOD)
        again_s = time.monotonic() - started
        pool.settings = replace(settings, worker_memory_mb=4096)  # as if the cause were fixed
        deadline = time.monotonic() + 15
        while not pool.status().ok:
            assert time.monotonic() < deadline
            time.sleep(0.1)
        recovered = pool.grade(GOOD)
    assert first.status == again.status == "error" and first_s < 10 and again_s < 0.5
    message = first.findings[0].message
    assert message.startswith("No grading worker could start (") and "GRADER_WORKER_MEMORY_MB=60)" in message
    assert not health.ok and "no grading worker can start" in health.reason
    assert recovered.status == "graded"


def test_the_queue_takes_clients_in_turns_and_drops_a_cancelled_job():
    queue = _FairQueue()
    clients = {"a": "A", "b": "A", "c": "A", "d": "B", "e": None}
    items = {name: _Job(GOOD, Future(), client) for name, client in clients.items()}
    for item in items.values():
        queue.put(item)
    assert items["c"].future.cancel()  # its client left before a worker took it
    taken = []
    while (item := queue.take()) is not None:
        taken.append(next(name for name, it in items.items() if it is item))
    assert taken == ["a", "d", "e", "b"] and len(queue) == 0
    assert all(items[name].future.running() for name in taken) and items["c"].future.cancelled()
