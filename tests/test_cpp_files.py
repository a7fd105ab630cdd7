"""Students' C++ files are untrusted: comments, `#if 0`, macros and odd encodings are read as the
compiler reads them; binary, huge, broken or hostile files give a sentence, never a crash or a
hang, and the reading is linear in the size of the file."""

from __future__ import annotations

import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_cpp_projects import BLUE, LIMIT, project_files, read

from grader.submission.cpp.lexer import Unreadable, decode, expand, lex
from grader.submission.cpp.project import find_projects, is_widget_source
from grader.submission.cpp.units import parse_unit
from grader.submission.files import HandIn

pytestmark = pytest.mark.usefixtures("no_gl")


def texts(tokens) -> list[str]:
    return [t.text for t in tokens]


def test_comments_and_disabled_code_are_left_out_and_lines_kept():
    text = (
        "a = 1; // b = 2;\n"
        "/* c = 3;\n d = 4; */ e = 5;\n"
        "#if 0\nf = 6;\n#else\ng = 7;\n#endif\n"
        "#ifdef NOT_DEFINED\nh = 8;\n#endif\n"
        '#define PAS 0.5f\ni = PAS; s = "// not a comment";\n'
    )
    lexed = lex(text, "x.cpp")
    tokens = expand(lexed.tokens, lexed.defines)
    assert texts(tokens) == [
        *("a", "=", "1", ";", "e", "=", "5", ";", "g", "=", "7", ";"),
        *("i", "=", "0.5f", ";", "s", "=", '"// not a comment"', ";"),
    ]
    assert [t.line for t in tokens if t.text in ("e", "g", "0.5f")] == [3, 7, 13]  # a macro: where used


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"\x00\x01\x02int x;", "is a binary file"),
        (b"x" * (LIMIT + 1), "larger than the limit"),
        (b" \n\t", "is empty"),
        (b"\xff\xfe\x00\xd8", "says it is UTF-16 but is not"),
    ],
)
def test_files_that_are_no_cpp_text_say_why(data, words):
    with pytest.raises(Unreadable, match=words):
        decode(data, "MyGLWidget.cpp", LIMIT)


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16", "latin-1", "cp1252"])
def test_other_encodings_of_a_project_are_read(encoding):
    files = project_files("base")
    text = (
        files["MyGLWidget.cpp"].decode("utf-8").replace("// MyGLWidget.cpp", "// Càlcul del focus: l'òptica")
    )
    files["MyGLWidget.cpp"] = text.replace("\n", "\r\n").encode(encoding)
    reading = read(files).reading
    assert reading.values["floor_wall_material"] == BLUE
    assert reading.read_from["floor_wall_material"] == "MyGLWidget.cpp:66-69"  # lines as in the file


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"\x00binary" * 100, "MyGLWidget.cpp is a binary file"),
        (b"int x;\n" * 40000, "larger than the limit"),
    ],
)
def test_an_unreadable_widget_source_leaves_every_value_unread(data, words):
    # Reading the base class alone would give its purple default, which is not what this
    # student's program sets.
    files = project_files("base")
    files["MyGLWidget.cpp"] = data
    (project,) = find_projects(files, LIMIT, [])
    assert any(words in p for p in project.problems)
    assert project.reading.values == {}
    assert all(words in why for why in project.reading.unread.values())


def test_hostile_nesting_is_bounded_and_the_rest_still_read():
    files = project_files("base")
    deep = "float x = " + "(" * 50_000 + "1" + ")" * 50_000 + ";"
    files["MyGLWidget.cpp"] += f"void MyGLWidget::nothing () {{ {deep} }}\n".encode()
    started = time.perf_counter()
    reading = read(files).reading
    assert time.perf_counter() - started < 5
    assert reading.values["floor_wall_material"] == BLUE


@pytest.mark.parametrize(
    "text",
    [
        "void MyGLWidget::paintGL () { glUniform3fv(",  # cut off in a call
        "}}}} ))) void f( { ] int x = ;",
        "class MyGLWidget : public { void initializeGL(); ",
        "#if 1\n#else\n#endif\n#endif\n#else\n",
        "#define A B B\n#define B A A\nint x = A;",
        "template <typename T> T f(T x) { return x < 2 ? x : f(x - 1); } int y = f<int>(3);",
        "auto g = [&](float a) { return a * 2; }; for (auto v : things) { posFocus += v; }",
    ],
)
def test_broken_code_never_breaks_the_reader(text):
    files = {"MyGLWidget.cpp": text.encode(), "p.pro": b"SOURCES += MyGLWidget.cpp"}
    (project,) = find_projects(files, LIMIT, [])
    assert project.reading.values.get("floor_wall_material") is None
    assert project.reading.unread["floor_wall_material"]


def test_macros_that_expand_without_end_are_refused():
    text = "".join(f"#define M{i} M{i + 1} M{i + 1}\n" for i in range(8)) + "int x = M0;\n" * 2000
    lexed = lex(text, "x.cpp")
    with pytest.raises(Unreadable, match="macros expand to more than"):
        expand(lexed.tokens, lexed.defines)


def test_reading_time_grows_linearly_with_the_file():
    body = "void MyGLWidget::f{n} () {{ amb = glm::vec3(0, 0, 0.2); /* x */ posFocus.x -= 0.1; }}\n"

    def parse(copies: int) -> float:
        """The fastest of five readings: a loaded machine only ever makes one slower."""
        text = "".join(body.format(n=i) for i in range(copies))
        times = []
        for _ in range(5):
            started = time.perf_counter()
            parse_unit(lex(text, "x.cpp").tokens)
            times.append(time.perf_counter() - started)
        return min(times)

    parse(50)  # warm
    small, large = parse(200), parse(1600)  # 8x the text: linear is ~8x, quadratic 64x
    assert large < 20 * small + 0.05, (small, large)


def test_a_directive_full_of_comment_openers_is_linear():
    text = "#define X " + "/* " * 60_000 + "\nint y;\n"
    started = time.perf_counter()
    assert texts(lex(text, "x.cpp").tokens) == ["int", "y", ";"]
    assert time.perf_counter() - started < 2


_PIECES = st.sampled_from(
    [
        "void", "MyGLWidget", "::", "initializeGL", "(", ")", "{", "}", ";", "posFocus", ".x", "-=",
        "0.1", "glm::vec3", "amb", "=", "glUniform3fv", ",", "&", "[0]", "if", "else", "for", "switch",
        "case", "Qt::Key_K", ":", "break", "#if 0\n", "#endif\n", "/*", "*/", "//", "\n", '"', "'",
        "class", "public", "BL3GLWidget", "return", "while", "++", "<", ">", "*", "~",
    ]
)  # fmt: skip


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_PIECES, max_size=120))
def test_any_soup_of_cpp_tokens_is_read_or_said_unread(pieces):
    files = {"MyGLWidget.cpp": " ".join(pieces).encode(), "MyGLWidget.h": b"class MyGLWidget {};"}
    for project in find_projects(files, LIMIT, []):
        assert set(project.reading.unread) | set(project.reading.values)


def test_a_folder_is_read_for_its_project_files_only(tmp_path):
    names = [
        "lab/Lab3.pro",
        "lab/MyGLWidget.cpp",
        "lab/MyGLWidget.h",
        "lab/BL3GLWidget.cpp",
        "lab/main.cpp",
        "lab/MyForm.cpp",
        "lab/shaders/basicLlumShader.vert",
        "build-Lab3-Desktop-Debug/moc_MyGLWidget.cpp",
        "Model/model.cpp",
        "lab/Lab3.pro.user",
    ]
    for name in names:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(b"x")
    assert sorted(HandIn.from_path(tmp_path, LIMIT).files) == [
        "lab/BL3GLWidget.cpp",
        "lab/Lab3.pro",
        "lab/MyGLWidget.cpp",
        "lab/MyGLWidget.h",
        "lab/shaders/basicLlumShader.vert",
    ]
    assert is_widget_source("src/GLWidget.hpp") and not is_widget_source("ui_MyGLWidget.h")
