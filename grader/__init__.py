"""Autograder for the GLSL lighting lab (OpenGL session 3.1): grade a student's vertex shader
on the lab's six exercises under headless EGL.

    from grader import HandIn, LocalRunner, Grader, grade_submission, submission_text
    with Grader() as grader:
        report = grade_submission(HandIn.shader(data, "ex2.vert"), LocalRunner(grader), exercises=[2])
    print(submission_text(report))

Untrusted sources are graded in worker processes (`WorkerPool`) rather than a `LocalRunner`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what type checkers see; at run time, __getattr__ below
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
    from grader.platforms.gradescope import build_gradescope_bundle, run_autograder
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
    from grader.service import ServiceSettings, create_app
    from grader.settings import Settings
    from grader.submission.discover import Plan, ShaderFile, plan
    from grader.submission.files import HandIn
    from grader.submission.source import Source, decode_source
    from grader.submission.widget import Widget, load_widget_file, load_widget_text, parse_widget
    from grader.submit import ClassGrading, Prepared, grade_submission, prepare

_HOMES: dict[str, str] = {
    "CheckResult": "grader.report.records",
    "ClassGrading": "grader.submit",
    "CompileResult": "grader.report.records",
    "ExerciseResult": "grader.report.records",
    "Finding": "grader.report.records",
    "GLError": "grader.errors",
    "GradeJob": "grader.grading.job",
    "GradedShader": "grader.report.records",
    "Grader": "grader.grading.grader",
    "GraderError": "grader.errors",
    "HandIn": "grader.submission.files",
    "InvalidClass": "grader.errors",
    "InvalidSetting": "grader.errors",
    "InvalidSubmission": "grader.errors",
    "InvalidWidget": "grader.errors",
    "LocalRunner": "grader.grading.pool",
    "MistakeMatch": "grader.report.records",
    "Plan": "grader.submission.discover",
    "Prepared": "grader.submit",
    "Report": "grader.report.records",
    "Runner": "grader.grading.pool",
    "SceneError": "grader.errors",
    "Selftest": "grader.selfcheck.selftest",
    "SelftestResult": "grader.selfcheck.selftest",
    "ServiceSettings": "grader.service",
    "Settings": "grader.settings",
    "ShaderFile": "grader.submission.discover",
    "Source": "grader.submission.source",
    "StudentResult": "grader.report.classes",
    "StudentWork": "grader.batch",
    "SubmissionReport": "grader.report.records",
    "UnknownExercise": "grader.errors",
    "UsageError": "grader.errors",
    "Widget": "grader.submission.widget",
    "WorkerPool": "grader.grading.pool",
    "ZipLimits": "grader.batch",
    "build_gradescope_bundle": "grader.platforms.gradescope",
    "create_app": "grader.service",
    "decode_source": "grader.submission.source",
    "discover_class": "grader.batch",
    "format_points": "grader.report.records",
    "grade_class": "grader.batch",
    "grade_submission": "grader.submit",
    "load_widget_file": "grader.submission.widget",
    "load_widget_text": "grader.submission.widget",
    "parse_widget": "grader.submission.widget",
    "plan": "grader.submission.discover",
    "prepare": "grader.submit",
    "read_class_zip": "grader.batch",
    "results_csv": "grader.report.classes",
    "results_json": "grader.report.classes",
    "run_autograder": "grader.platforms.gradescope",
    "run_selftest": "grader.selfcheck.selftest",
    "submission_text": "grader.report.text",
    "to_gradescope": "grader.report.formats",
    "to_junit": "grader.report.formats",
    "to_prairielearn": "grader.report.formats",
    "to_text": "grader.report.text",
}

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
    # Each name is imported from its module when first asked for, so that a process pays only
    # for what it uses: `grader grade` never loads the batch, the selftest or the worker pool, and
    # the HTTP service (FastAPI and its kin, ~0.6 s) loads only for create_app. Gradescope's module
    # is also run as `python -m grader.platforms.gradescope`, which warns if the package imported it.
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'grader' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value  # asked once
    return value
