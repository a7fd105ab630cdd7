"""The grades are right: the reference shaders agree with the independent float64 model on
every variant, and every mutant of a reference that computes something else loses points."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import grade_text, reference
from grader import parse_widget
from grader.engine.scene import OBJECTS
from grader.oracle import branch_slack
from grader.selfcheck.mutants import CORRECT_WIDGET, derive_mutants, run_mutants


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5, 6])
def test_reference_shaders_agree_with_the_oracle(grader, number):
    exercise = grader.exercises[number]
    worst_color = worst_position = 0.0
    for state in grader.states(exercise, parse_widget(CORRECT_WIDGET), grader.settings.seed):
        for obj in OBJECTS:
            colors, positions = grader.known_outputs(exercise.reference_source, state, obj)
            lighting = grader.lighting(state, obj)
            defined = np.isfinite(lighting.color).all(axis=1)
            # On a branch of the formula (dot(N, L) or dot(R, V) within 1e-6 of 0), float32 and
            # float64 may take different sides: by as much as the sample's sensitivity says.
            beyond = np.abs(colors - lighting.color).max(axis=1) - branch_slack(lighting)
            worst_color = max(worst_color, float(beyond[defined].max()))
            scale = 1.0 + np.abs(lighting.position[:, 3:])
            worst_position = max(worst_position, float((np.abs(positions - lighting.position) / scale).max()))
    assert worst_color < 1e-4
    assert worst_position < 1e-5


def test_mutants_cover_the_operators_the_issue_names():
    operators = {m.operator for m in derive_mutants(reference(2))}
    assert operators >= {
        "drop_term",
        "reflect_sign",
        "drop_normalize",
        "drop_view_on_light",
        "normal_matrix",
        "flip_comparison",
        "swap_materials",
        "fix_exponent",
        "drop_guard",
    }


def test_every_non_equivalent_mutant_is_killed(grader):
    results = run_mutants(grader)
    survivors = [(r.exercise, r.mutant.description) for r in results if r.verdict == "survivor"]
    assert survivors == []
    equivalent = [r for r in results if r.verdict == "equivalent"]
    assert all(r.reason for r in equivalent)
    guard = [r for r in equivalent if r.mutant.description == "drop the matshin == 0 guard"]
    assert guard and "matspec != 0 and matshin = 0" in guard[0].reason
    assert sum(r.verdict == "killed" for r in results) >= 100


def test_a_mutant_equivalent_here_is_caught_where_it_matters(grader):
    """Dropping the matshin == 0 guard only shows with matspec != 0 and matshin = 0: a floor
    material like that makes exercise 3 catch it."""
    text = reference(3).replace(" || (matshin == 0)", "")
    widget = {"floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 0}}
    correct = grade_text(grader, reference(3), [3], widget)
    mutant = grade_text(grader, text, [3], widget)
    floor = {c.name: c for c in mutant.exercises[0].checks}["floor_wall"]
    assert {c.name: c for c in correct.exercises[0].checks}["floor_wall"].passed
    assert not floor.passed
