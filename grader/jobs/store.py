"""Batch jobs that survive restarts: the store (SQLAlchemy Core, SQLite by default, any database
by URL) and the thread that works through the unfinished jobs, grading in the worker pool.

A job holds its students' checked work, not the upload, and each student's row is stored as soon
as it is graded: a service stopped or killed mid-job resumes at the first student without a row.

Several replicas may share one database: a runner works on a job only while it holds the job's
claim, a lease it renews as it goes. A replica that dies leaves its lease to run out, and another
takes the job over; one restarted under the same name (GRADER_REPLICA, by default the host's
name) takes its own jobs back at once.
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
    DateTime,
    Engine,
    ForeignKey,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    create_engine,
    event,
    func,
    insert,
    inspect,
    or_,
    select,
    text,
    update,
)
from sqlalchemy.exc import SQLAlchemyError

from grader.batch import StudentWork, prepare_work
from grader.grading.pool import Runner
from grader.report.classes import StudentResult, student_result
from grader.report.records import SubmissionReport
from grader.submit import ClassGrading, exercise_table

logger = logging.getLogger(__name__)

QUEUED = "queued"
RUNNING = "running"
DONE = "done"
FAILED = "failed"

_metadata = MetaData()
_jobs = Table(
    "batch_jobs",
    _metadata,
    Column("id", String(32), primary_key=True),
    Column("state", String(16), nullable=False),
    Column("total", Integer, nullable=False),
    Column("seed", Integer, nullable=True),
    Column("exercises", JSON, nullable=False),
    Column("error", Text, nullable=False, default=""),
    Column("created_at", DateTime(timezone=True), nullable=False),
    Column("finished_at", DateTime(timezone=True), nullable=True),
    Column("owner", String(128), nullable=True),
    Column("lease_until", DateTime(timezone=True), nullable=True),
)
# A replica's claim on a job lasts this long unless renewed.
LEASE_S = 60.0
_students = Table(
    "batch_students",
    _metadata,
    Column("job_id", String(32), ForeignKey("batch_jobs.id"), primary_key=True),
    Column("position", Integer, primary_key=True),
    Column("student", Text, nullable=False),
    Column("work", JSON, nullable=False),
    Column("result", JSON, nullable=True),
)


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


class JobStore:
    """Batch jobs and their results in a database given by URL (sqlite:///path by default)."""

    def __init__(self, url: str) -> None:
        self.engine: Engine = create_engine(url)
        if self.engine.dialect.name == "sqlite":
            event.listen(self.engine, "connect", _sqlite_pragmas)
        _metadata.create_all(self.engine)
        self._add_missing_columns()

    def _add_missing_columns(self) -> None:
        """A database made by an earlier version lacks the claim's columns: they are added."""
        have = {c["name"] for c in inspect(self.engine).get_columns(_jobs.name)}
        with self.engine.begin() as db:
            for column in _jobs.columns:
                if column.name not in have:
                    kind = column.type.compile(dialect=self.engine.dialect)
                    db.execute(text(f"ALTER TABLE {_jobs.name} ADD COLUMN {column.name} {kind}"))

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

    def unfinished(self) -> list[str]:
        """Jobs not yet done, oldest first: those queued and those a stopped service left."""
        with self.engine.connect() as db:
            return list(
                db.execute(
                    select(_jobs.c.id)
                    .where(_jobs.c.state.in_((QUEUED, RUNNING)))
                    .order_by(_jobs.c.created_at)
                ).scalars()
            )

    def pending(self, job_id: str) -> list[tuple[int, StudentWork]]:
        with self.engine.connect() as db:
            rows = db.execute(
                select(_students.c.position, _students.c.work)
                .where(_students.c.job_id == job_id, _students.c.result.is_(None))
                .order_by(_students.c.position)
            ).all()
        return [(position, StudentWork.from_dict(work)) for position, work in rows]

    def save(self, job_id: str, position: int, result: StudentResult) -> None:
        with self.engine.begin() as db:
            db.execute(
                update(_students)
                .where(_students.c.job_id == job_id, _students.c.position == position)
                .values(result=result.to_dict())
            )

    def claim(self, job_id: str, owner: str, lease_s: float = LEASE_S) -> bool:
        """Takes or renews `owner`'s claim on an unfinished job: whether it holds it now. A
        claim is free when nobody holds it, when `owner` does, or when its lease ran out; one
        UPDATE decides, so two replicas cannot both win."""
        now = datetime.now(UTC)
        with self.engine.begin() as db:
            taken = db.execute(
                update(_jobs)
                .where(
                    _jobs.c.id == job_id,
                    _jobs.c.state.in_((QUEUED, RUNNING)),
                    or_(_jobs.c.owner.is_(None), _jobs.c.owner == owner, _jobs.c.lease_until < now),
                )
                .values(owner=owner, lease_until=now + timedelta(seconds=lease_s))
            )
            return bool(taken.rowcount)

    def release(self, job_id: str, owner: str) -> None:
        """Gives up `owner`'s claim, so that another replica can take the job at once."""
        with self.engine.begin() as db:
            db.execute(
                update(_jobs)
                .where(_jobs.c.id == job_id, _jobs.c.owner == owner)
                .values(owner=None, lease_until=None)
            )

    def set_state(self, job_id: str, state: str, error: str = "") -> None:
        values: dict[str, Any] = {"state": state, "error": error}
        if state in (DONE, FAILED):
            values.update(finished_at=datetime.now(UTC), owner=None, lease_until=None)
        with self.engine.begin() as db:
            db.execute(update(_jobs).where(_jobs.c.id == job_id).values(**values))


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
        """`owner`: this replica's name in the jobs' claims (by default the host's name)."""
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
        self._thread.start()

    def notify(self) -> None:
        """A job was added."""
        self._wake.set()

    def stop(self, timeout: float = 10.0) -> None:
        """Stops between gradings; what is not stored yet is graded again after a restart."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout)

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                jobs = self.store.unfinished()
            except SQLAlchemyError:
                # The database may be away for a moment (locked, restarting): try again soon.
                logger.exception("cannot read the batch jobs")
                self._stop.wait(5.0)
                continue
            worked = False
            for job_id in jobs:
                if self._stop.is_set():
                    return
                try:
                    if not self.store.claim(job_id, self.owner, self.lease_s):
                        continue  # another replica's, for as long as its lease lasts
                    worked = True
                    self._run(job_id)
                except Exception as exc:
                    # A thread that died here would leave every later job queued for ever.
                    logger.exception("batch job %s failed", job_id)
                    with suppress(SQLAlchemyError):
                        self.store.set_state(job_id, FAILED, f"the grader failed on this job: {exc}")
            if not worked:  # nothing to do, or every job is another replica's
                self._wake.wait(timeout=min(5.0, self.lease_s / 2))
                self._wake.clear()

    def _run(self, job_id: str) -> None:
        status = self.store.status(job_id)
        if status is None:
            return
        self.store.set_state(job_id, RUNNING)
        queue = self.store.pending(job_id)
        table = exercise_table(self.pool.settings)
        grading = ClassGrading(self.pool)  # copies in a class are graded once
        renewed = time.monotonic()
        while (queue or grading.pending) and not self._stop.is_set():
            if time.monotonic() - renewed > self.lease_s / 3:
                if not self.store.claim(job_id, self.owner, self.lease_s):
                    # The lease ran out (the database was away for longer) and another replica
                    # took the job: it goes on from the students stored so far.
                    logger.warning("batch job %s was taken over by another replica", job_id)
                    return
                renewed = time.monotonic()
            # Gradings, not students, are counted: a student with six files takes six places.
            while queue and (
                not grading.pending or grading.pending + len(queue[0][1].files) <= self.in_flight
            ):
                position, work = queue.pop(0)
                grading.add(prepare_work(work, table, status.seed), self._saver(job_id, position, work))
            grading.wait(timeout=0.5)
        if self._stop.is_set():
            grading.cancel()
            with suppress(SQLAlchemyError):
                self.store.release(job_id, self.owner)
            return
        self.store.set_state(job_id, DONE)

    def _saver(self, job_id: str, position: int, work: StudentWork) -> Callable[[SubmissionReport], None]:
        def save(report: SubmissionReport) -> None:
            self.store.save(job_id, position, student_result(work.student, report, self.exercises))

        return save
