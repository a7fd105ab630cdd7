"""The resident grader (`grader daemon`): a `grader grade` it runs gives the report, output and
exit status the command gives in its own process; it runs only with its own settings, in the
caller's folder and with the caller's variables; it stops when the grader or the course changes;
and where it is missing, killed, not private or silent, `grader grade` still grades or says why."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_oneshot import _children_of

from grader.daemon import client, server
from grader.settings import Settings

ROOT = Path(__file__).resolve().parent.parent
REFERENCES = ROOT / "reference_shaders"
GRADER = [sys.executable, "-m", "grader"]


def grader(env: dict[str, str], *args: str, cwd: Path = ROOT, stdin: str | None = None):
    return subprocess.run(
        [*GRADER, *args], capture_output=True, text=True, timeout=180, env=env, cwd=cwd, input=stdin
    )


def short_folder() -> Path:
    """A daemon folder whose socket path fits a Unix socket's address."""
    return Path(tempfile.mkdtemp(prefix="gd-", dir="/tmp"))


@pytest.fixture(scope="module")
def daemon() -> Iterator[dict[str, str]]:
    """A resident grader of its own for this module's tests; yields the variables that reach it."""
    folder = short_folder()
    env = {**os.environ, "GRADER_DAEMON_DIR": str(folder / "d")}
    started = grader(env, "daemon", "start", "--idle", "300")
    assert started.returncode == 0, started.stderr
    try:
        yield env
    finally:
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def ping(env: dict[str, str]) -> dict | None:
    return server.ask(Path(env["GRADER_DAEMON_DIR"]), "ping")


def alone(env: dict[str, str]) -> dict[str, str]:
    return {**env, "GRADER_DAEMON": "off"}


def without_timing(report: object) -> object:
    """A JSON report but its timings, which no two runs share."""
    if isinstance(report, dict):
        return {k: without_timing(v) for k, v in report.items() if k != "timing"}
    return [without_timing(v) for v in report] if isinstance(report, list) else report


def fresh_shader(folder: Path, exercise: int, name: str | None = None) -> Path:
    """A reference shader no cache has seen."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / (name or f"ex{exercise}.vert")
    path.write_text((REFERENCES / f"ex{exercise}.vert").read_text() + f"\n// {time.time_ns()}\n")
    return path


def test_the_launcher_imports_only_the_standard_library():
    """What `grader grade` loads before it knows whether a daemon answers: none of the heavy
    packages, or the daemon would save nothing."""
    code = (
        "import sys, grader.launch, grader.daemon.client; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'pydantic', 'click', 'moderngl'}))"
    )
    found = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert found.stdout.strip() == "[]"


def test_a_grading_through_the_daemon_is_the_commands_own(daemon, tmp_path):
    """All six exercises of a student's folder: the same JSON (timings aside) and the same text
    as the command in its own process, and the daemon counts the grading."""
    for n in range(1, 7):
        fresh_shader(tmp_path / "repo", n)
    before = ping(daemon)["gradings"]
    there = grader(daemon, "grade", str(tmp_path / "repo"), "--format", "json")
    here = grader(alone(daemon), "grade", str(tmp_path / "repo"), "--format", "json")
    assert there.returncode == here.returncode == 0, there.stderr
    assert without_timing(json.loads(there.stdout)) == without_timing(json.loads(here.stdout))
    text_there = grader(daemon, "grade", str(tmp_path / "repo" / "ex2.vert"))
    text_here = grader(alone(daemon), "grade", str(tmp_path / "repo" / "ex2.vert"))
    assert text_there.stdout == text_here.stdout and "10 / 10" in text_there.stdout
    assert ping(daemon)["gradings"] == before + 2


def test_the_daemon_writes_in_the_callers_folder(daemon, tmp_path):
    """Relative paths are the caller's: the report, the JUnit file and the pictures land in the
    folder the command was run in."""
    fresh_shader(tmp_path, 4)
    args = ["grade", "ex4.vert", "--out", "report.txt", "--junit", "junit.xml", "--images", "pictures"]
    ran = grader(daemon, *args, cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    assert "10 / 10" in (tmp_path / "report.txt").read_text()
    assert "<testsuite" in (tmp_path / "junit.xml").read_text()
    assert sorted(p.name for p in (tmp_path / "pictures").iterdir()) == [
        "ex4_difference.png",
        "ex4_reference.png",
        "ex4_student.png",
    ]


def test_a_seed_and_a_language_of_the_callers_own(daemon, tmp_path):
    """--seed and --lang (and GRADER_SEED) are the command's: the daemon grades them, with the
    report the command gives alone."""
    shader = str(fresh_shader(tmp_path, 5))
    before = ping(daemon)["gradings"]
    there = grader({**daemon, "GRADER_SEED": "11"}, "grade", shader, "--lang", "ca", "--format", "json")
    here = grader({**alone(daemon), "GRADER_SEED": "11"}, "grade", shader, "--lang", "ca", "--format", "json")
    assert without_timing(json.loads(there.stdout)) == without_timing(json.loads(here.stdout))
    seeded = grader(daemon, "grade", shader, "--seed", "7")
    assert seeded.stdout == grader(alone(daemon), "grade", shader, "--seed", "7").stdout
    assert ping(daemon)["gradings"] == before + 2


@pytest.mark.parametrize(
    ("args", "variables", "field"),
    [
        (["--time-limit", "5"], {}, "time_limit_s"),
        ([], {"GRADER_IMAGE_SIZE": "64"}, "image_size"),
    ],
)
def test_other_settings_are_graded_in_the_commands_own_process(daemon, tmp_path, args, variables, field):
    """The daemon's workers are made for its settings: a command with others is left to its own
    process (it says which), and graded there all the same."""
    shader = str(fresh_shader(tmp_path, 2))
    before = ping(daemon)
    ran = grader({**daemon, **variables}, "grade", shader, *args)
    assert ran.returncode == 0 and "10 / 10" in ran.stdout, ran.stderr
    after = ping(daemon)
    assert (after["gradings"], after["declined"]) == (before["gradings"], before["declined"] + 1)
    assert field in after["last_declined"]


def test_exit_statuses_and_errors_are_the_commands_own(daemon, tmp_path):
    """A usage error (exit 2), a score below --min-score (exit 1) and a shader that does not
    compile (a result, exit 0) read the same through the daemon."""
    lambert = tmp_path / "ex2.vert"
    lambert.write_text((REFERENCES / "ex1.vert").read_text())
    broken = tmp_path / "broken.vert"
    broken.write_text("#version 330 core\nvoid main() { gl_Position = nope; }\n")
    for args in (
        ["grade", str(tmp_path / "missing.vert")],
        ["grade", str(lambert), "--min-score", "100%"],
        ["grade", str(broken), "-e", "1"],
        ["grade", str(lambert), "--seed", "x"],
    ):
        there, here = grader(daemon, *args), grader(alone(daemon), *args)
        assert (there.returncode, there.stdout, there.stderr) == (here.returncode, here.stdout, here.stderr)
    assert grader(daemon, "grade", str(lambert), "--min-score", "100%").returncode == 1


def test_standard_input_is_read_by_the_command_itself(daemon):
    """`grader grade -` reads its own standard input: the daemon is not asked."""
    before = ping(daemon)["gradings"]
    ran = grader(daemon, "grade", "-", "-e", "2", stdin=(REFERENCES / "ex2.vert").read_text())
    assert ran.returncode == 0 and "10 / 10" in ran.stdout, ran.stderr
    assert ping(daemon)["gradings"] == before


def test_a_change_to_the_course_stops_the_daemon(tmp_path):
    """A course's file edited while the daemon runs: the next command says so, is graded in its
    own process with the new file, and the daemon has ended."""
    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "scenes", scenes)
    folder = short_folder()
    env = {**os.environ, "GRADER_DAEMON_DIR": str(folder), "GRADER_SCENES": str(scenes)}
    try:
        assert grader(env, "daemon", "start").returncode == 0
        shader = str(fresh_shader(tmp_path, 2))
        assert grader(env, "grade", shader).returncode == 0
        exercise = scenes / "exercises" / "ex2.toml"
        exercise.write_text(exercise.read_text() + "\n")
        ran = grader(env, "grade", shader)
        assert ran.returncode == 0 and "10 / 10" in ran.stdout
        assert "the course's files changed" in ran.stderr
        assert grader(env, "daemon", "status").returncode == 1
    finally:
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def test_a_relative_course_folder_is_the_callers(tmp_path):
    """GRADER_SCENES=scenes, relative: the daemon started in the course's folder grades the
    commands run there; run elsewhere, where no such folder is, the command says what it says
    in its own process."""
    shutil.copytree(ROOT / "scenes", tmp_path / "course" / "scenes")
    folder = short_folder()
    env = {**os.environ, "GRADER_DAEMON_DIR": str(folder), "GRADER_SCENES": "scenes"}
    shader = str(fresh_shader(tmp_path, 2))
    try:
        assert grader(env, "daemon", "start", "--workers", "1", cwd=tmp_path / "course").returncode == 0
        ran = grader(env, "grade", shader, cwd=tmp_path / "course")
        assert ran.returncode == 0 and "10 / 10" in ran.stdout, ran.stderr
        assert ping(env)["gradings"] == 1
        elsewhere, alone_there = (
            grader(env, "grade", shader, cwd=tmp_path),
            grader({**env, "GRADER_DAEMON": "off"}, "grade", shader, cwd=tmp_path),
        )
        assert elsewhere.returncode == alone_there.returncode == 2
        assert elsewhere.stderr == alone_there.stderr
        assert ping(env)["gradings"] == 1
    finally:
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def test_a_killed_daemon_or_one_not_private_leaves_the_grading_here(tmp_path):
    """A daemon killed leaves its socket behind: commands grade in their own process, and a new
    daemon starts in its place. A folder others may read is not used, and start refuses it."""
    folder = short_folder()
    env = {**os.environ, "GRADER_DAEMON_DIR": str(folder)}
    shader = str(fresh_shader(tmp_path, 1))
    try:
        assert grader(env, "daemon", "start", "--workers", "1").returncode == 0
        os.kill(ping(env)["pid"], signal.SIGKILL)
        time.sleep(0.5)
        assert (folder / client.SOCKET).exists()
        ran = grader(env, "grade", shader)
        assert ran.returncode == 0 and "10 / 10" in ran.stdout and ran.stderr == ""
        assert grader(env, "daemon", "start", "--workers", "1").returncode == 0
        assert ping(env) is not None
        before = ping(env)["gradings"]
        folder.chmod(0o755)
        assert grader(env, "grade", shader).returncode == 0
        assert ping(env) is None  # nor asked by `status` or `stop`
        refused = grader(env, "daemon", "start")
        assert refused.returncode == 2 and "is not private to you" in refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1
        folder.chmod(0o700)
        assert ping(env)["gradings"] == before
    finally:
        folder.chmod(0o700)
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def test_a_shader_that_never_ends_is_a_timeout_and_the_daemon_goes_on(tmp_path):
    """A loop the driver cannot end: the daemon's worker is killed at the limit (here 2 s, the
    daemon's and the command's), the command reports a timeout, and the next one is graded."""
    folder = short_folder()
    env = {**os.environ, "GRADER_DAEMON_DIR": str(folder), "GRADER_TIME_LIMIT": "2"}
    loop = ROOT / "scenes" / "corpus" / "mistakes" / "endless_loop_accumulate.vert"
    try:
        assert grader(env, "daemon", "start", "--workers", "1").returncode == 0
        started = time.monotonic()
        ran = grader(env, "grade", str(loop), "-e", "1", "--format", "json")
        assert json.loads(ran.stdout)["status"] == "timeout", ran.stdout[:500]
        assert time.monotonic() - started < 60
        assert ping(env)["gradings"] == 1
        after = grader(env, "grade", str(fresh_shader(tmp_path / "next", 1)))
        assert after.returncode == 0 and "10 / 10" in after.stdout
        assert ping(env)["gradings"] == 2
    finally:
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def test_an_idle_daemon_ends():
    folder = short_folder()
    env = {**os.environ, "GRADER_DAEMON_DIR": str(folder)}
    try:
        assert grader(env, "daemon", "start", "--idle", "1", "--workers", "1").returncode == 0
        deadline = time.monotonic() + 30
        while grader(env, "daemon", "status").returncode == 0:
            assert time.monotonic() < deadline, "still running"
            time.sleep(0.5)
        assert not (folder / client.SOCKET).exists()
    finally:
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def test_a_daemon_started_on_other_code_answers_stale(tmp_path):
    """A command from changed code (another fingerprint) is not run: the daemon says it is
    stale and ends."""
    resident = server.Daemon(tmp_path)
    request = {"command": "run", "argv": ["grade", "x.vert"], "cwd": "/", "env": {}, "code": "other"}
    answer = resident._handle(request)
    assert answer["status"] == "stale" and "code" in answer["why"]
    assert resident._stopping


def test_the_daemon_runs_only_its_own_settings():
    mine = Settings.from_env({})
    resident = server.Resident(mine, pool=object(), environ={})
    runner = resident.runner_for(Settings.from_env({"GRADER_SEED": "3", "GRADER_LANG": "es"}))
    assert runner.settings.seed == 3 and runner.pool is resident.pool
    with pytest.raises(server.Declined, match="model_path"):
        resident.runner_for(Settings.from_env({}, model_path=ROOT / "scenes" / "model" / "figure.obj"))


def test_a_daemon_that_does_not_answer_is_an_error_not_a_grade(tmp_path, monkeypatch, capsys):
    """A daemon that takes the command and never answers: past the wait, exit status 3 and why."""
    folder = tmp_path / "d"
    folder.mkdir(mode=0o700)
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(folder / client.SOCKET))
    listener.listen(1)
    taken: list[socket.socket] = []  # held open, unanswered
    threading.Thread(target=lambda: taken.append(listener.accept()[0]), daemon=True).start()
    monkeypatch.setenv("GRADER_DAEMON_DIR", str(folder))
    monkeypatch.delenv("GRADER_DAEMON", raising=False)
    monkeypatch.setattr(client, "answer_timeout_s", lambda args: 0.3)
    try:
        assert client.run_in_daemon(["grade", "ex2.vert"]) == client.GRADER_FAILED
    finally:
        for connection in [*taken, listener]:
            connection.close()
    assert "gave no answer within 0.3 s" in capsys.readouterr().err


def test_the_user_at_the_other_end_is_known():
    first, second = socket.socketpair(socket.AF_UNIX)
    with first, second:
        assert server._peer_uid(first) == os.getuid()


def test_a_folder_it_cannot_use_is_refused_in_one_line(tmp_path):
    """A socket path too long for a Unix socket, a folder that cannot be made, a link (another
    user may have made it): one line, exit 2, and `grader grade` does not use it."""
    (tmp_path / "file").write_text("")
    (tmp_path / "mine").mkdir(mode=0o700)
    (tmp_path / "link").symlink_to(tmp_path / "mine")
    for folder, words in (
        (tmp_path / ("x" * 120), "too long for a Unix socket"),
        (tmp_path / "file" / "d", "cannot make the daemon's folder"),
        (tmp_path / "link", "is not private to you"),
    ):
        refused = grader({**os.environ, "GRADER_DAEMON_DIR": str(folder)}, "daemon", "start")
        assert refused.returncode == 2 and words in refused.stderr, refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1
    assert not client.private(tmp_path / "link") and client.private(tmp_path / "mine")


def test_the_answer_wait_follows_the_time_limit(monkeypatch):
    monkeypatch.delenv("GRADER_TIME_LIMIT", raising=False)
    assert client.answer_timeout_s(["grade", "x"]) == 7 * 40
    assert client.answer_timeout_s(["grade", "x", "--time-limit", "5"]) == 7 * 25
    assert client.answer_timeout_s(["grade", "x", "--time-limit=nope"]) == 7 * 40


@pytest.fixture
def own_daemon() -> Iterator[dict[str, str]]:
    """A daemon of the test's own, with a 2 s time limit, and the variables that reach it."""
    folder = short_folder()
    env = {**os.environ, "GRADER_DAEMON_DIR": str(folder), "GRADER_TIME_LIMIT": "2"}
    assert grader(env, "daemon", "start", "--workers", "2").returncode == 0
    try:
        yield env
    finally:
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def stopped_workers(env: dict[str, str]) -> list[int]:
    """The daemon's two grading workers (the fork server's children), stopped (SIGSTOP): a job
    handed to one waits until it is continued or killed."""
    deadline = time.monotonic() + 30
    while len(workers := [w for c in _children_of(ping(env)["pid"]) for w in _children_of(c)]) < 2:
        assert time.monotonic() < deadline, "the daemon's workers did not start"
        time.sleep(0.05)
    for worker in workers:
        os.kill(worker, signal.SIGSTOP)
    return workers


def test_a_daemon_stopped_by_a_signal_leaves_the_command_to_its_own_process(own_daemon, tmp_path):
    """SIGTERM while a command waits for the daemon's workers: the daemon ends, and the
    command, unanswered, is graded in its own process, never a silent success."""
    stopped_workers(own_daemon)
    pid = ping(own_daemon)["pid"]
    command = subprocess.Popen(
        [*GRADER, "grade", str(fresh_shader(tmp_path, 2))],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=own_daemon,
    )
    time.sleep(1.0)
    os.kill(pid, signal.SIGTERM)
    out, err = command.communicate(timeout=120)
    assert command.returncode == 0 and "10 / 10" in out, err
    assert grader(own_daemon, "daemon", "status").returncode == 1


def test_a_caller_that_went_away_gets_no_files_written(own_daemon, tmp_path):
    """The command's caller killed (Ctrl-C, a CI timeout) while the daemon grades: its command
    stops there, as in its own process, so no report appears when the grading ends; the daemon
    goes on."""
    workers = stopped_workers(own_daemon)
    fresh_shader(tmp_path, 2)
    command = subprocess.Popen(
        [*GRADER, "grade", "ex2.vert", "--out", "report.txt"], env=own_daemon, cwd=tmp_path
    )
    time.sleep(1.0)
    command.kill()
    command.wait()
    time.sleep(0.5)
    for worker in workers:
        os.kill(worker, signal.SIGCONT)  # the grading ends now, for no one
    ran = grader(own_daemon, "grade", str(fresh_shader(tmp_path / "next", 2)))
    assert ran.returncode == 0 and "10 / 10" in ran.stdout
    assert not (tmp_path / "report.txt").exists()
    assert ping(own_daemon)["gradings"] == 1


def test_what_the_caller_brings_is_the_commands(daemon, tmp_path):
    """Standard input by another name, an ASCII terminal, a removed working folder, a umask,
    a terminal's width: through the daemon as in the command's own process."""
    shader = fresh_shader(tmp_path, 2)
    text = shader.read_text()
    for args, extra, stdin in (
        (["grade", "./-", "-e", "2"], {}, text),
        (["grade", str(shader), "--lang", "ca"], {"PYTHONIOENCODING": "ascii"}, None),
        (["grade", "--help"], {"COLUMNS": "60"}, None),
    ):
        there = grader({**daemon, **extra}, *args, stdin=stdin)
        here = grader({**alone(daemon), **extra}, *args, stdin=stdin)
        assert (there.returncode, there.stdout, there.stderr) == (here.returncode, here.stdout, here.stderr)
        assert there.returncode == 0 and there.stdout, there.stderr
    gone = tmp_path / "gone"
    gone.mkdir()
    removed = subprocess.run(
        f"cd {gone} && rmdir {gone} && {sys.executable} -m grader grade {shader}",
        shell=True,
        capture_output=True,
        text=True,
        env=daemon,
    )
    assert removed.returncode == 0 and "10 / 10" in removed.stdout, removed.stderr
    for where, env in (("there", daemon), ("here", alone(daemon))):
        made = subprocess.run(
            f"umask 077 && {sys.executable} -m grader grade {shader} --out {tmp_path / where}.txt",
            shell=True,
            env=env,
        )
        assert made.returncode == 0
        assert (tmp_path / f"{where}.txt").stat().st_mode & 0o777 == 0o600


def test_the_models_materials_are_the_courses_files(tmp_path):
    """GRADER_MODEL elsewhere than the scenes: its .mtl edited makes the daemon stale."""
    shutil.copytree(ROOT / "scenes" / "model", tmp_path / "model")
    folder = short_folder()
    env = {
        **os.environ,
        "GRADER_DAEMON_DIR": str(folder),
        "GRADER_MODEL": str(tmp_path / "model" / "figure.obj"),
    }
    try:
        assert grader(env, "daemon", "start", "--workers", "1").returncode == 0
        shader = str(fresh_shader(tmp_path, 2))
        assert grader(env, "grade", shader).returncode == 0 and ping(env)["gradings"] == 1
        materials = tmp_path / "model" / "figure.mtl"
        materials.write_text(materials.read_text() + "\n")
        ran = grader(env, "grade", shader)
        assert ran.returncode == 0 and "the course's files changed" in ran.stderr
    finally:
        grader(env, "daemon", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def test_start_with_other_settings_than_the_running_daemons_is_refused(daemon):
    refused = grader({**daemon, "GRADER_TIME_LIMIT": "5"}, "daemon", "start")
    assert refused.returncode == 2 and "other settings (time_limit_s)" in refused.stderr
    assert grader({**daemon, "GRADER_SEED": "5"}, "daemon", "start").returncode == 0  # a job's own


def test_a_relative_daemon_folder_is_the_callers(tmp_path):
    env = {**os.environ, "GRADER_DAEMON_DIR": "d"}
    here = Path(tempfile.mkdtemp(prefix="gd-", dir="/tmp"))
    try:
        assert grader(env, "daemon", "start", "--workers", "1", cwd=here).returncode == 0
        assert (here / "d" / client.SOCKET).exists()
    finally:
        grader(env, "daemon", "stop", cwd=here)
        shutil.rmtree(here, ignore_errors=True)


def test_an_editors_files_and_a_dangling_link_are_not_code(tmp_path, monkeypatch):
    (tmp_path / "cli.py").write_text("x = 1\n")
    monkeypatch.setattr(client, "PACKAGE", tmp_path)
    before = client.code_fingerprint()
    (tmp_path / ".#cli.py").symlink_to(tmp_path / "nowhere")
    (tmp_path / "cli.py~").write_text("x = 0\n")
    assert client.code_fingerprint() == before
    (tmp_path / "cli.py").write_text("x = 22\n")
    assert client.code_fingerprint() != before
