"""The one discovery rule (no GL: only files): which file is graded for which exercise, for a
folder, a student of a class and a shader handed in alone alike."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from grader import HandIn, InvalidSubmission, InvalidWidget, Plan, Settings, UnknownExercise, load_widget_file
from grader.submission.discover import plan
from grader.submit import prepare

EXERCISES = (1, 2, 3, 4, 5, 6)
LIMIT = 256 * 1024
SHADER = b"#version 330 core\nvoid main() {}\n"
WIDGET = {"key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}


def planned(files: dict[str, bytes], chosen: tuple[int, ...] = ()) -> Plan:
    return plan(HandIn(files, "ana"), EXERCISES, chosen, LIMIT)


def graded(found: Plan) -> list[tuple[str, tuple[int, ...]]]:
    return [(s.name, s.exercises) for s in found.shaders if s.text is not None]


def reasons(found: Plan) -> list[str]:
    return [*found.problems, *(s.problem for s in found.shaders if s.text is None)]


def touch(root: Path, *names: str) -> None:
    for name in names:
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(SHADER)


def test_a_shader_alone_is_graded_on_the_chosen_exercises_or_the_one_its_name_says():
    alone = plan(HandIn.shader(SHADER, "ex2.vert"), EXERCISES, (5, 1), LIMIT)
    assert graded(alone) == [("ex2.vert", (5, 1))] and alone.single
    assert graded(plan(HandIn.shader(SHADER, "Ex2.vert"), EXERCISES, (), LIMIT)) == [("Ex2.vert", (2,))]
    assert graded(plan(HandIn.shader(SHADER, "ex9.vert"), EXERCISES, (), LIMIT)) == [("ex9.vert", EXERCISES)]
    assert graded(plan(HandIn.shader(SHADER, "mine.vert"), EXERCISES, (), LIMIT)) == [
        ("mine.vert", EXERCISES)
    ]


def test_exercise_files_are_graded_for_their_exercise():
    found = planned({"ex2.vert": SHADER, "EX5.VERT": SHADER})
    assert graded(found) == [("ex2.vert", (2,)), ("EX5.VERT", (5,))] and found.problems == ()


def test_a_lone_shader_covers_the_exercises_no_exercise_file_covers():
    assert graded(planned({"phong.vert": SHADER})) == [("phong.vert", EXERCISES)]
    assert graded(planned({"ex1.vert": SHADER, "final.vert": SHADER})) == [
        ("ex1.vert", (1,)),
        ("final.vert", (2, 3, 4, 5, 6)),
    ]


def test_exercise_files_anywhere_and_the_skeleton_for_the_rest():
    found = planned(
        {
            "lab/ex1.vert": SHADER,
            "lab/Ex2.vert": SHADER,
            "lab/shaders/basicLlumShader.vert": SHADER,
            "other.vert": SHADER,
            "widget.json": b"{}",
        }
    )
    assert graded(found) == [
        ("lab/ex1.vert", (1,)),
        ("lab/Ex2.vert", (2,)),
        ("lab/shaders/basicLlumShader.vert", (3, 4, 5, 6)),
    ]
    assert found.widget_name == "widget.json"


def test_a_student_whose_files_sit_in_a_sub_folder_is_found():
    assert graded(planned({"shaders/basicLlumShader.vert": SHADER})) == [
        ("shaders/basicLlumShader.vert", EXERCISES)
    ]
    assert graded(planned({"src/ex1.vert": SHADER})) == [("src/ex1.vert", (1,))]


def test_a_folder_named_for_exercises_serves_them():
    # One file often serves several exercises: folders named Ex2_3_4, Ex5_6 (real hand-ins).
    skeleton = "shaders/basicLlumShader.vert"
    found = planned(
        {
            f"Ex1/{skeleton}": SHADER,
            f"Ex2_3_4/{skeleton}": SHADER,
            f"Ex5-6/{skeleton}": SHADER,
            "ex4.vert": SHADER,
        }
    )
    assert graded(found) == [
        (f"Ex1/{skeleton}", (1,)),
        (f"Ex2_3_4/{skeleton}", (2, 3)),
        ("ex4.vert", (4,)),
        (f"Ex5-6/{skeleton}", (5, 6)),
    ]
    assert found.problems == ()
    spanish = planned(
        {"Ejercicio_2/phong.vert": SHADER, "exercici 5/final.vert": SHADER, "notes/a.vert": SHADER}
    )
    assert graded(spanish) == [
        ("Ejercicio_2/phong.vert", (2,)),
        ("exercici 5/final.vert", (5,)),
        ("notes/a.vert", (1, 3, 4, 6)),
    ]
    unknown = planned({"Ex9/shaders/basicLlumShader.vert": SHADER})
    assert graded(unknown) == [("Ex9/shaders/basicLlumShader.vert", EXERCISES)]
    tie = planned({"Ex2/a.vert": SHADER, "Ex2_3/b.vert": SHADER})
    assert "two folders for exercise 2: Ex2 and Ex2_3" in tie.problems


def test_chosen_exercises_limit_the_files():
    found = planned({"ex1.vert": SHADER, "ex2.vert": SHADER, "ex3.vert": SHADER}, (3, 1))
    assert graded(found) == [("ex3.vert", (3,)), ("ex1.vert", (1,))]
    missing = planned({"ex1.vert": SHADER}, (5,))
    assert graded(missing) == [] and "no ex5.vert" in missing.problems[0]


def test_the_shallowest_file_wins_and_a_tie_is_said():
    assert graded(planned({"ex1.vert": SHADER, "old/ex1.vert": SHADER})) == [("ex1.vert", (1,))]
    tie = planned({"a/ex2.vert": SHADER, "b/ex2.vert": SHADER, "ex1.vert": SHADER})
    assert graded(tie) == [("ex1.vert", (1,))]
    assert "two ex2.vert files: a/ex2.vert and b/ex2.vert; keep one" in tie.problems


def test_the_widget_applies_to_all_the_files():
    found = planned({"ex3.vert": SHADER, "ex6.vert": SHADER, "widget.json": json.dumps(WIDGET).encode()})
    assert found.widget == {"key_moves": {"K": [-0.1, 0.0, 0.0], "L": [0.1, 0.0, 0.0]}}
    jobs = prepare(HandIn({"ex3.vert": SHADER, "widget.json": json.dumps(WIDGET).encode()}), Settings()).jobs
    assert [job.widget for job in jobs if job is not None] == [found.widget]


@pytest.mark.parametrize(
    ("files", "readable", "words"),
    [
        ({}, [], "no .vert file"),
        ({"a.vert": SHADER, "b.vert": SHADER}, [], "cannot tell which shader to grade among a.vert, b.vert"),
        ({"ex9.vert": SHADER}, [], "there is no exercise 9"),
        ({"ex1.vert": b"", "ex2.vert": SHADER}, ["ex2.vert"], "ex1.vert is empty"),
        ({"ex1.vert": b"\x00\x01\x02"}, [], "binary"),
        ({"ex1.vert": "caf\u00e9".encode("latin-1")}, [], "not UTF-8"),
        ({"ex1.vert": b"x" * (LIMIT + 1)}, [], "larger than the limit"),
        (
            {"ex1.vert": SHADER, "widget.json": b"{oops"},
            ["ex1.vert"],
            "widget.json: the widget values are not",
        ),
        ({"ex1.vert": SHADER, "widget.json": b'{"colour": 1}'}, ["ex1.vert"], "unknown key 'colour'"),
        ({"ex1.vert": SHADER, "widget.json": b"\xff\xfe"}, ["ex1.vert"], "widget.json is not UTF-8 text"),
        ({"ex1.vert": SHADER, "x.vert": SHADER, "y.vert": SHADER}, ["ex1.vert"], "cannot tell which"),
    ],
)
def test_what_cannot_be_graded_is_said_and_the_rest_graded(files, readable, words):
    found = planned(files)
    assert [name for name, _ in graded(found)] == readable
    assert any(words in r for r in reasons(found)), reasons(found)


def test_a_plan_survives_a_round_trip_through_json():
    found = planned(
        {"ex1.vert": SHADER, "ex2.vert": b"", "final.vert": SHADER, "widget.json": b'{"oops": 1}'}
    )
    assert Plan.from_dict(json.loads(json.dumps(found.to_dict()))) == found


def test_a_folder_is_read_as_its_files_less_hidden_and_build_folders(tmp_path):
    touch(tmp_path, ".git/ex1.vert", "build/ex1.vert", ".venv/x/ex1.vert", "src/ex1.vert", "README.md")
    handed_in = HandIn.from_path(tmp_path, LIMIT)
    assert sorted(handed_in.files) == ["src/ex1.vert"] and not handed_in.single
    assert HandIn.from_path(tmp_path / "src" / "ex1.vert", LIMIT).single
    with pytest.raises(InvalidSubmission, match="cannot read"):
        HandIn.from_path(tmp_path / "missing", LIMIT)


def test_nothing_to_grade_is_the_callers_error_and_says_what_to_name_the_files():
    with pytest.raises(InvalidSubmission, match="ex1.vert ... ex6.vert, or keep the skeleton's shaders/"):
        prepare(HandIn({"one.vert": SHADER, "two.vert": SHADER}, "repo"), Settings())
    with pytest.raises(InvalidSubmission, match="is empty"):
        prepare(HandIn.shader(b"  \n", "ex1.vert"), Settings())
    with pytest.raises(UnknownExercise, match="unknown exercise 9"):
        prepare(HandIn.shader(SHADER, "ex1.vert"), Settings(), exercises=[9])


def test_a_widget_file_names_itself_in_its_errors(tmp_path):
    widget = tmp_path / "widget.json"
    widget.write_text('{"key_moves": {"K": [1, 2]}}')
    with pytest.raises(InvalidWidget, match=r"widget.json: key_moves.K must be a list of 3 numbers"):
        load_widget_file(widget)


def test_folder_names_that_are_ranges_or_odd_never_break_discovery():
    for name, numbers in [("Ex1-2-3", (1, 2, 3)), ("Ex 1 - 2", (1, 2)), ("Ex1--2", (1, 2)), ("Ej3-1", (3,))]:
        assert graded(planned({f"{name}/main.vert": SHADER, "ex4.vert": SHADER}, tuple(numbers))) == [
            (f"{name}/main.vert", numbers)
        ]


def test_links_and_dot_files_are_not_read(tmp_path):
    (tmp_path / "repo").mkdir()
    (tmp_path / "secret.vert").write_bytes(SHADER)
    (tmp_path / "repo" / "ex1.vert").symlink_to(tmp_path / "secret.vert")  # could be the reference
    (tmp_path / "repo" / "main.vert").write_bytes(SHADER)
    (tmp_path / "repo" / "._main.vert").write_bytes(b"\x00\x05\x16\x07 AppleDouble")
    handed_in = HandIn.from_path(tmp_path / "repo", LIMIT)
    assert sorted(handed_in.files) == ["main.vert"]


def test_two_widget_files_at_one_depth_are_said():
    found = planned({"a/widget.json": b"{}", "b/widget.json": b"{}", "ex1.vert": SHADER})
    assert found.widget_name is None
    assert any(
        "two widget.json files" in p and "a/widget.json and b/widget.json" in p for p in found.problems
    )


def test_unused_candidates_raise_no_false_alarm():
    files = {f"ex{n}.vert": SHADER for n in EXERCISES} | {"a/x.vert": SHADER, "b/y.vert": SHADER}
    assert not any("cannot tell" in p for p in planned(files).problems)
