"""Autograder for the GLSL lighting lab (OpenGL session 3.1): grade a student's vertex shader
on the lab's six exercises under headless EGL.

    from grader import HandIn, LocalRunner, Grader, grade_submission, submission_text
    with Grader() as grader:
        report = grade_submission(HandIn.shader(data, "ex2.vert"), LocalRunner(grader), exercises=[2])
    print(submission_text(report))

Untrusted sources are graded in worker processes (`WorkerPool`) rather than a `LocalRunner`.
"""

from __future__ import annotations

from grader.batch import StudentWork, ZipLimits, discover_class, grade_class, read_class_zip
from grader.errors import (
    GLError,
    GraderError,
    InvalidClass,
    InvalidSetting,
    InvalidSubmission,
    InvalidWidget,
    SceneError,
    UnknownExercise,
    UsageError,
)
from grader.grading.grader import Grader
from grader.grading.job import GradeJob
from grader.grading.pool import LocalRunner, Runner, WorkerPool
from grader.report.classes import StudentResult, results_csv, results_json
from grader.report.formats import to_gradescope, to_junit, to_prairielearn
from grader.report.records import (
    CheckResult,
    CompileResult,
    ExerciseResult,
    Finding,
    GradedShader,
    MistakeMatch,
    Report,
    SubmissionReport,
    format_points,
)
from grader.report.text import submission_text, to_text
from grader.selfcheck.selftest import Selftest, SelftestResult, run_selftest
from grader.settings import Settings
from grader.submission.discover import Plan, ShaderFile, plan
from grader.submission.files import HandIn
from grader.submission.source import Source, decode_source
from grader.submission.widget import Widget, load_widget_file, load_widget_text, parse_widget
from grader.submit import ClassGrading, Prepared, grade_submission, prepare

__all__ = [
    "CheckResult",
    "ClassGrading",
    "CompileResult",
    "ExerciseResult",
    "Finding",
    "GLError",
    "GradeJob",
    "GradedShader",
    "Grader",
    "GraderError",
    "HandIn",
    "InvalidClass",
    "InvalidSetting",
    "InvalidSubmission",
    "InvalidWidget",
    "LocalRunner",
    "MistakeMatch",
    "Plan",
    "Prepared",
    "Report",
    "Runner",
    "SceneError",
    "Selftest",
    "SelftestResult",
    "ServiceSettings",
    "Settings",
    "ShaderFile",
    "Source",
    "StudentResult",
    "StudentWork",
    "SubmissionReport",
    "UnknownExercise",
    "UsageError",
    "Widget",
    "WorkerPool",
    "ZipLimits",
    "build_gradescope_bundle",
    "create_app",
    "decode_source",
    "discover_class",
    "format_points",
    "grade_class",
    "grade_submission",
    "load_widget_file",
    "load_widget_text",
    "parse_widget",
    "plan",
    "prepare",
    "read_class_zip",
    "results_csv",
    "results_json",
    "run_autograder",
    "run_selftest",
    "submission_text",
    "to_gradescope",
    "to_junit",
    "to_prairielearn",
    "to_text",
]


def __getattr__(name: str) -> object:
    # The HTTP service is imported only when asked for: FastAPI and its kin cost ~0.6 s, which
    # every worker process and every `grader grade` would otherwise pay. Gradescope's module is
    # also run as `python -m grader.platforms.gradescope`, which warns if the package imported it.
    if name in ("ServiceSettings", "create_app"):
        from . import service

        return getattr(service, name)
    if name in ("build_gradescope_bundle", "run_autograder"):
        from .platforms import gradescope

        return getattr(gradescope, name)
    raise AttributeError(f"module 'grader' has no attribute {name!r}")
