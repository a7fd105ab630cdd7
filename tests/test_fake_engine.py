"""The numpy fake engine: a faithful stand-in for GL (it agrees with the oracle and declares the
reference shaders' interfaces), and grading logic tested through it without EGL, in milliseconds.

No test here may create an OpenGL context: the module-wide fixture makes GLContext and moderngl's
context creation fail loudly.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

import grader.engine.gl as gl
from conftest import assert_no_gl
from grader import Grader, Settings, decode_source, parse_widget
from grader.engine import protocol
from grader.engine.fake import MISTAKES, REFERENCES, FakeEngine, FakeShader, parse_spec
from grader.engine.gl import GLContext
from grader.engine.host import find_light_uniforms, make_draw
from grader.engine.protocol import CompiledProgram, Engine, ShaderBuildError
from grader.engine.scene import HostState, Scene
from grader.oracle import branch_slack, evaluate
from grader.report.records import Report

SETTINGS = Settings(image_size=64)
WIDGET = {
    "floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100},
    "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]},
}
PHONG_ATTRIBUTES = {"vertex": 3, "normal": 3, "matamb": 3, "matdiff": 3, "matspec": 3, "matshin": 1}
MATRICES = {"proj": 16, "view": 16, "TG": 16}


pytestmark = pytest.mark.usefixtures("no_gl")


@pytest.fixture(scope="module")
def lab() -> Iterator[Grader]:
    """One Grader on a fake that knows the references and the known mistakes."""
    with Grader(SETTINGS, FakeEngine.for_lab(SETTINGS)) as grader:
        yield grader


def grade(grader: Grader, text: str, exercise: int) -> Report:
    return grader.grade(decode_source(text.encode(), "test.vert"), [exercise], parse_widget(WIDGET))


def failed(report: Report) -> set[str]:
    return {c.name for e in report.exercises for c in e.checks if not c.passed}


def test_no_test_here_can_make_a_gl_context() -> None:
    assert_no_gl()


def test_both_engines_satisfy_the_protocol() -> None:
    engine = FakeEngine()
    assert isinstance(engine, Engine)
    assert isinstance(engine.compile("fake: ex2"), CompiledProgram)
    # GLContext cannot be made here: its methods are compared with the protocol's instead.
    for name in ("compile", "capture", "render", "forget", "release"):
        wanted = list(inspect.signature(getattr(Engine, name)).parameters)
        assert list(inspect.signature(getattr(GLContext, name)).parameters) == wanted, name
        assert list(inspect.signature(getattr(FakeEngine, name)).parameters) == wanted, name
    assert isinstance(inspect.getattr_static(GLContext, "info"), property)
    assert isinstance(gl.Program("x", _EmptyProgram()), CompiledProgram)  # type: ignore[arg-type]


class _EmptyProgram:
    """Stands for a moderngl.Program with no members, so gl.Program can be built without GL."""

    def __iter__(self) -> Iterator[str]:
        return iter(())


def test_gl_re_exports_the_shared_types() -> None:
    for name in ("Draw", "Interface", "ShaderBuildError", "CompilerMessage", "VARYINGS"):
        assert getattr(gl, name) is getattr(protocol, name)


@pytest.mark.parametrize("number", sorted(REFERENCES))
def test_reference_models_agree_with_the_oracle(scene: Scene, number: int) -> None:
    engine = FakeEngine()
    program = engine.compile(f"fake: ex{number}")
    lights = find_light_uniforms(program.interface, scene)
    model = REFERENCES[number]
    base = HostState(
        floor_wall_material=scene.default_floor_material,
        figure_specular=model.specular,
        light_position=model.light_position or (-1.2, 0.7, 1.5),
        light_color=model.light_color or (0.9, 0.5, 0.3),
        ambient_light=model.ambient_light or (0.3, 0.25, 0.1),
    )
    materials = len(scene.figure.materials)
    states = [
        base,
        replace(base, angle_y=50.0, angle_x=-25.0),
        replace(base, model_rotation=(70.0, (0.3, 1.0, 0.2)), model_scale=(1.6, 0.5, 1.1)),
        replace(
            base,
            angle_y=-30.0,
            model_specular=((0.7, 0.6, 0.5),) * materials,
            model_shininess=(8.0,) * materials,
        ),
        replace(base, model_ambient=((0.5, 0.4, 0.3),) * materials),
    ]
    for state in states:
        for obj in ("figure", "floor", "wall"):
            draw = make_draw(program.interface, scene, state, obj, lights, distinct=True)
            colors, positions = engine.capture(program, draw)
            lighting = evaluate(scene, state, obj)
            defined = np.isfinite(lighting.color).all(axis=1)
            beyond = np.abs(colors - lighting.color).max(axis=1) - branch_slack(lighting)
            assert float(beyond[defined].max()) < 1e-6, (state.describe(), obj)
            scale = 1.0 + np.abs(lighting.position[:, 3:])
            assert float((np.abs(positions - lighting.position) / scale).max()) < 1e-5


def test_reference_models_declare_what_the_reference_shaders_have_active() -> None:
    """As llvmpipe reports the reference shaders (exercise 1 never reads matspec or matshin)."""
    engine = FakeEngine()
    interfaces = {n: engine.compile(f"fake: ex{n}").interface for n in REFERENCES}
    lambert = {k: v for k, v in PHONG_ATTRIBUTES.items() if k not in ("matspec", "matshin")}
    assert dict(interfaces[1].attributes) == lambert
    for n in (1, 2, 3, 4):
        assert dict(interfaces[n].uniforms) == MATRICES
    for n in (2, 3, 4, 5, 6):
        assert dict(interfaces[n].attributes) == PHONG_ATTRIBUTES
    for n in (5, 6):
        assert dict(interfaces[n].uniforms) == {**MATRICES, "llumAmbient": 3, "colorFocus": 3, "posFocus": 3}
        assert set(interfaces[n].uniform_arrays.values()) == {1}
    skeleton = engine.compile("fake: unlit=on").interface
    assert dict(skeleton.attributes) == {"vertex": 3, "matdiff": 3}
    assert "colorFocus" not in engine.compile("fake: ex5 light_color=0.8,0.8,0.8").interface.uniforms


def test_for_lab_knows_every_reference_and_known_mistake(lab: Grader) -> None:
    engine = lab.gl
    assert isinstance(engine, FakeEngine)
    for number, exercise in lab.exercises.items():
        assert engine.compile(exercise.reference_source).shader == REFERENCES[number]
        for mistake in lab.mistakes:
            source = mistake.source_for(exercise)
            if source is not None:
                assert engine.compile(source).shader != REFERENCES[number], (mistake.id, number)
    assert {m.id for m in lab.mistakes} == {key for key, _ in MISTAKES}


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5, 6])
def test_a_reference_gets_full_marks(lab: Grader, number: int) -> None:
    report = grade(lab, lab.exercises[number].reference_source, number)
    assert report.status == "graded"
    assert report.score == report.max_score == lab.exercises[number].max_score
    assert report.exercises[0].mistake is None and not report.findings


@pytest.mark.parametrize(
    ("exercise", "knobs", "failing", "mistake"),
    [
        (2, "ambient=off", {"ambient"}, "ambient_missing"),
        (2, "specular_guard=off", {"guards"}, "specular_without_guard"),
        (2, "specular=off", {"specular", "highlight_moves"}, "lambert_for_phong"),
        (2, "reversed_matrices=on", {"position"}, "wrong_matrix_order"),
        (1, "normal=model_view", {"normals"}, "no_normal_matrix"),
        # Explained by one mistake: only the check that owns it loses points.
        (1, "light_view=off", {"scene_light"}, "light_not_in_sco"),
        # The colour fixed: its check, once (the uniforms check names the same mistake).
        (5, "light_color=0.8,0.8,0.8", {"light_color"}, "light_color_ignored"),
    ],
)
def test_one_knob_fails_the_checks_that_target_it(
    lab: Grader, exercise: int, knobs: str, failing: set[str], mistake: str
) -> None:
    """The checks that own a knob's mistake fail, the others pass (the mistake explains them),
    and the mistake it is gets named."""
    report = grade(lab, f"fake: ex{exercise} {knobs}", exercise)
    result = report.exercises[0]
    assert failed(report) == failing
    assert 0 < result.score < result.max_score
    assert result.mistake is not None and result.mistake.id == mistake


def test_a_compile_error_is_a_compile_error_report(lab: Grader) -> None:
    report = grade(lab, "fake: compile_error", 2)
    assert report.status == "compile_error" and report.score == 0
    assert not report.compile.ok and report.compile.errors[0]["line"] == 1
    assert all(e.status == "compile_error" for e in report.exercises)


def test_a_registered_build_error_keeps_its_log_and_lines() -> None:
    text = "#version 330 core\nvoid main() {\n    gl_Position = vec4(x);\n}\n"
    engine = FakeEngine(shaders={text: ShaderBuildError("compile", "0:3(24): error: `x' undeclared")})
    with Grader(SETTINGS, engine) as grader:
        report = grade(grader, text, 2)
        unknown = grade(grader, "#version 330 core\nvoid main() {}\n", 2)
    assert report.status == "compile_error"
    assert report.compile.errors == [
        {"line": 3, "message": "error: `x' undeclared", "text": "gl_Position = vec4(x);"}
    ]
    assert unknown.status == "compile_error" and "does not know" in unknown.compile.log


@pytest.mark.parametrize("knobs", ["nan=on", "rv_guard=off"])
def test_nan_output_gets_the_non_finite_finding(lab: Grader, knobs: str) -> None:
    report = grade(lab, f"fake: ex2 {knobs}", 2)
    found = [f for f in report.findings if f.kind == "non_finite"]
    assert found and "NaN" in found[0].message and "Patricio" in found[0].message
    assert report.exercises[0].score < report.exercises[0].max_score
    if knobs == "rv_guard=off":  # pow() of a negative base, as the oracle explains it
        assert "pow() of a negative base" in found[0].message
        # and the model without the dot(R, V) guard reproduces the rest: that is the name
        assert report.exercises[0].mistake is not None
        assert report.exercises[0].mistake.id == "specular_without_rv_guard"


def test_render_is_deterministic_and_shows_the_colours(scene: Scene) -> None:
    engine = FakeEngine(64)
    reference, dark = engine.compile("fake: ex2"), engine.compile("fake: ex2 ambient=off")
    state = HostState(floor_wall_material=scene.default_floor_material)
    lights = find_light_uniforms(reference.interface, scene)

    def render(program: CompiledProgram) -> np.ndarray:
        draws = [make_draw(program.interface, scene, state, obj, lights) for obj in ("figure", "room")]
        return engine.render(program, draws, scene.clear_color)  # type: ignore[arg-type]

    image = render(reference)
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert np.array_equal(image, render(reference))
    clear = np.round(np.array(scene.clear_color) * 255).astype(np.uint8)
    background = (image == clear).all(axis=2)
    assert 0.05 < background.mean() < 0.9  # the room and Patricio, with sky around them
    assert not np.array_equal(image, render(dark))
    assert np.array_equal(engine.render(reference, [], (0.0, 0.0, 0.0)), np.zeros((64, 64, 3), np.uint8))


def test_specs_parse_to_knobs() -> None:
    assert parse_spec("fake: ex4") == REFERENCES[4]
    assert parse_spec("fake:") == REFERENCES[2] == FakeShader()
    assert parse_spec("fake: ex5 light_color=1,1,1 shininess=10 normal=object") == replace(
        REFERENCES[5], light_color=(1.0, 1.0, 1.0), shininess=10.0, normal="object"
    )
    assert parse_spec("fake: ex2 light_position=uniform").light_position is None
    for bad in ("fake: colour=red", "fake: specular=maybe", "fake: normal=sideways", "fake: light_color=1,2"):
        with pytest.raises(ShaderBuildError) as error:
            parse_spec(bad)
        assert error.value.messages[0].line == 1


def test_programs_are_built_once_and_forgotten() -> None:
    engine = FakeEngine()
    program = engine.compile("fake: ex2")
    assert engine.compile("fake: ex2") is program and engine.compiled == ["fake: ex2"]
    assert program.key == engine.compile("fake: ex2").key != engine.compile("fake: ex1").key
    engine.forget(program)
    assert engine.compile("fake: ex2") is not program
    engine.release()
    assert engine.info["GL_RENDERER"] == "numpy fake"
