"""Autograder for the GLSL lighting lab (OpenGL session 3.1): grade a student's vertex shader
on the lab's six exercises under headless EGL.

    from grader import Grader, decode_source
    with Grader() as grader:
        report = grader.grade(decode_source(data, "ex2.vert"), exercises=[2])
"""

from __future__ import annotations

from grader.batch import (
    StudentResult,
    StudentWork,
    ZipLimits,
    discover_class,
    grade_class,
    read_class_zip,
    results_csv,
    results_json,
)
from grader.errors import (
    GLError,
    GraderError,
    InvalidClass,
    InvalidSubmission,
    InvalidWidget,
    SceneError,
    UnknownExercise,
    UsageError,
)
from grader.grading.grader import Grader
from grader.grading.pool import GradeJob, WorkerPool
from grader.platforms.gradescope import build_gradescope_bundle, run_autograder
from grader.report.formats import to_gradescope, to_junit, to_prairielearn
from grader.report.records import (
    CheckResult,
    CompileResult,
    ExerciseResult,
    Finding,
    MistakeMatch,
    Report,
    to_text,
)
from grader.selfcheck.selftest import Selftest, SelftestResult, run_selftest
from grader.settings import Settings
from grader.submission.discover import (
    GradedShader,
    Submission,
    SubmissionReport,
    find_submission,
    grade_submission,
)
from grader.submission.source import Source, decode_source
from grader.submission.widget import Widget, load_widget_text, parse_widget

__all__ = [
    "CheckResult",
    "CompileResult",
    "ExerciseResult",
    "Finding",
    "GLError",
    "GradeJob",
    "GradedShader",
    "Grader",
    "GraderError",
    "InvalidClass",
    "InvalidSubmission",
    "InvalidWidget",
    "MistakeMatch",
    "Report",
    "SceneError",
    "Selftest",
    "SelftestResult",
    "ServiceSettings",
    "Settings",
    "Source",
    "StudentResult",
    "StudentWork",
    "Submission",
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
    "find_submission",
    "grade_class",
    "grade_submission",
    "load_widget_text",
    "parse_widget",
    "read_class_zip",
    "results_csv",
    "results_json",
    "run_autograder",
    "run_selftest",
    "to_gradescope",
    "to_junit",
    "to_prairielearn",
    "to_text",
]


def __getattr__(name: str) -> object:
    # The HTTP service is imported only when asked for: FastAPI and its kin cost ~0.6 s, which
    # every worker process and every `grader grade` would otherwise pay.
    if name in ("ServiceSettings", "create_app"):
        from . import _service

        return getattr(_service, name)
    raise AttributeError(f"module 'grader' has no attribute {name!r}")
