"""Uniform roles no name decides (`uniform vec3 a, b;`), chosen by the outputs: the program
would set them somehow, and the way that makes the shader's captures agree best with the
reference's, on the exercise graded first, is the one taken for the whole submission."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from grader.engine.host import LightSpace, LightUniforms, lights_from_roles
from grader.engine.protocol import CompiledProgram
from grader.engine.scene import HostState
from grader.grading.capture import Captures, StudentRun
from grader.grading.checks import capture_check
from grader.grading.exercises import Exercise
from grader.grading.reference import ReferenceSide
from grader.i18n import Message

Roles = dict[str, tuple[str, str]]


def roles_from_outputs(
    ref: ReferenceSide,
    program: CompiledProgram,
    exercise: Exercise,
    roles: Mapping[str, tuple[str, str]],
    choices: Sequence[Mapping[str, str]],
    states_for: Callable[[LightUniforms], list[HostState]],
    spaces_for: Callable[[LightUniforms], list[LightSpace]],
    deadline: float,
) -> Roles:
    """`roles` with the choice (uniform -> role) under which `exercise`'s capture checks score
    best, each such uniform with why. The first choice (all left unset) wins ties: a role is
    given only where it explains more of the outputs."""
    scored = []
    for choice in choices:
        lights = lights_from_roles({**roles, **{name: (role, "") for name, role in choice.items()}})
        best = max(
            _capture_score(ref, program, exercise, lights, space, states_for(lights), deadline)
            for space in spaces_for(lights)
        )
        scored.append((best, choice))
    unset = scored[0][0]
    score, choice = max(scored, key=lambda found: found[0])  # the first of the best
    if not choice or score <= unset:
        return dict(roles)
    why = Message(
        "no name says: set so, exercise {number}'s captures earn {score} points, against {unset} left unset",
        number=exercise.number,
        score=round(score, 2),
        unset=round(unset, 2),
    )
    return {**roles, **{name: (role, why) for name, role in choice.items()}}


def _capture_score(
    ref: ReferenceSide,
    program: CompiledProgram,
    exercise: Exercise,
    lights: LightUniforms,
    space: LightSpace,
    states: list[HostState],
    deadline: float,
) -> float:
    """The points of `exercise`'s capture checks with the program's uniforms set as `lights`."""
    run = StudentRun(program, lights, space, Captures(keep_images=False))
    return sum(
        capture_check(ref, exercise, check, states, run, deadline)[0].score
        for check in exercise.checks
        if check.kind == "capture"
    )
