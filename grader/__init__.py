"""Autograder for the GLSL lighting lab (OpenGL session 3.1): grade a student's vertex shader
on the lab's six exercises under headless EGL.

    from grader import Grader, decode_source
    with Grader() as grader:
        report = grader.grade(decode_source(data, "ex2.vert"), exercises=[2])
"""

from __future__ import annotations

from ._errors import (
    GLError,
    GraderError,
    InvalidSubmission,
    InvalidWidget,
    SceneError,
    UnknownExercise,
    UsageError,
)
from ._grade import Grader
from ._report import CheckResult, CompileResult, ExerciseResult, Finding, MistakeMatch, Report, to_text
from ._settings import Settings
from ._source import Source, decode_source
from ._widget import Widget, load_widget_text, parse_widget

__all__ = [
    "CheckResult",
    "CompileResult",
    "ExerciseResult",
    "Finding",
    "GLError",
    "Grader",
    "GraderError",
    "InvalidSubmission",
    "InvalidWidget",
    "MistakeMatch",
    "Report",
    "SceneError",
    "Settings",
    "Source",
    "UnknownExercise",
    "UsageError",
    "Widget",
    "decode_source",
    "load_widget_text",
    "parse_widget",
    "to_text",
]
