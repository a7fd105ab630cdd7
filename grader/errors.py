"""Exceptions of the grader.

A student's faults (a shader that does not compile, loops, or writes NaN) are *results* and never
raised past the grading call. What is raised is either the caller's fault or the grader's:

    GraderError
    ├── UsageError            the caller asked for something that cannot be done
    │   ├── UnknownExercise
    │   ├── InvalidSetting    a setting or GRADER_* variable of the wrong type or range
    │   ├── InvalidWidget     widget values of the wrong shape, type or range
    │   ├── InvalidSubmission empty, binary, non-UTF-8 or oversized source
    │   └── InvalidClass      a class folder or zip that cannot be graded at all
    ├── SceneError            a scene, exercise or model file is broken (a teacher's edit)
    └── GLError               the GL driver misbehaved (no context, a GL error after a call)

`GradingTimeout` is internal: it stops the work when a submission runs past its time limit and
is turned into a timeout result.
"""

from __future__ import annotations


class GraderError(Exception):
    """Base of every error the grader raises."""


class UsageError(GraderError):
    """The caller's request cannot be carried out; the message says why in one line."""


class UnknownExercise(UsageError):
    pass


class InvalidSetting(UsageError):
    """A setting (a `Settings` or `ServiceSettings` field, or the GRADER_* variable it is read
    from) of the wrong type or range: `name` and what the `problem` is, in one line."""

    def __init__(self, name: str, problem: str) -> None:
        super().__init__(name, problem)
        self.name = name
        self.problem = problem

    def __str__(self) -> str:
        return f"{self.name} {self.problem}"


class InvalidWidget(UsageError):
    pass


class InvalidSubmission(UsageError):
    pass


class InvalidClass(UsageError):
    """A class folder or zip that cannot be graded at all (no student folders, not a zip, over
    the limits)."""


class SceneError(GraderError):
    pass


class GLError(GraderError):
    pass


def said(exc: BaseException) -> str:
    """An error's message as raised: a `grader.i18n.Message` keeps its id, so that it can be
    said in the student's language (str(exc) would make it plain text)."""
    return exc.args[0] if len(exc.args) == 1 and isinstance(exc.args[0], str) else str(exc)


class GradingTimeout(Exception):
    """Raised inside the grading loop when the submission's deadline has passed, or a draw
    took far too long; its message, if any, is what the student is told."""
