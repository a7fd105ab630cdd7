"""The command line: a thin layer over the library. Usage errors exit with 2 and one line;
a grading that ran exits with 0 whatever the shader did."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from ._errors import UsageError
from ._exercises import load_exercises, select
from ._images import save_images
from ._report import Report, to_text
from ._settings import Settings
from ._source import decode_source
from ._widget import load_widget_text
from ._worker import GradeJob, WorkerPool


class _Usage(click.UsageError):
    """A usage error printed as one line, exit status 2."""

    def show(self, file: Any = None) -> None:
        click.echo(f"grader: {self.format_message()}", err=True)


def _settings(seed: int | None, model: Path | None, time_limit: float | None) -> Settings:
    return Settings.from_env(seed=seed, model_path=model, time_limit_s=time_limit)


def _read_widget(path: Path | None) -> dict[str, Any]:
    if path is None:
        return {}
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise _Usage(f"cannot read the widget file {path}: {exc}") from None
    try:
        widget = load_widget_text(text)
    except UsageError as exc:
        raise _Usage(f"{path}: {exc}") from None
    return widget.to_json()


@click.group()
@click.version_option(package_name="glsl-lighting-grader")
def main() -> None:
    """Autograder for the GLSL lighting lab (OpenGL session 3.1)."""


_seed = click.option("--seed", type=int, help="Seed of the variants (default: GRADER_SEED or the built-in).")
_model = click.option(
    "--model",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="An OBJ to grade with instead of the project's figure (e.g. the course's Patricio.obj).",
)
_time_limit = click.option("--time-limit", type=float, help="Wall-clock limit of one grading, in seconds.")


@main.command()
@click.argument("shader", type=click.Path(path_type=Path))
@click.option(
    "--exercise",
    "-e",
    "exercises",
    type=int,
    multiple=True,
    help="Exercise to grade (repeatable); all six when absent.",
)
@click.option(
    "--widget", type=click.Path(path_type=Path), help="JSON file with the values set in MyGLWidget."
)
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the report here instead of standard output.",
)
@click.option(
    "--images",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write the student, reference and difference PNGs into this folder.",
)
@_seed
@_model
@_time_limit
def grade(
    shader: Path,
    exercises: tuple[int, ...],
    widget: Path | None,
    fmt: str,
    out: Path | None,
    images: Path | None,
    seed: int | None,
    model: Path | None,
    time_limit: float | None,
) -> None:
    """Grade SHADER on the given exercises."""
    settings = _settings(seed, model, time_limit)
    try:
        data = shader.read_bytes()
    except OSError as exc:
        raise _Usage(f"cannot read {shader}: {exc.strerror or exc}") from None
    try:
        select(load_exercises(settings.scenes_dir, settings.reference_dir), list(exercises) or None)
        source = decode_source(data, shader.name, settings.max_source_bytes)
    except UsageError as exc:
        raise _Usage(str(exc)) from None
    job = GradeJob(source=source, exercises=exercises, widget=_read_widget(widget), images=images is not None)
    with WorkerPool(settings, jobs=1) as pool:
        report = pool.grade(job)
    _emit(report, fmt, out, shader.name)
    if images is not None:
        save_images(report.images, images)


def _emit(report: Report, fmt: str, out: Path | None, name: str) -> None:
    text = report.to_json() if fmt == "json" else to_text(report, name=name)
    if out is None:
        click.echo(text)
    else:
        out.write_text(text + "\n", encoding="utf-8")


@main.command()
@click.option("--exercise", "-e", "exercises", type=int, multiple=True)
def exercises(exercises: tuple[int, ...]) -> None:
    """List the exercises and their checks."""
    settings = Settings.from_env()
    try:
        chosen = select(load_exercises(settings.scenes_dir, settings.reference_dir), list(exercises) or None)
    except UsageError as exc:
        raise _Usage(str(exc)) from None
    listing = [
        {
            "exercise": e.number,
            "title": e.title,
            "max_score": e.max_score,
            "checks": [{"name": c.name, "title": c.title, "points": c.points} for c in e.checks],
        }
        for e in chosen
    ]
    click.echo(json.dumps(listing, indent=2))


if __name__ == "__main__":
    sys.exit(main())
