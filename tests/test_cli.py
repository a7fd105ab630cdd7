"""The command line: exit 0 whenever grading ran, 2 with one line for a usage error."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import ROOT, SHADERS, free_loopback_port

GRADER = [sys.executable, "-m", "grader.cli"]


def run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*GRADER, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_grade_json_for_a_compile_error_exits_0():
    result = run(
        "grade", str(SHADERS / "mistakes" / "compile_error_semicolon.vert"), "-e", "1", "--format", "json"
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["compile"]["ok"] is False and report["score"] == 0
    assert report["exercises"][0]["exercise"] == 1


def test_grade_text_writes_images(tmp_path):
    widget = tmp_path / "widget.json"
    widget.write_text(
        json.dumps(
            {"floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100}}
        )
    )
    result = run(
        "grade",
        str(ROOT / "reference_shaders" / "ex3.vert"),
        "-e",
        "3",
        "--widget",
        str(widget),
        "--images",
        str(tmp_path / "img"),
        "--seed",
        "5",
    )
    assert result.returncode == 0, result.stderr
    assert "10 / 10 points" in result.stdout
    assert sorted(p.name for p in (tmp_path / "img").iterdir()) == [
        "ex3_difference.png",
        "ex3_reference.png",
        "ex3_student.png",
    ]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["grade", "no/such/file.vert"], "cannot read"),
        (["grade", str(SHADERS / "correct" / "ex6_final.vert"), "-e", "9"], "unknown exercise 9"),
        (
            ["grade", str(SHADERS / "correct" / "ex6_final.vert"), "--widget", str(ROOT / "pyproject.toml")],
            "not valid JSON",
        ),
    ],
)
def test_usage_errors_exit_2_with_one_line(args, words):
    result = run(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], result.stderr


def test_an_oversized_shader_is_a_usage_error(tmp_path):
    big = tmp_path / "big.vert"
    big.write_text("#version 330 core\n" + "// padding\n" * 30000)
    result = run("grade", str(big))
    assert result.returncode == 2 and "larger than the limit of 262144 bytes" in result.stderr


def test_a_hanging_draw_is_killed_and_answered(tmp_path):
    """The worker is killed when one draw outlives the limit; the command still answers."""
    result = run(
        "grade",
        str(SHADERS / "mistakes" / "endless_loop_accumulate.vert"),
        "-e",
        "1",
        "--time-limit",
        "0.5",
        "--format",
        "json",
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["status"] == "timeout"


def test_exercises_lists_checks():
    result = run("exercises")
    listing = json.loads(result.stdout)
    assert [e["exercise"] for e in listing] == [1, 2, 3, 4, 5, 6]
    assert all(sum(c["points"] for c in e["checks"]) == 10 for e in listing)


def test_a_broken_teacher_file_is_one_line_and_exit_2(monkeypatch):
    from click.testing import CliRunner

    import grader.submit
    from grader.cli import main
    from grader.errors import SceneError

    def broken(settings):
        raise SceneError("scenes/exercises/ex1.toml: Expected '=' after a key (line 3)")

    monkeypatch.setattr(grader.submit, "exercise_table", broken)
    result = CliRunner().invoke(main, ["grade", str(ROOT / "examples" / "broken" / "ex2.vert")])
    assert result.exit_code == 2
    assert result.output.strip() == "grader: scenes/exercises/ex1.toml: Expected '=' after a key (line 3)"


def test_a_bug_in_the_grader_is_exit_3_with_its_traceback(monkeypatch, caplog):
    from click.testing import CliRunner

    import grader.submit
    from grader.cli import main

    def bug(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(grader.submit, "prepare", bug)
    monkeypatch.setattr(grader.cli, "grade_submission", grader.submit.grade_submission)
    result = CliRunner().invoke(main, ["grade", str(ROOT / "examples" / "broken" / "ex2.vert")])
    assert result.exit_code == 3 and "nothing was graded" in result.output
    (record,) = [r for r in caplog.records if r.name == "grader"]
    assert record.exc_info is not None and "ZeroDivisionError: a bug" in caplog.text


def test_a_broken_model_is_a_usage_error_not_a_zero(tmp_path):
    model = tmp_path / "Patricio.obj"
    model.write_text("v 0 0 0\n")  # no faces
    result = run("grade", str(ROOT / "examples" / "broken" / "ex2.vert"), "--model", str(model))
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith("grader: ") and len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "120%"])
def test_min_score_must_be_a_number_in_range(value):
    result = run("grade", str(ROOT / "examples" / "broken" / "ex2.vert"), "--min-score", value)
    assert result.returncode == 2 and "--min-score" in result.stderr


def _broken_scenes(tmp_path, name: str, extra: str):
    import shutil

    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "scenes", scenes)
    with (scenes / name).open("a", encoding="utf-8") as file:
        file.write(extra)
    return scenes


@pytest.mark.parametrize(
    ("name", "extra", "words"),
    [
        ("mistakes.toml", "\n[[mistake]]\nid = 3\n", "mistakes.toml: mistake"),
        ("scene.toml", "\nradius = 'x'\n", "scene.toml: interface.radius"),
    ],
)
def test_a_broken_course_file_stops_grade_batch_and_serve_at_start(tmp_path, name, extra, words):
    """A course's own scenes (GRADER_SCENES) with a broken known-mistakes or scene file: one
    line and exit 2 before anything is graded, and the service does not start."""
    import os

    env = {**os.environ, "GRADER_SCENES": str(_broken_scenes(tmp_path, name, extra))}
    shader = str(ROOT / "examples" / "broken" / "ex2.vert")
    for args in (
        ["grade", shader],
        ["batch", str(ROOT / "examples"), "--out", str(tmp_path / "r.csv")],
        ["serve", "--port", str(free_loopback_port())],
    ):
        result = subprocess.run([*GRADER, *args], capture_output=True, text=True, timeout=60, env=env)
        assert result.returncode == 2, (args, result.stderr)
        assert result.stderr.startswith("grader: ") and words in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert not (tmp_path / "r.csv").exists()


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--seed", "x"], "grader: grade: Invalid value for '--seed': 'x' is not a valid integer."),
        (["--seed", str(2**63)], "grader: --seed must be between 0 and 9223372036854775807"),
        (["--time-limit", "-1"], "grader: --time-limit must be positive, got -1"),
        (["--format", "nope"], "grader: grade: Invalid value for '--format'"),
        (["--bogus"], "grader: grade: No such option '--bogus'"),
        (["--seed", "-5"], "grader: --seed must be between 0"),
    ],
)
def test_a_bad_option_is_one_line_naming_it(args, words):
    result = run("grade", str(ROOT / "examples" / "broken" / "ex2.vert"), *args)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith(words) and len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_prairielearn_gets_results_when_an_option_is_bad_or_the_grader_fails(tmp_path, monkeypatch):
    out = tmp_path / "results.json"
    shader = str(ROOT / "examples" / "broken" / "ex2.vert")
    result = run("grade", shader, "-e", "x", "--format=prairielearn", "--out", str(out))
    assert result.returncode == 2
    written = json.loads(out.read_text())
    assert written["gradable"] is False and "--exercise" in written["message"]

    from click.testing import CliRunner

    import grader.submit
    from grader.cli import main

    def bug(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(grader.submit, "prepare", bug)
    monkeypatch.setattr(grader.cli, "grade_submission", grader.submit.grade_submission)
    failed = CliRunner().invoke(main, ["grade", shader, "--format", "prairielearn"])
    assert failed.exit_code == 3
    answer = json.loads(failed.output.splitlines()[0])
    assert answer["gradable"] is False and "grader itself failed" in answer["message"]


def test_batch_into_a_missing_folder_is_refused_before_grading(tmp_path):
    result = run("batch", str(ROOT / "examples"), "--out", str(tmp_path / "nowhere" / "r.csv"))
    assert result.returncode == 2 and "is not a folder" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
