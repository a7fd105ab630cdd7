"""The bench's cold-start rows: whole commands in fresh processes, as a student's terminal, a CI
job or a just-started service meets them, beside a naive grader written here for the comparison
(one process that opens an EGL context, renders the student's shader and the reference once
each at 500x500 and diffs them). Each time is the fastest of a few runs: noise only adds."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path

from grader.cpus import process_cpus
from grader.settings import DEFAULT_REFERENCE_SHADERS as REFERENCES

NAIVE_GRADER = r"""
import sys
import moderngl
import numpy as np

student, reference = (open(path).read() for path in sys.argv[1:3])
ctx = moderngl.create_standalone_context(require=330, backend="egl")
fbo = ctx.simple_framebuffer((500, 500))
fbo.use()
# A sphere of 64 x 32 quads, its normals its positions.
u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 65), np.linspace(0, np.pi, 33))
p = np.stack([np.cos(u) * np.sin(v), np.cos(v), np.sin(u) * np.sin(v)], -1).astype("f4")
quads = [(i, j) for i in range(32) for j in range(64)]
index = np.array([[i * 65 + j, i * 65 + j + 1, (i + 1) * 65 + j, (i + 1) * 65 + j,
                   i * 65 + j + 1, (i + 1) * 65 + j + 1] for i, j in quads], "i4").ravel()
vertices = p.reshape(-1, 3)[index]
fragment = "#version 330 core\nin vec3 fcolor;\nout vec4 c;\nvoid main() { c = vec4(fcolor, 1); }\n"
view = np.eye(4, dtype="f4")
view[3, 2] = -3.0  # column-major: the camera 3 units back
proj = np.zeros((4, 4), "f4")
proj[0, 0] = proj[1, 1] = 1.7
proj[2, 2], proj[2, 3], proj[3, 2] = -1.02, -1.0, -0.2

def render(source):
    program = ctx.program(vertex_shader=source, fragment_shader=fragment)
    values = {"proj": proj, "view": view, "TG": np.eye(4, dtype="f4")}
    for name, value in values.items():
        if name in program:
            program[name].write(value.tobytes())
    count = len(vertices)
    data = {"vertex": vertices, "normal": vertices, "matamb": np.full((count, 3), 0.2, "f4"),
            "matdiff": np.full((count, 3), 0.6, "f4"), "matspec": np.ones((count, 3), "f4"),
            "matshin": np.full((count, 1), 50.0, "f4")}
    buffers = [(ctx.buffer(a.tobytes()), f"{a.shape[1]}f", n) for n, a in data.items() if n in program]
    array = ctx.vertex_array(program, buffers)
    fbo.clear(0.5, 0.7, 1.0)
    array.render()
    return np.frombuffer(fbo.read(), np.uint8).astype(np.int16)

diff = np.abs(render(student) - render(reference))
print("score", 10 if diff.max() <= 8 else 0, "mean difference", float(diff.mean()))
"""

RUNS = 3


# Runs a command and prints its wall time and peak memory: started from this small process, the
# command's peak is its own, where one started from the bench's big process would count the
# bench's pages it shares until it executes.
_TIMED = """
import os, subprocess, sys, time
started = time.perf_counter()
process = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL)
_, status, usage = os.wait4(process.pid, 0)
print(time.perf_counter() - started, usage.ru_maxrss, os.waitstatus_to_exitcode(status))
"""


def _fastest(commands: Sequence[list[str]], environment: dict[str, str] | None = None) -> tuple[float, int]:
    """The fastest wall time of `commands` (one run each: the same command each time, but for a
    fresh copy of the shader), and the most memory (KB of RSS) of any process they ran; each
    must exit 0."""
    best, memory = float("inf"), 0
    for command in commands:
        found = subprocess.run(
            [sys.executable, "-c", _TIMED, *command], capture_output=True, text=True, env=environment
        )
        seconds, peak, status = found.stdout.split()
        assert found.returncode == 0 and status == "0", f"{command} exited {status}: {found.stderr}"
        best, memory = min(best, float(seconds)), max(memory, int(peak))
    return best, memory


def _grader(*args: str) -> list[str]:
    """The `grader` command as its entry point runs it (the resident grader's client first)."""
    return [sys.executable, "-m", "grader", *args]


def _fresh_copy(source: Path, folder: Path, name: str) -> Path:
    """A copy no cache has seen (Mesa's, a worker's reports): what a new student's shader is."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(f"{source.read_text(encoding='utf-8')}\n// {uuid.uuid4()}\n", encoding="utf-8")
    return folder / name


def _fresh_repository(folder: Path) -> Path:
    for n in range(1, 7):
        _fresh_copy(REFERENCES / f"ex{n}.vert", folder, f"ex{n}.vert")
    return folder


def cold_starts(floor_s: float, runs: int = RUNS, class_size: int = 60) -> dict[str, float]:
    """Seconds (and KB) of the cold commands, and of the same commands answered by a resident
    grader (`grader daemon start`); `floor_s` is the bench's bare floor per shader."""
    found: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="grader-cold-") as temp:
        root = Path(temp)
        # A daemon folder of the bench's own: empty for the cold rows (none a developer left
        # running answers them), then the resident rows' daemon's.
        daemons = Path(tempfile.mkdtemp(prefix="gd-", dir="/tmp"))
        environment = {**os.environ, "GRADER_DAEMON_DIR": str(daemons)}
        ex2 = REFERENCES / "ex2.vert"
        students = [_fresh_copy(ex2, root / f"run{i}", "student.vert") for i in range(runs)]
        naive = [[sys.executable, "-c", NAIVE_GRADER, str(student), str(ex2)] for student in students]
        found["naive_one_image_s"], found["naive_one_image_kb"] = _fastest(naive, environment)
        one = [_grader("grade", str(student), "-e", "2") for student in students]
        found["one_exercise_s"], found["one_exercise_kb"] = _fastest(one, environment)
        six = [_grader("grade", str(_fresh_repository(root / f"repo{i}"))) for i in range(runs)]
        found["all_six_s"], found["all_six_kb"] = _fastest(six, environment)
        for i in range(class_size):
            n = i % 6 + 1
            _fresh_copy(REFERENCES / f"ex{n}.vert", root / "class" / f"student{i:02d}", f"ex{n}.vert")
        batch = _grader("batch", str(root / "class"), "--out", str(root / "class.csv"))
        found["class_s"], _ = _fastest([batch], environment)
        # The floor of the warm batch's row too: its ratio is wall time per shader over it.
        found["class_floor_s"] = class_size * floor_s
        found["first_request_s"], found["service_start_s"], found["worker_kb"] = first_request(root, ex2)
        found.update(resident(root, runs, environment))
        shutil.rmtree(daemons, ignore_errors=True)
    return found


def resident(root: Path, runs: int, environment: dict[str, str]) -> dict[str, float]:
    """The one-shot commands again, answered by a resident grader started for them: the start
    until it answers, then each command with a shader it has not seen."""
    found: dict[str, float] = {}
    environment = {k: v for k, v in environment.items() if k != "GRADER_DAEMON"}  # on, whatever the caller's
    started = time.perf_counter()
    start = _grader("daemon", "start", "--idle", "300")
    subprocess.run(start, env=environment, check=True, capture_output=True)
    found["daemon_start_s"] = time.perf_counter() - started
    try:
        time.sleep(3.0)  # its workers warm, as between a student's `daemon start` and first grade
        ex2 = REFERENCES / "ex2.vert"
        students = [_fresh_copy(ex2, root / f"resident{i}", "student.vert") for i in range(runs)]
        one = [_grader("grade", str(student), "-e", "2") for student in students]
        found["resident_one_exercise_s"], found["resident_one_exercise_kb"] = _fastest(one, environment)
        six = [_grader("grade", str(_fresh_repository(root / f"resident-repo{i}"))) for i in range(runs)]
        found["resident_all_six_s"], found["resident_all_six_kb"] = _fastest(six, environment)
        about = json.loads(
            subprocess.run(
                [sys.executable, "-c", _PING], env=environment, check=True, capture_output=True, text=True
            ).stdout
        )
        assert about["gradings"] == 2 * runs, f"the resident grader ran {about['gradings']} of {2 * runs}"
        found["daemon_kb"] = tree_memory(about["pid"])
    finally:
        subprocess.run(_grader("daemon", "stop"), env=environment, capture_output=True)
    return found


# The daemon's own count of the commands it ran: the resident rows are its, not a fallback's.
_PING = """
import json
from grader.daemon.client import daemon_folder
from grader.daemon.server import ask
print(json.dumps(ask(daemon_folder(), "ping")))
"""


def first_request(root: Path, shader: Path) -> tuple[float, float, float]:
    """`grader serve` in a fresh process: the seconds from when it accepts connections to the
    answer of its first POST /grade, from its launch to that answer, and the memory of each of
    its workers once they have warmed (`worker_memory`)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    environment = {**os.environ, "GRADER_DATA_DIR": str(root / "service")}
    started = time.perf_counter()
    server = subprocess.Popen(
        _grader("serve", "--port", str(port)),
        env=environment,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        url = f"http://127.0.0.1:{port}"
        _until(lambda: _answers(f"{url}/exercises"), 60.0)
        listening = time.perf_counter()
        body, kind = _multipart(shader.read_bytes() + f"\n// {uuid.uuid4()}\n".encode(), "2")
        request = urllib.request.Request(f"{url}/grade", body, {"Content-Type": kind})
        with urllib.request.urlopen(request, timeout=120) as answer:
            assert json.loads(answer.read())["status"] == "graded"
        answered = time.perf_counter()
        memory = worker_memory(server.pid)
    finally:
        server.terminate()
        server.wait(30)
        shutil.rmtree(root / "service", ignore_errors=True)
    return answered - listening, answered - started, memory


def worker_memory(server: int, settle_s: float = 3.0) -> float:
    """The mean proportional set size (KB, shared pages split among the processes sharing them)
    of a service's grading workers, after `settle_s` for their warming: the leaves of its tree
    of processes but multiprocessing's resource tracker (linux only, else 0)."""
    time.sleep(settle_s)
    tree = _descendants(server)
    leaves = [pid for pid in tree if pid != server and not any(_parent(p) == pid for p in tree)]
    sizes = [size for pid in leaves if not _tracker(pid) and (size := _pss_kb(pid)) is not None]
    return sum(sizes) / len(sizes) if sizes else 0.0


def tree_memory(root: int) -> float:
    """The proportional set size (KB) of `root` and every process below it, all together."""
    return sum(size for pid in _descendants(root) if (size := _pss_kb(pid)) is not None)


def _parent(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return None


def _descendants(root: int) -> list[int]:
    """`root` and the processes below it (linux only, else none)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        if (parent := _parent(int(stat.parent.name))) is not None:
            children.setdefault(parent, []).append(int(stat.parent.name))
    found, tree = [], [root]
    while tree:
        pid = tree.pop()
        found.append(pid)
        tree += children.get(pid, [])
    return found if Path(f"/proc/{root}").exists() else []


def _tracker(pid: int) -> bool:
    try:
        return b"resource_tracker" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return True


def _pss_kb(pid: int) -> float | None:
    try:
        rollup = Path(f"/proc/{pid}/smaps_rollup").read_text()
    except OSError:
        return None
    return sum(float(line.split()[1]) for line in rollup.splitlines() if line.startswith("Pss:"))


def _answers(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=5):
            return True
    except (urllib.error.URLError, ConnectionError):
        return False


def _until(condition: Callable[[], bool], limit_s: float) -> None:
    deadline = time.monotonic() + limit_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"not ready within {limit_s:g} s")
        time.sleep(0.01)


def _multipart(shader: bytes, exercise: str) -> tuple[bytes, str]:
    boundary = uuid.uuid4().hex
    parts = [
        f'--{boundary}\r\nContent-Disposition: form-data; name="shader"; filename="ex2.vert"\r\n\r\n'.encode()
        + shader
        + b"\r\n",
        f'--{boundary}\r\nContent-Disposition: form-data; name="exercise"\r\n\r\n{exercise}\r\n'.encode(),
        f'--{boundary}\r\nContent-Disposition: form-data; name="images"\r\n\r\nfalse\r\n'.encode(),
    ]
    return b"".join(parts) + f"--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"


def cold_rows(measured: dict[str, float]) -> list[str]:
    """The bench table's rows of the cold starts (`measured`'s cold_* keys)."""
    naive = measured["cold_naive_one_image_s"]
    floor = measured["cold_class_floor_s"]

    def row(what: str, key: str, goal: str) -> str:
        seconds = measured[f"cold_{key}_s"]
        memory = measured.get(f"cold_{key}_kb")
        peak = f", {memory / 1024:.0f} MB peak" if memory else ""
        ratio = f"{seconds / naive:.2f}x the naive grader"
        return f"| {what} | {seconds * 1000:.0f} ms = {ratio}{peak} | {goal} |"

    return [
        row("cold: a naive grader (one process: EGL, one 500x500 image each, a diff)", "naive_one_image", ""),
        row("cold: `grader grade ex2.vert -e 2`, whole command", "one_exercise", "<= 0.8x naive (0.5x)"),
        row("cold: `grader grade` of a folder with ex1-ex6.vert, whole command", "all_six", "<= 500 ms"),
        row(
            "resident: `grader grade ex2.vert -e 2` after `grader daemon start`, whole command",
            "resident_one_exercise",
            "<= 0.8x naive (0.5x)",
        ),
        row(
            "resident: `grader grade` of a folder with ex1-ex6.vert, whole command",
            "resident_all_six",
            "<= 500 ms",
        ),
        row("resident: `grader daemon start`, until it answers", "daemon_start", ""),
        f"| resident: the daemon's memory, its workers and fork server included (proportional set size) "
        f"| {measured.get('cold_daemon_kb', 0) / 1024:.0f} MB | |",
        row("cold: `grader serve`, its first POST /grade from when it listens", "first_request", "<= 500 ms"),
        row("cold: `grader serve`, from its launch to its first answer", "service_start", ""),
        f"| cold: `grader serve`, memory per worker (proportional set size, warmed) "
        f"| {measured.get('cold_worker_kb', 0) / 1024:.0f} MB | |",
        f"| cold: `grader batch` of a class of 60 (one exN.vert each), whole command "
        f"| {measured['cold_class_s'] * 1000:.0f} ms = {measured['cold_class_s'] / floor:.2f}x the floor "
        f"({floor * 1000:.0f} ms: 60 floors, as in the warm batch's row; {process_cpus()} workers) "
        "| <= 1.5x the floor |",
    ]


def main() -> None:
    """The bench's cold rows alone (`python -m grader.selfcheck.coldstart`), with the floor
    measured first in this process, as `grader bench` measures it."""
    from grader.grading.grader import Grader
    from grader.selfcheck.bench import floor_seconds, load_cases

    with Grader() as grader:
        grader.warm()
        floor = floor_seconds(grader, load_cases())
    measured = {f"cold_{k}": v for k, v in cold_starts(floor).items()}
    print("\n".join([f"floor per shader: {floor * 1000:.1f} ms", *cold_rows(measured)]))
    print(json.dumps(measured))


if __name__ == "__main__":
    main()
