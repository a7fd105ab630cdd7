"""`grader daemon start|run|stop|status`: the resident grader's commands (`grader.daemon.server`
is the daemon, `grader.daemon.client` what `grader grade` asks it)."""

from __future__ import annotations

import sys

import click

from grader.daemon import client, server


@click.group()
def daemon() -> None:
    """The resident grader: a process of yours that keeps warm grading workers, so that each
    `grader grade` after `grader daemon start` is answered in a tenth of a second, with the same
    report. It grades with the GRADER_* settings it started with (a command with others, or
    other --model or --time-limit, runs in its own process, as without it), and ends after
    --idle seconds without a grading, on `grader daemon stop`, or when the grader or the
    course's files change. GRADER_DAEMON=off keeps `grader grade` from using it."""


_idle = click.option(
    "--idle",
    type=click.FloatRange(min=1),
    default=1800,
    show_default=True,
    help="Seconds without a grading after which it ends.",
)
_daemon_workers = click.option(
    "--workers", type=click.IntRange(min=1), help="Grading workers (default: one per CPU)."
)


@daemon.command("start")
@_idle
@_daemon_workers
def daemon_start(idle: float, workers: int | None) -> None:
    """Start the resident grader in the background (where none runs), and wait until it answers."""
    from grader.cli import GRADER_FAILED, check_teacher_files, command_settings

    settings = command_settings()
    check_teacher_files(settings)
    try:
        about = server.start(settings, idle, workers)
    except RuntimeError as exc:
        click.echo(f"grader: {exc}", err=True)
        sys.exit(GRADER_FAILED)
    if about is server.BUSY:
        click.echo("grader daemon: already running, busy with a grading")
        return
    click.echo(
        f"grader daemon: running (pid {about['pid']}, {about['workers']} workers); it ends after "
        f"{about['idle_s']:.10g} s without a grading, or with `grader daemon stop`"
    )


@daemon.command("run")
@_idle
@_daemon_workers
def daemon_run(idle: float, workers: int | None) -> None:
    """Run the resident grader in the foreground (as `start` does in the background)."""
    server.run(idle, workers)


@daemon.command("stop")
def daemon_stop() -> None:
    """Stop the resident grader."""
    about = server.stop(server.daemon_folder())
    if about is server.BUSY:
        click.echo(f"grader: the resident grader did not stop within {server.STOP_S:.10g} s", err=True)
        sys.exit(1)
    click.echo(
        "grader daemon: not running" if about is None else f"grader daemon: stopped (pid {about['pid']})"
    )


@daemon.command("status")
def daemon_status() -> None:
    """Say whether the resident grader runs, and what it has done. Exit status 1 when it does not run."""
    folder = server.daemon_folder()
    about = server.ask(folder, "ping")
    if about is None:
        click.echo(f"grader daemon: not running ({folder})")
        sys.exit(1)
    if about is server.BUSY:
        click.echo(f"grader daemon: running, busy with a grading (in {folder})")
        return
    current = "" if about["code"] == client.code_fingerprint() else "; started on other code, it will stop"
    declined = f" (last: {about['last_declined']})" if about["last_declined"] else ""
    click.echo(
        f"grader daemon: running (pid {about['pid']}, {about['workers']} workers, in {folder}){current}\n"
        f"  {about['gradings']} gradings, {about['declined']} left to their own process{declined}; "
        f"ends after {about['idle_s']:.10g} s without a grading"
    )
