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
from collections.abc import Callable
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


def _fastest(command: list[str], runs: int, **kwargs: object) -> tuple[float, int]:
    """The fastest wall time of `command` over `runs` runs, and the most memory (KB of RSS) of
    any process it ran; it must exit 0."""
    best, memory = float("inf"), 0
    for _ in range(runs):
        started = time.perf_counter()
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, **kwargs)  # type: ignore[call-overload]
        _, status, usage = os.wait4(process.pid, 0)
        best = min(best, time.perf_counter() - started)
        process.returncode = os.waitstatus_to_exitcode(status)
        assert process.returncode == 0, f"{command} exited {process.returncode}"
        memory = max(memory, usage.ru_maxrss)
    return best, memory


def _grader(*args: str) -> list[str]:
    return [sys.executable, "-m", "grader.cli", *args]


def _fresh_copy(source: Path, folder: Path, name: str) -> None:
    """A copy no cache has seen: what a new student's shader is."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(f"{source.read_text(encoding='utf-8')}\n// {uuid.uuid4()}\n", encoding="utf-8")


def cold_starts(floor_s: float, runs: int = RUNS, class_size: int = 60) -> dict[str, float]:
    """Seconds (and KB) of the cold commands; `floor_s` is the bench's bare floor per shader."""
    found: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="grader-cold-") as temp:
        root = Path(temp)
        ex2 = REFERENCES / "ex2.vert"
        _fresh_copy(ex2, root, "student.vert")
        naive = [sys.executable, "-c", NAIVE_GRADER, str(root / "student.vert"), str(ex2)]
        found["naive_one_image_s"], found["naive_one_image_kb"] = _fastest(naive, runs)
        one = _grader("grade", str(root / "student.vert"), "-e", "2")
        found["one_exercise_s"], found["one_exercise_kb"] = _fastest(one, runs)
        for n in range(1, 7):
            _fresh_copy(REFERENCES / f"ex{n}.vert", root / "repo", f"ex{n}.vert")
        found["all_six_s"], found["all_six_kb"] = _fastest(_grader("grade", str(root / "repo")), runs)
        for i in range(class_size):
            n = i % 6 + 1
            _fresh_copy(REFERENCES / f"ex{n}.vert", root / "class" / f"student{i:02d}", f"ex{n}.vert")
        batch = _grader("batch", str(root / "class"), "--out", str(root / "class.csv"))
        found["class_s"], _ = _fastest(batch, 1)  # every run after the first would meet Mesa's cache
        found["class_floor_s"] = class_size * floor_s / process_cpus()
        found["first_request_s"], found["service_start_s"] = first_request(root, ex2)
    return found


def first_request(root: Path, shader: Path) -> tuple[float, float]:
    """`grader serve` in a fresh process: the seconds from when it accepts connections to the
    answer of its first POST /grade, and from its launch to that answer."""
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
    finally:
        server.terminate()
        server.wait(30)
        shutil.rmtree(root / "service", ignore_errors=True)
    return answered - listening, answered - started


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
        row("cold: `grader serve`, its first POST /grade from when it listens", "first_request", "<= 500 ms"),
        row("cold: `grader serve`, from its launch to its first answer", "service_start", ""),
        f"| cold: `grader batch` of a class of 60 (one exN.vert each), whole command "
        f"| {measured['cold_class_s'] * 1000:.0f} ms = {measured['cold_class_s'] / floor:.2f}x the floor "
        f"({floor * 1000:.0f} ms: 60 floors over {process_cpus()} cores) | <= 1.5x the floor |",
    ]
