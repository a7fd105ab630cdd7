"""The corpus of student-like shaders in scenes/corpus: correct rewrites get full marks;
shaders with one mistake lose at least a tenth of the exercise's points and are told which."""

from __future__ import annotations

import pytest

from conftest import grade_file, load_corpus

CORPUS = load_corpus()
CORRECT = [e for e in CORPUS if e.expect == "full"]
MISTAKES = [e for e in CORPUS if e.expect == "mistake"]


@pytest.mark.parametrize("entry", CORRECT, ids=[e.file for e in CORRECT])
def test_correct_rewrite_gets_full_marks(grader, entry):
    report = grade_file(grader, entry.path, entry.exercises, entry.widget)
    failed = [(e.exercise, c.name, c.message) for e in report.exercises for c in e.checks if not c.passed]
    assert failed == [], entry.note
    assert report.score == report.max_score


@pytest.mark.parametrize("entry", MISTAKES, ids=[e.file for e in MISTAKES])
def test_mistake_loses_points_and_is_named(grader, entry):
    report = grade_file(grader, entry.path, entry.exercises, entry.widget)
    for exercise in report.exercises:
        assert exercise.score <= exercise.max_score * 0.9, (exercise.exercise, entry.note)
    if entry.mistake == "compile_error":
        assert report.status == "compile_error"
        assert report.compile.errors and report.compile.errors[0]["line"]
        return
    if entry.mistake == "endless_loop" and report.status == "timeout":
        assert any(f.kind == "timeout" for f in report.findings)
        return
    accepted = {entry.mistake, *entry.also_accept}
    for exercise in report.exercises:
        assert exercise.mistake is not None, (exercise.exercise, entry.note)
        named = {exercise.mistake.id, *exercise.mistake.alternatives}
        assert named & accepted, (exercise.exercise, exercise.mistake.id, entry.note)
