"""Gradescope's autograder: the zip a teacher uploads (`grader gradescope-bundle OUT.zip`) and
what runs inside it.

Gradescope unpacks the zip into /autograder/source, runs its `setup.sh` once as root to build
the image, copies `run_autograder` to /autograder/run_autograder and runs it for every
submission. The zip carries the grader's own source, and `setup.sh` runs the project's
`scripts/setup.sh` (Mesa's EGL and llvmpipe from apt, a virtual environment with the package):
the same set-up as the README's and the Dockerfile's. `run_autograder` calls
`python -m grader.platforms.gradescope`, which grades /autograder/submission (the files the student
uploaded, or their repository) with its widget.json into /autograder/results/results.json,
and writes a results.json that says why when there is nothing to grade.

GRADER_AUTOGRADER_ROOT moves /autograder (the tests lay a temporary folder out like it) and
GRADER_PYTHON the interpreter.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from grader.errors import InvalidSetting, UsageError, said
from grader.grading.oneshot import ForkRunner
from grader.grading.worker import fork_is_safe
from grader.i18n import DEFAULT_LANGUAGE, LANGUAGES, translator
from grader.report.formats import GRADESCOPE_VISIBILITY, gradescope_failure, to_gradescope
from grader.report.records import SubmissionReport, format_points
from grader.report.text import submission_text
from grader.settings import PROJECT_ROOT, Settings
from grader.submission.files import HandIn
from grader.submit import grade_submission

logger = logging.getLogger(__name__)
ROOT_VARIABLE = "GRADER_AUTOGRADER_ROOT"
# What the grader needs at run time, relative to the project's root; scenes/ carries the
# selftest's goldens (scenes/selftest) and the bench's corpus (scenes/corpus) too.
BUNDLED = (
    "pyproject.toml",
    "setup.py",
    "README.md",
    "grader",
    "scenes",
    "reference_shaders",
    "scripts/setup.sh",
)
_SKIPPED = {"__pycache__", ".cache"}

SETUP_SH = """#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder's image.
# Mesa's EGL with llvmpipe and the grader, through the project's own set-up (scripts/setup.sh).
set -euo pipefail
cd /autograder/source
if ! python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
    # Ubuntu 22.04's python3 is 3.10; the grader needs 3.11 (Ubuntu 24.04's is 3.12).
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends python3.11 python3.11-venv
    [ -x .venv/bin/python ] || python3.11 -m venv .venv
fi
bash scripts/setup.sh --runtime
"""

RUN_AUTOGRADER = """#!/usr/bin/env bash
# Gradescope runs this for every submission: grades the shaders in /autograder/submission (and
# its widget.json) into /autograder/results/results.json.
set -euo pipefail
root="${{GRADER_AUTOGRADER_ROOT:-/autograder}}"
source="$root/source"
python="${{GRADER_PYTHON:-$source/.venv/bin/python}}"
{seed}{lang}cd "$source"
PYTHONPATH="$source" exec "$python" -m grader.platforms.gradescope "$root" --visibility {visibility}
"""


def _project_files(project: Path) -> list[tuple[Path, str]]:
    files = []
    for entry in BUNDLED:
        path = project / entry
        if path.is_file():
            files.append((path, entry))
            continue
        for found in sorted(path.rglob("*")):
            parts = found.relative_to(project).parts
            if found.is_file() and not _SKIPPED & set(parts) and found.suffix != ".pyc":
                files.append((found, "/".join(parts)))
    return files


def _add(archive: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=(2026, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o100755 if executable else 0o100644) << 16
    archive.writestr(info, data)


def build_gradescope_bundle(
    out: Path,
    *,
    seed: int | None = None,
    visibility: str = "visible",
    lang: str | None = None,
    project: Path = PROJECT_ROOT,
) -> list[str]:
    """Writes the autograder zip to `out`; returns the names in it. `seed` fixes the course's
    seed of the variants in run_autograder, `lang` the language of the feedback (GRADER_LANG).
    The same inputs give the same bytes."""
    if visibility not in GRADESCOPE_VISIBILITY:
        raise UsageError(f"visibility must be one of {', '.join(GRADESCOPE_VISIBILITY)}")
    if lang is not None and lang not in LANGUAGES:
        raise UsageError(f"--lang must be {', '.join(LANGUAGES[:-1])} or {LANGUAGES[-1]}, got {lang!r}")
    seed_line = f'export GRADER_SEED="${{GRADER_SEED:-{int(seed)}}}"\n' if seed is not None else ""
    lang_line = f'export GRADER_LANG="${{GRADER_LANG:-{lang}}}"\n' if lang is not None else ""
    out.parent.mkdir(parents=True, exist_ok=True)
    names = ["setup.sh", "run_autograder"]
    with zipfile.ZipFile(out, "w") as archive:
        _add(archive, "setup.sh", SETUP_SH.encode(), executable=True)
        run = RUN_AUTOGRADER.format(seed=seed_line, lang=lang_line, visibility=visibility)
        _add(archive, "run_autograder", run.encode(), executable=True)
        for path, name in _project_files(project):
            _add(archive, name, path.read_bytes(), executable=name.endswith(".sh"))
            names.append(name)
    return names


def run_autograder(
    root: Path, *, settings: Settings | None = None, visibility: str = "visible"
) -> dict[str, Any]:
    """Grades `root`/submission into `root`/results/results.json and returns what it wrote. A
    submission with nothing to grade gets results that say why, with no points; where the grader
    or the teacher's set-up failed, results with the reason and no score at all."""
    results = root / "results" / "results.json"
    results.parent.mkdir(parents=True, exist_ok=True)
    try:
        settings = settings or Settings.from_env()
        handed_in = HandIn.from_path(root / "submission", settings.max_source_bytes)
        if fork_is_safe():  # as `grader grade`: one child forked from here, no worker pool
            result = grade_submission(handed_in, ForkRunner(settings))
        else:  # called from a process with GL or threads (tests)
            from grader.grading.pool import WorkerPool

            with WorkerPool(settings, jobs=1, warm=False) as pool:
                result = grade_submission(handed_in, pool)
        if result.gradable:
            data = to_gradescope(result, visibility=visibility, lang=settings.lang)
        else:
            data = _not_graded(result, settings.lang)
    except InvalidSetting as exc:  # the teacher's set-up, not the student's doing
        data = _failed(f"The autograder is not set up right ({exc}); tell your teacher.")
    except UsageError as exc:
        tr = translator(settings.lang if settings else DEFAULT_LANGUAGE)
        data = gradescope_failure(tr.say("Nothing was graded: {why}.", why=said(exc)))
    except Exception as exc:  # a fault of the grader's own: logged, and no grade
        logger.error("the autograder failed", exc_info=exc)
        data = _failed(f"The autograder failed ({type(exc).__name__}: {exc}); tell your teacher.")
    results.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return data


def _failed(message: str, seconds: float = 0.0) -> dict[str, Any]:
    """Results with the reason and no score at all, so that Gradescope records no 0 as a grade
    (the run is marked failed, and can be run again)."""
    return {"execution_time": round(seconds, 3), "output": message, "visibility": "visible", "tests": []}


def _not_graded(result: SubmissionReport, lang: str) -> dict[str, Any]:
    """Results for a submission the grader itself failed on."""
    message = translator(lang).gettext(
        "The autograder failed on this submission; it was not graded. Tell your teacher."
    )
    return _failed(f"{message}\n\n{submission_text(result, lang=lang)}", result.seconds)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m grader.platforms.gradescope", description=run_autograder.__doc__
    )
    parser.add_argument(
        "root",
        type=Path,
        nargs="?",
        default=Path(os.environ.get(ROOT_VARIABLE, "/autograder")),
        help=f"the autograder's root (default: {ROOT_VARIABLE} or /autograder)",
    )
    parser.add_argument("--visibility", choices=GRADESCOPE_VISIBILITY, default="visible")
    args = parser.parse_args(argv)
    data = run_autograder(args.root, visibility=args.visibility)
    where = args.root / "results" / "results.json"
    if "score" not in data:
        print(f"the autograder failed on this submission: not graded; results in {where}")
        return 3
    print(f"{format_points(data['score'])} points; results in {where}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
