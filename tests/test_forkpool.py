"""A batch's fork pool (`grader/grading/forkpool.py`): its workers are forked from `grader batch`
and grade as in-process; a worker past the time limit is killed and its job is a timeout, one
that dies is an error, never a grade, and the jobs after it are graded by a replacement. The
commands run in subprocesses, so that this process, which has GL contexts, never forks; here,
with moderngl imported, a pool's workers come from the fork server."""

from __future__ import annotations

import csv
import io
import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path

from test_oneshot import HANG, _busy_child

from conftest import ROOT, reference
from grader import Settings
from grader.grading.forkpool import ForkPool, _Worker
from grader.grading.job import GradeJob
from grader.submission.source import Source

BATCH = [sys.executable, "-m", "grader.cli", "batch"]


def _class(root: Path, shaders: dict[str, tuple[str, str]]) -> Path:
    for student, (name, text) in shaders.items():
        (root / "class" / student).mkdir(parents=True)
        (root / "class" / student / name).write_text(text)
    return root / "class"


def _rows(out: Path) -> dict[str, dict[str, str]]:
    return {r["student"]: r for r in csv.DictReader(io.StringIO(out.read_text()))}


def _workers(pid: int) -> list[int]:
    """The processes forked from `pid` that have started grading (spent some CPU)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and int(fields[11]) + int(fields[12]) > 0:
            found.append(int(stat.parent.name))
    return found


def _batch_and(tmp_path: Path, do: Callable[[int], None], time_limit: str) -> dict[str, dict[str, str]]:
    """`grader batch` of ana (a shader that never ends) then bob (a correct one), one worker,
    doing `do` to the worker while it grades ana's."""
    shaders = {"ana": ("ex1.vert", HANG), "bob": ("ex2.vert", reference(2))}
    folder, out = _class(tmp_path, shaders), tmp_path / "r.csv"
    command = [*BATCH, str(folder), "--out", str(out), "--jobs", "1", "--time-limit", time_limit]
    environment = {**os.environ, "GRADER_SLOW_DRAW_S": "100"}
    with subprocess.Popen(command, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=environment) as process:
        deadline = time.monotonic() + 30
        while not (workers := _workers(process.pid)) and time.monotonic() < deadline:
            time.sleep(0.02)
        (worker,) = workers
        assert _busy_child(process.pid) == worker
        do(worker)
        _, err = process.communicate(timeout=120)
    assert process.returncode == 0, err
    return _rows(out)


def test_a_worker_that_never_answers_is_killed_at_the_limit_and_a_replacement_grades_the_rest(tmp_path):
    # Stopped, it can check no deadline of its own: only the pool's kill ends it.
    rows = _batch_and(tmp_path, lambda worker: os.kill(worker, signal.SIGSTOP), "2")
    assert rows["ana"]["status"] == "timeout" and "time limit (2 s)" in rows["ana"]["message"]
    assert (rows["bob"]["status"], rows["bob"]["ex2"]) == ("graded", "10")


def test_a_worker_that_dies_is_an_error_and_a_replacement_grades_the_rest(tmp_path):
    rows = _batch_and(tmp_path, lambda worker: os.kill(worker, signal.SIGKILL), "30")  # a driver's crash
    assert rows["ana"]["status"] == "error" and "worker died (exit code -9)" in rows["ana"]["message"]
    assert (rows["bob"]["status"], rows["bob"]["ex2"]) == ("graded", "10")


def test_a_pool_made_where_gl_is_imported_grades_with_workers_of_the_fork_server(grader):
    job = GradeJob(Source(reference(3), "ex3.vert"), (3,), None)
    with ForkPool(Settings(), workers=2) as pool:
        assert {type(w.process).__name__ for w in pool._workers} == {"ForkServerProcess"}
        futures = [pool.submit(job) for _ in range(3)]
        reports = [pool.result(job, f) for f in futures]
    here = grader.grade(job.source, [3])
    assert all(r.to_dict(timing=False) == here.to_dict(timing=False) for r in reports)


def _waiting(*exercises: tuple[int, ...]) -> ForkPool:
    """A pool with no workers and these jobs waiting, in this order: enough for its choice."""
    pool = ForkPool.__new__(ForkPool)
    jobs = [GradeJob(Source(reference(2), f"{i}.vert"), e) for i, e in enumerate(exercises)]
    pool._queue = deque((job, Future()) for job in jobs)
    return pool


def test_a_worker_is_given_the_first_job_on_exercises_it_has_graded_else_the_first():
    pool = _waiting((1,), (), (3,), (2,), (2, 3))
    has_graded_2_and_3 = _Worker(process=None, connection=None, exercises={2, 3})
    assert pool._next_for(has_graded_2_and_3)[0].exercises == (3,)
    assert pool._next_for(has_graded_2_and_3)[0].exercises == (2,)
    assert pool._next_for(_Worker(process=None, connection=None))[0].exercises == (1,)
    assert [job.exercises for job, _ in pool._queue] == [(), (2, 3)]


def test_a_pool_forked_from_the_command_freezes_what_the_command_made_before_it_forks():
    # In a fresh process: this one has GL, so its pools come from the fork server.
    script = (
        "import gc; from grader import Settings; from grader.grading.forkpool import ForkPool\n"
        "before = gc.get_freeze_count()\n"
        "with ForkPool(Settings(), workers=1) as pool:\n"
        "    print(before, gc.get_freeze_count(), type(pool._workers[0].process).__name__)\n"
    )
    found = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT)
    assert found.returncode == 0, found.stderr
    before, after, kind = found.stdout.split()
    assert (int(before), kind) == (0, "ForkProcess") and int(after) > 0
