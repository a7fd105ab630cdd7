"""The job store and its runner without a server: what was stored survives a new store on the
same database, and the runner resumes at the first student without a result."""

from __future__ import annotations

import threading
import time
from concurrent.futures import Future
from typing import Any

from grader import Settings
from grader.batch import plan_student
from grader.grading.job import GradeJob
from grader.jobs.store import DONE, QUEUED, BatchRunner, JobStatus, JobStore
from grader.report.classes import StudentResult
from grader.report.records import CompileResult, ExerciseResult, Report

EXERCISES = [1, 2, 3, 4, 5, 6]
SHADER = b"#version 330 core\nvoid main() {}\n"


class InstantPool:
    def __init__(self) -> None:
        self.settings = Settings()
        self.jobs: list[GradeJob] = []

    def submit(self, job: GradeJob) -> Future[Any]:
        self.jobs.append(job)
        future: Future[Any] = Future()
        future.set_result(
            Report(
                score=7.0,
                max_score=10.0,
                status="graded",
                compile=CompileResult(ok=True),
                exercises=[ExerciseResult(n, "t", 7.0, 10.0, []) for n in job.exercises],
            )
        )
        return future

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        return future.result()


def run_until_done(store: JobStore, job_id: str, pool: InstantPool, in_flight: int) -> JobStatus:
    runner = BatchRunner(store, pool, EXERCISES, in_flight=in_flight)
    runner.start()
    deadline = time.monotonic() + 20
    while (status := store.status(job_id)) is not None and status.state != DONE:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    runner.stop()
    assert status is not None
    return status


def test_a_new_store_on_the_same_database_resumes_where_the_last_stopped(tmp_path):
    url = f"sqlite:///{tmp_path / 'jobs.db'}"
    students = [plan_student(name, {"ex1.vert": SHADER}, EXERCISES, 1024) for name in ("ana", "bob", "cid")]
    store = JobStore(url)
    job_id = store.create(students, EXERCISES, seed=5)
    earlier = StudentResult("ana", {1: 10.0}, 10.0, 10.0, "graded", "")
    store.save(job_id, 0, earlier)
    store.close()

    store = JobStore(url)
    status = store.status(job_id)
    assert status is not None and (status.state, status.total, status.done, status.seed) == (QUEUED, 3, 1, 5)
    assert store.unfinished() == [job_id]
    assert [(p, w.student) for p, w in store.pending(job_id)] == [(1, "bob"), (2, "cid")]
    pool = InstantPool()
    status = run_until_done(store, job_id, pool, in_flight=1)
    # bob's and cid's shaders are byte-identical: graded once, both get the report
    assert [j.source.name for j in pool.jobs] == ["ex1.vert"] and pool.jobs[0].seed == 5
    results = store.results(job_id)
    assert [r.student for r in results] == ["ana", "bob", "cid"]
    assert results[0] == earlier and results[1].scores[1] == results[2].scores[1] == 7.0
    assert status is not None and status.finished_at is not None and store.unfinished() == []
    assert store.status("nope") is None
    store.close()


class SlowPool(InstantPool):
    """Answers each job after a moment, counting how many are outstanding at most."""

    def __init__(self) -> None:
        super().__init__()
        self.outstanding = 0
        self.seen: list[tuple[str, int]] = []  # (source, gradings outstanding once it is in)
        self._lock = threading.Lock()

    def submit(self, job: GradeJob) -> Future[Any]:
        answered = super().submit(job)
        future: Future[Any] = Future()
        with self._lock:
            self.outstanding += 1
            self.seen.append((job.source.text, self.outstanding))

        def answer() -> None:
            time.sleep(0.02)
            with self._lock:
                self.outstanding -= 1
            future.set_result(answered.result())

        threading.Thread(target=answer).start()
        return future


def test_the_runner_keeps_at_most_its_share_of_gradings_in_the_pool(tmp_path):
    def files(name: str, count: int) -> dict[str, bytes]:
        return {f"ex{n}.vert": SHADER + f"// {name} {n}\n".encode() for n in range(1, count + 1)}

    students = [plan_student(f"s{i}", files(f"s{i}", 2), EXERCISES, 1024) for i in range(6)]
    students.append(plan_student("six", files("six", 6), EXERCISES, 1024))
    store = JobStore(f"sqlite:///{tmp_path / 'jobs.db'}")
    job_id = store.create(students, EXERCISES, seed=1)
    pool = SlowPool()
    run_until_done(store, job_id, pool, in_flight=3)
    assert len(pool.jobs) == 6 * 2 + 6 and len(store.results(job_id)) == 7
    # Three at most, or one student's six files on their own.
    assert all(count <= 3 for text, count in pool.seen if "six" not in text)
    six = [count for text, count in pool.seen if "six" in text]
    assert len(six) == 6 and six[0] == 1  # let in when nothing else was running
    store.close()


def class_of(tag: str, count: int) -> list:
    return [
        plan_student(f"{tag}{i}", {"ex1.vert": SHADER + f"// {tag} {i}\n".encode()}, EXERCISES, 1024)
        for i in range(count)
    ]


def test_two_replicas_on_one_database_grade_each_job_once(tmp_path):
    url = f"sqlite:///{tmp_path / 'jobs.db'}"
    stores = [JobStore(url), JobStore(url)]  # two replicas: an engine each
    jobs = [stores[0].create(class_of(tag, 5), EXERCISES, seed=1) for tag in "abc"]
    pools = [SlowPool(), SlowPool()]
    runners = [
        BatchRunner(store, pool, EXERCISES, in_flight=2, owner=name)
        for store, pool, name in zip(stores, pools, ("replica-a", "replica-b"), strict=True)
    ]
    for runner in runners:
        runner.start()
    deadline = time.monotonic() + 20
    while any(stores[0].status(j).state != DONE for j in jobs):  # type: ignore[union-attr]
        assert time.monotonic() < deadline
        time.sleep(0.02)
    for runner in runners:
        runner.stop()
    graded = [job.source.text for pool in pools for job in pool.jobs]
    assert len(graded) == len(set(graded)) == 15  # no student graded twice
    assert all(len(stores[1].results(j)) == 5 for j in jobs)
    for store in stores:
        store.close()


def test_a_dead_replicas_job_is_taken_over_when_its_lease_runs_out(tmp_path):
    store = JobStore(f"sqlite:///{tmp_path / 'jobs.db'}")
    job_id = store.create(class_of("s", 3), EXERCISES, seed=1)
    assert store.claim(job_id, "dead", lease_s=0.6)  # a replica that died holding the job
    assert not store.claim(job_id, "other", lease_s=0.6)
    pool = InstantPool()
    runner = BatchRunner(store, pool, EXERCISES, in_flight=2, owner="other", lease_s=0.6)
    started = time.monotonic()
    runner.start()
    time.sleep(0.3)
    assert pool.jobs == []  # the lease still runs
    deadline = started + 20
    while (status := store.status(job_id)) is not None and status.state != DONE:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    runner.stop()
    assert len(pool.jobs) == 3 and time.monotonic() - started >= 0.6
    assert store.claim(job_id, "anyone") is False  # done: nobody claims it again
    store.close()


def test_a_database_of_an_earlier_version_gets_the_claim_columns(tmp_path):
    import sqlite3

    path = tmp_path / "old.db"
    with sqlite3.connect(path) as db:
        db.execute(
            "CREATE TABLE batch_jobs (id VARCHAR(32) PRIMARY KEY, state VARCHAR(16) NOT NULL, "
            "total INTEGER NOT NULL, seed INTEGER, exercises JSON NOT NULL, error TEXT NOT NULL, "
            "created_at DATETIME NOT NULL, finished_at DATETIME)"
        )
    store = JobStore(f"sqlite:///{path}")
    job_id = store.create(class_of("s", 1), EXERCISES, seed=1)
    assert store.claim(job_id, "me") and store.status(job_id) is not None
    store.close()
