"""The `grader` command: a `grade` is run by the resident grader where one runs for this
installation (`grader daemon start`), having imported only the standard library; everything else,
and a grade the resident grader leaves to this process, runs `grader.cli` here."""

from __future__ import annotations

import sys


def main() -> None:
    from grader.daemon.client import run_in_daemon

    status = run_in_daemon(sys.argv[1:])
    if status is not None:
        sys.exit(status)
    from grader.cli import main as command_line

    command_line()
