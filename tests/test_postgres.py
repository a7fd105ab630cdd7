"""The job store on the session's PostgreSQL server, where PostgreSQL differs from SQLite: the
migrations wait for the advisory lock, and claims skip the rows another replica is claiming
(FOR UPDATE SKIP LOCKED) instead of waiting for them. (tests/test_store.py runs the rest of the
store's tests on both.)"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from itertools import count

import psycopg
import pytest
from sqlalchemy.engine import make_url

from grader.batch import plan_student
from grader.jobs.migrations import LOCK_KEY
from grader.jobs.store import JobStore

EXERCISES = [1]
SHADER = b"#version 330 core\nvoid main() {}\n"


def connect(url: str) -> psycopg.Connection:
    """A connection of the test's own, as another replica's would be."""
    parts = make_url(url)
    return psycopg.connect(host=parts.host, port=parts.port, user=parts.username, dbname=parts.database)


def job_of(store: JobStore, students: int) -> str:
    work = [plan_student(f"s{i}", {"ex1.vert": SHADER}, EXERCISES, 1024) for i in range(students)]
    return store.create(work, EXERCISES, seed=1)


def test_a_store_opening_waits_for_the_migrations_lock(postgres_url):
    with connect(postgres_url) as other:
        other.execute("SELECT pg_advisory_lock(%s)", (LOCK_KEY,))  # a replica migrating
        opened: list[JobStore] = []
        opening = threading.Thread(target=lambda: opened.append(JobStore(postgres_url)))
        opening.start()
        opening.join(1.0)
        assert opening.is_alive() and not opened
        other.execute("SELECT pg_advisory_unlock(%s)", (LOCK_KEY,))
        opening.join(10)
    assert opened and opened[0].next_job() is None
    opened[0].close()


def test_a_claim_skips_the_students_another_replica_is_claiming(postgres_url):
    store = JobStore(postgres_url)
    job_id = job_of(store, 5)
    # The connection closes first, if the claim waits: the thread's wait ends with it.
    with ThreadPoolExecutor(1) as background, connect(postgres_url) as other:
        # Another replica's claim, between its SELECT ... FOR UPDATE and its commit.
        other.execute("SELECT position FROM batch_students WHERE position < 2 FOR UPDATE")
        claimed = background.submit(store.claim, job_id, "b", 5).result(timeout=5)  # no waiting
        assert [p for p, _ in claimed] == [2, 3, 4]
        other.rollback()
    assert [p for p, _ in store.claim(job_id, "b", 5)] == [0, 1]
    store.close()


@pytest.mark.parametrize("per_claim", [1, 3])
def test_replicas_claiming_at_once_never_claim_a_student_twice(postgres_url, per_claim):
    stores = [JobStore(postgres_url), JobStore(postgres_url)]
    job_id = job_of(stores[0], 120)
    claimers = count()

    def claim_until_none(store: JobStore) -> list[int]:
        owner = f"replica-{next(claimers)}"
        taken: list[int] = []
        while claimed := store.claim(job_id, owner, per_claim):
            taken += [position for position, _ in claimed]
        return taken

    with ThreadPoolExecutor(8) as threads:
        takes = list(threads.map(claim_until_none, [stores[i % 2] for i in range(8)]))
    positions = [p for take in takes for p in take]
    assert sorted(positions) == list(range(120))  # every student once
    assert sum(1 for take in takes if take) > 1  # claimed by several at once, not one after another
    for store in stores:
        store.close()
