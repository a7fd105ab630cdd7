"""The resident grader's client: what `grader grade` does before it imports anything heavy. Where
the daemon of this installation runs (`grader daemon start`), the command runs there, with this
process's working folder and GRADER_* variables, and its output and exit status are this
process's; where none runs, or it declines (other settings than its own, its code or the course's
files changed since it started), the caller grades here, as without it. Standard library only:
this runs before every command."""

from __future__ import annotations

import json
import os
import socket
import stat
import sys
import zlib
from pathlib import Path
from typing import Any

SWITCH = "GRADER_DAEMON"
"""`off` (or 0, no, false): never ask the resident grader."""
FOLDER = "GRADER_DAEMON_DIR"
"""The daemon's folder (its socket, lock and log), in place of the per-user one."""
SOCKET, LOCK, LOG = "grader.sock", "grader.lock", "grader.log"
MAX_MESSAGE_BYTES = 64 * 1024 * 1024
"""The largest message either side reads: a report with every picture fits many times."""
GRADER_FAILED = 3
PACKAGE = Path(__file__).resolve().parents[1]


def daemon_folder(environ: Any = os.environ) -> Path:
    """The folder of this user's daemon for this installation (this package, this Python):
    GRADER_DAEMON_DIR, else one in $XDG_RUNTIME_DIR or /tmp named by the user and installation."""
    if chosen := environ.get(FOLDER):
        return Path(chosen).absolute()
    installation = zlib.crc32(f"{PACKAGE}\0{sys.executable}".encode())
    base = environ.get("XDG_RUNTIME_DIR") or "/tmp"
    return Path(base) / f"glsl-grader-{os.getuid()}-{installation:08x}"


def private(folder: Path) -> bool:
    """Whether `folder` is this user's alone: no one else may answer or read a grading there (a
    link is not: another user may have made it)."""
    try:
        found = os.lstat(folder)
    except OSError:
        return False
    return stat.S_ISDIR(found.st_mode) and found.st_uid == os.getuid() and not found.st_mode & 0o077


def code_fingerprint() -> str:
    """The installed grader's files as they are now (names, sizes, times): a daemon started on
    other code must not answer for this one. An editor's hidden or backup files are not code."""
    entries = []
    for folder, subfolders, files in os.walk(PACKAGE):
        subfolders[:] = sorted(d for d in subfolders if d != "__pycache__" and not d.startswith("."))
        for name in files:
            if name.startswith(".") or name.endswith(("~", ".swp")):
                continue
            try:
                found = os.lstat(os.path.join(folder, name))
            except OSError:  # gone while walked
                continue
            entries.append(f"{os.path.join(folder, name)}:{found.st_size}:{found.st_mtime_ns}")
    return f"{zlib.crc32(chr(10).join(sorted(entries)).encode()):08x}-{len(entries)}"


def exchange(folder: Path, request: dict[str, Any], timeout_s: float) -> dict[str, Any]:
    """Sends `request` to the daemon in `folder` and returns its answer. Raises OSError where
    none listens there, TimeoutError past `timeout_s`, ValueError for an answer cut short."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as connection:
        connection.settimeout(timeout_s)
        connection.connect(str(folder / SOCKET))
        connection.sendall(json.dumps(request).encode())
        connection.shutdown(socket.SHUT_WR)
        return json.loads(read_all(connection))


def read_all(connection: socket.socket) -> bytes:
    """Everything the other side sends until it closes its end, at most MAX_MESSAGE_BYTES."""
    chunks, size = [], 0
    while chunk := connection.recv(1 << 16):
        size += len(chunk)
        if size > MAX_MESSAGE_BYTES:
            raise ValueError("message too large")
        chunks.append(chunk)
    return b"".join(chunks)


def _time_limit_s(args: list[str]) -> float:
    """The command's limit of one grading (--time-limit, GRADER_TIME_LIMIT, else 20 s), to bound
    the wait for its answer."""
    value = os.environ.get("GRADER_TIME_LIMIT", "")
    for i, arg in enumerate(args):
        if arg == "--time-limit" and i + 1 < len(args):
            value = args[i + 1]
        elif arg.startswith("--time-limit="):
            value = arg.partition("=")[2]
    try:
        limit = float(value)
    except ValueError:
        return 20.0
    return limit if 0 < limit < 3600 else 20.0


def answer_timeout_s(args: list[str]) -> float:
    """How long an answer may take: each of six exercises' jobs up to its limit and the worker
    pool's margins (a job past them is answered by the pool itself), and a worker's start."""
    return 7 * (_time_limit_s(args) + 20.0)


def _program_name() -> str:
    """The command's name in its usage and help, as click would find it here."""
    name = os.path.basename(sys.argv[0])
    return "python -m grader" if name == "__main__.py" else name


def run_in_daemon(args: list[str]) -> int | None:
    """Runs `grader ARGS` (a `grade`) in the resident grader and returns its exit status, having
    written its output here; None where it is to run here instead."""
    if os.environ.get(SWITCH, "").strip().lower() in ("off", "0", "no", "false"):
        return None
    if args[:1] != ["grade"] or "-" in args[1:]:  # standard input is this process's to read
        return None
    folder = daemon_folder()
    if not private(folder) or not os.path.exists(folder / SOCKET):
        return None
    try:
        request = {
            "command": "run",
            "argv": args,
            "cwd": os.getcwd(),
            "env": {name: value for name, value in os.environ.items() if name.startswith("GRADER_")},
            "umask": _umask(),
            "columns": _columns(),
            "code": code_fingerprint(),
            "prog": _program_name(),
        }
    except OSError:  # no working folder (removed under the shell): the command says so itself
        return None
    timeout_s = answer_timeout_s(args)
    try:
        answer = exchange(folder, request, timeout_s)
    except TimeoutError:
        print(
            f"grader: the resident grader gave no answer within {timeout_s:g} s, so nothing was graded; "
            "`grader daemon stop` ends it",
            file=sys.stderr,
        )
        return GRADER_FAILED
    except (OSError, ValueError):  # none listens, or it ended before answering: grade here
        return None
    except KeyboardInterrupt:  # as the command says it in its own process
        print("\nAborted!", file=sys.stderr)
        return 1
    if answer.get("status") == "stale":
        print(f"grader: {answer.get('why', 'the resident grader stopped')}; grading here", file=sys.stderr)
    if answer.get("status") != "ran":
        return None
    _write(sys.stdout, answer["stdout"])
    _write(sys.stderr, answer["stderr"])
    return int(answer["exit"])


def _write(stream: Any, text: str) -> None:
    """`text` on `stream`, in UTF-8 where the stream's own encoding cannot hold it (an ASCII
    locale), as click writes the command's output in its own process."""
    try:
        stream.write(text)
    except UnicodeEncodeError:
        stream.flush()
        stream.buffer.write(text.encode("utf-8"))
    stream.flush()


def _umask() -> int:
    """This process's umask (to read it is to set it): the command's files are made with it."""
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def _columns() -> int | None:
    """The width the command's help wraps to: COLUMNS, else the terminal's, as click finds it."""
    try:
        return int(os.environ["COLUMNS"])
    except (KeyError, ValueError):
        pass
    try:
        return os.get_terminal_size(sys.__stdout__.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return None
