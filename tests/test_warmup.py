"""A service's workers warm in the background: a worker takes students' jobs as soon as it has
started, warm-up jobs (the reference side of every exercise) only while no student's job waits,
and the reference side they compute is the one later gradings reuse."""

from __future__ import annotations

import time
from concurrent.futures import Future

from conftest import REFERENCES
from grader import Settings, decode_source
from grader.grading.pool import WARMING, GradeJob, WorkerPool, _FairQueue, _Job, warm_up_jobs

GOOD = GradeJob(decode_source((REFERENCES / "ex1.vert").read_bytes()), (1,))


def test_warm_up_jobs_are_taken_only_while_no_student_waits():
    queue = _FairQueue()
    warm = [_Job(job, Future(), WARMING) for job in warm_up_jobs(Settings())]
    for item in warm:
        queue.put(item)
    students = [_Job(GOOD, Future(), "A"), _Job(GOOD, Future(), "B")]
    queue.put(students[0])
    first = queue.take()
    queue.put(students[1])  # arrives while the warm-up waits: still before it
    taken = [first, *iter(queue.take, None)]
    assert taken == [*students, *warm]
    assert [item.job.exercises for item in warm] == [(n,) for n in range(1, 7)]


def test_a_warm_pool_answers_its_first_job_and_warms_every_exercise_after_it():
    with WorkerPool(Settings(), jobs=1, warm=True) as pool:
        assert pool.grade(GOOD).status == "graded"
        deadline = time.monotonic() + 60
        while pool._running or len(pool._queue):  # the warm-up jobs, after the student's
            assert time.monotonic() < deadline
            time.sleep(0.05)
        again = [pool.grade(job) for job in warm_up_jobs(pool.settings)]
    # Graded already, in the background: the worker gives its earlier report again.
    assert all(r.status == "graded" and r.timing.get("reused") == 1.0 for r in again)
