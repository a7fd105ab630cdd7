"""Shared fixtures: one EGL context (one Grader) for the whole session, as moderngl's own tests
do, and the corpus of student-like shaders in scenes/corpus/."""

from __future__ import annotations

import hashlib
import io
import os
import tempfile
import threading
import tomllib
import zipfile
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
import pytest

from grader import Grader, Report, Settings, Widget, decode_source, parse_widget
from grader.engine.model import Material, read_obj
from grader.engine.scene import OBJECTS, Scene
from grader.grading.exercises import Exercise, load_exercises
from grader.grading.job import GradeJob
from grader.grading.reference import ReferenceSide
from grader.report.records import CheckResult, CompileResult, ExerciseResult

ROOT = Path(__file__).resolve().parent.parent
# No test meets a resident grader its developer left running: the session's daemon folder is
# its own, and empty (tests/test_daemon.py starts its own daemons).
os.environ["GRADER_DAEMON_DIR"] = tempfile.mkdtemp(prefix="gd-", dir="/tmp")
SHADERS = ROOT / "scenes" / "corpus"
REFERENCES = ROOT / "reference_shaders"
BLUE_PLASTIC = {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100}
FULL_WIDGET = {"floor_wall_material": BLUE_PLASTIC, "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}


@dataclass(frozen=True)
class CorpusEntry:
    file: str
    exercises: tuple[int, ...]
    expect: str
    mistake: str | None
    also_accept: tuple[str, ...]
    widget: dict[str, Any]
    note: str

    @property
    def path(self) -> Path:
        return SHADERS / self.file


def load_corpus() -> list[CorpusEntry]:
    data = tomllib.loads((SHADERS / "corpus.toml").read_text(encoding="utf-8"))
    return [
        CorpusEntry(
            file=e["file"],
            exercises=tuple(e["exercises"]),
            expect=e["expect"],
            mistake=e.get("mistake"),
            also_accept=tuple(e.get("also_accept", ())),
            widget=e.get("widget", {}),
            note=e.get("note", ""),
        )
        for e in data["shader"]
    ]


@pytest.fixture(scope="session")
def grader() -> Iterator[Grader]:
    with Grader(Settings(time_limit_s=6.0)) as g:
        yield g


def grade_file(
    grader: Grader,
    path: Path,
    exercises: list[int] | tuple[int, ...] | None = None,
    widget: dict[str, Any] | None = None,
) -> Report:
    source = decode_source(path.read_bytes(), path.name)
    return grader.grade(source, exercises, parse_widget(widget) if widget else Widget())


def scene_with_figure(
    scene: Scene,
    folder: Path,
    positions: np.ndarray,
    normals: np.ndarray,
    materials: Sequence[Material],
    face_material: Sequence[int],
) -> Scene:
    """`scene` with its figure written as OBJ and MTL files (one face per three corners, each of
    its material) and read back, as the program and the oracle each read the course's model."""

    def numbers(row: Sequence[float]) -> str:
        return " ".join(repr(float(x)) for x in row)

    obj = ["mtllib figure.mtl"]
    obj += [f"v {numbers(p)}" for p in np.asarray(positions, dtype=np.float32)]
    obj += [f"vn {numbers(n)}" for n in np.asarray(normals, dtype=np.float32)]
    for face, material in enumerate(face_material):
        corners = (3 * face + 1, 3 * face + 2, 3 * face + 3)
        obj += [f"usemtl m{material}", "f " + " ".join(f"{c}//{c}" for c in corners)]
    mtl = []
    for number, m in enumerate(materials):
        mtl += [f"newmtl m{number}", f"Ka {numbers(m.amb)}", f"Kd {numbers(m.diff)}"]
        mtl += [f"Ks {numbers(m.spec)}", f"Ns {float(m.shin)!r}"]
    text = "\n".join(obj) + "\n"
    # A file per content: the oracle keeps what it read of a path.
    place = folder / hashlib.sha1(text.encode() + "\n".join(mtl).encode()).hexdigest()[:16]
    place.mkdir(parents=True, exist_ok=True)
    (place / "figure.mtl").write_text("\n".join(mtl) + "\n")
    (place / "figure.obj").write_text(text)
    return replace(scene, figure=read_obj(place / "figure.obj"), model_path=place / "figure.obj")


def grade_text(
    grader: Grader, text: str, exercises: list[int] | None = None, widget: dict[str, Any] | None = None
) -> Report:
    return grader.grade(
        decode_source(text.encode(), "test.vert"), exercises, parse_widget(widget) if widget else Widget()
    )


def reference(n: int) -> str:
    return (REFERENCES / f"ex{n}.vert").read_text(encoding="utf-8")


def class_zip(students: dict[str, dict[str, bytes]], root: str = "") -> bytes:
    """A zip in the class layout of `grader batch`: one folder per student, under `root`."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for student, files in students.items():
            for name, data in files.items():
                archive.writestr(f"{root}{student}/{name}", data)
    return buffer.getvalue()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-reports", action="store_true", help="Save the reports tests/test_saved_reports.py compares."
    )


@contextmanager
def refusing_gl() -> Iterator[None]:
    """Within it, asking for an OpenGL context fails: what the EGL-free tests run under."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a test meant to run without EGL asked for an OpenGL context")

    from grader.engine.gl import GLContext

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(GLContext, "__init__", refuse)
        patch.setattr(moderngl, "create_standalone_context", refuse)
        yield


@pytest.fixture(scope="module")
def no_gl() -> Iterator[None]:
    """A module of EGL-free tests uses it (`pytestmark = pytest.mark.usefixtures("no_gl")`)."""
    with refusing_gl():
        yield


def assert_no_gl() -> None:
    """The guard holds: neither moderngl nor the grader can make a context here."""
    from grader.engine.gl import GLContext

    with pytest.raises(AssertionError, match="OpenGL context"):
        GLContext()
    with pytest.raises(AssertionError, match="OpenGL context"):
        moderngl.create_standalone_context()


@pytest.fixture(scope="session")
def scene() -> Scene:
    """The lab's scene, as the default settings load it (no GL needed)."""
    return Scene.load(Settings().scenes_dir)


@pytest.fixture(scope="session")
def exercises() -> dict[int, Exercise]:
    settings = Settings()
    return load_exercises(settings.scenes_dir, settings.reference_dir)


@pytest.fixture(scope="session")
def ex2(exercises: dict[int, Exercise]) -> Exercise:
    return exercises[2]


def warm_reference(settings: Settings, scene: Scene, engine: Any, exercise: Exercise) -> ReferenceSide:
    """A reference side on `engine` with `exercise`'s outputs and lighting computed up front (as a
    worker's warm-up does), rather than in whichever test comes first."""
    side = ReferenceSide(settings, scene, lambda: engine)
    for state in side.states(exercise, Widget(), settings.seed):
        for obj in OBJECTS:
            side.outputs(exercise.reference_source, state, obj)
            side.lighting(state, obj)
    return side


class FakePool:
    """A worker pool for the service's tests: answers every job with full marks (and a picture
    per exercise when asked), after `gate` opens; keeps the jobs it was given."""

    def __init__(self, settings: Settings | None = None) -> None:
        self.settings = settings or Settings()
        self.jobs: list[GradeJob] = []
        self.gate = threading.Event()
        self.gate.set()
        self._threads = ThreadPoolExecutor(4)

    def submit(self, job: GradeJob) -> Future[Any]:
        self.jobs.append(job)
        return self._threads.submit(self._answer, job)

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        return future.result()

    def _answer(self, job: GradeJob) -> Report:
        self.gate.wait(30)
        numbers = job.exercises or (1, 2, 3, 4, 5, 6)
        images = {f"ex{n}_{k}": np.full((4, 4, 3), 200, np.uint8) for n in numbers for k in ("student",)}
        return Report(
            score=10.0 * len(numbers),
            max_score=10.0 * len(numbers),
            status="graded",
            compile=CompileResult(ok=True),
            exercises=[
                ExerciseResult(
                    n, f"Exercise {n}", 10.0, 10.0, [CheckResult("c", "A check", 10, 10, True, "")]
                )
                for n in numbers
            ],
            images=images if job.images else {},
        )


# ---- PostgreSQL for the job store's tests ------------------------------------------------------
# The job store is tested on a real server that the session starts itself (Debian's package,
# which scripts/test installs). Where it cannot start, its tests fail: they are never skipped.


def free_loopback_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _postgres_programs() -> Path:
    """The folder of PostgreSQL's server programs: initdb's on PATH, or Debian's newest
    /usr/lib/postgresql/N/bin (which is not on PATH)."""
    import shutil

    found = shutil.which("initdb")
    if found is not None:
        return Path(found).resolve().parent  # a link on PATH: postgres is beside its target
    installed = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"), key=lambda p: int(p.parts[-3]))
    if not installed:
        pytest.fail("PostgreSQL's server is not installed: bash scripts/test installs Debian's postgresql")
    return installed[-1].parent


@dataclass(frozen=True)
class PostgresServer:
    """A running PostgreSQL server on 127.0.0.1 whose superuser `grader` needs no password."""

    port: int

    def url(self, database: str) -> str:
        return f"postgresql+psycopg://grader@127.0.0.1:{self.port}/{database}"

    def execute(self, statement: str, database: str = "postgres") -> None:
        import psycopg

        with psycopg.connect(f"host=127.0.0.1 port={self.port} user=grader dbname={database}") as db:
            db.autocommit = True  # CREATE and DROP DATABASE run outside a transaction
            db.execute(statement)


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[PostgresServer]:
    """A server of the session's own: initdb in a temporary folder and the server on a free
    loopback port, without durability (a test database is thrown away). Run by an unprivileged
    account when the tests run as root, since initdb refuses root: Debian's `postgres`, or
    `nobody` where there is none."""
    import os
    import pwd
    import shutil
    import signal
    import subprocess
    import tempfile
    import time

    import psycopg

    programs = _postgres_programs()
    folder = Path(tempfile.mkdtemp(prefix="grader-postgres-"))
    account: dict[str, Any] = {}
    if os.geteuid() == 0:
        names = {entry.pw_name: entry for entry in pwd.getpwall()}
        user = names.get("postgres") or names["nobody"]
        os.chown(folder, user.pw_uid, user.pw_gid)
        account = {"user": user.pw_uid, "group": user.pw_gid, "extra_groups": []}
    data = folder / "data"
    initdb = [str(programs / "initdb"), "-D", str(data), "-U", "grader", "-A", "trust", "-E", "UTF8"]
    made = subprocess.run(
        [*initdb, "--locale=C", "--no-sync"], cwd=folder, capture_output=True, text=True, **account
    )
    if made.returncode != 0:
        shutil.rmtree(folder)
        pytest.fail(f"initdb failed:\n{made.stdout}{made.stderr}")
    port = free_loopback_port()
    settings = ("listen_addresses=127.0.0.1", "unix_socket_directories=", "fsync=off", "full_page_writes=off")
    command = [str(programs / "postgres"), "-D", str(data), "-p", str(port)]
    command += [part for setting in settings for part in ("-c", setting)]
    log = folder / "server.log"
    with log.open("wb") as output:  # the server keeps its own copy of the descriptor
        process = subprocess.Popen(command, cwd=folder, stdout=output, stderr=subprocess.STDOUT, **account)
    server = PostgresServer(port)
    deadline = time.monotonic() + 30
    while True:
        try:
            server.execute("SELECT 1")
            break
        except psycopg.OperationalError:
            if process.poll() is not None or time.monotonic() > deadline:
                process.kill()
                pytest.fail(f"PostgreSQL did not start:\n{log.read_text(errors='replace')}")
            time.sleep(0.1)
    yield server
    process.send_signal(signal.SIGINT)  # a fast shutdown: the sessions still open are ended
    process.wait(30)
    shutil.rmtree(folder)


@pytest.fixture
def postgres_url(postgres_server: PostgresServer) -> Iterator[str]:
    """The SQLAlchemy URL of a new, empty database on the session's server, dropped after the test."""
    import uuid

    name = f"test_{uuid.uuid4().hex[:16]}"
    postgres_server.execute(f'CREATE DATABASE "{name}"')
    yield postgres_server.url(name)
    postgres_server.execute(f'DROP DATABASE "{name}" WITH (FORCE)')
