"""Every shape of submission students hand in, through every way in: `grader grade FOLDER`,
`grader batch` (a class folder), a class zip, Gradescope's run_autograder and PrairieLearn
(`grader grade --format prairielearn`). Each finds the same files for the same exercises by the
one discovery rule, says what it could not grade, and writes a usable result."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from conftest import REFERENCES, ROOT
from grader import LocalRunner, discover_class, grade_class, read_class_zip, run_autograder

GRADER = [sys.executable, "-m", "grader.cli"]
LAMBERT = (REFERENCES / "ex1.vert").read_bytes()
ALL = (1, 2, 3, 4, 5, 6)


@dataclass(frozen=True)
class Shape:
    name: str
    files: dict[str, bytes]
    graded: dict[str, tuple[int, ...]]
    """file -> exercises it is graded on; empty when nothing can be graded."""
    said: str = ""
    """Words the result must carry about what was not graded."""


SHAPES = [
    Shape("exN.vert in a sub-folder", {"src/ex1.vert": LAMBERT}, {"src/ex1.vert": (1,)}),
    Shape(
        "the skeleton's shader",
        {"lab/shaders/basicLlumShader.vert": LAMBERT, "lab/shaders/basicShader.frag": b"x"},
        {"lab/shaders/basicLlumShader.vert": ALL},
    ),
    Shape("one lone .vert anywhere", {"work/phong.vert": LAMBERT}, {"work/phong.vert": ALL}),
    Shape(
        "two unnamed shaders",
        {"a.vert": LAMBERT, "b.vert": LAMBERT},
        {},
        "cannot tell which shader to grade among a.vert, b.vert",
    ),
    Shape(
        "widget.json in a sub-folder",
        {"ex1.vert": LAMBERT, "qt/widget.json": b'{"key_moves": {"K": [-0.2, 0, 0], "L": [0.2, 0, 0]}}'},
        {"ex1.vert": (1,)},
    ),
    Shape("nothing at all", {"README.md": b"I did not finish"}, {}, "no .vert file"),
    Shape(
        "a bad widget.json",
        {"ex1.vert": LAMBERT, "widget.json": b"{oops"},
        {"ex1.vert": (1,)},
        "graded without widget values",
    ),
]


def lay_out(root: Path, files: dict[str, bytes]) -> Path:
    for name, data in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_bytes(data)
    return root


def exercises_of(graded: dict[str, tuple[int, ...]]) -> set[int]:
    return {n for numbers in graded.values() for n in numbers}


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*GRADER, *args], capture_output=True, text=True, timeout=120, cwd=ROOT)


@pytest.mark.slow
@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
def test_grader_grade_folder(shape: Shape, tmp_path):
    result = cli("grade", str(lay_out(tmp_path / "repo", shape.files)), "--format", "json")
    if not shape.graded:
        assert result.returncode == 2 and shape.said in result.stderr and result.stdout == ""
        return
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    graded = {s["file"]: tuple(e["exercise"] for e in s["exercises"]) for s in data["shaders"]}
    assert graded == shape.graded
    assert shape.said in " ".join(data.get("problems", []))
    if "qt/widget.json" in shape.files:
        assert data["widget"] == "qt/widget.json"


@pytest.mark.slow
@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
def test_prairielearn(shape: Shape, tmp_path):
    out = tmp_path / "results" / "results.json"
    student = lay_out(tmp_path / "student", shape.files)
    result = cli("grade", str(student), "--format", "prairielearn", "--out", str(out), "-e", "1")
    assert result.returncode == 0, result.stderr  # whatever was handed in, PrairieLearn gets results
    data = json.loads(out.read_text())
    assert shape.said in data["message"]
    if shape.graded:
        assert data["gradable"] is True and data["score"] == 1.0 and data["tests"]
    else:
        assert data["gradable"] is False and data["format_errors"] and data["tests"] == []
        return
    # Without -e: the same files, on the same exercises, as the other ways in find.
    result = cli("grade", str(student), "--format", "prairielearn", "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert {int(t["name"].split(":")[0].removeprefix("Exercise ")) for t in data["tests"]} == exercises_of(
        shape.graded
    )
    for file in shape.graded:
        assert f"{file}: " in data["output"]


@pytest.mark.slow
def test_prairielearn_compile_error_is_not_gradable(tmp_path):
    out = tmp_path / "results.json"
    student = lay_out(tmp_path / "student", {"ex1.vert": b"#version 330 core\nvoid main() { x }\n"})
    result = cli("grade", str(student), "--format", "prairielearn", "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert data["gradable"] is False and "line 2" in data["format_errors"][0]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
def test_a_class_folder_and_a_class_zip(shape: Shape, tmp_path, grader):
    lay_out(tmp_path / "class" / "ana", shape.files)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, data in shape.files.items():
            archive.writestr(f"class/ana/{name}", data)
    for students in (
        discover_class(tmp_path / "class", grader.settings),
        read_class_zip(buffer.getvalue(), grader.settings),
    ):
        (row,) = grade_class(students, LocalRunner(grader))
        assert row.student == "ana"
        assert {f["file"]: tuple(f["exercises"]) for f in row.files} == shape.graded
        assert shape.said in row.message
        assert row.status == ("graded" if shape.graded else "invalid")
        graded = {n for n, score in row.scores.items() if score is not None}
        assert graded == exercises_of(shape.graded)


@pytest.mark.slow
@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
def test_gradescope(shape: Shape, tmp_path, capfd):
    root = tmp_path / "autograder"
    lay_out(root / "submission", shape.files)
    data = run_autograder(root)
    assert json.loads((root / "results" / "results.json").read_text()) == data
    tags = {int(tag.split()[1]) for t in data["tests"] for tag in t["tags"] if tag.startswith("exercise ")}
    assert tags == exercises_of(shape.graded)
    assert shape.said in data["output"]
    if not shape.graded:
        assert data["score"] == 0 and "Nothing was graded" in data["output"]
    assert capfd.readouterr().err == ""  # no stray warnings in what Gradescope shows


@pytest.mark.slow
def test_a_lone_exercise_file_means_its_exercise_on_the_command_line(tmp_path):
    shader = tmp_path / "ex1.vert"
    shader.write_bytes(LAMBERT)
    result = cli("grade", str(shader), "--format", "json", "--min-score", "80%")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert [e["exercise"] for e in data["exercises"]] == [1] and data["score"] == 10
    both = json.loads(cli("grade", str(shader), "--format", "json", "-e", "1", "-e", "2").stdout)
    assert [e["exercise"] for e in both["exercises"]] == [1, 2]


@pytest.mark.slow
def test_standard_input_is_a_shader():
    result = subprocess.run(
        [*GRADER, "grade", "-", "-e", "1", "--format", "json"],
        input=LAMBERT,
        capture_output=True,
        timeout=120,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["score"] == 10


@pytest.mark.slow
def test_a_grader_failure_exits_3_and_is_no_grade(tmp_path):
    # A worker that cannot start (its address space far too small) is the grader's fault.
    shader = tmp_path / "ex1.vert"
    shader.write_bytes(LAMBERT)
    env = {**os.environ, "GRADER_WORKER_MEMORY_MB": "60"}
    result = subprocess.run(
        [*GRADER, "grade", str(shader)], capture_output=True, text=True, timeout=120, cwd=ROOT, env=env
    )
    assert result.returncode == 3
    assert "[error]" in result.stdout and "this is not a grade" in result.stderr


@pytest.mark.slow
def test_gradescope_records_no_zero_when_the_grader_fails(tmp_path):
    from grader import Settings

    root = tmp_path / "autograder"
    lay_out(root / "submission", {"ex1.vert": LAMBERT})
    data = run_autograder(root, settings=Settings(worker_memory_mb=60))  # no worker can start
    assert "score" not in data and data["tests"] == []
    assert "was not graded" in data["output"]
    assert json.loads((root / "results" / "results.json").read_text()) == data


@pytest.mark.slow
def test_gradescope_records_no_zero_for_a_teachers_bad_setting(tmp_path, monkeypatch):
    root = tmp_path / "autograder"
    lay_out(root / "submission", {"ex1.vert": LAMBERT})
    monkeypatch.setenv("GRADER_TIME_LIMIT", "abc")
    data = run_autograder(root)
    assert "score" not in data and "GRADER_TIME_LIMIT" in data["output"] and "teacher" in data["output"]


@pytest.mark.slow
def test_prairielearn_gets_results_for_a_bad_setting_too(tmp_path):
    out = tmp_path / "no" / "such" / "results.json"
    env = {**os.environ, "GRADER_TIME_LIMIT": "abc"}
    result = subprocess.run(
        [*GRADER, "grade", str(REFERENCES / "ex1.vert"), "--format", "prairielearn", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        env=env,
    )
    assert result.returncode == 2 and "GRADER_TIME_LIMIT" in result.stderr
    data = json.loads(out.read_text())
    assert data["gradable"] is False and "GRADER_TIME_LIMIT" in data["message"]


def _class_of_every_shape(root: Path) -> Path:
    """A class with one student per shape, students named by their shape's position."""
    for number, shape in enumerate(SHAPES):
        lay_out(root / f"s{number}", shape.files)
    return root


def _check_rows(rows: dict[str, dict]) -> None:
    for number, shape in enumerate(SHAPES):
        row = rows[f"s{number}"]
        assert {f["file"]: tuple(f["exercises"]) for f in row["files"]} == shape.graded, shape.name
        assert shape.said in row["message"], shape.name
        assert row["status"] == ("graded" if shape.graded else "invalid"), shape.name


@pytest.mark.slow
def test_the_grader_batch_command_with_every_shape(tmp_path):
    out, data = tmp_path / "results.csv", tmp_path / "results.json"
    folder = _class_of_every_shape(tmp_path / "class")
    result = cli("batch", str(folder), "--out", str(out), "--json", str(data), "--jobs", "1")
    assert result.returncode == 0, result.stderr
    _check_rows({r["student"]: r for r in json.loads(data.read_text())})
    assert len(out.read_text().splitlines()) == 1 + len(SHAPES)


def test_post_batch_and_the_upload_page_with_every_shape(tmp_path):
    """The service's two ways in for zips: a class (POST /batch, each student's row) and one
    student's work (POST /, the page naming each shader graded or saying why none was)."""
    from fastapi.testclient import TestClient

    from conftest import FakePool, class_zip
    from grader import Settings
    from grader.service import ServiceSettings, create_app

    settings = ServiceSettings(data_dir=tmp_path / "data", token="t0ken", workers=1)
    students = {f"s{n}": shape.files for n, shape in enumerate(SHAPES)}
    with TestClient(create_app(settings, pool=FakePool(Settings()))) as client:
        auth = {"Authorization": "Bearer t0ken"}
        answer = client.post("/batch", files={"zip": ("class.zip", class_zip(students))}, headers=auth)
        assert answer.status_code == 202, answer.text
        for _ in range(600):
            body = client.get(f"/batch/{answer.json()['id']}", headers=auth).json()
            if body["state"] == "done":
                break
            time.sleep(0.05)
        _check_rows({r["student"]: r for r in body["results"]})
        for shape in SHAPES:
            buffer = io.BytesIO()
            with zipfile.ZipFile(buffer, "w") as archive:
                for name, data in shape.files.items():
                    archive.writestr(name, data)
            page = client.post("/", files={"shader": ("work.zip", buffer.getvalue())}, data={"exercise": "1"})
            if shape.graded:
                assert page.status_code == 200, (shape.name, page.text)
                assert all(name in page.text for name in shape.graded), shape.name
            else:
                assert page.status_code == 400 and shape.said in page.text, shape.name
