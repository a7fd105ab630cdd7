"""Grading a class: the layout rules, a zip read safely, rows and their CSV/JSON, and
`grader batch` end to end."""

from __future__ import annotations

import csv
import io
import json
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import REFERENCES, ROOT, SHADERS
from grader import InvalidClass, Settings
from grader.batch import StudentWork, ZipLimits, discover_class, plan_student, read_class_zip
from grader.report.classes import StudentResult, results_csv, results_json, student_result
from grader.report.records import CompileResult, ExerciseResult, Report, SubmissionReport
from grader.submit import exercise_table, prepare_plan

EXERCISES = [1, 2, 3, 4, 5, 6]
LIMIT = 256 * 1024
SHADER = b"#version 330 core\nvoid main() {}\n"
WIDGET = {"key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}


def plan(files: dict[str, bytes], student: str = "ana") -> StudentWork:
    return plan_student(student, files, EXERCISES, LIMIT)


def test_work_survives_a_round_trip_through_json():
    work = plan({"ex1.vert": SHADER, "final.vert": SHADER, "widget.json": json.dumps(WIDGET).encode()})
    assert StudentWork.from_dict(json.loads(json.dumps(work.to_dict()))) == work


def test_discover_reads_one_folder_per_student(tmp_path):
    (tmp_path / "bob").mkdir()
    (tmp_path / "bob" / "ex1.vert").write_bytes(SHADER)
    (tmp_path / "ana").mkdir()
    (tmp_path / "ana" / "shader.vert").write_bytes(SHADER)
    (tmp_path / ".git").mkdir()
    (tmp_path / "README.md").write_text("not a student")
    students = discover_class(tmp_path, Settings())
    assert [s.student for s in students] == ["ana", "bob"]
    with pytest.raises(InvalidClass, match="no student folders"):
        discover_class(tmp_path / "ana", Settings())
    with pytest.raises(InvalidClass, match="is not a folder"):
        discover_class(tmp_path / "nobody", Settings())


def make_zip(entries: dict[str, bytes], compression: int = zipfile.ZIP_DEFLATED) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    return buffer.getvalue()


def test_a_zip_in_the_class_layout_or_inside_one_folder():
    entries = {
        "ana/ex1.vert": SHADER,
        "bob/final.vert": SHADER,
        "bob/widget.json": json.dumps(WIDGET).encode(),
    }
    for data in (make_zip(entries), make_zip({f"class/{k}": v for k, v in entries.items()})):
        students = read_class_zip(data, Settings())
        assert [(s.student, [f.name for f in s.files]) for s in students] == [
            ("ana", ["ex1.vert"]),
            ("bob", ["final.vert"]),
        ]
        assert students[1].plan.widget["key_moves"]["K"] == [-0.1, 0.0, 0.0]


def test_students_whose_files_sit_in_sub_folders_are_found():
    data = make_zip(
        {
            "bob/shaders/basicLlumShader.vert": SHADER,
            "carol/src/ex1.vert": SHADER,
            "dan/notes.txt": b"nothing to grade",
        }
    )
    students = read_class_zip(data, Settings())
    assert [(s.student, [(f.name, f.exercises) for f in s.files]) for s in students] == [
        ("bob", [("shaders/basicLlumShader.vert", tuple(EXERCISES))]),
        ("carol", [("src/ex1.vert", (1,))]),
        ("dan", []),
    ]
    assert students[2].problems == ("no .vert file",)


def test_work_stored_by_an_earlier_version_is_read():
    old = {"student": "ana", "files": [{"name": "ex1.vert", "exercises": [1], "text": "x"}], "widget": {}}
    work = StudentWork.from_dict({**old, "problems": ["b.vert is empty"]})
    assert [(f.name, f.exercises, f.text) for f in work.files] == [("ex1.vert", (1,), "x")]
    assert work.problems == ("b.vert is empty",)


def test_a_zip_skips_links_folders_and_metadata():
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("ana/ex1.vert", SHADER)
        link = zipfile.ZipInfo("ana/ex2.vert")
        link.external_attr = (stat.S_IFLNK | 0o777) << 16
        archive.writestr(link, "/etc/passwd")
        archive.writestr("__MACOSX/ana/._ex1.vert", b"junk")
        archive.writestr("ana/.DS_Store", b"junk")
    (student,) = read_class_zip(buffer.getvalue(), Settings())
    assert [f.name for f in student.files] == ["ex1.vert"]


@pytest.mark.parametrize(
    ("data", "limits", "words"),
    [
        (b"this is no zip", ZipLimits(), "not a zip file"),
        (make_zip({"../../etc/ex1.vert": SHADER}), ZipLimits(), "unsafe path"),
        (make_zip({"/abs/ex1.vert": SHADER}), ZipLimits(), "unsafe path"),
        (make_zip({"ana/..\\..\\ex1.vert": SHADER}), ZipLimits(), "unsafe path"),
        (make_zip({"C:/ana/ex1.vert": SHADER}), ZipLimits(), "unsafe path"),
        (make_zip({f"s{i}/ex1.vert": SHADER for i in range(5)}), ZipLimits(max_entries=4), "5 entries"),
        (make_zip({f"s{i}/ex1.vert": SHADER for i in range(5)}), ZipLimits(max_students=4), "5 students"),
        (
            make_zip({"a/ex1.vert": b"x" * 600, "b/ex1.vert": b"x" * 600}),
            ZipLimits(max_total_bytes=1000),
            "unpacks",
        ),
        (make_zip({"ana/ex1.vert": SHADER}), ZipLimits(max_bytes=10), "the limit is 10 bytes"),
        (make_zip({"README.txt": b"hello"}), ZipLimits(), "no student folders"),
    ],
)
def test_zips_that_cannot_be_a_class_are_refused(data, limits, words):
    with pytest.raises(InvalidClass, match=words):
        read_class_zip(data, Settings(), limits)


def test_a_zip_bomb_inflates_no_further_than_the_shader_limit():
    bomb = make_zip({"ana/ex1.vert": b"\0" * (64 * 1024 * 1024)})  # 64 MB of zeros in ~64 KB
    assert len(bomb) < 200 * 1024
    (student,) = read_class_zip(bomb, Settings())
    assert student.files[0].text is None and "larger than the limit" in student.files[0].problem


def report(scores: dict[int, float], status: str = "graded") -> Report:
    return Report(
        score=sum(scores.values()),
        max_score=10.0 * len(scores),
        status=status,
        compile=CompileResult(ok=status != "compile_error", errors=[{"line": 3, "message": "syntax error"}]),
        exercises=[ExerciseResult(n, f"ex {n}", s, 10.0, []) for n, s in scores.items()],
    )


def graded(work: StudentWork, reports: list[Report | None]) -> SubmissionReport:
    """A student's SubmissionReport as the submission path makes it from their jobs' reports."""
    return prepare_plan(work.plan, exercise_table(Settings())).finish(reports)


def test_rows_csv_and_json():
    ana = plan({"ex1.vert": SHADER, "final.vert": SHADER})
    bob = plan({"ex2.vert": SHADER, "ex7.vert": SHADER}, "bob")
    cid = plan({"ex1.vert": b""}, "cid")
    rows = [
        student_result(
            "ana", graded(ana, [report({1: 10.0}), report({n: 5.0 for n in range(2, 7)})]), EXERCISES
        ),
        student_result("bob", graded(bob, [report({2: 0.0}, "compile_error")]), EXERCISES),
        student_result("cid", graded(cid, [None]), EXERCISES),
    ]
    assert rows[0].total == 35 and rows[0].status == "graded" and rows[0].message == ""
    assert rows[1].status == "compile_error"
    assert "there is no exercise 7" in rows[1].message and "does not compile (line 3" in rows[1].message
    assert rows[2].status == "invalid" and rows[2].message == "ex1.vert is empty"
    table = list(csv.DictReader(io.StringIO(results_csv(rows, EXERCISES))))
    assert list(table[0]) == [
        "student",
        "ex1",
        "ex2",
        "ex3",
        "ex4",
        "ex5",
        "ex6",
        "total",
        "status",
        "message",
    ]
    assert [r["student"] for r in table] == ["ana", "bob", "cid"]
    assert (table[0]["ex1"], table[0]["ex6"], table[0]["total"]) == ("10", "5", "35")
    assert (table[1]["ex1"], table[1]["ex2"], table[1]["total"]) == ("", "0", "0")
    assert table[2]["status"] == "invalid"
    again = [StudentResult.from_dict(r) for r in json.loads(results_json(rows))]
    assert again == rows


def test_csv_cells_are_never_formulas():
    rows = [
        StudentResult(name, {1: 1.0}, 1.0, 10.0, "graded", "-x") for name in ("=1+2", "+a", "@b", "\tc", "ok")
    ]
    table = list(csv.reader(io.StringIO(results_csv(rows, [1]))))[1:]
    assert [r[0] for r in table] == ["'=1+2", "'+a", "'@b", "'\tc", "ok"]
    assert all(r[-1] == "'-x" for r in table)


def test_grader_batch_grades_a_class_quietly(tmp_path):
    folder = tmp_path / "class"
    for student, files in {
        "ana": {"ex1.vert": (REFERENCES / "ex1.vert").read_bytes()},
        "bob": {"ex2.vert": (ROOT / "examples" / "broken" / "ex2.vert").read_bytes()},
        "cid": {"ex1.vert": (SHADERS / "mistakes" / "compile_error_semicolon.vert").read_bytes()},
        "dan": {"ex1.vert": b"\x00\x01binary"},
    }.items():
        (folder / student).mkdir(parents=True)
        for name, data in files.items():
            (folder / student / name).write_bytes(data)
    out, js = tmp_path / "results.csv", tmp_path / "results.json"
    result = subprocess.run(
        [sys.executable, "-m", "grader.cli", "batch", str(folder), "--out", str(out), "--json", str(js)]
        + ["--jobs", "1"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""  # no terminal: no progress bar
    rows = {r["student"]: r for r in csv.DictReader(io.StringIO(out.read_text()))}
    assert (rows["ana"]["ex1"], rows["ana"]["total"], rows["ana"]["status"]) == ("10", "10", "graded")
    assert 0 < float(rows["bob"]["ex2"]) < 10
    assert rows["cid"]["status"] == "compile_error" and "does not compile" in rows["cid"]["message"]
    assert rows["dan"]["status"] == "invalid" and "binary" in rows["dan"]["message"]
    reports = {r["student"]: r for r in json.loads(js.read_text())}
    assert reports["bob"]["files"][0]["report"]["exercises"][0]["mistake"] is not None


def test_grader_batch_without_students_is_a_usage_error(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "grader.cli", "batch", str(tmp_path), "--out", str(tmp_path / "r.csv")],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert result.returncode == 2 and "no student folders" in result.stderr
    assert not Path(tmp_path / "r.csv").exists()


class _CountingPool:
    """A fake pool that answers every job with an empty report and counts the jobs."""

    def __init__(self) -> None:
        from grader import Settings as _Settings

        self.settings = _Settings()
        self.jobs: list[object] = []

    def submit(self, job):
        from concurrent.futures import Future

        self.jobs.append(job)
        future: Future = Future()
        future.set_result(Report(0.0, 10.0, "graded", CompileResult(ok=True), []))
        return future

    def result(self, job, future):
        return future.result()


def test_copies_in_a_class_are_graded_once():
    from grader.batch import grade_class

    shader = b"#version 330 core\nvoid main() {}\n"
    students = [plan_student(name, {"ex1.vert": shader}, [1, 2, 3, 4, 5, 6], 262144) for name in "abc"]
    students.append(plan_student("d", {"ex1.vert": shader + b"// mine\n"}, [1, 2, 3, 4, 5, 6], 262144))
    pool = _CountingPool()
    results = grade_class(students, pool)
    assert len(pool.jobs) == 2 and len(results) == 4


def test_a_grader_failure_is_no_score_in_the_row_or_the_json():
    work = plan({"ex1.vert": SHADER, "ex2.vert": SHADER})
    failed = report({2: 0.0}, "error")
    result = graded(work, [report({1: 10.0}), failed])
    row = student_result("ana", result, EXERCISES)
    assert row.scores[1] == 10.0 and row.scores[2] is None and row.status == "error"
    table = list(csv.DictReader(io.StringIO(results_csv([row], EXERCISES))))
    assert (table[0]["ex1"], table[0]["ex2"], table[0]["total"]) == ("10", "", "")
    assert row.total is None and json.loads(results_json([row]))[0]["total"] is None
    data = result.to_dict()
    assert data["score"] is None and data["shaders"][1]["score"] is None
    assert data["shaders"][1]["exercises"][0]["score"] is None and data["shaders"][0]["score"] == 10.0


def test_a_zip_of_one_students_exercise_folders_is_one_student():
    data = make_zip({"alice/Ex1/a.vert": SHADER, "alice/Ex2_3/b.vert": SHADER})
    (student,) = read_class_zip(data, Settings())
    assert student.student == "alice"
    assert [(f.name, f.exercises) for f in student.files] == [("Ex1/a.vert", (1,)), ("Ex2_3/b.vert", (2, 3))]
    (skeleton,) = read_class_zip(make_zip({"bob/shaders/basicLlumShader.vert": SHADER}), Settings())
    assert skeleton.student == "bob"


def _class_shapes() -> dict[str, bytes]:
    """A class as platforms hand it over: a student's folder, Moodle's flat download of another
    (student_id_assignsubmission_file_name), a third's uploaded zip inside their folder, and a
    shader that is nobody's."""
    return {
        "bob/ex1.vert": SHADER,
        "Ana Garcia_123456_assignsubmission_file_ex1.vert": SHADER,
        "Ana Garcia_123456_assignsubmission_file_widget.json": b"{}",
        "carol/Lab3.zip": make_zip({"Lab3/shaders/basicLlumShader.vert": SHADER}),
        "loose_ex2.vert": SHADER,
        "README.txt": b"the teacher's notes",
    }


def _rows(students) -> dict[str, tuple[list[tuple[str, tuple[int, ...]]], tuple[str, ...]]]:
    return {s.student: ([(f.name, f.exercises) for f in s.files], s.problems) for s in students}


def test_no_student_vanishes_from_a_class_zip_or_folder(tmp_path):
    shapes = _class_shapes()
    for name, data in shapes.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    for students in (read_class_zip(make_zip(shapes), Settings()), discover_class(tmp_path, Settings())):
        rows = _rows(students)
        assert set(rows) == {"Ana Garcia_123456", "bob", "carol", "loose_ex2.vert"}
        assert rows["Ana Garcia_123456"][0] == [("ex1.vert", (1,))]
        assert rows["carol"][0] == [("Lab3/Lab3/shaders/basicLlumShader.vert", (1, 2, 3, 4, 5, 6))]
        assert rows["loose_ex2.vert"][0] == []
        assert "outside any student's folder" in rows["loose_ex2.vert"][1][0]


def test_a_students_zip_that_cannot_be_read_is_said_in_their_row():
    students = read_class_zip(make_zip({"bob/ex1.vert": SHADER, "dan/work.zip": b"PK not a zip"}), Settings())
    rows = _rows(students)
    assert rows["dan"][1][0] == "work.zip: the upload is not a zip file"
    assert rows["bob"][0] == [("ex1.vert", (1,))]
