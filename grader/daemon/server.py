"""The resident grader: one process per user and installation that keeps warm grading workers
(a WorkerPool, as the service's) and runs the `grader grade` commands its client sends, one at a
time, each in the caller's working folder with the caller's GRADER_* variables, exactly as the
command would run in the caller's process. It declines a command whose settings are not its own
(its workers are made for them), and stops, answering "stale", when the grader's code or the
course's files have changed since it started; it ends after `idle_s` without a command, or on
`grader daemon stop`. Only its own user can reach it: its folder is private, and a connection
from another user is closed unanswered."""

from __future__ import annotations

import dataclasses
import fcntl
import io
import json
import logging
import os
import select
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Future
from contextlib import contextmanager, nullcontext, redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Any, TextIO

from grader.daemon.client import (
    LOCK,
    LOG,
    SOCKET,
    code_fingerprint,
    daemon_folder,
    exchange,
    private,
    read_all,
)
from grader.errors import UsageError
from grader.grading.job import GradeJob
from grader.report.records import Report
from grader.settings import Settings

logger = logging.getLogger(__name__)

IDLE_S = 1800.0
"""Seconds without a command after which the daemon ends."""
READ_S = 10.0
"""How long a client that connected may take to send its request."""
START_S = 60.0
"""How long `grader daemon start` waits for the daemon to answer."""
STOP_S = 300.0
"""How long `grader daemon stop` waits for the grading in hand to end (each is bounded by its
time limit and the worker pool's margins)."""
DECLINED = "declined"


class Declined(BaseException):
    """The command is not the daemon's to run: its caller runs it. A BaseException, so that the
    command line's handlers of the grader's faults let it through."""


class _Stopped(BaseException):
    """The daemon was told to end by a signal (SIGTERM, Ctrl-C): the command in hand is left
    unanswered, so that its caller grades it in its own process."""


class _CallerGone(BaseException):
    """The command's caller went away (Ctrl-C, killed): the command stops where it is, as it
    would in its caller's process, and writes nothing more."""


class _NoInput(io.TextIOBase):
    """The standard input of a command the daemon runs: the caller's is not here to read, so a
    command that reads it is its caller's to run."""

    def read(self, size: int | None = -1) -> str:
        raise Declined("the command reads its standard input")

    def readline(self, size: int | None = -1) -> str:  # type: ignore[override]
        raise Declined("the command reads its standard input")

    @property
    def buffer(self) -> Any:
        raise Declined("the command reads its standard input")


@dataclasses.dataclass(frozen=True)
class _CommandsRunner:
    """The daemon's workers under a command's settings (the daemon's, but for the seed and the
    language): each job carries the command's seed, which the command's own process would have
    in its settings (the reports are the same)."""

    pool: Any
    settings: Settings

    def _job(self, job: GradeJob) -> GradeJob:
        return job if job.seed is not None else dataclasses.replace(job, seed=self.settings.seed)

    def submit(self, job: GradeJob) -> Future[Report]:
        return self.pool.submit(self._job(job))

    def result(self, job: GradeJob, future: Future[Any]) -> Report:
        return self.pool.result(self._job(job), future)


@dataclasses.dataclass
class Resident:
    """What a command run by the daemon is given (click's `obj`): the caller's environment, and
    the daemon's workers for gradings with the daemon's settings (the seed and language aside,
    which a job and a render carry)."""

    settings: Settings
    pool: Any
    environ: dict[str, str]

    def runner_for(self, settings: Settings) -> Any:
        """The daemon's workers for a command run in its caller's folder with `settings`; raises
        Declined where they are not the daemon's but for the seed and language."""
        settings = absolute(settings)
        same = dataclasses.replace(settings, seed=self.settings.seed, lang=self.settings.lang)
        if same != self.settings:
            changed = [
                f for f in type(settings).model_fields if getattr(same, f) != getattr(self.settings, f)
            ]
            raise Declined(f"other settings than the daemon's: {', '.join(changed)}")
        return _CommandsRunner(self.pool, settings)


def absolute(settings: Settings) -> Settings:
    """`settings` with its paths made absolute from this process's folder: a daemon's workers
    read them wherever its commands come from."""
    model = None if settings.model_path is None else settings.model_path.absolute()
    return dataclasses.replace(
        settings,
        scenes_dir=settings.scenes_dir.absolute(),
        reference_dir=settings.reference_dir.absolute(),
        model_path=model,
    )


def course_fingerprint(settings: Settings) -> list[tuple[str, int, int]]:
    """The course's files the workers read at start (the scenes, the reference shaders, the
    model), as names, sizes and times: changed ones make the daemon stale."""
    found = []
    for root in (settings.scenes_dir, settings.reference_dir, settings.model_path):
        if root is None:
            continue
        paths = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
        if root == settings.model_path:  # its materials, which the figure's colours come from
            paths += sorted(root.parent.glob("*.mtl"))
        for path in paths:
            about = path.stat()
            found.append((str(path), about.st_size, about.st_mtime_ns))
    return found


def _peer_uid(connection: socket.socket) -> int:
    """The user id of the process at the other end of a Unix socket (Linux)."""
    credentials = connection.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i"))
    return struct.unpack("3i", credentials)[1]


class Daemon:
    """The daemon's life: take the folder's lock (one daemon per folder), listen, warm the
    workers, answer until idle, stopped or stale."""

    def __init__(self, folder: Path, idle_s: float = IDLE_S, workers: int | None = None) -> None:
        self.folder, self.idle_s, self.workers = folder, idle_s, workers
        self.settings = absolute(Settings.from_env())
        self.code = code_fingerprint()
        self.course = course_fingerprint(self.settings)
        self.started = time.time()
        self._last_grading = time.monotonic()
        self.gradings = self.declined = 0
        self.last_declined = ""
        self.pool: Any = None  # the WorkerPool, while it serves
        self._stopping = False
        self._commanding = False  # a command runs: a caller gone interrupts it

    def serve(self) -> None:
        from grader.cli import check_teacher_files
        from grader.grading.pool import WorkerPool

        check_teacher_files(self.settings)  # once: a request then only sees whether they changed
        signal.signal(signal.SIGUSR1, self._interrupt)
        with _locked(self.folder / LOCK), _listening(self.folder / SOCKET) as listener:
            with WorkerPool(self.settings, self.workers, warm=True) as pool:
                self.pool = pool
                logger.info("the resident grader listens at %s (pid %d)", self.folder / SOCKET, os.getpid())
                while not self._stopping:
                    # Idle is since the last grading: a `grader daemon status` does not keep it.
                    left_s = self._last_grading + self.idle_s - time.monotonic()
                    listener.settimeout(max(left_s, 0.001))  # 0 would make it non-blocking
                    try:
                        connection, _ = listener.accept()
                    except TimeoutError:
                        logger.info("idle for %g s: the resident grader ends", self.idle_s)
                        break
                    with connection:
                        self._answer(connection)

    def _interrupt(self, signum: int, frame: Any) -> None:
        if self._commanding:  # else the command has ended already: nothing to stop
            raise _CallerGone

    @contextmanager
    def _while_caller_waits(self, connection: socket.socket) -> Iterator[None]:
        """Runs a command while its caller waits for it: should the caller go away, the command
        is interrupted (SIGUSR1, `_interrupt`), as Ctrl-C would interrupt it in its own process."""
        wake, woken = os.pipe()  # the watcher's poll ends at once when the command does

        def watch() -> None:
            poller = select.poll()
            poller.register(connection, select.POLLHUP)
            poller.register(wake, select.POLLIN)
            if any(fd == connection.fileno() for fd, _ in poller.poll()):  # the caller closed its end
                signal.pthread_kill(threading.main_thread().ident or 0, signal.SIGUSR1)

        watcher = threading.Thread(target=watch, name="caller-watch", daemon=True)
        self._commanding = True
        watcher.start()
        try:
            yield
        finally:
            self._commanding = False
            os.write(woken, b"x")
            watcher.join()
            os.close(wake)
            os.close(woken)

    def _answer(self, connection: socket.socket) -> None:
        if _peer_uid(connection) != os.getuid():
            logger.warning("a connection from another user was closed unanswered")
            return
        try:
            connection.settimeout(READ_S)
            request = json.loads(read_all(connection))
            connection.settimeout(None)
            answer = self._handle(request, connection)
        except (OSError, ValueError) as exc:
            logger.warning("a request could not be read: %s", exc)
            return
        except Exception:  # the daemon's own fault: its caller grades in its own process
            logger.exception("the resident grader failed on a request")
            answer = {"status": "error"}
        try:
            connection.sendall(json.dumps(answer).encode())
        except OSError as exc:  # the caller gave up waiting
            logger.warning("an answer could not be sent: %s", exc)

    def _handle(self, request: dict[str, Any], connection: socket.socket | None = None) -> dict[str, Any]:
        """The answer to a request: stop, ping, or run a command (unless the daemon is stale)."""
        command = request.get("command")
        if command == "stop":
            self._stopping = True
            return {"status": "stopping", "pid": os.getpid()}
        if command == "ping":
            return self.about()
        if command != "run":
            return {"status": "error", "why": f"unknown command {command!r}"}
        self._last_grading = time.monotonic()
        if request.get("code") != self.code or course_fingerprint(self.settings) != self.course:
            self._stopping = True
            what = "the grader's code" if request.get("code") != self.code else "the course's files"
            return {"status": "stale", "why": f"{what} changed since the resident grader started; it stopped"}
        try:
            with self._while_caller_waits(connection) if connection is not None else nullcontext():
                return self._run(request)
        except _CallerGone:  # raised by `_interrupt`, in the command or as it ends
            logger.info("the caller went away: its command was stopped")
            return {"status": "gone"}

    def about(self) -> dict[str, Any]:
        return {
            "status": "ready",
            "pid": os.getpid(),
            "code": self.code,
            "started": self.started,
            "idle_s": self.idle_s,
            "workers": self.pool.workers,
            "gradings": self.gradings,
            "declined": self.declined,
            "last_declined": self.last_declined,
            "settings": self.settings.model_dump(mode="json"),
        }

    def _run(self, request: dict[str, Any]) -> dict[str, Any]:
        """Runs `grader ARGV` as the caller's process would (its folder, variables, umask and
        terminal width), on this daemon's workers."""
        from grader.cli import main

        argv = request["argv"]
        if argv[:1] != ["grade"]:
            return {"status": DECLINED, "why": "the resident grader runs `grader grade` only"}
        out, err = io.StringIO(), io.StringIO()
        status: Any = 0
        try:
            with _as_caller(request), _streams(out, err):
                resident = Resident(self.settings, self.pool, request["env"])
                main.main(
                    args=argv, prog_name=request.get("prog", "grader"), obj=resident, standalone_mode=True
                )
        except SystemExit as exc:
            status = exc.code
        except Declined as exc:
            self.declined += 1
            self.last_declined = str(exc)
            return {"status": DECLINED, "why": str(exc)}
        self.gradings += 1
        if not isinstance(status, int):  # sys.exit("message"): printed, status 1, as Python does
            err.write(f"{status}\n" if status is not None else "")
            status = 0 if status is None else 1
        return {"status": "ran", "exit": status, "stdout": out.getvalue(), "stderr": err.getvalue()}


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """Holds the folder's lock while the daemon lives: a second daemon for it ends at once."""
    with open(path, "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError(f"a resident grader already runs in {path.parent}") from None
        yield


@contextmanager
def _listening(path: Path) -> Iterator[socket.socket]:
    path.unlink(missing_ok=True)  # a daemon that was killed left it; the lock says none runs
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as listener:
        listener.bind(str(path))
        os.chmod(path, 0o600)
        listener.listen(16)
        try:
            yield listener
        finally:
            path.unlink(missing_ok=True)


@contextmanager
def _as_caller(request: dict[str, Any]) -> Iterator[None]:
    """The caller's working folder, umask and terminal width (COLUMNS, which click's help
    reads), for the time of its command."""
    before, mask, columns = os.getcwd(), os.umask(int(request.get("umask", 0o022))), os.environ.get("COLUMNS")
    if request.get("columns"):
        os.environ["COLUMNS"] = str(request["columns"])
    else:
        os.environ.pop("COLUMNS", None)
    try:
        os.chdir(request["cwd"])
        yield
    finally:
        os.chdir(before)
        os.umask(mask)
        if columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = columns


@contextmanager
def _streams(out: TextIO, err: TextIO) -> Iterator[None]:
    """The command's standard streams: its output and errors (log records too) are its caller's;
    it has no input."""
    handler = logging.StreamHandler(err)
    handler.setLevel(logging.WARNING)  # as Python's own last resort writes them in a command
    root = logging.getLogger()
    stdin, sys.stdin = sys.stdin, _NoInput()
    root.addHandler(handler)
    try:
        with redirect_stdout(out), redirect_stderr(err):
            yield
    finally:
        root.removeHandler(handler)
        sys.stdin = stdin


def prepare_folder(folder: Path) -> None:
    """Makes the daemon's folder, private to this user; one that others may read is refused, as
    is one whose socket's path is longer than a Unix socket's address holds."""
    if len(str(folder / SOCKET).encode()) > 100:
        raise UsageError(f"the daemon's socket path is too long for a Unix socket: {folder / SOCKET}")
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        why = f"cannot make the daemon's folder {folder} ({exc.strerror}); set GRADER_DAEMON_DIR"
        raise UsageError(why) from None
    if not private(folder):
        raise UsageError(
            f"{folder} is not private to you (another user may read or own it); "
            "remove it, or choose another folder with GRADER_DAEMON_DIR"
        )


BUSY = {"status": "busy"}
"""What `ask` says of a daemon that took the command but did not answer in time: it answers one
command at a time, and a grading can take its time limit."""


def ask(folder: Path, command: str, timeout_s: float = 30.0) -> dict[str, Any] | None:
    """The daemon's answer to `command` (ping, stop); BUSY where it did not answer within
    `timeout_s`; None where none listens in `folder`, or it is not private (then none is ours)."""
    if not private(folder):
        return None
    try:
        return exchange(folder, {"command": command}, timeout_s)
    except TimeoutError:
        return BUSY
    except (OSError, ValueError):
        return None


def run(idle_s: float = IDLE_S, workers: int | None = None) -> None:
    """The daemon in this process, until it ends (`grader daemon run`)."""
    from grader.grading.worker import start_fork_server

    folder = daemon_folder()
    prepare_folder(folder)
    start_fork_server()  # before any thread of this process: its workers' imports, beside ours
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    daemon = Daemon(folder, idle_s, workers)
    os.chdir("/")  # its settings' paths are absolute; a command runs in its caller's folder

    def stopped(signum: int, frame: Any) -> None:
        raise _Stopped

    signal.signal(signal.SIGTERM, stopped)
    signal.signal(signal.SIGINT, stopped)
    try:
        daemon.serve()
    except _Stopped:
        logger.info("stopped by a signal")


def start(settings: Settings, idle_s: float = IDLE_S, workers: int | None = None) -> dict[str, Any]:
    """Starts the daemon of this user and installation with `settings`, detached, unless one
    runs already with this code; returns its ping answer. Raises UsageError for a folder that is
    not private or one whose daemon has other settings, and RuntimeError, with its log's end,
    when it does not come up."""
    folder = daemon_folder()
    prepare_folder(folder)
    running = ask(folder, "ping")
    if running is not None and running is not BUSY and running.get("code") != code_fingerprint():
        stop(folder)  # started on other code: it must not answer for this one
        running = None
    if running is BUSY or running is None:
        return running or _spawn(folder, idle_s, workers)
    wanted = absolute(settings).model_dump(mode="json")
    other = sorted(
        k for k, v in running["settings"].items() if wanted.get(k) != v and k not in ("seed", "lang")
    )
    if other:
        raise UsageError(
            f"a resident grader runs already with other settings ({', '.join(other)}); "
            "`grader daemon stop` it first"
        )
    return running


def _spawn(folder: Path, idle_s: float, workers: int | None) -> dict[str, Any]:
    """Starts `grader daemon run` detached, and returns its first answer."""
    command = [sys.executable, "-m", "grader", "daemon", "run", "--idle", repr(idle_s)]
    if workers:
        command += ["--workers", str(workers)]
    with open(folder / LOG, "ab") as log:
        process = subprocess.Popen(
            command,
            cwd=os.getcwd(),  # where the caller's relative GRADER_SCENES or GRADER_MODEL are
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # not its terminal's: closing that does not end it
        )
    deadline = time.monotonic() + START_S
    while time.monotonic() < deadline:
        if (answer := ask(folder, "ping")) is not None:
            return answer
        if process.poll() is not None:
            break
        time.sleep(0.05)
    else:
        process.kill()
    tail = (folder / LOG).read_text(errors="replace").splitlines()[-10:]
    raise RuntimeError("the resident grader did not start:\n" + "\n".join(tail))


def stop(folder: Path, wait_s: float = 10.0) -> dict[str, Any] | None:
    """Stops the daemon in `folder`, waiting for it to let its lock go; its answer, or None
    where none ran."""
    answer = ask(folder, "stop", STOP_S)
    if answer is None or answer is BUSY:
        return answer
    deadline = time.monotonic() + wait_s
    with open(folder / LOCK, "a") as lock:
        while time.monotonic() < deadline:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return answer
            except BlockingIOError:
                time.sleep(0.05)
    os.kill(answer["pid"], signal.SIGKILL)
    return answer
