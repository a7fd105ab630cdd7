"""The `grader` command: a `grade` is run by the resident grader where one runs for this
installation (`grader daemon start`), having imported only the standard library; everything else,
and a grade the resident grader leaves to this process, runs `grader.cli` here."""

from __future__ import annotations

import os
import sys


def main() -> None:
    from grader.daemon.client import run_in_daemon

    args = sys.argv[1:]
    status = run_in_daemon(args)
    if status is not None:
        sys.exit(status)
    from grader.cli import main as command_line

    if args[:1] != ["grade"]:
        command_line()
        return
    try:
        command_line()
    except SystemExit as exc:
        _end_now(exc.code)


def _end_now(code: object) -> None:
    """Ends a one-shot grading once its output is out, without the interpreter's teardown of
    numpy, pydantic and the grader's modules (~40 ms of a ~0.35 s command): nothing of it is
    left to finish (its files are closed as they are written, its child reaped)."""
    import logging

    logging.shutdown()
    if code is not None and not isinstance(code, int):  # sys.exit("why"), as Python says it
        print(code, file=sys.stderr)
        code = 1
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:  # `grader grade ... | head -1`: what was read was all that was wanted
        pass
    os._exit(code or 0)
