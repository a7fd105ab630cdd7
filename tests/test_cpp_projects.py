"""Reading the C++ side of real-looking Qt projects: both skeleton generations (tests/data/qt/old:
everything in MyGLWidget, the floor's material as locals copied into 12-vertex arrays;
tests/data/qt/base: a BL3GLWidget base class and a MyGLWidget that overrides it), edited the
ways students edit them, with the traps real projects hold. No GL: only files."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from grader.submission.cpp.project import Project, find_projects

DATA = Path(__file__).parent / "data" / "qt"
LIMIT = 256 * 1024
BLUE = {"amb": [0.0, 0.0, 0.2], "diff": [0.0, 0.0, 0.8], "spec": [1.0, 1.0, 1.0], "shin": 100.0}
PURPLE = {"amb": [0.2, 0.0, 0.2], "diff": [0.8, 0.0, 0.8], "spec": [0.0, 0.0, 0.0], "shin": 100.0}
KEYS = {"K": [-0.1, 0.0, 0.0], "L": [0.1, 0.0, 0.0]}

pytestmark = pytest.mark.usefixtures("no_gl")


def project_files(base: str, root: str = "") -> dict[str, bytes]:
    """The files of tests/data/qt/`base`, as a submission holds them under `root`."""
    folder = DATA / base
    prefix = f"{root}/" if root else ""
    return {
        prefix + p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()
    }


def edit(files: dict[str, bytes], name: str, old: str, new: str) -> None:
    text = files[name].decode("utf-8")
    assert old in text, f"{old!r} is not in {name}"
    files[name] = text.replace(old, new, 1).encode("utf-8")


def function(files: dict[str, bytes], name: str, signature: str, body: str) -> None:
    """Replaces the definition of `signature` (e.g. `void MyGLWidget::keyPressEvent`) in `name`
    with `body`, or adds `body` when there is none."""
    text = files[name].decode("utf-8")
    start = text.find(signature)
    if start < 0:
        files[name] = (text + "\n" + body + "\n").encode("utf-8")
        return
    depth, i = 0, text.index("{", start)
    while True:
        depth += {"{": 1, "}": -1}.get(text[i], 0)
        i += 1
        if depth == 0:
            break
    files[name] = (text[:start] + body + text[i:]).encode("utf-8")


def read(files: dict[str, bytes]) -> Project:
    problems: list[str] = []
    projects = find_projects(files, LIMIT, problems)
    assert len(projects) == 1 and problems == [], problems
    return projects[0]


def line(files: dict[str, bytes], place: str) -> str:
    """The text at `MyGLWidget.cpp:52` (the first line of a place as read_from gives it)."""
    match = re.match(r"([^:;]+):(\d+)", place)
    assert match is not None, place
    return files[match[1]].decode("utf-8").splitlines()[int(match[2]) - 1]


def keys(k: str, l_: str, before: str = "") -> str:
    """A MyGLWidget::keyPressEvent of the new skeleton with these cases for K and L."""
    return f"""void MyGLWidget::keyPressEvent(QKeyEvent* event) {{
  makeCurrent();
  {before}
  switch (event->key()) {{
  case Qt::Key_K: {{
    {k}
    break;
  }}
  case Qt::Key_L: {{
    {l_}
    break;
  }}
  default: BL3GLWidget::keyPressEvent(event); break;
  }}
  update();
}}"""


# -- the floor and wall's material --------------------------------------------------------------


def test_the_new_skeleton_is_read_with_where_each_value_comes_from():
    files = project_files("base")
    reading = read(files).reading
    assert reading.values["floor_wall_material"] == BLUE
    assert reading.values["key_moves"] == KEYS
    assert reading.values["uniform_names"] == {
        "light_position": "posFocus",
        "light_color": "colorFocus",
        "ambient_light": "llumAmbient",
    }
    assert reading.values["light_position_space"] == "SCA"
    assert reading.values["light_position"] == [1.0, 1.0, 1.0]
    assert reading.values["light_color"] == [0.8, 0.8, 0.8]
    assert reading.read_from["floor_wall_material"] == "MyGLWidget.cpp:66-69"
    assert "amb = glm::vec3(0, 0, 0.2);" in line(files, reading.read_from["floor_wall_material"])
    assert "posFocus.x -= 0.1;" in line(files, reading.read_from["key_moves"].removeprefix("K: "))
    assert reading.unread == {} and reading.notes == []


def test_the_old_skeleton_reads_the_locals_not_the_defaults_commented_out_beside_them():
    files = project_files("old")
    project = read(files)
    reading = project.reading
    assert project.sources == ("MyGLWidget.h", "MyGLWidget.cpp")  # from the .pro; the model is outside
    assert reading.values["floor_wall_material"] == BLUE
    assert "glm::vec3 amb(0.f,0.f,0.2f);" in line(files, reading.read_from["floor_wall_material"])
    assert reading.values["key_moves"] == {"K": [-0.2, 0.0, 0.0], "L": [0.2, 0.0, 0.0]}
    assert reading.values["uniform_names"] == {"light_position": "posFocus", "light_color": "colFocus"}
    assert project.loaded == ("shaders/basicLlumShader.vert",)


def test_an_edited_base_class_is_read_when_my_widget_leaves_the_material_alone():
    files = project_files("base")
    function(files, "MyGLWidget.cpp", "void MyGLWidget::iniMaterialTerra", "")
    edit(files, "MyGLWidget.h", "virtual void iniMaterialTerra ();", "")
    edit(
        files,
        "BL3GLWidget.cpp",
        "  amb = glm::vec3(0.2,0,0.2);\n  diff = glm::vec3(0.8,0,0.8);\n  spec = glm::vec3(0,0,0);",
        "  amb = glm::vec3(0,0,0.2);\n  diff = glm::vec3(0,0,0.8);\n  spec = glm::vec3(1,1,1);",
    )
    reading = read(files).reading
    assert reading.values["floor_wall_material"] == BLUE
    assert reading.read_from["floor_wall_material"].startswith("BL3GLWidget.cpp:")


def test_calling_the_base_then_setting_some_members_mixes_both_files():
    files = project_files("base")
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::iniMaterialTerra",
        "void MyGLWidget::iniMaterialTerra ()\n{\n  BL3GLWidget::iniMaterialTerra();\n"
        "  spec = glm::vec3(1.0f);\n  shin = 50;\n}",
    )
    reading = read(files).reading
    assert reading.values["floor_wall_material"] == {**PURPLE, "spec": [1.0, 1.0, 1.0], "shin": 50.0}
    sources = reading.read_from["floor_wall_material"]
    assert "BL3GLWidget.cpp:" in sources and "MyGLWidget.cpp:" in sources


def test_what_the_student_wrote_is_read_even_far_from_the_handout():
    files = project_files("base")
    edit(files, "MyGLWidget.cpp", "amb = glm::vec3(0, 0, 0.2);", "amb = glm::vec3(0.f, 0.f, .8f);")
    edit(files, "MyGLWidget.cpp", "diff = glm::vec3(0, 0, 0.8);", "diff = glm::vec3(0., 0., 2/10.);")
    edit(files, "MyGLWidget.cpp", "spec = glm::vec3(1, 1, 1);", "spec = glm::vec3(0, 0, 1) ; // blau")
    edit(files, "MyGLWidget.cpp", "shin = 100;", "shin = 1e4f;")
    material = read(files).reading.values["floor_wall_material"]
    assert material == {
        "amb": [0.0, 0.0, 0.8],
        "diff": [0.0, 0.0, 0.2],
        "spec": [0.0, 0.0, 1.0],
        "shin": 10000.0,
    }


def test_integer_division_is_cpp_division():
    files = project_files("base")
    edit(files, "MyGLWidget.cpp", "diff = glm::vec3(0, 0, 0.8);", "diff = glm::vec3(0, 0, 4/5);")
    assert read(files).reading.values["floor_wall_material"]["diff"] == [0.0, 0.0, 0.0]


def test_a_material_written_into_the_arrays_and_filled_by_a_loop():
    files = project_files("old")
    edit(
        files,
        "MyGLWidget.cpp",
        "  glm::vec3 matambterra[12] = {\n\tamb, amb, amb, amb, amb, amb, amb, amb, amb, amb, amb, amb\n  };",
        "  glm::vec3 matambterra[12];\n  for (int i = 0; i < 12; ++i) matambterra[i] = glm::vec3(0, 0, 0.3);",
    )
    edit(
        files,
        "MyGLWidget.cpp",
        "  float matshinterra[12] = {\n\t" + ", ".join(["shin"] * 12) + "\n  };",
        "  float matshinterra[12] = {50,50,50,50,50,50,50,50,50,50,50,50};",
    )
    material = read(files).reading.values["floor_wall_material"]
    assert material["amb"] == [0.0, 0.0, 0.3] and material["shin"] == 50.0


def test_a_local_that_shadows_the_member_leaves_the_member_as_it_was():
    files = project_files("base")
    edit(files, "MyGLWidget.cpp", "  amb = glm::vec3(0, 0, 0.2);", "  glm::vec3 amb(0, 0, 0.2);")
    reading = read(files).reading  # the member is never set: glm leaves it undefined
    assert reading.unread["floor_wall_material"] == "matamb: it is fed a vector that is never set"
    edit(
        files,
        "MyGLWidget.cpp",
        "  glm::vec3 amb(0, 0, 0.2);",
        "  BL3GLWidget::iniMaterialTerra();\n  glm::vec3 amb(0, 0, 0.2);",
    )
    material = read(files).reading.values["floor_wall_material"]
    assert material == {**BLUE, "amb": PURPLE["amb"]}  # as the program draws it


def test_a_flat_array_of_floats_is_read_three_by_three():
    files = project_files("old")
    edit(files, "MyGLWidget.cpp", "glm::vec3 matspecterra[12] = {", "float matspecterra[36] = {")
    edit(
        files,
        "MyGLWidget.cpp",
        "\tspec, spec, spec, spec, spec, spec, spec, spec, spec, spec, spec, spec",
        ", ".join(["0.5f, 0.5f, 1"] * 12),
    )
    assert read(files).reading.values["floor_wall_material"]["spec"] == [0.5, 0.5, 1.0]


def test_a_function_never_called_and_an_if_0_block_are_not_read():
    files = project_files("base")
    decoys = (
        "void MyGLWidget::materialBlau ()\n{\n  amb = glm::vec3(0,0,0.5);\n  diff = glm::vec3(0,0,1);\n}\n"
        "#if 0\nvoid MyGLWidget::iniMaterialTerra ()\n{\n  amb = glm::vec3(1,1,1);\n}\n#endif\n"
        "/* void MyGLWidget::iniMaterialTerra () { amb = glm::vec3(0.5,0.5,0.5); } */\n"
    )
    files["MyGLWidget.cpp"] += decoys.encode()
    assert read(files).reading.values["floor_wall_material"] == BLUE


def test_two_definitions_of_one_method_are_unread_not_guessed():
    files = project_files("base")
    files["MyGLWidget.cpp"] += b"void MyGLWidget::iniMaterialTerra () { amb = glm::vec3(0,0,0.4); }\n"
    reading = read(files).reading
    assert "floor_wall_material" not in reading.values
    assert "iniMaterialTerra is defined twice (MyGLWidget.cpp:" in reading.unread["floor_wall_material"]
    assert "floor_wall_material" in reading.failed


def test_floor_and_wall_with_their_own_materials_are_unread_with_both():
    files = project_files("old")
    edit(
        files,
        "MyGLWidget.cpp",
        "\tdiff, diff, diff, diff, diff, diff, diff, diff, diff, diff, diff, diff",
        "\tdiff, diff, diff, diff, diff, diff, amb, amb, amb, amb, amb, amb",
    )
    why = read(files).reading.unread["floor_wall_material"]
    assert "floor and wall vertices get different matdiff: (0, 0, 0.8) and (0, 0, 0.2)" in why


def test_a_missing_base_class_leaves_unread_what_it_could_set():
    files = project_files("base")
    for name in ("BL3GLWidget.cpp", "BL3GLWidget.h"):
        del files[name]
    problems: list[str] = []
    (project,) = find_projects(files, LIMIT, problems)
    assert any("lists BL3GLWidget.cpp, which is not in the submission" in p for p in project.problems)
    reading = project.reading
    assert "BL3GLWidget is not in the files read" in reading.unread["floor_wall_material"]
    # MyGLWidget's paintGL calls the base's, which could send anything: the light is unread too,
    # though the names MyGLWidget gives its uniforms are known.
    assert reading.unread["key_moves"] == "after K: BL3GLWidget::paintGL() is not in the files read"
    assert reading.failed == {
        "floor_wall_material",
        "key_moves",
        "light_position",
        "light_position_space",
        "light_color",
    }
    assert reading.values["uniform_names"]["light_position"] == "posFocus"


# -- K and L ------------------------------------------------------------------------------------

STYLES = {
    "lane": ("posFocus.x -= 0.1;\n    enviaFocus();", "posFocus.x += 0.1;\n    enviaFocus();", KEYS),
    "index_and_member_step": (
        "posFocus[0] -= pas;\n    enviaFocus();",
        "posFocus[0] += pas;\n    enviaFocus();",
        {"K": [-0.05, 0.0, 0.0], "L": [0.05, 0.0, 0.0]},
    ),
    "vector_sum_and_macro": (
        "posFocus = posFocus + glm::vec3(-STEP, 0, 0); enviaFocus();",
        "posFocus = posFocus + glm::vec3(STEP,0,0); enviaFocus();",
        {"K": [-0.25, 0.0, 0.0], "L": [0.25, 0.0, 0.0]},
    ),
    "float_rebuilt_into_a_vector": (
        "xFocus -= 0.5;\n    posFocus = glm::vec3(xFocus, 1.0, 1.0);\n    enviaFocus();",
        "xFocus += 0.5;\n    posFocus = glm::vec3(xFocus, 1.0, 1.0);\n    enviaFocus();",
        {"K": [-0.5, 0.0, 0.0], "L": [0.5, 0.0, 0.0]},
    ),
    "increments": (
        "posFocus.x--; enviaFocus();",
        "++posFocus.x; enviaFocus();",
        {"K": [-1.0, 0.0, 0.0], "L": [1.0, 0.0, 0.0]},
    ),
    "helper_with_a_signed_argument": ("mouFocus(-0.1f);", "mouFocus(+0.1f);", KEYS),
    "helper_by_reference": (
        "mou(posFocus, -PAS); enviaFocus();",
        "mou(posFocus, PAS); enviaFocus();",
        {"K": [-0.2, 0.0, 0.0], "L": [0.2, 0.0, 0.0]},
    ),
    "opposite_keys": (
        "posFocus.x += 0.1; enviaFocus();",
        "posFocus.x -= 0.1; enviaFocus();",
        {
            "K": [0.1, 0.0, 0.0],
            "L": [-0.1, 0.0, 0.0],
        },
    ),
}


@pytest.mark.parametrize("style", STYLES)
def test_k_and_l_written_the_ways_students_write_them(style):
    k, l_, expected = STYLES[style]
    files = project_files("base")
    function(files, "MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", keys(k, l_))
    edit(
        files,
        "MyGLWidget.h",
        "    glm::vec3 posFocus,",
        "    float pas = 0.05f;\n    float xFocus;\n    glm::vec3 posFocus,",
    )
    edit(
        files, "MyGLWidget.h", "    void enviaFocus();", "    void enviaFocus();\n    void mouFocus(float d);"
    )
    edit(
        files,
        "MyGLWidget.cpp",
        "#include <iostream>",
        "#include <iostream>\n#define STEP 0.25\nconst float PAS = 0.2f;",
    )
    edit(
        files,
        "MyGLWidget.cpp",
        "  posFocus = glm::vec3(1, 1, 1);",
        "  xFocus = 1;\n  posFocus = glm::vec3(1, 1, 1);",
    )
    files["MyGLWidget.cpp"] += (
        b"void MyGLWidget::mouFocus (float d) {\n  posFocus.x += d;\n  enviaFocus();\n}\n"
        b"static void mou (glm::vec3 &p, float d) { p.x += d; }\n"
    )
    reading = read(files).reading
    assert reading.values["key_moves"] == expected
    assert reading.notes == []


def test_an_if_chain_and_other_keys_on_other_axes():
    files = project_files("base")
    handler = """void MyGLWidget::keyPressEvent(QKeyEvent* e) {
  makeCurrent();
  if (e->key() == Qt::Key_K) { posFocus.x -= 0.3; }
  else if (e->key() == Qt::Key_L) posFocus.x += 0.3;
  else if (e->key() == Qt::Key_I) posFocus.y += 0.3;
  else if (e->key() == Qt::Key_M) posFocus.y -= 0.3;
  else BL3GLWidget::keyPressEvent(e);
  enviaFocus();
  update();
}"""
    function(files, "MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", handler)
    assert read(files).reading.values["key_moves"] == {"K": [-0.3, 0.0, 0.0], "L": [0.3, 0.0, 0.0]}


def test_a_position_sent_only_in_paint_gl_is_followed():
    files = project_files("base")
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::keyPressEvent",
        keys("posFocus.x -= 0.1;", "posFocus.x += 0.1;"),
    )
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::paintGL",
        "void MyGLWidget::paintGL ()\n{\n  glUniform3fv(posFocusLoc, 1, &posFocus[0]);\n"
        "  BL3GLWidget::paintGL();\n}",
    )
    assert read(files).reading.values["key_moves"] == KEYS


def test_a_position_changed_but_never_sent_again_moves_nothing_and_says_why():
    files = project_files("base")
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::keyPressEvent",
        keys("posFocus.x -= 0.1;", "posFocus.x += 0.1;"),
    )
    reading = read(files).reading
    assert "key_moves" not in reading.values and "key_moves" not in reading.failed
    assert reading.unread["key_moves"] == "K and L never change the posFocus sent to the shader"
    assert any(
        "K changes posFocus but the posFocus the shader gets stays (1, 1, 1)" in n for n in reading.notes
    )


@pytest.mark.parametrize(
    ("handler", "why"),
    [
        (keys("", ""), "pressing K or L changes nothing (no case for Qt::Key_K or Qt::Key_L)"),
        ("", "the program has no keyPressEvent"),  # with BL3GLWidget's own dropped as well
    ],
)
def test_no_k_or_l_is_said_not_guessed(handler, why):
    files = project_files("base")
    function(files, "MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", handler)
    if not handler:
        function(files, "BL3GLWidget.cpp", "void BL3GLWidget::keyPressEvent", "")
    reading = read(files).reading
    assert reading.unread["key_moves"] == why and "key_moves" not in reading.failed


def test_one_key_handled_gives_the_other_no_move_and_says_so():
    files = project_files("base")
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::keyPressEvent",
        keys("posFocus.x -= 0.1; enviaFocus();", ""),
    )
    reading = read(files).reading
    assert reading.values["key_moves"] == {"K": [-0.1, 0.0, 0.0], "L": [0.0, 0.0, 0.0]}
    assert "pressing L changes nothing" in reading.notes


def test_a_clamped_light_is_read_by_its_step_and_the_stop_is_said():
    files = project_files("base")
    step = "posFocus.x = std::max(posFocus.x - 0.1f, -1.0f); enviaFocus();"
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::keyPressEvent",
        keys(step, "if (posFocus.x < 2) posFocus.x += 0.1; enviaFocus();"),
    )
    reading = read(files).reading
    assert reading.values["key_moves"] == KEYS
    assert any(
        n.startswith("from press 21 of K on, the light moves by (0, 0, 0) instead of (-0.1, 0, 0)")
        for n in reading.notes
    )
    assert any(n.startswith("from press 11 of L on") for n in reading.notes)


def test_a_move_that_depends_on_what_cannot_be_known_is_unread():
    files = project_files("base")
    k = "if (event->modifiers() & Qt::ShiftModifier) posFocus.x -= 1; else posFocus.x -= 0.1; enviaFocus();"
    function(
        files, "MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", keys(k, "posFocus.x += 0.1; enviaFocus();")
    )
    reading = read(files).reading
    assert "key_moves" in reading.failed
    assert re.search(
        r"it depends on a condition at MyGLWidget\.cpp:\d+ that cannot be evaluated",
        reading.unread["key_moves"],
    )


def test_a_macro_defined_twice_is_unknown_where_used():
    files = project_files("base")
    edit(files, "MyGLWidget.h", '#include "BL3GLWidget.h"', '#include "BL3GLWidget.h"\n#define PAS 0.1')
    edit(files, "MyGLWidget.cpp", "#include <iostream>", "#include <iostream>\n#define PAS 0.5")
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::keyPressEvent",
        keys("posFocus.x -= PAS; enviaFocus();", "posFocus.x += PAS; enviaFocus();"),
    )
    reading = read(files).reading
    assert (
        "PAS is #defined twice, differently (MyGLWidget.h:2 and MyGLWidget.cpp:"
        in reading.unread["key_moves"]
    )


def test_a_macro_of_one_source_is_its_own():
    files = project_files("base")
    edit(files, "BL3GLWidget.cpp", '#include "BL3GLWidget.h"', '#include "BL3GLWidget.h"\n#define PAS 9')
    edit(files, "MyGLWidget.cpp", "#include <iostream>", "#include <iostream>\n#define PAS 0.5")
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::keyPressEvent",
        keys("posFocus.x -= PAS; enviaFocus();", "posFocus.x += PAS; enviaFocus();"),
    )
    assert read(files).reading.values["key_moves"] == {"K": [-0.5, 0.0, 0.0], "L": [0.5, 0.0, 0.0]}


# -- the light's uniforms -----------------------------------------------------------------------


def test_a_light_sent_in_sco_under_its_own_name():
    files = project_files("base")
    edit(files, "MyGLWidget.cpp", '"posFocus"', '"scoLlum"')
    edit(files, "MyGLWidget.cpp", '"colorFocus"', '"colFoc"')
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::enviaFocus",
        "void MyGLWidget::enviaFocus ()\n{\n"
        "  glm::mat4 VM = View;\n  glm::vec3 posSCO = glm::vec3(VM * glm::vec4(posFocus, 1.0));\n"
        "  glUniform3fv (posFocusLoc, 1, &posSCO[0]);\n  glUniform3fv (colFocusLoc, 1, &colFocus[0]);\n"
        "  glUniform3fv (llumAmbientLoc, 1, &llumAmbient[0]);\n}",
    )
    reading = read(files).reading
    assert reading.values["uniform_names"] == {
        "light_position": "scoLlum",
        "light_color": "colFoc",
        "ambient_light": "llumAmbient",
    }
    assert reading.values["light_position_space"] == "SCO"
    assert "VM * glm::vec4(posFocus, 1.0)" in line(files, reading.read_from["light_position_space"])
    assert reading.values["light_position"] == [1.0, 1.0, 1.0]  # in SCA, before the view matrix
    assert reading.values["key_moves"] == KEYS


def test_a_uniform_whose_role_cannot_be_told_is_said():
    files = project_files("base")
    edit(files, "MyGLWidget.cpp", '"llumAmbient"', '"ka"')
    reading = read(files).reading
    assert reading.values["uniform_names"] == {"light_position": "posFocus", "light_color": "colorFocus"}
    assert reading.notes == [
        "whether the uniform ka is the light's position, colour or ambient cannot be told"
    ]


def test_a_position_times_another_matrix_is_not_called_sco():
    files = project_files("base")
    function(
        files,
        "MyGLWidget.cpp",
        "void MyGLWidget::enviaFocus",
        "void MyGLWidget::enviaFocus ()\n{\n"
        "  glm::mat4 M = glm::rotate(glm::mat4(1.f), 0.5f, glm::vec3(0,1,0));\n"
        "  glm::vec4 p = M * glm::vec4(posFocus, 1.0);\n  glUniform3fv (posFocusLoc, 1, &p[0]);\n}",
    )
    reading = read(files).reading
    assert "light_position_space" in reading.failed
    assert "not the view matrix" in reading.unread["light_position_space"]


def test_a_program_of_exercises_one_to_four_sets_no_light_and_that_is_no_failure():
    files = project_files("base")
    function(files, "MyGLWidget.cpp", "void MyGLWidget::initializeGL", "")
    function(files, "MyGLWidget.cpp", "void MyGLWidget::keyPressEvent", "")
    reading = read(files).reading
    assert reading.values["floor_wall_material"] == BLUE
    assert set(reading.unread) == {
        "uniform_names",
        "light_position",
        "light_position_space",
        "light_color",
        "key_moves",
    }
    assert reading.failed == set()


# -- programs the reader cannot follow ----------------------------------------------------------


def test_a_program_that_recurses_forever_is_unread_quickly():
    files = project_files("base")
    function(
        files, "MyGLWidget.cpp", "void MyGLWidget::paintGL", "void MyGLWidget::paintGL () { paintGL(); }"
    )
    reading = read(files).reading
    assert reading.failed == {"floor_wall_material", "key_moves", "uniform_names"}
    assert "calls nest more than 32 deep" in reading.unread["key_moves"]


def test_a_program_too_long_to_follow_is_unread_not_guessed():
    files = project_files("base")
    loops = "for (int i = 0; i < 4000; i++) for (int j = 0; j < 4000; j++) escala += 1;"
    edit(
        files,
        "MyGLWidget.cpp",
        "  BL3GLWidget::initializeGL();",
        "  BL3GLWidget::initializeGL();\n  " + loops,
    )
    reading = read(files).reading
    assert reading.unread["floor_wall_material"] == "the program takes too many steps to follow"
