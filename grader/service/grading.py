"""The service's calls into the grading library, kept here alone so that handlers never build a
GradeJob or a batch themselves: an upload goes the one submission path (`grader.submit`) with
its jobs run in the worker pool, a class's zip is planned and queued as a batch job, a report's
images are made into PNG data URLs."""

from __future__ import annotations

from typing import Any

from grader.batch import StudentWork, read_class_zip, read_work_zip
from grader.report.records import SubmissionReport
from grader.service.state import Client, Service
from grader.submission.files import HandIn
from grader.submission.widget import parse_widget
from grader.submit import prepare


async def grade_upload(
    service: Service,
    data: bytes,
    name: str,
    exercises: tuple[int, ...],
    widget: dict[str, Any],
    seed: int | None,
    images: bool,
    client: Client | None = None,
) -> SubmissionReport:
    """The report of an uploaded shader, graded in the pool; raises UnknownExercise or
    InvalidSubmission before queueing anything, ServiceBusy when the queue is full,
    TooManyRequests past `client`'s share of it, and ClientGone when it left before a worker
    took its shader. A zip (the page's upload of a Qt project or of exercise folders) is one
    student's work, graded by the discovery rule."""
    handed_in = (
        read_work_zip(data, service.grading, service.settings.zip_limits, name)
        if name.lower().endswith(".zip")
        else HandIn.shader(data, name)
    )
    prepared = prepare(
        handed_in,
        service.grading,
        exercises=exercises,
        # No values given: a project's own (its C++, its widget.json) stand.
        widget=parse_widget(widget) if widget else None,
        seed=seed,
        images=images,
    )
    reports = [None if job is None else await service.grade(job, client) for job in prepared.jobs]
    return prepared.finish(reports)


def plan_class_zip(service: Service, data: bytes) -> list[StudentWork]:
    """The students of a class's zip; raises InvalidClass for a zip that is not one."""
    return read_class_zip(data, service.grading, service.settings.zip_limits)


def queue_batch(service: Service, students: list[StudentWork], seed: int | None) -> str:
    """Stores a batch job of the students on every exercise and wakes the runner; its id."""
    assert service.store is not None and service.runner is not None
    job_id = service.store.create(students, service.exercises, seed)
    service.runner.notify()
    return job_id
