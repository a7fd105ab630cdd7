"""The one path of a submission: what a student handed in -> the plan of what is graded for
which exercise -> gradings in a runner (worker processes, or this process) -> SubmissionReport.

Every way in goes through it and only parses its own input and renders its own output: the CLI,
Gradescope and PrairieLearn call `grade_submission`; the service, which waits for its workers
without holding a thread, calls its two halves (`prepare`, then `Prepared.finish` on the reports);
a class (`grader batch`, the service's batch jobs) is many plans through `prepare_plan` and
`ClassGrading`, whose copies are graded once.

    handed_in = HandIn.from_path(Path("student-repo"), settings.max_source_bytes)
    with WorkerPool(settings, jobs=1, warm=False) as pool:
        report = grade_submission(handed_in, pool)
    print(submission_text(report))
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from grader.errors import InvalidSubmission
from grader.grading.exercises import Exercise, load_exercises, select
from grader.grading.job import GradeJob
from grader.report.records import (
    STATUS_INVALID,
    STATUS_TIMEOUT,
    Finding,
    GradedShader,
    Report,
    SubmissionReport,
)
from grader.settings import Settings
from grader.submission.discover import Plan, ShaderFile, nothing_to_grade, plan
from grader.submission.files import HandIn
from grader.submission.source import Source
from grader.submission.widget import Widget

if TYPE_CHECKING:  # the pool (pebble) is not needed by a one-shot grading
    from grader.grading.pool import Runner


@dataclass(frozen=True)
class Prepared:
    """A planned submission and the gradings it needs (None where a file is no shader text)."""

    plan: Plan
    jobs: tuple[GradeJob | None, ...]
    table: dict[int, Exercise] = field(repr=False)

    def finish(self, reports: Sequence[Report | None], seconds: float = 0.0) -> SubmissionReport:
        """The submission's report from its jobs' reports, in the order of `jobs`."""
        graded = []
        for shader, report in zip(self.plan.shaders, reports, strict=True):
            values = self.plan.widget if shader.widget is None else shader.widget
            origin = shader.origin
            if not origin and self.plan.widget_name:  # every value from the one widget.json
                origin = {"read_from": dict.fromkeys(values, self.plan.widget_name)}
            report = report or self._unreadable(shader)
            graded.append(GradedShader(shader.name, shader.exercises, report, dict(values), origin))
        return SubmissionReport(
            graded, self.plan.widget_name, list(self.plan.problems), self.plan.single, seconds
        )

    def _unreadable(self, shader: ShaderFile) -> Report:
        exercises = select(self.table, list(shader.exercises))
        return Report.failed(
            [e.ungraded(shader.problem, STATUS_INVALID) for e in exercises],
            STATUS_INVALID,
            findings=[Finding(STATUS_INVALID, shader.problem)],
        )


def prepare(
    handed_in: HandIn,
    settings: Settings,
    *,
    exercises: Sequence[int] = (),
    widget: Widget | None = None,
    widget_name: str = "--widget",
    seed: int | None = None,
    images: bool = False,
) -> Prepared:
    """Plans `handed_in` on `exercises` (all when empty). `widget` replaces the submission's
    own widget.json. Raises UnknownExercise, and InvalidSubmission for a shader handed in alone
    that is no shader text or a set of files with no shader to grade (the caller's mistake)."""
    table = exercise_table(settings)
    select(table, list(exercises) or None)
    found = plan(handed_in, sorted(table), exercises, settings.max_source_bytes)
    if found.single and found.shaders[0].text is None:
        raise InvalidSubmission(found.shaders[0].problem)
    if not found.shaders:
        raise nothing_to_grade(handed_in, found)
    return prepare_plan(found, table, widget=widget, widget_name=widget_name, seed=seed, images=images)


def prepare_plan(
    found: Plan,
    table: dict[int, Exercise],
    *,
    widget: Widget | None = None,
    widget_name: str = "--widget",
    seed: int | None = None,
    images: bool = False,
) -> Prepared:
    """The gradings of a plan already made (a class's students, a stored batch job). A shader
    of a Qt project is graded with its project's widget values; `widget` replaces them all."""
    if widget is not None:
        shaders = tuple(replace(s, widget=None, origin={}) for s in found.shaders)
        name = None if found.single else widget_name
        found = replace(found, shaders=shaders, widget=widget.to_json(), widget_name=name)
    jobs = tuple(
        None
        if s.text is None
        else GradeJob(
            Source(s.text, s.name),
            s.exercises,
            dict(found.widget if s.widget is None else s.widget),
            seed,
            images,
        )
        for s in found.shaders
    )
    return Prepared(found, jobs, table)


def grade_submission(
    handed_in: HandIn,
    runner: Runner,
    *,
    exercises: Sequence[int] = (),
    widget: Widget | None = None,
    widget_name: str = "--widget",
    seed: int | None = None,
    images: bool = False,
) -> SubmissionReport:
    """Grades what a student handed in, in `runner`. Student faults are results; the
    caller's faults raise UsageError (see `prepare`)."""
    started = time.perf_counter()
    prepared = prepare(
        handed_in,
        runner.settings,
        exercises=exercises,
        widget=widget,
        widget_name=widget_name,
        seed=seed,
        images=images,
    )
    futures = [None if job is None else runner.submit(job) for job in prepared.jobs]
    reports = [
        None if job is None or future is None else runner.result(job, future)
        for job, future in zip(prepared.jobs, futures, strict=True)
    ]
    return prepared.finish(reports, time.perf_counter() - started)


class ClassGrading:
    """Many submissions graded in one runner, where jobs with the same key (copies in a class)
    share one grading. Add submissions, then `wait` until `pending` is empty; each
    submission's report is handed to its callback as soon as its last job is done."""

    def __init__(self, runner: Runner) -> None:
        self.runner = runner
        self._running: dict[Future[Any], tuple[GradeJob, list[Callable[[Report], None]]]] = {}
        self._by_key: dict[tuple[Any, ...], Future[Any]] = {}
        self._graded: dict[tuple[Any, ...], Report] = {}

    @property
    def pending(self) -> int:
        """Gradings in the runner now."""
        return len(self._running)

    def add(self, prepared: Prepared, done: Callable[[SubmissionReport], None]) -> None:
        reports: list[Report | None] = [None] * len(prepared.jobs)
        waiting = {i for i, job in enumerate(prepared.jobs) if job is not None}
        if not waiting:
            done(prepared.finish(reports))

        def deliver(index: int, report: Report) -> None:
            reports[index] = report
            waiting.discard(index)
            if not waiting:
                done(prepared.finish(reports))

        for index, job in enumerate(prepared.jobs):
            if job is not None:
                self._add_job(job, lambda report, index=index: deliver(index, report))

    def _add_job(self, job: GradeJob, deliver: Callable[[Report], None]) -> None:
        key = job.key
        if key in self._graded:
            deliver(self._graded[key])
        elif key in self._by_key:
            self._running[self._by_key[key]][1].append(deliver)
        else:
            future = self.runner.submit(job)
            self._by_key[key] = future
            self._running[future] = (job, [deliver])

    def wait(self, timeout: float | None = None) -> int:
        """Waits for at least one grading to end (or `timeout`) and delivers what ended;
        returns how many submissions' jobs were delivered."""
        if not self._running:
            return 0
        done, _ = wait(list(self._running), timeout=timeout, return_when=FIRST_COMPLETED)
        delivered = 0
        for future in done:
            job, waiting = self._running.pop(future)
            report = self.runner.result(job, future)
            self._by_key.pop(job.key, None)
            if report.status != STATUS_TIMEOUT:  # a timeout may be the machine's load: try again
                self._graded[job.key] = report
            for deliver in waiting:
                deliver(report)
            delivered += len(waiting)
        return delivered

    def cancel(self) -> None:
        for future in self._running:
            future.cancel()


def exercise_table(settings: Settings) -> dict[int, Exercise]:
    return load_exercises(settings.scenes_dir, settings.reference_dir)
