"""The teacher's page of a class and each student's page, as self-contained HTML: the style is
inline (its hash is what the service's Content-Security-Policy allows), the pictures are inline
SVG or PNG data URLs, and nothing needs JavaScript or the network. Every text of a student's
(folder names, file names, compiler messages) is escaped by the templates' autoescape.

`grader batch --report` writes them as files; the service's GET /batch/{id} shows them."""

from __future__ import annotations

import base64
import hashlib
from collections.abc import Callable, Mapping
from typing import Any

from jinja2 import DictLoader, Environment, StrictUndefined

from grader.i18n import N_, translator
from grader.report import pagetemplates
from grader.report.classes import StudentResult
from grader.report.classview import ATTENTION, ClassView
from grader.report.localize import localized, page_helpers
from grader.report.records import (
    STATUS_COMPILE_ERROR,
    STATUS_ERROR,
    STATUS_GRADED,
    STATUS_INVALID,
    STATUS_TIMEOUT,
)
from grader.report.svgcharts import fraction_bar, histogram

STATUS_WORDS = {
    STATUS_GRADED: N_("graded"),
    STATUS_COMPILE_ERROR: N_("does not compile"),
    STATUS_TIMEOUT: N_("ran out of time"),
    STATUS_ERROR: N_("not graded: the grader failed"),
    STATUS_INVALID: N_("nothing to grade"),
}
"""A student's status, in the table."""
COUNT_WORDS = {
    STATUS_GRADED: N_("graded"),
    STATUS_COMPILE_ERROR: N_("did not compile"),
    STATUS_TIMEOUT: N_("ran out of time"),
    STATUS_ERROR: N_("not graded (the grader failed)"),
    STATUS_INVALID: N_("with nothing to grade"),
}
"""How many students had each status, in the summary."""
SKELETON_NOTE = N_(
    "The lab starts from one skeleton (basicLlumShader.vert) and the handout gives the code of "
    "Ambient(), Difus() and Especular(), so shaders that look alike are expected: these groups "
    "are the same once comments and whitespace are removed, for you to judge."
)


def style_source() -> str:
    """The CSP source that allows the pages' one inline style element."""
    digest = hashlib.sha256(pagetemplates.CSS.encode("utf-8")).digest()
    return f"'sha256-{base64.b64encode(digest).decode('ascii')}'"


def _exercises(numbers: tuple[int, ...] | list[int]) -> str:
    """Exercise numbers as a reader writes them: 1–6, or 2, 5."""
    ordered = sorted(numbers)
    if len(ordered) > 2 and ordered == list(range(ordered[0], ordered[-1] + 1)):
        return f"{ordered[0]}–{ordered[-1]}"
    return ", ".join(str(n) for n in ordered)


_env = Environment(
    loader=DictLoader(pagetemplates.TEMPLATES), autoescape=True, undefined=StrictUndefined, trim_blocks=True
)
_env.globals.update(
    exercises=_exercises,
    status_words=STATUS_WORDS,
    count_words=COUNT_WORDS,
    histogram=histogram,
    fraction_bar=fraction_bar,
    css=pagetemplates.CSS,
    picture_kinds=(
        ("student", N_("Theirs")),
        ("reference", N_("Reference")),
        ("difference", N_("Difference (red: pixels that differ)")),
    ),
)


def _helpers(lang: str) -> dict[str, Any]:
    return page_helpers(lang, "—")


def class_page(
    view: ClassView,
    link: Callable[[int], str | None],
    *,
    heading: str,
    facts: tuple[str, ...] = (),
    csv_url: str | None = None,
    lang: str = "en",
) -> str:
    """The class's page in `lang` (`view` from rows in that language: `localized`). `link(i)`:
    the address of row i's own page (None: no page)."""
    tr = translator(lang)
    return _env.get_template("class.html").render(
        **_helpers(lang),
        heading=tr.text(heading),
        facts=[tr.text(fact) for fact in facts],
        view=view,
        link=link,
        csv_url=csv_url,
        attention_titles=ATTENTION,
        skeleton_note=tr.gettext(SKELETON_NOTE),
        refresh=None,
    )


def progress_page(
    heading: str, done: int, total: int, state: str, error: str, refresh_s: int = 5, lang: str = "en"
) -> str:
    """What the class's page shows until the job is done: how far it is (reloading itself)."""
    refresh = None if error else refresh_s  # a failed job will not change
    return _env.get_template("progress.html").render(
        **_helpers(lang),
        heading=translator(lang).text(heading),
        done=done,
        total=total,
        state=state,
        error=error,
        refresh=refresh,
    )


def sign_in_form(target: str, error: str) -> str:
    """The form a teacher's browser signs in with before it reads `target`, a batch page."""
    return _env.get_template("sign_in.html").render(
        **_helpers("en"), target=target, error=error, refresh=None
    )


def student_page(
    row: StudentResult,
    pictures: Mapping[str, Mapping[str, str]],
    *,
    back: str | None,
    groups: tuple[str, ...] = (),
    lang: str = "en",
) -> str:
    """One student's page in `lang`: every file's checks, mistakes and compiler messages, and the
    pictures (`pictures[file][image name]`, data URLs) where they were rendered; `back` leads to
    the class."""
    return _env.get_template("student.html").render(
        **_helpers(lang),
        row=localized(row, translator(lang)),
        pictures=pictures,
        back=back,
        groups=groups,
        refresh=None,
    )
