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


def _child_of(pid: int) -> int:
    """The pid of `pid`'s child process, once it has one."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                return int(stat.parent.name)
        time.sleep(0.01)
    raise AssertionError("the command forked no child")


def _busy(pid: int) -> None:
    """Returns once `pid` has spent 0.3 s of CPU: it is drawing."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        if int(fields[11]) + int(fields[12]) >= 30:
            return
        time.sleep(0.02)
    raise AssertionError("the child never got busy")


def _grade_and(path: Path, do: Any, *options: str) -> subprocess.CompletedProcess[str]:
    environment = {**os.environ, "GRADER_SLOW_DRAW_S": "100"}
    command = [*GRADER, "grade", str(path), "--format", "json", *options]
    with subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=environment
    ) as process:
        do(_child_of(process.pid))
        out, err = process.communicate(timeout=60)
    return subprocess.CompletedProcess(command, process.returncode, out, err)


def test_a_child_that_never_answers_is_killed_at_the_limit_and_answered_as_a_timeout(tmp_path):
    shader = tmp_path / "ex1.vert"
    shader.write_text(HANG)
    # Stopped, it can check no deadline of its own: only the command's kill ends it.
    result = _grade_and(shader, lambda child: os.kill(child, signal.SIGSTOP), "--time-limit", "0.5")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["status"] == "timeout" and report["score"] == 0
    assert "Grading stopped at the time limit (0.5 s)" in report["findings"][0]["message"]


def test_a_killed_child_is_an_error_exit_3_and_the_next_shader_is_graded_in_a_new_child(tmp_path):
    (tmp_path / "ex1.vert").write_text(HANG)
    (tmp_path / "ex2.vert").write_text(reference(2))

    def kill(child: int) -> None:
        _busy(child)
        os.kill(child, signal.SIGKILL)  # as a driver crash or the OOM killer would

    result = _grade_and(tmp_path, kill, "-e", "1", "-e", "2", "--time-limit", "30")
    assert result.returncode == 3 and "this is not a grade" in result.stderr
    first, second = json.loads(result.stdout)["shaders"]
    assert (first["file"], first["status"], first["score"]) == ("ex1.vert", "error", None)  # no grade
    assert "worker died (exit code -9)" in first["findings"][0]["message"]
    assert (second["file"], second["status"], second["score"]) == ("ex2.vert", "graded", 10)


def test_grading_a_shader_that_passes_imports_no_scipy():
    # scipy is for the diagnosis' fits, which only a shader that loses points needs.
    statement = (
        "from grader import Grader, decode_source; g = Grader(); "
        "[g.grade(decode_source(open(f'reference_shaders/ex{n}.vert', 'rb').read(), 'a.vert'), [n]) "
        "for n in range(1, 7)]"
    )
    assert not [m for m in _loaded(statement) if m.split(".")[0] == "scipy"]
