"""Compile bombs (grader/grading/compile_guard.py and the bounds of compile.py): a short shader
that the driver takes minutes and gigabytes to compile is refused before the driver sees it, in
the student's words, and a compile that still runs past its bounds ends the worker, which the
pool answers as a compile error and replaces.

The estimate's tests need no GL. The bound of the driver's compile runs in a process of its own
(it ends that process), and the end-to-end test grades through a real WorkerPool."""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import Future

import pytest
from pebble import ProcessExpired

from conftest import REFERENCES, ROOT, SHADERS, grade_text
from grader import Settings, decode_source
from grader.engine.protocol import ShaderBuildError
from grader.grading import compile as stage
from grader.grading.compile import (
    COMPILE_TIMEOUT_EXIT,
    CompileTooLong,
    check_expansion,
    expansion_error,
    explain_build_error,
    stopped_report,
)
from grader.grading.compile_guard import (
    ARRAY_VALUES_LIMIT,
    EXPANSION_LIMIT,
    NESTING_LIMIT,
    REAL_TERMS,
    estimate,
)
from grader.grading.exercises import load_exercises
from grader.grading.job import GradeJob
from grader.grading.mistakes import load_mistakes
from grader.grading.pool import WorkerPool, report_of

HEAD = "#version 330 core\nin vec3 vertex;\nin vec3 normal;\nuniform mat4 proj, view, TG;\nout vec3 fcolor;\n"
MAIN = "void main(){{fcolor=vec3({});gl_Position=proj*view*TG*vec4(vertex,1);}}\n"


def nested_calls(levels: int = 20) -> str:
    """Each function calls the one before twice: 2^levels copies of f0 once inlined."""
    functions = ["float f0(float x){return sin(x);}"]
    functions += [f"float f{i}(float x){{return f{i - 1}(x)+f{i - 1}(-x);}}" for i in range(1, levels)]
    return HEAD + "\n".join(functions) + "\n" + MAIN.format(f"f{levels - 1}(normal.x)")


def define_chain(levels: int = 20) -> str:
    """Each macro uses the one before twice: 2^levels copies of normal.x."""
    lines = ["#define A0 normal.x", *(f"#define A{i} (A{i - 1}+A{i - 1})" for i in range(1, levels + 1))]
    return HEAD + "\n".join(lines) + "\n" + MAIN.format(f"A{levels}")


def const_array(n: int = 20_000) -> str:
    values = ",".join(f"{i % 97}.0" for i in range(n))
    return HEAD + f"const float T[{n}] = float[{n}]({values});\n" + MAIN.format(f"T[int(normal.x*{n - 1}.0)]")


def function_macros(levels: int = 8) -> str:
    """A(x) = A'(A'(x)): 2^(2^levels) copies."""
    lines = ["#define A0(x) (x+x)", *(f"#define A{i}(x) A{i - 1}(A{i - 1}(x))" for i in range(1, levels + 1))]
    return HEAD + "\n".join(lines) + "\n" + MAIN.format(f"A{levels}(normal.x)")


def applied_macros(levels: int = 4) -> str:
    """The doubling hidden behind a macro that applies the macro it is given: only cpp's
    rescanning shows it (levels 4: 2^16 copies, 1 s and 4 GB on llvmpipe)."""
    lines = ["#define D0(x) (x+x)"]
    for i in range(1, levels + 1):
        lines += [f"#define AP{i}(f, x) f(x)", f"#define D{i}(x) AP{i}(D{i - 1}, AP{i}(D{i - 1}, x))"]
    return HEAD + "\n".join(lines) + "\n" + MAIN.format(f"D{levels}(normal.x)")


def macro_calls(levels: int = 20) -> str:
    """The calls that double are written by a macro."""
    functions = ["#define TWICE(f, x) (f(x) + f(-x))", "float f0(float x){return sin(x);}"]
    functions += [f"float f{i}(float x){{return TWICE(f{i - 1}, x);}}" for i in range(1, levels)]
    return HEAD + "\n".join(functions) + "\n" + MAIN.format(f"f{levels - 1}(normal.x)")


def long_sum(n: int = 20_000) -> str:
    """One expression 20,000 operations deep: the compiler's recursion overflows its stack."""
    return HEAD + MAIN.format("+".join(["normal.x"] * n))


BOMBS = {"functions": nested_calls, "macros": define_chain, "arrays": const_array}


def real_shaders() -> dict[str, str]:
    """Every real shader there is: the corpus, the references, the examples and the known
    mistakes' shaders of each exercise."""
    files = [*SHADERS.rglob("*.vert"), *REFERENCES.rglob("*.vert"), *(ROOT / "examples").rglob("*.vert")]
    found = {str(p.relative_to(ROOT)): p.read_text(encoding="utf-8") for p in files}
    scenes, references = ROOT / "scenes", REFERENCES
    for exercise in load_exercises(scenes, references).values():
        for mistake in load_mistakes(scenes, references):
            source = mistake.source_for(exercise)
            if source is not None:
                found[f"mistake {mistake.id} on ex{exercise.number}"] = source
    assert len(found) > 100
    return found


# ---- the estimate ---------------------------------------------------------------------------


def test_the_bombs_are_small():
    assert len(nested_calls(20)) < 1024 and len(define_chain(20)) < 1024 and len(function_macros()) < 600


@pytest.mark.parametrize(
    "kind, words, line",
    [
        (
            "functions",
            ["its 20 functions then expand to about 9,400,000 terms", "f19 calls f18 twice, f18 calls f17"],
            "float f19(float x){return f18(x)+f18(-x);}",
        ),
        (
            "macros",
            ["macros expand to about 6,300,000 terms", "because A20 uses A19 twice, A19 uses"],
            "#define A20",
        ),
        ("arrays", ["its array lists 20,000 values", "at most 2,000"], "const float T[20000]"),
    ],
)
def test_each_bomb_is_refused_saying_what_expands_and_how_much(kind: str, words: list[str], line: str):
    source = BOMBS[kind]()
    started = time.perf_counter()
    result = expansion_error(source)
    assert time.perf_counter() - started < 0.5
    assert result is not None and not result.ok and not result.log
    assert result.explanation.startswith("This shader takes too long to compile: ")
    for word in words:
        assert word in result.explanation
    assert f"The lab's shaders {'list no array values' if kind == 'arrays' else 'expand to under 600'}" in (
        result.explanation
    )
    (error,) = result.errors
    assert error["message"].startswith("too long to compile") and error["text"].startswith(line)
    assert source.splitlines()[error["line"] - 1].startswith(line)
    growth = estimate(source).past_bounds()  # type: ignore[union-attr]
    assert growth is not None and growth.what == kind


@pytest.mark.parametrize(
    "make, kind, words",
    [
        (function_macros, "macros", "more than a million billion terms (names, numbers and symbols)"),
        (applied_macros, "macros", "more than 60,000 terms"),
        (macro_calls, "functions", "expand to about 10,000,000 terms"),
        (long_sum, "nesting", "line 6 chains 20,001 operations in one expression"),
    ],
)
def test_bombs_behind_macros_and_deep_expressions_are_refused(make, kind: str, words: str):
    result = expansion_error(make())
    growth = estimate(make()).past_bounds()  # type: ignore[union-attr]
    assert result is not None and growth is not None and growth.what == kind
    assert words in result.explanation


def test_a_macro_undefined_before_its_use_does_not_count_and_one_used_before_does():
    unused = define_chain(20).replace("void main", "#undef A20\n#define A20 1.0\nvoid main")
    assert expansion_error(unused) is None
    used = define_chain(20).replace("void main", "float g = A20;\n#undef A20\n#define A20 1.0\nvoid main")
    assert expansion_error(used) is not None


def test_real_shaders_are_accepted_far_within_the_bounds():
    shaders = real_shaders()
    refused = [name for name, text in shaders.items() if expansion_error(text) is not None]
    assert refused == []
    found = [estimate(text) for text in shaders.values()]
    assert all(e is not None for e in found)
    largest = max(e.inlined_terms for e in found if e)
    growth = max(max(e.macro_terms, e.inlined_terms) - e.terms for e in found if e)
    assert largest < REAL_TERMS and 100 * largest < EXPANSION_LIMIT and 100 * growth < EXPANSION_LIMIT
    assert max(e.array_values for e in found if e) == 0 < ARRAY_VALUES_LIMIT
    assert 100 * max(e.nesting for e in found if e) < NESTING_LIMIT


def test_bombs_a_little_smaller_are_accepted():
    """Just under the bounds: these compile in well under a second (2^12 calls: 0.2 s)."""
    assert expansion_error(nested_calls(12)) is None and expansion_error(define_chain(12)) is None
    assert expansion_error(const_array(1000)) is None and expansion_error(long_sum(1500)) is None
    assert expansion_error(function_macros(3)) is None and expansion_error(applied_macros(3)) is None


def test_a_large_flat_shader_is_accepted_quickly():
    """A source of max_source_bytes that expands nothing compiles in ~0.6 s: not refused."""
    lines = [
        "void main(){",
        "float x = normal.x;",
        *(f"x = x * 1.0001 + sin(x + {i}.0);" for i in range(6500)),
    ]
    source = HEAD + "\n".join(lines) + "\nfcolor = vec3(x);\ngl_Position = vec4(vertex, 1);\n}\n"
    assert len(source) < 256 * 1024
    started = time.perf_counter()
    assert expansion_error(source) is None
    assert time.perf_counter() - started < 2.0


def test_odd_sources_are_estimated_without_failing():
    odd = [
        HEAD + "#define A B\n#define B A\n" + MAIN.format("A"),  # a macro cycle
        HEAD + "float f(float x){return f(x);}\n" + MAIN.format("f(1.0)"),  # recursion (a compile error)
        HEAD + "float f(float x){return x;}\nfloat f(vec2 x){return x.x;}\n" + MAIN.format("f(1.0)"),
        HEAD
        + "/* float g() { #define X */ // }\n#define L(a, \\\n b) (a + b)\n"
        + MAIN.format("L(1.0, 2.0)"),
        HEAD + "#define F(x) x\n" + MAIN.format("F((1.0, 2.0)") + "}}}",  # unbalanced
        "",
        "#define\n#undef\n)(}{",
    ]
    for source in odd:
        found = estimate(source)
        assert found is not None and found.past_bounds() is None


def test_the_refusal_is_a_compile_error_with_its_own_words():
    source = nested_calls()
    with pytest.raises(CompileTooLong) as raised:
        check_expansion(source)
    assert isinstance(raised.value, ShaderBuildError) and raised.value.stage == "compile"
    assert explain_build_error(source, raised.value) is raised.value.result
    check_expansion(nested_calls(5))  # accepted: nothing raised


# Refused by the guard, and yet quick for the driver to compile (~20 ms): where the grader does
# not call the guard, the tests below fail at once on it instead of waiting minutes on a bomb.
PROBE = long_sum(2_500)
NOT_GUARDED = "the grader gave the driver a shader the compile guard refuses (Grader._grade calls check?)"


def test_a_bomb_graded_is_a_compile_error_at_once(grader):
    assert grade_text(grader, PROBE, [1]).status == "compile_error", NOT_GUARDED
    started = time.perf_counter()
    report = grade_text(grader, nested_calls(), [1, 2])
    assert time.perf_counter() - started < 2.0  # the driver would take minutes
    assert report.status == "compile_error" and report.score == 0 and not report.compile.ok
    assert report.compile.explanation.startswith("This shader takes too long to compile")
    assert all(e.status == "compile_error" for e in report.exercises)


# ---- the bound of the driver's compile ------------------------------------------------------


def _compile_in_bounds(source: str, limit_s: float) -> None:
    """In a process of its own: a worker's compile of `source`, bounded; exits 0 if it ends."""
    from grader.engine.gl import GLContext

    stage.COMPILE_LIMIT_S = limit_s
    gl = GLContext(16)
    stage.bound_compiles_here()
    with stage.bounded_compile():
        gl.compile((REFERENCES / "ex1.vert").read_text())
    with stage.bounded_compile():
        try:
            gl.compile(source)
        except ShaderBuildError:
            pass


def _run_bounded(source: str, limit_s: float = 1.0) -> tuple[int | None, float]:
    process = multiprocessing.get_context("spawn").Process(target=_compile_in_bounds, args=(source, limit_s))
    started = time.perf_counter()
    process.start()
    process.join(60)
    if process.is_alive():
        process.kill()
    return process.exitcode, time.perf_counter() - started


@pytest.mark.slow
def test_a_compile_past_its_time_ends_the_worker_with_its_exit_code():
    code, took = _run_bounded(nested_calls(15), limit_s=1.0)  # 30 s unbounded
    assert code == COMPILE_TIMEOUT_EXIT and took < 10


@pytest.mark.slow
def test_a_compile_that_runs_out_of_memory_or_stack_ends_the_worker_with_its_exit_code():
    code, took = _run_bounded(function_macros(8), limit_s=30.0)  # 4 GB in ~6 s unbounded
    assert code == 11 and took < 15  # SIGSEGV's number: the crash came while compiling
    code, _ = _run_bounded(long_sum(), limit_s=30.0)  # the compiler's stack overflows
    assert code == 11


def test_outside_a_worker_the_bound_does_nothing(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(stage, "_enabled", False)
    with stage.bounded_compile():
        time.sleep(0.01)


def test_the_stopped_worker_is_answered_as_a_compile_error():
    settings = Settings()
    job = GradeJob(decode_source(nested_calls(16).encode()), (1, 2))
    timed = stopped_report(settings, job, COMPILE_TIMEOUT_EXIT)
    assert timed is not None and timed.status == "compile_error" and not timed.compile.ok
    assert timed.compile.explanation.startswith(
        "This shader takes too long to compile: the driver was still compiling it after 5 s"
    )
    assert "its 16 functions then expand to about 590,000 terms" in timed.compile.explanation
    assert [e.status for e in timed.exercises] == ["compile_error"] * 2
    crashed = stopped_report(settings, job, 11)
    assert crashed is not None and "the compiler crashed while compiling it" in crashed.compile.explanation
    for other in (None, 0, 1, -9, -11, -14):
        assert stopped_report(settings, job, other) is None


def test_the_pool_answers_a_worker_that_ended_while_compiling():
    future: Future[object] = Future()
    future.set_exception(ProcessExpired("Abnormal termination", code=COMPILE_TIMEOUT_EXIT, pid=1))
    job = GradeJob(decode_source(nested_calls(16).encode()), (1,))
    report = report_of(Settings(), job, future)
    assert report.status == "compile_error"
    assert report.compile.explanation.startswith("This shader takes too long to compile")


# ---- end to end -----------------------------------------------------------------------------


@pytest.mark.slow
def test_a_worker_pool_answers_each_bomb_and_then_grades_a_normal_shader():
    good = GradeJob(decode_source((REFERENCES / "ex1.vert").read_bytes()), (1,))
    with WorkerPool(Settings(), jobs=1, warm=False) as pool:
        assert pool.grade(good).status == "graded"  # the worker has started
        assert pool.grade(GradeJob(decode_source(PROBE.encode()), (1,))).status == "compile_error", (
            NOT_GUARDED
        )
        for make in (*BOMBS.values(), function_macros, applied_macros):
            started = time.perf_counter()
            bomb = pool.grade(GradeJob(decode_source(make().encode()), (1,)))
            answered = time.perf_counter() - started
            after = pool.grade(good)
            graded = time.perf_counter() - started - answered
            assert bomb.status == "compile_error" and answered < 10, make.__name__
            assert bomb.compile.explanation.startswith("This shader takes too long to compile")
            assert after.status == "graded" and after.score == after.max_score and graded < 10
