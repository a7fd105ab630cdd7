"""The one path of a submission (grader/submit.py): `prepare` refusing the caller's mistakes and
planning the gradings, `prepare_plan` with a widget that replaces each shader's own, and
`grade_submission` and `ClassGrading` on FakePool-like runners that record the jobs they get.
No EGL: the runners answer without grading."""

from __future__ import annotations

import json
from concurrent.futures import Future
from typing import Any

import pytest

from conftest import BLUE_PLASTIC, FULL_WIDGET, FakePool, reference
from grader import Settings
from grader.errors import InvalidSubmission, UnknownExercise
from grader.grading.job import GradeJob
from grader.report.records import (
    STATUS_INVALID,
    STATUS_TIMEOUT,
    CompileResult,
    ExerciseResult,
    Report,
    SubmissionReport,
)
from grader.submission.discover import Plan, ShaderFile
from grader.submission.files import HandIn
from grader.submission.widget import parse_widget
from grader.submit import ClassGrading, exercise_table, grade_submission, prepare, prepare_plan

SETTINGS = Settings()
SHADER = reference(2).encode()

pytestmark = pytest.mark.usefixtures("no_gl")


class RecordingRunner:
    """A runner whose jobs end when the test says, each with the report `answer` gives it."""

    def __init__(self, answer: Any) -> None:
        self.settings = SETTINGS
        self.answer = answer
        self.jobs: list[GradeJob] = []
        self.futures: list[Future[Any]] = []

    def submit(self, job: GradeJob) -> Future[Any]:
        self.jobs.append(job)
        self.futures.append(Future())
        return self.futures[-1]

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        return future.result()

    def finish_all(self) -> None:
        for job, future in zip(self.jobs, self.futures, strict=True):
            if not future.done():
                future.set_result(self.answer(job))


def graded(job: GradeJob, status: str = "graded") -> Report:
    numbers = job.exercises or (1, 2, 3, 4, 5, 6)
    results = [ExerciseResult(n, f"Exercise {n}", 7.0, 10.0, []) for n in numbers]
    return Report(7.0 * len(numbers), 10.0 * len(numbers), status, CompileResult(ok=True), results)


def test_prepare_refuses_the_callers_mistakes() -> None:
    with pytest.raises(UnknownExercise, match="unknown exercise 9"):
        prepare(HandIn.shader(SHADER, "shader.vert"), SETTINGS, exercises=[2, 9])
    with pytest.raises(InvalidSubmission):  # a shader alone that is no shader text
        prepare(HandIn.shader(b"", "ex2.vert"), SETTINGS)
    with pytest.raises(InvalidSubmission, match="alice has no shader to grade"):
        prepare(HandIn({"widget.json": json.dumps(FULL_WIDGET).encode()}, "alice"), SETTINGS)


def test_prepare_plans_one_job_per_shader_with_the_submissions_widget() -> None:
    files = {"ex1.vert": SHADER, "ex2.vert": SHADER, "widget.json": json.dumps(FULL_WIDGET).encode()}
    prepared = prepare(HandIn(files, "bob"), SETTINGS, exercises=[1, 2], seed=5, images=True)
    assert [(s.name, s.exercises) for s in prepared.plan.shaders] == [("ex1.vert", (1,)), ("ex2.vert", (2,))]
    for job, shader in zip(prepared.jobs, prepared.plan.shaders, strict=True):
        assert job is not None
        assert (job.source.name, job.exercises, job.seed, job.images) == (
            shader.name,
            shader.exercises,
            5,
            True,
        )
        assert job.source.text == SHADER.decode()
        assert job.widget == parse_widget(FULL_WIDGET).to_json()
    # A shader alone named for an exercise is graded on it when none is asked for.
    (alone,) = prepare(HandIn.shader(SHADER, "ex4.vert"), SETTINGS).jobs
    assert alone is not None and alone.exercises == (4,)


def test_prepare_plan_with_a_widget_replaces_each_shaders_own() -> None:
    own = {"floor_wall_material": {**BLUE_PLASTIC, "shin": 7}}
    found = Plan(
        (
            ShaderFile("a/ex1.vert", (1,), "void main() {}", widget=own, origin={"read_from": {"x": "y"}}),
            ShaderFile("ex2.vert", (2,), "void main() {}"),
        ),
        widget={"key_moves": {"K": [-0.5, 0, 0], "L": [0.5, 0, 0]}},
        widget_name="widget.json",
    )
    table = exercise_table(SETTINGS)
    mine = prepare_plan(found, table)
    assert [job.widget for job in mine.jobs if job] == [own, found.widget]
    given = parse_widget(FULL_WIDGET)
    replaced = prepare_plan(found, table, widget=given, widget_name="--widget")
    assert [job.widget for job in replaced.jobs if job] == [given.to_json()] * 2
    assert all(s.widget is None and s.origin == {} for s in replaced.plan.shaders)
    assert replaced.plan.widget_name == "--widget"
    report = replaced.finish([graded(job) for job in replaced.jobs if job])
    assert all(s.origin == {"read_from": dict.fromkeys(given.to_json(), "--widget")} for s in report.shaders)


def test_a_file_that_is_no_shader_text_gets_no_job_and_an_invalid_report() -> None:
    found = Plan((ShaderFile("ex3.vert", (3,), None, "ex3.vert is empty"),))
    prepared = prepare_plan(found, exercise_table(SETTINGS))
    assert prepared.jobs == (None,)
    (shader,) = prepared.finish([None]).shaders
    assert shader.report.status == STATUS_INVALID and shader.report.score == 0.0
    assert [e.exercise for e in shader.report.exercises] == [3]
    assert shader.report.findings[0].message == "ex3.vert is empty"


def test_grade_submission_returns_one_graded_shader_per_planned_shader() -> None:
    pool = FakePool(SETTINGS)
    files = {"ex1.vert": SHADER, "sub/ex2.vert": SHADER, "ex5.vert": SHADER}
    report = grade_submission(HandIn(files, "carol"), pool, exercises=[1, 2, 5])
    assert isinstance(report, SubmissionReport) and not report.single
    assert [(s.name, s.exercises) for s in report.shaders] == [
        ("ex1.vert", (1,)),
        ("sub/ex2.vert", (2,)),
        ("ex5.vert", (5,)),
    ]
    assert sorted(job.exercises for job in pool.jobs) == [(1,), (2,), (5,)]
    assert report.score == report.max_score == 30.0  # FakePool's 10 of 10 per exercise
    assert all(s.report.exercises[0].exercise == s.exercises[0] for s in report.shaders)


def test_class_grading_grades_identical_jobs_once() -> None:
    runner = RecordingRunner(graded)
    classes = ClassGrading(runner)
    files = {"ex1.vert": SHADER, "ex2.vert": SHADER}
    got: dict[str, SubmissionReport] = {}
    for student in ("dan", "eve"):  # copies of one another
        prepared = prepare(HandIn(files, student), SETTINGS, exercises=[1, 2])
        classes.add(prepared, lambda report, student=student: got.__setitem__(student, report))
    assert len(runner.jobs) == 2 and classes.pending == 2  # one grading per distinct job
    runner.finish_all()
    delivered = 0
    while classes.pending:
        delivered += classes.wait(5)
    assert delivered == 4  # each grading went to both students
    assert set(got) == {"dan", "eve"}
    assert got["dan"].score == got["eve"].score == 14.0
    # A third copy added afterwards is answered from what was graded, without the runner.
    classes.add(
        prepare(HandIn(files, "fay"), SETTINGS, exercises=[1, 2]), lambda r: got.__setitem__("fay", r)
    )
    assert len(runner.jobs) == 2 and got["fay"].score == 14.0


def test_class_grading_grades_a_timed_out_job_again() -> None:
    runner = RecordingRunner(lambda job: graded(job, STATUS_TIMEOUT))
    classes = ClassGrading(runner)
    got: list[SubmissionReport] = []
    classes.add(prepare(HandIn.shader(SHADER, "ex2.vert"), SETTINGS), got.append)
    runner.finish_all()
    assert classes.wait(5) == 1 and got[0].status == STATUS_TIMEOUT
    classes.add(prepare(HandIn.shader(SHADER, "ex2.vert"), SETTINGS), got.append)
    assert len(runner.jobs) == 2  # the timeout may have been the machine's load: not kept
