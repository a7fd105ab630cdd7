"""Two replicas of the service on one PostgreSQL database, as a deployment starts them: at the
same moment, on a database that has no tables yet. A class posted to one is graded by both; the
one it was posted to is killed (SIGKILL) mid-batch and the other finishes the class. Every
student is stored once, no student is graded by two replicas at once, and the dead replica's
students are taken over only once their leases have run out.

Each replica is the service's app under uvicorn in a process of its own (run from this file, at
the end), with a fake pool: a grading takes a moment, scores the replica's number, and logs when
it began and ended (real grading of a class is tests/test_service_server.py's)."""

from __future__ import annotations

import functools
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import psycopg
import pytest
from sqlalchemy.engine import make_url

from conftest import class_zip, free_loopback_port
from grader import Settings
from grader.grading.job import GradeJob
from grader.report.records import CompileResult, ExerciseResult, Report

pytestmark = pytest.mark.slow

TOKEN = "teacher-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
NAMES = ("replica-a", "replica-b")
WORKERS = 2  # per replica: its runner has as many students in hand
GRADING_S = 0.1
LEASE_S = 2.0  # the service's is 60 s
STUDENTS = 60
SHADER = b"#version 330 core\nvoid main() {}\n"


class LoggedPool:
    """Grades each job in GRADING_S, scoring it `score`, and appends to the shared log a line
    when the grading begins and one when it ends (one write each: lines never mix)."""

    def __init__(self, name: str, score: float, log: Path) -> None:
        self.settings = Settings()
        self.name = name
        self.score = score
        self._log = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
        self._threads = ThreadPoolExecutor(WORKERS)

    def submit(self, job: GradeJob) -> Future[Any]:
        return self._threads.submit(self._grade, job)

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        return future.result()

    def _grade(self, job: GradeJob) -> Report:
        student = re.findall(r"// (s\d+)", job.source.text)[0]
        os.write(self._log, f"begin {self.name} {student} {time.time()}\n".encode())
        time.sleep(GRADING_S)
        os.write(self._log, f"end {self.name} {student} {time.time()}\n".encode())
        exercises = [ExerciseResult(n, "t", self.score, 10.0, []) for n in job.exercises]
        return Report(self.score, 10.0, "graded", CompileResult(ok=True), exercises)


def replica(url: str, port: str, name: str, log: str) -> None:
    """One replica: the service's app with a LoggedPool, started once told on stdin."""
    import uvicorn

    import grader.service.state
    from grader.jobs.store import BatchRunner
    from grader.service import ServiceSettings, create_app

    # The lease made short, so that a takeover takes seconds.
    grader.service.state.BatchRunner = functools.partial(BatchRunner, lease_s=LEASE_S)  # type: ignore[misc]
    settings = ServiceSettings(
        token=TOKEN, db_url=url, replica=name, workers=WORKERS, data_dir=Path(log).parent
    )
    app = create_app(settings, pool=LoggedPool(name, float(NAMES.index(name) + 1), Path(log)))
    print("ready", flush=True)
    sys.stdin.readline()
    uvicorn.run(app, host="127.0.0.1", port=int(port), log_level="warning")


def wait_up(process: subprocess.Popen[str], url: str, errors: Path) -> None:
    deadline = time.monotonic() + 60
    while True:
        assert process.poll() is None, errors.read_text()
        try:
            if httpx.get(f"{url}/health", timeout=1).status_code == 200:
                return
        except httpx.TransportError:
            pass
        assert time.monotonic() < deadline, errors.read_text()
        time.sleep(0.05)


def progress(url: str, job_id: str) -> dict[str, Any]:
    return dict(httpx.get(f"{url}/batch/{job_id}", headers=AUTH, timeout=10).json())


def held_by(database: str, owner: str) -> dict[str, float]:
    """The students that `owner` holds and has not stored, with the moment each lease ends."""
    parts = make_url(database)
    with psycopg.connect(host=parts.host, port=parts.port, user=parts.username, dbname=parts.database) as db:
        rows = db.execute(
            "SELECT student, lease_until FROM batch_students WHERE owner = %s AND result IS NULL", (owner,)
        ).fetchall()
    return {student: until.timestamp() for student, until in rows}


def gradings(log: Path, killed_at: float) -> dict[str, list[tuple[str, float, float]]]:
    """Each student's gradings: (replica, began, ended), a grading cut off by the kill ending then."""
    began: dict[tuple[str, str], float] = {}
    found: dict[str, list[tuple[str, float, float]]] = defaultdict(list)
    for line in log.read_text().splitlines():
        event, name, student, moment = line.split()
        if event == "begin":
            began[name, student] = float(moment)
        else:
            found[student].append((name, began.pop((name, student)), float(moment)))
    for (name, student), moment in began.items():
        found[student].append((name, moment, killed_at))
    return found


def test_two_replicas_started_together_grade_a_class_and_one_finishes_when_the_other_is_killed(
    postgres_url, tmp_path
):
    log = tmp_path / "gradings.log"
    urls = [f"http://127.0.0.1:{free_loopback_port()}" for _ in NAMES]
    errors = [tmp_path / f"{name}.err" for name in NAMES]
    processes = []
    for name, url, error in zip(NAMES, urls, errors, strict=True):
        with error.open("w") as stream:  # each child keeps its own copy of the descriptor
            command = [sys.executable, __file__, postgres_url, url.rsplit(":", 1)[1], name, str(log)]
            processes.append(
                subprocess.Popen(
                    command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stream, text=True
                )
            )
    try:
        for process, error in zip(processes, errors, strict=True):
            assert process.stdout is not None and process.stdout.readline() == "ready\n", error.read_text()
        for process in processes:  # both let go at once: both migrate the empty database
            assert process.stdin is not None
            process.stdin.write("go\n")
            process.stdin.flush()
        ups = zip(processes, urls, errors, strict=True)
        waits = [threading.Thread(target=wait_up, args=up) for up in ups]
        for wait in waits:
            wait.start()
        for wait in waits:
            wait.join()
        for process, error in zip(processes, errors, strict=True):
            assert process.poll() is None, error.read_text()

        students = {f"s{i:02d}": {"ex1.vert": SHADER + f"// s{i:02d}\n".encode()} for i in range(STUDENTS)}
        answer = httpx.post(f"{urls[0]}/batch", files={"zip": ("c.zip", class_zip(students))}, headers=AUTH)
        assert answer.status_code == 202, answer.text
        job_id = answer.json()["id"]
        deadline = time.monotonic() + 30
        while not all(f"end {name} " in log.read_text() for name in NAMES):  # both at work
            assert time.monotonic() < deadline
            time.sleep(0.02)
        processes[0].send_signal(signal.SIGKILL)  # mid-batch: no shutdown of any kind
        processes[0].wait(10)
        killed_at = time.time()
        held = held_by(postgres_url, NAMES[0])
        while (body := progress(urls[1], job_id))["state"] != "done":
            assert time.monotonic() < deadline, body
            time.sleep(0.05)
    finally:
        for process in processes:
            process.terminate()  # B's stop gives its claims back; A is gone already
            process.communicate(timeout=30)

    stored_by = {r["student"]: NAMES[int(r["scores"]["1"]) - 1] for r in body["results"]}
    assert sorted(stored_by) == sorted(students) and body["graded"] == STUDENTS  # each stored once
    assert set(stored_by.values()) == set(NAMES)  # both graded the class
    found = gradings(log, killed_at)
    for student, replica_name in stored_by.items():
        done = found[student]
        # Never two replicas on one student at once.
        ordered = sorted(done, key=lambda g: g[1])
        assert all(a[2] <= b[1] for a, b in zip(ordered, ordered[1:], strict=False)), (student, done)
        # Graded once by the replica that stored it, and by no other but for what the dead one
        # had in hand when it was killed.
        assert sum(g[0] == replica_name for g in done) == 1, (student, done)
        again = [g for g in done if g[0] != replica_name]
        assert not again or (replica_name == NAMES[1] and student in held), (student, done)
    taken_over = {s: min(g[1] for g in found[s] if g[0] == NAMES[1]) for s in held}
    assert held and len(held) <= WORKERS and all(stored_by[s] == NAMES[1] for s in held)
    assert all(taken_over[s] >= until for s, until in held.items())  # not before the lease ran out


if __name__ == "__main__":
    replica(*sys.argv[1:])
