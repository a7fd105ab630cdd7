"""A grading said in another language: every student-facing string of a report translated
(check titles and messages, the mistake, findings, the compile explanation, why each uniform got
its role, what could not be graded), its ids kept (check names, mistake ids, statuses, numbers).
It works on the records and on their JSON alike (the pages and the stored class jobs hold JSON),
so one grading can be rendered in any language."""

from __future__ import annotations

from dataclasses import fields, is_dataclass, replace
from typing import Any, TypeVar

from grader.i18n import Translator, translator
from grader.report.records import mistake_headline

T = TypeVar("T")

TEXT = frozenset({"title", "message", "explanation", "light_position_space", "summary"})
"""Fields that are text for people."""
TEXT_LISTS = frozenset({"problems"})
TEXT_VALUES = frozenset({"uniforms"})
"""A uniform's name -> what the program sets in it, and why."""
NESTED = frozenset(
    {"shaders", "report", "exercises", "checks", "findings", "mistake", "compile", "errors", "files"}
)
_KEYS = TEXT | TEXT_LISTS | TEXT_VALUES | NESTED


def localized(value: T, tr: Translator) -> T:
    """`value` (a SubmissionReport, Report, ExerciseResult, StudentResult, or the JSON of one)
    with its text in the language of `tr`; the same object in English."""
    if tr.english:
        return value
    return _walk(value, tr)


def _walk(value: Any, tr: Translator) -> Any:
    if isinstance(value, list):
        return [_walk(item, tr) for item in value]
    if isinstance(value, dict):
        return {key: _field(key, item, tr) for key, item in value.items()}
    if is_dataclass(value) and not isinstance(value, type):
        changes = {
            f.name: _field(f.name, getattr(value, f.name), tr) for f in fields(value) if f.name in _KEYS
        }
        return replace(value, **changes)
    return value


def _field(key: str, value: Any, tr: Translator) -> Any:
    if key in TEXT:
        return tr.text(value) if isinstance(value, str) else value
    if key in TEXT_LISTS and isinstance(value, list | tuple):
        return [tr.text(item) for item in value]
    if key in TEXT_VALUES and isinstance(value, dict):
        return {name: tr.text(what) for name, what in value.items()}
    if key in NESTED:
        return _walk(value, tr)
    return value


def page_helpers(lang: str, no_points: str) -> dict[str, Any]:
    """What a page's Jinja template says things with, in `lang`: `_` (a constant), `say` (a
    message with values), `points` (`no_points` where a report has none) and `mistake_headline`;
    the records it shows are `localized` already."""
    tr = translator(lang)

    def points(value: float | None) -> str:
        return no_points if value is None else tr.points(value)

    def headline(exercise: dict[str, Any]) -> str:
        return mistake_headline(exercise, tr)

    return {"lang": lang, "_": tr.gettext, "say": tr.say, "points": points, "mistake_headline": headline}
