"""Batch jobs that survive restarts: the store (SQLAlchemy Core: SQLite by default, PostgreSQL
for several replicas; the schema by the migrations in `grader.jobs.migrations`) and the thread
that works through the unfinished jobs, grading in the worker pool.

A job holds its students' checked work, not the upload, and each student's row is stored as soon
as it is graded: a service stopped or killed mid-job resumes at the first student without a row.

Several replicas may share one database and grade one job together: a runner grades a student
only while it holds the student's claim, a lease it renews as it goes, taken a few students at a
time (on PostgreSQL by `SELECT ... FOR UPDATE SKIP LOCKED`, so that replicas claiming at once
take different students without waiting for each other). A replica that dies leaves its leases
to run out, and another takes its students over; one that stops gives its claims back at once,
and one restarted under the same name (GRADER_REPLICA, by default the host's name) takes its own
back when it starts.
"""

from __future__ import annotations

import logging
import socket
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from contextlib import suppress
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import (
    JSON,
    Column,
    ColumnElement,
    DateTime,
    Engine,
    ForeignKey,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    and_,
    create_engine,
    event,
    exists,
    func,
    insert,
    or_,
    select,
    update,
)
from sqlalchemy.exc import SQLAlchemyError

from grader.batch import StudentWork, prepare_work
from grader.errors import InvalidSetting
from grader.grading.pool import Runner
from grader.jobs import migrations
from grader.report.classes import StudentResult, student_result
from grader.report.records import SubmissionReport
from grader.submit import ClassGrading, exercise_table

logger = logging.getLogger(__name__)

QUEUED = "queued"
RUNNING = "running"
DONE = "done"
FAILED = "failed"

# The tables as the latest migration leaves them (tests/test_store.py compares the two).
_metadata = MetaData()
_jobs = Table(
    "batch_jobs",
    _metadata,
    Column("id", String(32), primary_key=True),
    Column("state", String(16), nullable=False),
    Column("total", Integer, nullable=False),
    Column("seed", Integer, nullable=True),
    Column("exercises", JSON, nullable=False),
    Column("error", Text, nullable=False),
    Column("created_at", DateTime(timezone=True), nullable=False),
    Column("finished_at", DateTime(timezone=True), nullable=True),
)
_students = Table(
    "batch_students",
    _metadata,
    Column("job_id", String(32), ForeignKey("batch_jobs.id"), primary_key=True),
    Column("position", Integer, primary_key=True),
    Column("student", Text, nullable=False),
    Column("work", JSON, nullable=False),
    Column("result", JSON, nullable=True),
    Column("owner", String(128), nullable=True),
    Column("lease_until", DateTime(timezone=True), nullable=True),
)
# A replica's claim on a student lasts this long unless renewed.
LEASE_S = 60.0


@dataclass(frozen=True)
class JobStatus:
    id: str
    state: str
    total: int
    done: int
    seed: int | None
    exercises: list[int]
    error: str
    created_at: datetime
    finished_at: datetime | None


def _utc(moment: datetime | None) -> datetime | None:
    # SQLite gives back naive datetimes; every moment stored here is UTC.
    if moment is not None and moment.tzinfo is None:
        return moment.replace(tzinfo=UTC)
    return moment


def _claimable(now: datetime) -> ColumnElement[bool]:
    """A student nobody grades: no result, and no claim or one whose lease ran out."""
    return and_(_students.c.result.is_(None), or_(_students.c.owner.is_(None), _students.c.lease_until < now))


class JobStore:
    """Batch jobs and their results in a database given by URL (sqlite:///path by default, or
    postgresql+psycopg://...), its schema migrated when the store opens."""

    def __init__(self, url: str) -> None:
        try:
            # A replica outlives restarts of the database: a pooled connection is checked before use.
            self.engine: Engine = create_engine(url, pool_pre_ping=True)
        except ModuleNotFoundError as exc:  # the URL's driver: SQLAlchemy imports it here
            raise InvalidSetting(
                "GRADER_DB_URL",
                f"needs the database driver {exc.name}, which is not installed (for PostgreSQL: "
                "pip install 'glsl-lighting-grader[postgres]', or scripts/setup.sh --runtime --postgres)",
            ) from exc
        if self.engine.dialect.name == "sqlite":
            event.listen(self.engine, "connect", _sqlite_pragmas)
        migrations.upgrade(self.engine)

    def close(self) -> None:
        self.engine.dispose()

    def create(self, students: Sequence[StudentWork], exercises: Sequence[int], seed: int | None) -> str:
        job_id = uuid.uuid4().hex
        with self.engine.begin() as db:
            db.execute(
                insert(_jobs).values(
                    id=job_id,
                    state=QUEUED,
                    total=len(students),
                    seed=seed,
                    exercises=list(exercises),
                    error="",
                    created_at=datetime.now(UTC),
                )
            )
            if students:
                db.execute(
                    insert(_students),
                    [
                        {"job_id": job_id, "position": i, "student": w.student, "work": w.to_dict()}
                        for i, w in enumerate(students)
                    ],
                )
        return job_id

    def status(self, job_id: str) -> JobStatus | None:
        with self.engine.connect() as db:
            row = db.execute(select(_jobs).where(_jobs.c.id == job_id)).mappings().first()
            if row is None:
                return None
            done = db.execute(
                select(func.count())
                .select_from(_students)
                .where(_students.c.job_id == job_id, _students.c.result.is_not(None))
            ).scalar_one()
        return JobStatus(
            id=row["id"],
            state=row["state"],
            total=row["total"],
            done=int(done),
            seed=row["seed"],
            exercises=list(row["exercises"]),
            error=row["error"],
            created_at=_utc(row["created_at"]) or datetime.now(UTC),
            finished_at=_utc(row["finished_at"]),
        )

    def results(self, job_id: str) -> list[StudentResult]:
        with self.engine.connect() as db:
            rows = db.execute(
                select(_students.c.result)
                .where(_students.c.job_id == job_id, _students.c.result.is_not(None))
                .order_by(_students.c.position)
            ).scalars()
            return [StudentResult.from_dict(r) for r in rows]

    def works(self, job_id: str) -> list[StudentWork]:
        """Every student's work of a job, in order (the class page reads its shaders back)."""
        with self.engine.connect() as db:
            rows = db.execute(
                select(_students.c.work).where(_students.c.job_id == job_id).order_by(_students.c.position)
            ).scalars()
            return [StudentWork.from_dict(work) for work in rows]

    def next_job(self) -> str | None:
        """The oldest unfinished job with a student to claim."""
        claimable = exists().where(_students.c.job_id == _jobs.c.id, _claimable(datetime.now(UTC)))
        with self.engine.connect() as db:
            return db.execute(
                select(_jobs.c.id)
                .where(_jobs.c.state.in_((QUEUED, RUNNING)), claimable)
                .order_by(_jobs.c.created_at)
                .limit(1)
            ).scalar()

    def claim(
        self, job_id: str, owner: str, count: int, lease_s: float = LEASE_S
    ) -> list[tuple[int, StudentWork]]:
        """Claims for `owner` up to `count` of an unfinished job's students that nobody grades,
        first by position, and marks the job running: the students claimed.

        On PostgreSQL the SELECT locks the rows it picks and skips those that another replica's
        claim has locked (FOR UPDATE SKIP LOCKED), so that replicas claiming at once take
        different students without waiting for each other. The UPDATE checks every row again:
        on SQLite the SELECT locks nothing, and the UPDATE, one writer at a time, decides."""
        now = datetime.now(UTC)
        free = and_(_students.c.job_id == job_id, _claimable(now))
        unfinished = exists().where(_jobs.c.id == job_id, _jobs.c.state.in_((QUEUED, RUNNING)))
        with self.engine.begin() as db:
            # Two statements, not an UPDATE of a subquery: PostgreSQL may run such a subquery
            # again for each row, and each run past the rows just claimed finds the next ones.
            chosen = db.execute(
                select(_students.c.position)
                .where(free, unfinished)
                .order_by(_students.c.position)
                .limit(count)
                .with_for_update(skip_locked=True)
            ).scalars()
            rows = db.execute(
                update(_students)
                .where(free, _students.c.position.in_(list(chosen)))
                .values(owner=owner, lease_until=now + timedelta(seconds=lease_s))
                .returning(_students.c.position, _students.c.work)
            ).all()
            if rows:
                db.execute(
                    update(_jobs).where(_jobs.c.id == job_id, _jobs.c.state == QUEUED).values(state=RUNNING)
                )
        return [
            (position, StudentWork.from_dict(work)) for position, work in sorted(rows, key=lambda r: r[0])
        ]

    def renew(self, owner: str, lease_s: float = LEASE_S) -> None:
        """Extends `owner`'s claims on the students it has not stored yet."""
        with self.engine.begin() as db:
            db.execute(
                update(_students)
                .where(_students.c.owner == owner, _students.c.result.is_(None))
                .values(lease_until=datetime.now(UTC) + timedelta(seconds=lease_s))
            )

    def release(self, owner: str) -> None:
        """Gives up `owner`'s claims on the students it has not stored, so that any replica can
        take them at once."""
        with self.engine.begin() as db:
            db.execute(
                update(_students)
                .where(_students.c.owner == owner, _students.c.result.is_(None))
                .values(owner=None, lease_until=None)
            )

    def save(self, job_id: str, position: int, owner: str, result: StudentResult) -> bool:
        """Stores a student's result while `owner` holds the student's claim: whether it did
        (not when the lease ran out and another replica took the student over)."""
        with self.engine.begin() as db:
            saved = db.execute(
                update(_students)
                .where(
                    _students.c.job_id == job_id,
                    _students.c.position == position,
                    _students.c.owner == owner,
                    _students.c.result.is_(None),
                )
                .values(result=result.to_dict())
            )
            return bool(saved.rowcount)

    def finish(self) -> None:
        """Marks done the unfinished jobs with every student stored. The replica that stores a
        job's last student finds it so after its commit, whoever else stored the others."""
        left = exists().where(_students.c.job_id == _jobs.c.id, _students.c.result.is_(None))
        with self.engine.begin() as db:
            db.execute(
                update(_jobs)
                .where(_jobs.c.state.in_((QUEUED, RUNNING)), ~left)
                .values(state=DONE, finished_at=datetime.now(UTC))
            )

    def fail(self, job_id: str, error: str) -> None:
        with self.engine.begin() as db:
            db.execute(
                update(_jobs)
                .where(_jobs.c.id == job_id)
                .values(state=FAILED, error=error, finished_at=datetime.now(UTC))
            )


def _sqlite_pragmas(connection: Any, _record: Any) -> None:
    # WAL lets the request threads read while the runner writes; the busy timeout makes a
    # writer wait for a lock instead of failing.
    cursor = connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA busy_timeout=10000")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


class BatchRunner:
    """A thread that grades the stored jobs' students in the pool, oldest job first, with at
    most `in_flight` gradings in the pool at once (more only for one student with more files).
    The pool takes jobs first come, first served, so a student's interactive request waits
    behind at most `in_flight` of a class's gradings, not behind the whole class."""

    def __init__(
        self,
        store: JobStore,
        pool: Runner,
        exercises: Sequence[int],
        in_flight: int,
        owner: str | None = None,
        lease_s: float = LEASE_S,
    ) -> None:
        """`owner`: this replica's name in the students' claims (by default the host's name)."""
        self.store = store
        self.pool = pool
        self.exercises = list(exercises)
        self.in_flight = max(1, in_flight)
        self.owner = owner or socket.gethostname()
        self.lease_s = lease_s
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="batch-runner", daemon=True)

    def start(self) -> None:
        """Gives back the claims that an earlier run under this name left (killed, it could not),
        so that a replica restarted on the same host goes on with its students at once."""
        self.store.release(self.owner)
        self._thread.start()

    def notify(self) -> None:
        """A job was added."""
        self._wake.set()

    def stop(self, timeout: float = 10.0) -> None:
        """Stops between gradings and gives back the claims on the students not stored yet, for
        another replica (or this one, restarted) to grade."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout)
        with suppress(SQLAlchemyError):
            self.store.release(self.owner)

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.store.finish()
                job_id = self.store.next_job()
            except SQLAlchemyError:
                # The database may be away for a moment (locked, restarting): try again soon.
                logger.exception("cannot read the batch jobs")
                self._stop.wait(5.0)
                continue
            if job_id is None:  # nothing to do, or every student left is another replica's
                self._wake.wait(timeout=min(5.0, self.lease_s / 2))
                self._wake.clear()
                continue
            try:
                self._run(job_id)
            except SQLAlchemyError:
                # The claims held run out, or are renewed when the database is back.
                logger.exception("the job store failed during batch job %s", job_id)
                self._stop.wait(5.0)
            except Exception as exc:
                # A thread that died here would leave every later job queued for ever.
                logger.exception("batch job %s failed", job_id)
                with suppress(SQLAlchemyError):
                    self.store.fail(job_id, f"the grader failed on this job: {exc}")

    def _run(self, job_id: str) -> None:
        """Grades the job's students that this replica claims, until none is left to claim."""
        status = self.store.status(job_id)
        if status is None:
            return
        table = exercise_table(self.pool.settings)
        grading = ClassGrading(self.pool)  # copies in a class are graded once
        queue: list[tuple[int, StudentWork]] = []  # claimed, not in the pool yet
        renewed = time.monotonic()
        try:
            while not self._stop.is_set():
                if time.monotonic() - renewed > self.lease_s / 3:
                    self.store.renew(self.owner, self.lease_s)
                    renewed = time.monotonic()
                # Claimed a few at a time, as places free up: what one replica holds, the
                # others cannot grade.
                if not queue and grading.pending < self.in_flight:
                    queue = self.store.claim(
                        job_id, self.owner, self.in_flight - grading.pending, self.lease_s
                    )
                    if not queue and not grading.pending:
                        return  # every student stored, or in another replica's hands
                # Gradings, not students, are counted: a student with six files takes six places.
                while queue and (
                    not grading.pending or grading.pending + len(queue[0][1].files) <= self.in_flight
                ):
                    position, work = queue.pop(0)
                    grading.add(prepare_work(work, table, status.seed), self._saver(job_id, position, work))
                grading.wait(timeout=0.5)
        finally:
            grading.cancel()  # stopped or failed: what is not stored is graded again

    def _saver(self, job_id: str, position: int, work: StudentWork) -> Callable[[SubmissionReport], None]:
        def save(report: SubmissionReport) -> None:
            result = student_result(work.student, report, self.exercises)
            if not self.store.save(job_id, position, self.owner, result):
                # The lease ran out (the database was away for longer) and another replica took
                # the student over: its result stands.
                logger.warning("batch job %s: %s was taken over by another replica", job_id, work.student)

        return save
