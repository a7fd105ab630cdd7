"""Finding the shaders in a student's repository (no GL: only files)."""

from __future__ import annotations

from pathlib import Path

import pytest

from grader import InvalidSubmission, InvalidWidget, UnknownExercise
from grader.submission.discover import find_submission, load_widget_file

EXERCISES = (1, 2, 3, 4, 5, 6)


def touch(root: Path, *names: str) -> None:
    for name in names:
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("#version 330 core\n")


def plan(submission) -> list[tuple[str, tuple[int, ...]]]:
    return [(s.name, s.exercises) for s in submission.shaders]


def test_a_file_is_graded_on_the_chosen_exercises(tmp_path):
    touch(tmp_path, "mine.vert")
    submission = find_submission(tmp_path / "mine.vert", EXERCISES, (2,))
    assert plan(submission) == [("mine.vert", (2,))] and not submission.is_folder


def test_exn_files_anywhere_and_the_skeleton_for_the_rest(tmp_path):
    touch(
        tmp_path,
        "lab/ex1.vert",
        "lab/Ex2.vert",
        "lab/shaders/basicLlumShader.vert",
        "lab/shaders/basicShader.frag",
    )
    (tmp_path / "widget.json").write_text("{}")
    submission = find_submission(tmp_path, EXERCISES)
    assert plan(submission) == [
        ("lab/ex1.vert", (1,)),
        ("lab/Ex2.vert", (2,)),
        ("lab/shaders/basicLlumShader.vert", (3, 4, 5, 6)),
    ]
    assert submission.widget == tmp_path / "widget.json"


def test_chosen_exercises_limit_the_files(tmp_path):
    touch(tmp_path, "ex1.vert", "ex2.vert", "ex3.vert")
    assert plan(find_submission(tmp_path, EXERCISES, (3, 1))) == [("ex3.vert", (3,)), ("ex1.vert", (1,))]
    with pytest.raises(UnknownExercise, match="no ex5.vert"):
        find_submission(tmp_path, EXERCISES, (5,))


def test_only_exn_files_grade_only_those_exercises(tmp_path):
    touch(tmp_path, "ex4.vert", "ex9.vert")
    assert plan(find_submission(tmp_path, EXERCISES)) == [("ex4.vert", (4,))]


def test_hidden_and_build_folders_are_skipped(tmp_path):
    touch(tmp_path, ".git/ex1.vert", "build/ex1.vert", ".venv/x/ex1.vert", "src/ex1.vert")
    assert plan(find_submission(tmp_path, EXERCISES)) == [("src/ex1.vert", (1,))]


def test_the_shallowest_file_wins_and_a_tie_is_an_error(tmp_path):
    touch(tmp_path, "ex1.vert", "old/ex1.vert")
    assert plan(find_submission(tmp_path, EXERCISES)) == [("ex1.vert", (1,))]
    touch(tmp_path, "a/ex2.vert", "b/ex2.vert")
    with pytest.raises(InvalidSubmission, match="two ex2.vert files: a/ex2.vert and b/ex2.vert"):
        find_submission(tmp_path, EXERCISES)


def test_a_lone_shader_covers_every_exercise_as_in_a_batch(tmp_path):
    touch(tmp_path, "shader.vert", "README.md")
    (only,) = find_submission(tmp_path, EXERCISES).shaders
    assert only.name == "shader.vert" and only.exercises == tuple(sorted(EXERCISES))


def test_nothing_to_grade_says_what_to_name_the_files(tmp_path):
    touch(tmp_path, "one.vert", "two.vert", "README.md")
    with pytest.raises(InvalidSubmission, match="ex1.vert ... ex6.vert, or keep the skeleton's shaders/"):
        find_submission(tmp_path, EXERCISES)
    with pytest.raises(InvalidSubmission, match="cannot read"):
        find_submission(tmp_path / "missing", EXERCISES)


def test_a_widget_file_names_itself_in_its_errors(tmp_path):
    widget = tmp_path / "widget.json"
    widget.write_text('{"key_moves": {"K": [1, 2]}}')
    with pytest.raises(InvalidWidget, match=r"widget.json: key_moves.K must be a list of 3 numbers"):
        load_widget_file(widget)
