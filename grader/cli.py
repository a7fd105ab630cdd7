"""The command line: a thin layer over the library.

Exit status: 0 when grading ran, whatever the shader did (a compile error is a result); 1 when
the score is below --min-score; 2 for a usage error, with one line saying why; 3 when the grader
itself failed (a worker died, a bug), with the reason and never a grade."""

from __future__ import annotations

import json
import logging
import math
import sys
from pathlib import Path
from typing import Any

import click

from grader.daemon.commands import daemon
from grader.errors import GraderError, InvalidSetting, InvalidSubmission, SceneError, UsageError, said
from grader.grading.exercises import select
from grader.grading.oneshot import ForkRunner
from grader.i18n import LANGUAGES, N_, translator
from grader.report.catalog import catalog
from grader.report.formats import FORMATS, GRADESCOPE_VISIBILITY, prairielearn_not_gradable, render, to_junit
from grader.report.images import save_images
from grader.report.localize import localized
from grader.report.records import SubmissionReport, format_points
from grader.settings import Settings
from grader.submission.files import HandIn
from grader.submission.widget import load_widget_file
from grader.submit import grade_submission


class _Usage(click.UsageError):
    """A usage error printed as one line, exit status 2."""

    def show(self, file: Any = None) -> None:
        click.echo(f"grader: {self.format_message()}", err=True)


OPTION_OF = {
    **{"seed": "--seed", "time_limit_s": "--time-limit", "model_path": "--model"},
    **{"host": "--host", "port": "--port", "workers": "--workers"},
}
"""The option that sets each setting, for a message about its value."""


def _resident() -> Any:
    """The resident grader this command runs in (`grader.daemon.server.Resident`: the caller's
    environment, the daemon's warm workers), or None in a process of its own."""
    context = click.get_current_context(silent=True)
    return None if context is None else context.obj


def command_settings(
    seed: int | None = None, model: Path | None = None, time_limit: float | None = None
) -> Settings:
    """The grading settings: the options over the GRADER_* variables (the caller's, where the
    resident grader runs the command); a bad one is a usage error naming the option or the
    variable."""
    resident = _resident()
    environ = None if resident is None else resident.environ
    try:
        return Settings.from_env(environ, seed=seed, model_path=model, time_limit_s=time_limit)
    except InvalidSetting as exc:
        raise InvalidSetting(OPTION_OF.get(exc.name, exc.name), exc.problem) from None


GRADER_FAILED = 3
"""Exit status when the grader itself failed: no grade was given."""
GRADER_FAULT = N_("The grader itself failed on this submission (not the student's doing); it was not graded.")


class _Commands(click.Group):
    """The commands, where a fault of the grader's own is an error with its traceback and exit
    status 3, never a traceback with Python's status 1 (the status of a low score)."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        ctx.meta["grader.args"] = list(args)  # what the command was given, for an error's output
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as exc:
            raise _Usage(exc.format_message()) from None

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except _Usage:
            raise
        except click.UsageError as exc:  # click's own words on an option, in one line
            command = ctx.invoked_subcommand
            words = f"{command}: {exc.format_message()}" if command else exc.format_message()
            _prairielearn_cannot_grade(ctx.meta.get("grader.args", []), words)
            raise _Usage(words) from None
        except (click.exceptions.Exit, click.ClickException, click.Abort, SystemExit, KeyboardInterrupt):
            raise
        except (UsageError, SceneError) as exc:  # a bad option, or a teacher's file: an input
            raise _Usage(str(exc)) from None
        except Exception:
            logging.getLogger("grader").exception("the grader failed")
            click.echo("grader: the grader failed (the traceback is above); nothing was graded", err=True)
            sys.exit(GRADER_FAILED)


def _prairielearn_cannot_grade(args: list[str], why: str) -> None:
    """Where a `grade --format prairielearn` could not start, its results still say why (PL
    shows a grading failure where results are missing), at --out or on standard output."""
    if args[:1] != ["grade"]:
        return
    options: dict[str, str] = {}
    for i, arg in enumerate(args):
        name, equals, value = arg.partition("=")
        if name in ("--format", "--out"):
            options[name] = value if equals else (args[i + 1] if i + 1 < len(args) else "")
    if options.get("--format") == "prairielearn":
        out = Path(options["--out"]) if options.get("--out") else None
        _emit(json.dumps(prairielearn_not_gradable(why)), out)


@click.group(cls=_Commands)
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


def _check_lang(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    if value is not None and value not in LANGUAGES:
        raise _Usage(f"--lang must be {', '.join(LANGUAGES[:-1])} or {LANGUAGES[-1]}, got {value!r}")
    return value


_lang = click.option(
    "--lang",
    callback=_check_lang,
    metavar="|".join(LANGUAGES),
    help="Language of the feedback (default: GRADER_LANG, or en); the JSON's ids stay the same.",
)


class _MinScore(click.ParamType):
    """A passing score: points (48) or a percentage of the maximum (80%)."""

    name = "points|percent"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> str:
        text = str(value).strip()
        try:
            number = float(text.rstrip("%"))
        except ValueError:
            self.fail(f"{value!r} is not a number of points or a percentage such as 80%", param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a number of points or a percentage such as 80%", param, ctx)
        if number < 0 or (text.endswith("%") and number > 100):
            self.fail(f"{value!r} is out of range", param, ctx)
        return text


def _passing(min_score: str, max_score: float) -> float:
    if min_score.endswith("%"):
        return float(min_score[:-1]) / 100 * max_score
    return float(min_score)


@main.command()
@click.argument("shader", type=click.Path(path_type=Path))
@click.option(
    "--exercise",
    "-e",
    "exercises",
    type=int,
    multiple=True,
    help="Exercise to grade (repeatable); without it, exN.vert's own exercise, or all six.",
)
@click.option(
    "--widget",
    type=click.Path(path_type=Path),
    help="JSON file with the values set in MyGLWidget (default for a folder: its widget.json).",
)
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="text", show_default=True)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the report here instead of standard output.",
)
@click.option(
    "--junit",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the checks as JUnit XML here (a testsuite per exercise).",
)
@click.option(
    "--min-score",
    type=_MinScore(),
    help="Exit with status 1 when the score is below this: points (48) or a percentage (80%).",
)
@click.option(
    "--images",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write the student, reference and difference PNGs into this folder.",
)
@_seed
@_model
@_time_limit
@_lang
def grade(
    shader: Path,
    exercises: tuple[int, ...],
    widget: Path | None,
    fmt: str,
    out: Path | None,
    junit: Path | None,
    min_score: str | None,
    images: Path | None,
    seed: int | None,
    model: Path | None,
    time_limit: float | None,
    lang: str | None,
) -> None:
    """Grade SHADER on the given exercises. SHADER is a .vert file (exN.vert: exercise N unless
    -e says otherwise), `-` for standard input, or a folder (a student's repository): there
    exN.vert is graded on exercise N and shaders/basicLlumShader.vert on the others, with the
    folder's widget.json. Exit status: 0 when grading ran, 1 when the score is below
    --min-score, 2 for a usage error, 3 when the grader itself failed."""
    try:
        settings = command_settings(seed, model, time_limit)
        handed_in = _handed_in(shader, settings)
        values = load_widget_file(widget) if widget is not None else None
        resident = _resident()
        if resident is None:
            check_teacher_files(settings)  # the resident grader read them as it started
        # No worker pool of its own: one child forked from here grades what was asked, nothing
        # more, or the resident grader's warm workers do.
        runner = ForkRunner(settings) if resident is None else resident.runner_for(settings)
        pictures = images is not None or fmt == "prairielearn"
        result = grade_submission(handed_in, runner, exercises=exercises, widget=values, images=pictures)
    except UsageError as exc:
        message = translator(lang or "en").text(said(exc))
        if fmt == "prairielearn":  # PrairieLearn shows a grading failure where results are missing
            _emit(json.dumps(prairielearn_not_gradable(message)), out)
            if isinstance(exc, InvalidSubmission):
                sys.exit(0)  # the student's doing, and said where the student reads it
        raise _Usage(message) from None
    except Exception:
        if fmt == "prairielearn":
            fault = translator(lang or "en").text(GRADER_FAULT)
            _emit(json.dumps(prairielearn_not_gradable(fault)), out)
        raise
    lang = lang or settings.lang
    _emit(render(result, fmt, lang), out)
    if junit is not None:
        junit.write_text(to_junit(result, lang=lang), encoding="utf-8")
    if images is not None:
        save_images(result.images, images)
    _exit_status(result, min_score)


def _handed_in(shader: Path, settings: Settings) -> HandIn:
    """The submission at SHADER, or a shader on standard input for `-`."""
    if str(shader) == "-":
        return HandIn.shader(sys.stdin.buffer.read(settings.max_source_bytes + 1), "stdin.vert")
    return HandIn.from_path(shader, settings.max_source_bytes)


def check_teacher_files(settings: Settings) -> None:
    """The course's files (the scene, the model, the known mistakes; the exercises are read
    before) are read once here, so that a broken one is a usage error of one line at start, not
    every worker's failure."""
    from grader.engine.scene import Scene
    from grader.grading.mistakes import load_mistakes

    try:
        Scene.load(settings.scenes_dir, settings.model_path)
        load_mistakes(settings.scenes_dir, settings.reference_dir)
    except SceneError as exc:
        raise UsageError(str(exc)) from None


def _exit_status(result: SubmissionReport, min_score: str | None) -> None:
    if not result.gradable:
        click.echo(
            "grader: the grader failed on this submission (see the report); this is not a grade", err=True
        )
        sys.exit(GRADER_FAILED)
    if min_score is not None and result.score < _passing(min_score, result.max_score):
        click.echo(
            f"grader: {format_points(result.score)} / {format_points(result.max_score)} points "
            f"is below --min-score {min_score}",
            err=True,
        )
        sys.exit(1)


def _emit(text: str, out: Path | None) -> None:
    if out is None:
        click.echo(text)
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n", encoding="utf-8")


@main.command()
@click.option("--exercise", "-e", "exercises", type=int, multiple=True)
@_lang
def exercises(exercises: tuple[int, ...], lang: str | None) -> None:
    """List the exercises and their checks (titles in --lang; ids and numbers the same)."""
    try:
        settings = Settings.from_env()
        listing = catalog(settings, exercises)
    except UsageError as exc:
        raise _Usage(translator(lang or "en").text(said(exc))) from None
    click.echo(json.dumps(localized(listing, translator(lang or settings.lang)), indent=2))


@main.command()
@click.argument("folder", type=click.Path(path_type=Path))
@click.option(
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="CSV file: a row per student, a column per exercise, the total.",
)
@click.option(
    "--json",
    "json_out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write every student's reports as JSON here.",
)
@click.option(
    "--report",
    "report_out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the class's page here (HTML), with each student's page in a folder beside it.",
)
@click.option("--jobs", type=click.IntRange(min=1), help="Worker processes (default: one per core).")
@_seed
@_model
@_time_limit
@_lang
def batch(
    folder: Path,
    out: Path,
    json_out: Path | None,
    report_out: Path | None,
    jobs: int | None,
    seed: int | None,
    model: Path | None,
    time_limit: float | None,
    lang: str | None,
) -> None:
    """Grade a class: FOLDER holds one folder per student (exN.vert for exercise N, or one .vert
    for all six, and widget.json)."""
    from tqdm import tqdm

    from grader.batch import ClassPages, discover_class, grade_class
    from grader.grading.forkpool import ForkPool
    from grader.report.classes import results_csv, results_json
    from grader.submit import exercise_table

    settings = command_settings(seed, model, time_limit)
    check_teacher_files(settings)
    for written in (out, json_out):  # known before a class is graded, not after
        if written is not None and not written.parent.is_dir():
            raise UsageError(f"cannot write {written}: {written.parent} is not a folder")
    lang = lang or settings.lang
    try:
        students = discover_class(folder, settings)
        pages = None if report_out is None else ClassPages(report_out, folder, students, settings, lang=lang)
    except UsageError as exc:
        raise _Usage(str(exc)) from None
    files = sum(len(s.files) for s in students)
    with (
        ForkPool(settings, jobs) as pool,  # first: its workers fork before tqdm starts a thread
        tqdm(total=files, unit="shader", disable=not sys.stderr.isatty(), file=sys.stderr) as bar,
    ):
        results = grade_class(students, pool, seed=seed, progress=bar.update, pages=pages)
    out.write_text(results_csv(results, sorted(exercise_table(settings)), lang=lang), encoding="utf-8")
    if json_out is not None:
        json_out.write_text(results_json(results, lang=lang) + "\n", encoding="utf-8")
    if pages is not None:
        pages.finish(results)


@main.command()
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to listen on.")
@click.option("--port", default=8000, show_default=True, type=int, help="Port to listen on.")
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    help="Grading workers (default: GRADER_WORKERS or one per CPU this process may use).",
)
def serve(host: str, port: int, workers: int | None) -> None:
    """Run the HTTP service: the upload page at /, the JSON API (/openapi.json), batch jobs.
    Configured by GRADER_TOKEN, GRADER_DATA_DIR, GRADER_DB_URL, GRADER_WORKERS, GRADER_QUEUE_SIZE,
    GRADER_CLIENT_QUEUE_SIZE and the others in docs/service.md."""
    from grader.grading.worker import start_fork_server

    start_fork_server()  # its workers' imports, beside this process's import of the service's stack
    from grader.service.app import ServiceSettings
    from grader.service.app import serve as run_service

    try:
        settings = ServiceSettings.from_env(host=host, port=port, workers=workers)
    except InvalidSetting as exc:
        raise InvalidSetting(OPTION_OF.get(exc.name, exc.name), exc.problem) from None
    check_teacher_files(settings.grading)  # a broken one stops the service here, not its workers
    run_service(settings)


@main.command()
@click.option(
    "--exercise", "-e", "exercises", type=int, multiple=True, help="Exercise (repeatable); all when absent."
)
@click.option(
    "--out", type=click.Path(dir_okay=False, path_type=Path), help="Write the Markdown report here."
)
@_seed
def mutants(exercises: tuple[int, ...], out: Path | None, seed: int | None) -> None:
    """Derive mutants from the reference shaders, grade them, and report the mutation score."""
    from grader.grading.grader import Grader
    from grader.selfcheck.mutants import mutants_markdown, run_mutants

    settings = command_settings(seed, None, None)
    with Grader(settings) as grader:
        try:
            results = run_mutants(grader, list(exercises) or None)
        except UsageError as exc:
            raise _Usage(str(exc)) from None
    command = "grader mutants" + "".join(f" -e {n}" for n in exercises) + (f" --seed {seed}" if seed else "")
    text = mutants_markdown(results, command)
    if out is None:
        click.echo(text)
    else:
        out.write_text(text, encoding="utf-8")
        survivors = sum(r.verdict == "survivor" for r in results)
        click.echo(f"{len(results)} mutants, {survivors} survivors; written to {out}")


@main.command()
@click.option(
    "--exercise", "-e", "exercises", type=int, multiple=True, help="Check only these exercises (repeatable)."
)
@click.option(
    "--junit",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the results as JUnit XML here (a testsuite per exercise).",
)
@click.option(
    "--update-goldens", is_flag=True, help="Write the golden images from this run instead of comparing."
)
@click.option(
    "--goldens",
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder of the golden images and known_gaps.toml (default: the scenes' selftest/).",
)
@click.option("--quiet", "-q", is_flag=True, help="Print only failures and known gaps, and the summary.")
@_seed
@_model
def selftest(
    exercises: tuple[int, ...],
    junit: Path | None,
    update_goldens: bool,
    goldens: Path | None,
    quiet: bool,
    seed: int | None,
    model: Path | None,
) -> None:
    """Check that this installation and this driver grade correctly: references get full marks,
    known mistakes lose points, renders match the golden images, the oracle agrees with GL.
    Exit status 0 when everything holds, 1 when anything does not."""
    from grader.grading.grader import Grader
    from grader.selfcheck.selftest import DEFAULT_GOLDENS, header, run_selftest

    settings = command_settings(seed, model, None)
    with Grader(settings) as grader:
        try:
            select(grader.exercises, list(exercises) or None)
        except UsageError as exc:
            raise _Usage(str(exc)) from None
        try:
            click.echo(header(grader.gl.info, settings.seed))
            result = run_selftest(
                grader,
                exercises=list(exercises) or None,
                goldens=goldens or DEFAULT_GOLDENS,
                update_goldens=update_goldens,
                on_result=lambda r: None if quiet and not r.notable else click.echo(r.line()),
            )
        except GraderError as exc:  # no EGL, a GL error: the installation does not hold
            click.echo(f"selftest FAILED: {exc}", err=True)
            sys.exit(1)
    click.echo(result.summary())
    if junit is not None:
        junit.write_text(result.to_junit(), encoding="utf-8")
    sys.exit(0 if result.ok else 1)


@main.command("gradescope-bundle")
@click.argument("out", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--seed", type=int, help="The course's seed of the variants, fixed in the bundle.")
@click.option(
    "--visibility",
    type=click.Choice(GRADESCOPE_VISIBILITY),
    default="visible",
    show_default=True,
    help="When students see the tests' results.",
)
@_lang
def gradescope_bundle(out: Path, seed: int | None, visibility: str, lang: str | None) -> None:
    """Build a Gradescope autograder zip at OUT: its setup.sh installs Mesa's EGL and the grader,
    its run_autograder grades /autograder/submission into /autograder/results/results.json (in
    --lang's language: GRADER_LANG in the bundle)."""
    from grader.platforms.gradescope import build_gradescope_bundle

    names = build_gradescope_bundle(out, seed=seed, visibility=visibility, lang=lang)
    click.echo(f"{out}: {len(names)} files; upload it as the assignment's autograder (Ubuntu base image)")


@main.command()
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("docs"),
    show_default=True,
    help="Folder for bench.md, bench.json and bench.png.",
)
@click.option("--quick", is_flag=True, help="A dozen shaders and fewer settings: a smoke run.")
def bench(out: Path, quick: bool) -> None:
    """Benchmark grading time against grading error, and the speed targets."""
    from grader.selfcheck.bench import run_bench

    table = run_bench(out, quick=quick)
    (out / "bench.md").write_text(f"Produced by `grader bench{' --quick' if quick else ''}`.\n\n{table}")
    click.echo(table)


main.add_command(daemon)

if __name__ == "__main__":
    sys.exit(main())
