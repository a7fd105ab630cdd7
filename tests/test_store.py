"""The job store and its runner without a server, each test on a SQLite file and on the session's
PostgreSQL server: what was stored survives a new store on the same database, the runner resumes
at the first student without a result, replicas sharing a database grade a class together and
take over a dead one's students, and databases of every earlier version are migrated."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from concurrent.futures import Future
from datetime import UTC, datetime
from typing import Any

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import JSON, Column, DateTime, ForeignKey, Integer, MetaData, String, Table, Text, text

from grader import Settings
from grader.batch import StudentWork, plan_student
from grader.errors import InvalidSetting
from grader.grading.job import GradeJob
from grader.jobs import migrations
from grader.jobs.store import DONE, RUNNING, BatchRunner, JobStatus, JobStore, _metadata
from grader.report.classes import StudentResult
from grader.report.records import CompileResult, ExerciseResult, Report

EXERCISES = [1, 2, 3, 4, 5, 6]
SHADER = b"#version 330 core\nvoid main() {}\n"
HEAD = ScriptDirectory(str(migrations.SCRIPTS)).get_current_head()


@pytest.fixture(params=["sqlite", "postgresql"])
def url(request: pytest.FixtureRequest, tmp_path) -> str:
    """The test's database: a SQLite file, or a new database on the session's PostgreSQL."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'jobs.db'}"
    return str(request.getfixturevalue("postgres_url"))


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


def wait_done(store: JobStore, job_ids: list[str], timeout: float = 20) -> list[JobStatus]:
    deadline = time.monotonic() + timeout
    while True:
        statuses = [store.status(j) for j in job_ids]
        if all(s is not None and s.state == DONE for s in statuses):
            return [s for s in statuses if s is not None]
        assert time.monotonic() < deadline, statuses
        time.sleep(0.02)


def run_until_done(store: JobStore, job_id: str, pool: InstantPool, in_flight: int) -> JobStatus:
    runner = BatchRunner(store, pool, EXERCISES, in_flight=in_flight)
    runner.start()
    (status,) = wait_done(store, [job_id])
    runner.stop()
    return status


def test_a_new_store_on_the_same_database_resumes_where_the_last_stopped(url):
    students = [plan_student(name, {"ex1.vert": SHADER}, EXERCISES, 1024) for name in ("ana", "bob", "cid")]
    store = JobStore(url)
    job_id = store.create(students, EXERCISES, seed=5)
    assert store.next_job() == job_id
    assert [(p, w.student) for p, w in store.claim(job_id, "earlier", 1)] == [(0, "ana")]
    earlier = StudentResult("ana", {1: 10.0}, 10.0, 10.0, "graded", "")
    assert store.save(job_id, 0, "earlier", earlier)
    store.close()

    store = JobStore(url)
    status = store.status(job_id)
    assert status is not None and (status.state, status.total, status.done, status.seed) == (RUNNING, 3, 1, 5)
    pool = InstantPool()
    status = run_until_done(store, job_id, pool, in_flight=1)
    # bob's and cid's shaders are byte-identical: graded once, both get the report
    assert [j.source.name for j in pool.jobs] == ["ex1.vert"] and pool.jobs[0].seed == 5
    results = store.results(job_id)
    assert [r.student for r in results] == ["ana", "bob", "cid"]
    assert results[0] == earlier and results[1].scores[1] == results[2].scores[1] == 7.0
    assert status.finished_at is not None and store.next_job() is None
    assert store.status("nope") is None
    store.close()


def test_claims_are_leased_renewed_released_and_only_their_owner_stores(url):
    store = JobStore(url)
    job_id = store.create(class_of("s", 4), EXERCISES, seed=1)
    assert [p for p, _ in store.claim(job_id, "a", 3, lease_s=0.3)] == [0, 1, 2]
    assert [p for p, _ in store.claim(job_id, "b", 3, lease_s=60)] == [3]  # a's are a's
    store.renew("a", lease_s=60)
    time.sleep(0.4)  # past the first lease: the renewal holds
    assert store.claim(job_id, "b", 3) == [] and store.next_job() is None
    result = StudentResult("s0", {1: 1.0}, 1.0, 10.0, "graded", "")
    assert not store.save(job_id, 0, "b", result) and store.save(job_id, 0, "a", result)
    assert not store.save(job_id, 0, "a", result)  # stored once
    store.release("a")
    assert [p for p, _ in store.claim(job_id, "b", 3)] == [1, 2]  # at once; 0 is stored
    store.close()


def test_a_lease_that_ran_out_goes_to_another_replica_and_the_first_cannot_store(url):
    store = JobStore(url)
    job_id = store.create(class_of("s", 1), EXERCISES, seed=1)
    assert store.claim(job_id, "away", 1, lease_s=0.2)
    time.sleep(0.3)
    assert store.next_job() == job_id
    assert [p for p, _ in store.claim(job_id, "other", 1)] == [0]
    late = StudentResult("s0", {1: 1.0}, 1.0, 10.0, "graded", "")
    assert not store.save(job_id, 0, "away", late)
    assert store.save(job_id, 0, "other", StudentResult("s0", {1: 2.0}, 2.0, 10.0, "graded", ""))
    store.finish()
    status = store.status(job_id)
    assert status is not None and status.state == DONE and store.results(job_id)[0].total == 2.0
    store.close()


class SlowPool(InstantPool):
    """Answers each job after a moment, counting how many are outstanding at most."""

    def __init__(self, gate: threading.Event | None = None) -> None:
        super().__init__()
        self.outstanding = 0
        self.seen: list[tuple[str, int]] = []  # (source, gradings outstanding once it is in)
        self.gate = gate or threading.Event()
        if gate is None:
            self.gate.set()
        self._lock = threading.Lock()

    def submit(self, job: GradeJob) -> Future[Any]:
        answered = super().submit(job)
        future: Future[Any] = Future()
        with self._lock:
            self.outstanding += 1
            self.seen.append((job.source.text, self.outstanding))

        def answer() -> None:
            self.gate.wait(20)
            time.sleep(0.02)
            with self._lock:
                self.outstanding -= 1
            if future.set_running_or_notify_cancel():  # not cancelled by a stopping runner
                future.set_result(answered.result())

        threading.Thread(target=answer).start()
        return future


def test_the_runner_keeps_at_most_its_share_of_gradings_in_the_pool(url):
    def files(name: str, count: int) -> dict[str, bytes]:
        return {f"ex{n}.vert": SHADER + f"// {name} {n}\n".encode() for n in range(1, count + 1)}

    students = [plan_student(f"s{i}", files(f"s{i}", 2), EXERCISES, 1024) for i in range(6)]
    students.append(plan_student("six", files("six", 6), EXERCISES, 1024))
    store = JobStore(url)
    job_id = store.create(students, EXERCISES, seed=1)
    pool = SlowPool()
    run_until_done(store, job_id, pool, in_flight=3)
    assert len(pool.jobs) == 6 * 2 + 6 and len(store.results(job_id)) == 7
    # Three at most, or one student's six files on their own.
    assert all(count <= 3 for text, count in pool.seen if "six" not in text)
    six = [count for text, count in pool.seen if "six" in text]
    assert len(six) == 6 and six[0] == 1  # let in when nothing else was running
    store.close()


def class_of(tag: str, count: int) -> list[StudentWork]:
    return [
        plan_student(f"{tag}{i}", {"ex1.vert": SHADER + f"// {tag} {i}\n".encode()}, EXERCISES, 1024)
        for i in range(count)
    ]


def test_two_replicas_on_one_database_grade_the_jobs_together_each_student_once(url):
    stores = [JobStore(url), JobStore(url)]  # two replicas: an engine each
    jobs = [stores[0].create(class_of(tag, 8), EXERCISES, seed=1) for tag in "abc"]
    pools = [SlowPool(), SlowPool()]
    runners = [
        BatchRunner(store, pool, EXERCISES, in_flight=2, owner=name)
        for store, pool, name in zip(stores, pools, ("replica-a", "replica-b"), strict=True)
    ]
    for runner in runners:
        runner.start()
    wait_done(stores[0], jobs)
    for runner in runners:
        runner.stop()
    graded = [job.source.text for pool in pools for job in pool.jobs]
    assert len(graded) == len(set(graded)) == 24  # no student graded twice
    assert all(pool.jobs for pool in pools)  # both took part
    assert all(len(stores[1].results(j)) == 8 for j in jobs)
    for store in stores:
        store.close()


def test_a_dead_replicas_students_are_taken_over_when_their_lease_runs_out(url):
    store = JobStore(url)
    job_id = store.create(class_of("s", 3), EXERCISES, seed=1)
    assert len(store.claim(job_id, "dead", 2, lease_s=0.6)) == 2  # a replica that died holding them
    pool = InstantPool()
    runner = BatchRunner(store, pool, EXERCISES, in_flight=2, owner="other", lease_s=0.6)
    started = time.monotonic()
    runner.start()
    time.sleep(0.3)
    assert [j.source.text.split("// ")[1] for j in pool.jobs] == ["s 2\n"]  # the dead one's wait
    wait_done(store, [job_id])
    runner.stop()
    assert len(pool.jobs) == 3 and time.monotonic() - started >= 0.6
    assert store.claim(job_id, "anyone", 3) == []  # done: nobody claims it again
    store.close()


def test_a_replica_restarted_under_its_name_takes_its_students_back_at_once(url):
    store = JobStore(url)
    job_id = store.create(class_of("s", 2), EXERCISES, seed=1)
    assert len(store.claim(job_id, "me", 2, lease_s=600)) == 2  # then killed
    runner = BatchRunner(store, InstantPool(), EXERCISES, in_flight=2, owner="me")
    runner.start()
    wait_done(store, [job_id], timeout=5)  # well within the lease
    runner.stop()
    store.close()


def test_a_stopped_runner_gives_its_claims_back(url):
    store = JobStore(url)
    job_id = store.create(class_of("s", 3), EXERCISES, seed=1)
    pool = SlowPool(gate=threading.Event())  # its gradings never end
    runner = BatchRunner(store, pool, EXERCISES, in_flight=2, owner="stopping")
    runner.start()
    deadline = time.monotonic() + 10
    while len(pool.jobs) < 2:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    assert [p for p, _ in store.claim(job_id, "other", 3)] == [2]  # two in the pool, one left
    runner.stop()
    assert [p for p, _ in store.claim(job_id, "other", 3)] == [0, 1]
    pool.gate.set()
    store.close()


OPEN_WHEN_TOLD = """
import sys, time
from grader.jobs.store import JobStore
print("ready", flush=True)
sys.stdin.readline()
started = time.perf_counter()
JobStore(sys.argv[1]).close()
print(time.perf_counter() - started)
"""


def test_replicas_opening_a_store_at_the_same_moment_all_come_up(url):
    """Each migrates or waits for the one that does: none fails on a table another made."""
    processes = [
        subprocess.Popen(
            [sys.executable, "-c", OPEN_WHEN_TOLD, url],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(4)
    ]
    for process in processes:  # every one has imported the store
        assert process.stdout is not None and process.stdout.readline() == "ready\n"
    for process in processes:  # then all are let go at once
        assert process.stdin is not None
        process.stdin.write("go\n")
        process.stdin.flush()
    outcomes = [process.communicate(timeout=60) for process in processes]
    assert all(p.returncode == 0 for p in processes), [err for _, err in outcomes]
    store = JobStore(url)
    with store.engine.connect() as db:
        assert db.execute(text("SELECT version_num FROM alembic_version")).scalars().all() == [HEAD]
    store.close()


def schema_differences(store: JobStore) -> list[Any]:
    with store.engine.connect() as db:
        return list(compare_metadata(MigrationContext.configure(db), _metadata))


def test_the_migrations_make_the_tables_the_store_describes(url):
    store = JobStore(url)
    assert schema_differences(store) == []
    store.close()


def old_tables(claims: bool) -> MetaData:
    """The tables as the store's `create_all` made them before the migrations."""
    old = MetaData()
    claim_columns = [Column("owner", String(128)), Column("lease_until", DateTime(timezone=True))]
    Table(
        "batch_jobs",
        old,
        Column("id", String(32), primary_key=True),
        Column("state", String(16), nullable=False),
        Column("total", Integer, nullable=False),
        Column("seed", Integer, nullable=True),
        Column("exercises", JSON, nullable=False),
        Column("error", Text, nullable=False, default=""),
        Column("created_at", DateTime(timezone=True), nullable=False),
        Column("finished_at", DateTime(timezone=True), nullable=True),
        *(claim_columns if claims else []),
    )
    Table(
        "batch_students",
        old,
        Column("job_id", String(32), ForeignKey("batch_jobs.id"), primary_key=True),
        Column("position", Integer, primary_key=True),
        Column("student", Text, nullable=False),
        Column("work", JSON, nullable=False),
        Column("result", JSON, nullable=True),
    )
    return old


@pytest.mark.parametrize("made", ["before claims", "claims by ALTER TABLE", "with claims"])
def test_a_database_of_an_earlier_version_is_migrated_with_its_jobs(url, made):
    from sqlalchemy import create_engine

    engine = create_engine(url)
    old_tables(claims=made == "with claims").create_all(engine)
    old = old_tables(claims=made != "before claims")  # the tables as they are once ALTERed
    with engine.begin() as db:
        if made == "claims by ALTER TABLE":  # as the last version before the migrations did
            kind = DateTime(timezone=True).compile(dialect=engine.dialect)
            db.execute(text("ALTER TABLE batch_jobs ADD COLUMN owner VARCHAR(128)"))
            db.execute(text(f"ALTER TABLE batch_jobs ADD COLUMN lease_until {kind}"))
        claim = {} if made == "before claims" else {"owner": "old", "lease_until": datetime.now(UTC)}
        job = {"id": "j" * 32, "state": RUNNING, "total": 2, "seed": 3, "exercises": EXERCISES, "error": ""}
        db.execute(old.tables["batch_jobs"].insert().values(**job, **claim, created_at=datetime.now(UTC)))
        stored = StudentResult("ana", {1: 4.0}, 4.0, 10.0, "graded", "")
        for position, student in enumerate(("ana", "bob")):
            work = plan_student(student, {"ex1.vert": SHADER}, EXERCISES, 1024).to_dict()
            values = {"job_id": job["id"], "position": position, "student": student, "work": work}
            db.execute(old.tables["batch_students"].insert().values(**values))
        db.execute(
            old.tables["batch_students"].update().where(text("position = 0")).values(result=stored.to_dict())
        )
    engine.dispose()

    store = JobStore(url)
    assert schema_differences(store) == []
    with store.engine.connect() as db:
        assert db.execute(text("SELECT version_num FROM alembic_version")).scalar() == HEAD
    status = store.status(job["id"])
    assert status is not None and (status.state, status.total, status.done, status.seed) == (RUNNING, 2, 1, 3)
    # The old replica's claim on the whole job is gone: its students are anyone's.
    assert store.next_job() == job["id"]
    run_until_done(store, job["id"], InstantPool(), in_flight=1)
    assert [r.student for r in store.results(job["id"])] == ["ana", "bob"]
    assert store.results(job["id"])[0] == stored
    store.close()


def test_a_database_whose_driver_is_missing_is_a_setting_that_says_what_to_install():
    with pytest.raises(
        InvalidSetting, match=r"GRADER_DB_URL needs the database driver psycopg2.*\[postgres\]"
    ):
        JobStore("postgresql+psycopg2://grader@127.0.0.1/grader")  # psycopg2: not the one installed
