"""The C++ side through the one discovery rule: a Qt project's values reach the shaders that
belong to it, widget.json wins and a disagreement is said, the shader graded is the one the
program loads, and a class of project folders is graded end to end by `grader batch`."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys

import pytest
from test_cpp_projects import BLUE, KEYS, LIMIT, PURPLE, edit, function, keys, project_files

from conftest import REFERENCES, ROOT, class_zip
from grader import HandIn, Plan, Settings, parse_widget
from grader.batch import read_class_zip
from grader.submission.discover import plan
from grader.submit import prepare

EXERCISES = (1, 2, 3, 4, 5, 6)
SHADER = "shaders/basicLlumShader.vert"
NAMES = {"light_position": "posFocus", "light_color": "colorFocus", "ambient_light": "llumAmbient"}


def planned(files: dict[str, bytes]) -> Plan:
    return plan(HandIn(files, "ana"), EXERCISES, (), LIMIT)


def test_a_project_folder_is_graded_with_what_its_program_sets():
    found = planned(project_files("base"))
    (shader,) = found.shaders
    assert (shader.name, shader.exercises) == (SHADER, EXERCISES)
    assert shader.widget == {
        "floor_wall_material": BLUE,
        "key_moves": KEYS,
        "uniform_names": NAMES,
        "light_position_space": "SCA",
    }
    assert shader.origin["read_from"]["floor_wall_material"] == "MyGLWidget.cpp:66-69"
    assert shader.origin["light"] == {"light_position": [1.0, 1.0, 1.0], "light_color": [0.8, 0.8, 0.8]}
    assert found.widget_name == "MyGLWidget.cpp" and found.problems == ()
    (job,) = prepare(HandIn(project_files("base"), "ana"), Settings()).jobs
    assert job is not None and parse_widget(job.widget).floor_wall_material.diff == (0.0, 0.0, 0.8)


def test_a_plan_with_programs_survives_a_round_trip_through_json():
    found = planned(project_files("old", "Lab3"))
    assert Plan.from_dict(json.loads(json.dumps(found.to_dict()))) == found


def test_widget_json_wins_and_a_disagreement_is_said():
    files = project_files("base")
    given = {"floor_wall_material": {**BLUE, "shin": 50}, "key_moves": KEYS}
    files["widget.json"] = json.dumps(given).encode()
    found = planned(files)
    (shader,) = found.shaders
    assert shader.widget["floor_wall_material"]["shin"] == 50 and shader.widget["key_moves"] == KEYS
    assert shader.widget["uniform_names"] == NAMES  # what widget.json leaves out, the program gives
    assert shader.origin["read_from"]["floor_wall_material"] == "widget.json"
    assert found.widget_name == "widget.json, MyGLWidget.cpp"
    (problem,) = found.problems
    assert problem.startswith('widget.json gives floor_wall_material {"amb": [0.0, 0.0, 0.2]')
    assert '"shin": 100.0}' in problem and "(MyGLWidget.cpp:66-69); graded with widget.json's" in problem


def test_each_project_of_a_student_gives_its_own_shader_its_values():
    # Real hand-ins keep one project per group of exercises: Ex2_3_4 before the keys exist.
    early = project_files("base", "Ex2_3_4")
    function(early, "Ex2_3_4/MyGLWidget.cpp", "void MyGLWidget::iniMaterialTerra", "")
    function(early, "Ex2_3_4/MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", "")
    late = project_files("base", "Ex5_6")
    found = planned(
        {**early, **late, "Ex1/shaders/basicLlumShader.vert": b"#version 330 core\nvoid main() {}\n"}
    )
    shaders = {s.name: s for s in found.shaders}
    assert [(s.name, s.exercises) for s in found.shaders] == [
        (f"Ex1/{SHADER}", (1,)),
        (f"Ex2_3_4/{SHADER}", (2, 3, 4)),
        (f"Ex5_6/{SHADER}", (5, 6)),
    ]
    assert shaders[f"Ex2_3_4/{SHADER}"].widget["floor_wall_material"] == PURPLE
    assert "key_moves" not in shaders[f"Ex2_3_4/{SHADER}"].widget
    assert (
        shaders[f"Ex2_3_4/{SHADER}"]
        .origin["unread"]["key_moves"]
        .startswith("pressing K or L changes nothing")
    )
    assert shaders[f"Ex5_6/{SHADER}"].widget["floor_wall_material"] == BLUE
    assert shaders[f"Ex5_6/{SHADER}"].widget["key_moves"] == KEYS
    assert shaders[f"Ex1/{SHADER}"].widget is None  # no program of its own
    assert found.widget_name == "Ex2_3_4/MyGLWidget.cpp, Ex5_6/MyGLWidget.cpp"
    assert found.problems == ()  # a project without K and L lacks them; nothing failed


def test_shaders_beside_the_only_project_get_its_values():
    files = project_files("base", "projecte")
    files["ex6.vert"] = files[f"projecte/{SHADER}"]
    found = planned(files)
    assert {s.name: s.exercises for s in found.shaders} == {
        "ex6.vert": (6,),
        f"projecte/{SHADER}": (1, 2, 3, 4, 5),
    }
    assert all(s.widget is not None and s.widget["key_moves"] == KEYS for s in found.shaders)


def test_the_shader_graded_is_the_one_the_program_loads():
    files = project_files("base")
    files["shaders/phong.vert"] = files[SHADER]
    edit(
        files,
        "BL3GLWidget.cpp",
        'vs.compileSourceFile("shaders/basicLlumShader.vert");',
        'vs.compileSourceFile("/home/anna/idi/lab3/shaders/phong.vert");',
    )
    assert [s.name for s in planned(files).shaders] == ["shaders/phong.vert"]


def test_a_uniform_the_shader_calls_otherwise_is_said():
    files = project_files("base")
    edit(files, "MyGLWidget.cpp", '"colorFocus"', '"colFocus"')
    (problem,) = planned(files).problems
    assert problem == (
        f"MyGLWidget.cpp sets the uniform colFocus, but {SHADER} declares colorFocus: "
        "the shader never gets the program's value"
    )


def test_values_that_cannot_be_read_are_said_and_the_rest_used():
    files = project_files("base")
    edit(files, "MyGLWidget.cpp", "shin = 100;", "shin = 20000;")
    k = "if (event->modifiers() & Qt::ShiftModifier) posFocus.x -= 1; else posFocus.x -= 0.1; enviaFocus();"
    function(
        files, "MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", keys(k, "posFocus.x += 0.1; enviaFocus();")
    )
    found = planned(files)
    (shader,) = found.shaders
    assert set(shader.widget) == {"uniform_names", "light_position_space"}
    unread = shader.origin["unread"]
    assert unread["floor_wall_material"] == (
        "MyGLWidget.cpp:66-69: floor_wall_material.shin must be between 0 and 10000, got 20000.0"
    )
    assert found.problems[0].startswith("MyGLWidget.cpp: the floor/wall material could not be read: ")
    assert found.problems[1].startswith(
        "MyGLWidget.cpp: what K and L do could not be read: after K: it depends"
    )


def test_the_command_lines_widget_replaces_the_programs():
    given = parse_widget({"key_moves": {"K": [-0.5, 0, 0], "L": [0.5, 0, 0]}})
    (job,) = prepare(HandIn(project_files("base"), "ana"), Settings(), widget=given).jobs
    assert job is not None and job.widget == given.to_json()


def test_a_class_zip_of_project_folders():
    data = class_zip({"ana": project_files("base", "Lab3"), "bob": project_files("old")}, root="classe/")
    students = read_class_zip(data, Settings())
    assert [s.student for s in students] == ["ana", "bob"]
    assert students[0].files[0].name == f"Lab3/{SHADER}"
    assert students[0].files[0].widget["key_moves"] == KEYS
    assert students[1].files[0].widget["key_moves"] == {"K": [-0.2, 0.0, 0.0], "L": [0.2, 0.0, 0.0]}


@pytest.mark.slow
def test_grader_batch_grades_a_class_of_qt_projects_by_what_their_programs_do(tmp_path):
    final = (REFERENCES / "ex6.vert").read_bytes()
    ana = project_files("base")
    bob = project_files("base")
    function(bob, "MyGLWidget.cpp", "void MyGLWidget::iniMaterialTerra", "")  # the purple default
    function(
        bob,
        "MyGLWidget.cpp",
        "void MyGLWidget::keyPressEvent",
        keys("posFocus.x += 0.1; enviaFocus();", "posFocus.x -= 0.1; enviaFocus();"),
    )
    cid = project_files("old")
    function(cid, "MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", "")
    for student, files in {"ana": ana, "bob": bob, "cid": cid}.items():
        files[SHADER] = final if student != "cid" else final.replace(b"colorFocus", b"colFocus")
        for name, data in files.items():
            (tmp_path / "class" / student / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / "class" / student / name).write_bytes(data)
    out, js = tmp_path / "results.csv", tmp_path / "results.json"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "grader.cli",
            "batch",
            str(tmp_path / "class"),
            "--out",
            str(out),
            "--json",
            str(js),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    rows = {r["student"]: r for r in csv.DictReader(io.StringIO(out.read_text()))}
    assert set(rows) == {"ana", "bob", "cid"}
    checks = {}
    for entry in json.loads(js.read_text()):
        (graded,) = entry["files"]
        for exercise in graded["report"]["exercises"]:
            for check in exercise["checks"]:
                checks[entry["student"], exercise["exercise"], check["name"]] = check
    assert checks["ana", 3, "material"]["passed"] and checks["ana", 6, "keys"]["passed"]
    assert not checks["bob", 3, "material"]["passed"]
    assert checks["bob", 3, "material"]["details"]["mistake"] == "floor_not_shiny"
    assert checks["bob", 6, "keys"]["details"]["mistake"] == "swapped_keys"
    assert checks["cid", 3, "material"]["passed"]  # the old skeleton's locals
    assert checks["cid", 6, "keys"]["details"]["mistake"] == "no_key_moves"
    assert float(rows["ana"]["ex6"]) > float(rows["bob"]["ex6"])


def test_the_json_report_carries_the_widget_values_used_and_where_each_came_from(grader):
    from grader import LocalRunner, grade_submission

    report = grade_submission(HandIn(project_files("base"), "ana"), LocalRunner(grader), exercises=[3, 6])
    (shader,) = report.to_dict(timing=False)["shaders"]
    used = shader["widget"]
    assert used["floor_wall_material"] == BLUE and used["key_moves"] == KEYS
    assert used["uniform_names"] == NAMES and used["light_position_space"] == "SCA"
    assert used["read_from"]["floor_wall_material"] == "MyGLWidget.cpp:66-69"
    assert used["read_from"]["key_moves"].startswith("K: MyGLWidget.cpp:") and used["unread"] == {}
    plain = grade_submission(
        HandIn(
            {
                "ex3.vert": (REFERENCES / "ex3.vert").read_bytes(),
                "widget.json": json.dumps({"key_moves": KEYS}).encode(),
            },
            "bo",
        ),
        LocalRunner(grader),
    )
    (shader,) = plain.to_dict(timing=False)["shaders"]
    assert shader["widget"]["key_moves"] == KEYS and shader["widget"]["floor_wall_material"] is None
    assert shader["widget"]["read_from"] == {"key_moves": "widget.json"}
