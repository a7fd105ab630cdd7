"""The one-shot path: `import grader` loads none of the service's stack, `grader grade` grades in a
child forked from the command (no worker pool) with the same reports as in-process, and a child
that hangs or dies is answered as a timeout or an error (exit 3), never a grade. The commands
run in subprocesses, so that this process, which has GL contexts, never forks."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from conftest import REFERENCES, ROOT, reference
from grader import Grader, HandIn, LocalRunner, Settings, grade_submission

GRADER = [sys.executable, "-m", "grader.cli"]
# Two nested loops: with a slow-draw limit this high, the grading runs until it is stopped.
HANG = reference(1).replace(
    "fcolor = Ambient()",
    "float acc = 0.0;\n"
    "    for (int i = 0; i >= 0; i++) for (int j = 0; j >= 0; j++) acc += sin(acc + normal.x);\n"
    "    fcolor = vec3(acc) + Ambient()",
)
UNUSED = ("fastapi", "starlette", "uvicorn", "sqlalchemy", "alembic", "jinja2", "scipy", "matplotlib")


def _loaded(statement: str) -> list[str]:
    code = f"import json, sys; {statement}; print(json.dumps(sorted(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_import_grader_and_the_command_line_load_no_service_stack():
    for statement in ("import grader", "import grader.cli"):
        loaded = _loaded(statement)
        assert [m for m in loaded if m.split(".")[0] in UNUSED] == [], statement
    assert "grader.batch" not in _loaded("import grader")
    # the one-shot path needs no worker pool, so not pebble; nor GL until the child grades
    assert not {"pebble", "moderngl", "grader.grading.pool"} & set(_loaded("import grader.cli"))


def test_the_lazy_package_still_has_every_name():
    loaded = _loaded("import grader; [getattr(grader, n) for n in grader.__all__]")
    assert "fastapi" in loaded and "grader.batch" in loaded


def _without_timing(data: dict[str, Any]) -> dict[str, Any]:
    data.pop("seconds", None)
    for part in (data, *data.get("shaders", [])):
        part.pop("timing", None)
    return data


def test_a_one_shot_grading_reports_what_grading_in_process_reports(tmp_path):
    result = subprocess.run(
        [*GRADER, "grade", str(REFERENCES), "--format", "json"], capture_output=True, text=True, cwd=ROOT
    )
    assert result.returncode == 0, result.stderr
    with Grader(Settings()) as grader:
        handed_in = HandIn.from_path(REFERENCES, grader.settings.max_source_bytes)
        here = grade_submission(handed_in, LocalRunner(grader)).to_dict()
    assert _without_timing(json.loads(result.stdout)) == _without_timing(here)


def _children_of(pid: int) -> dict[int, int]:
    """`pid`'s child processes, and the CPU time (in ticks) each has spent."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found[int(stat.parent.name)] = int(fields[11]) + int(fields[12])
    return found


def _child_of(pid: int) -> int:
    """The pid of `pid`'s child process, once it has one."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if children := _children_of(pid):
            return min(children)
        time.sleep(0.01)
    raise AssertionError("the command forked no child")


def _busy_child(pid: int) -> int:
    """The child of `pid` that has spent 0.3 s of CPU (it is drawing), once one has."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        busy = [child for child, ticks in _children_of(pid).items() if ticks >= 30]
        if busy:
            return busy[0]
        time.sleep(0.02)
    raise AssertionError("no child got busy")


def _grade_and(
    path: Path, do: Any, *options: str, command: list[str] | None = None
) -> subprocess.CompletedProcess[str]:
    """`grader grade PATH` (or `command`), with `do` done to the command's pid once it runs."""
    environment = {**os.environ, "GRADER_SLOW_DRAW_S": "100"}
    command = command or [*GRADER, "grade", str(path), "--format", "json", *options]
    with subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=environment
    ) as process:
        do(process.pid)
        out, err = process.communicate(timeout=60)
    return subprocess.CompletedProcess(command, process.returncode, out, err)


def _stop_the_child(command: int) -> None:
    os.kill(_child_of(command), signal.SIGSTOP)


def _kill_the_busy_child(command: int) -> None:
    os.kill(_busy_child(command), signal.SIGKILL)  # as a driver crash or the OOM killer would


def test_a_child_that_never_answers_is_killed_at_the_limit_and_answered_as_a_timeout(tmp_path):
    shader = tmp_path / "ex1.vert"
    shader.write_text(HANG)
    # Stopped, it can check no deadline of its own: only the command's kill ends it.
    result = _grade_and(shader, _stop_the_child, "--time-limit", "0.5")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["status"] == "timeout" and report["score"] == 0
    assert "Grading stopped at the time limit (0.5 s)" in report["findings"][0]["message"]


def _one_dead_one_graded(shaders: list[dict[str, Any]]) -> None:
    first, second = shaders
    assert (first["file"], first["status"], first["score"]) == ("ex1.vert", "error", None)  # no grade
    assert "worker died (exit code -9)" in first["findings"][0]["message"]
    assert (second["file"], second["status"], second["score"]) == ("ex2.vert", "graded", 10)


def test_a_killed_child_is_an_error_exit_3_and_the_other_shader_is_graded(tmp_path):
    """Two shaders, graded by two children at once on two cores (one where there is one)."""
    (tmp_path / "ex1.vert").write_text(HANG)
    (tmp_path / "ex2.vert").write_text(reference(2))
    result = _grade_and(tmp_path, _kill_the_busy_child, "-e", "1", "-e", "2", "--time-limit", "30")
    assert result.returncode == 3 and "this is not a grade" in result.stderr
    _one_dead_one_graded(json.loads(result.stdout)["shaders"])


# One child for a folder's shaders, as on one core: the shader after one that ended it goes to a
# new child.
_ONE_CHILD = """
import json, sys
from pathlib import Path
from grader import HandIn, Settings, grade_submission
from grader.grading.oneshot import ForkRunner
settings = Settings.from_env()
handed_in = HandIn.from_path(Path(sys.argv[1]), settings.max_source_bytes)
report = grade_submission(handed_in, ForkRunner(settings, children=1), exercises=[1, 2])
print(json.dumps(report.to_dict()))
"""


def test_with_one_child_the_shader_after_a_killed_child_is_graded_in_a_new_child(tmp_path):
    (tmp_path / "ex1.vert").write_text(HANG)
    (tmp_path / "ex2.vert").write_text(reference(2))
    command = [sys.executable, "-c", _ONE_CHILD, str(tmp_path)]
    result = _grade_and(tmp_path, _kill_the_busy_child, command=command)
    assert result.returncode == 0, result.stderr
    _one_dead_one_graded(json.loads(result.stdout)["shaders"])


def test_grading_a_shader_that_passes_imports_no_scipy():
    # scipy is for the diagnosis' fits, which only a shader that loses points needs.
    statement = (
        "from grader import Grader, decode_source; g = Grader(); "
        "[g.grade(decode_source(open(f'reference_shaders/ex{n}.vert', 'rb').read(), 'a.vert'), [n]) "
        "for n in range(1, 7)]"
    )
    assert not [m for m in _loaded(statement) if m.split(".")[0] == "scipy"]
