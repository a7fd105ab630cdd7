"""Feedback in the course's languages: English (the grader's own words, the message ids),
Catalan and Spanish, with the standard gettext machinery.

Gradings keep English text; a renderer says it in another language at render time. A message
formatted with values is a `Message`: English text that remembers its id and parameters, so that
the renderer formats the translated id with the same values (numbers as the language writes
them). A constant is looked up by its text, and text read back from JSON (where a Message is
a plain string again) is matched to the catalogue's templates (`grader.i18n_match`). Only a
non-English `Translator` loads a catalogue: English needs none, and neither gettext's
catalogues nor Babel are imported on its path.

The catalogues are grader/locale/{ca,es}/LC_MESSAGES/grader.po; an installed wheel carries them
compiled (.mo, by setup.py), and a checkout compiles a .po in memory when its .mo is missing or
older (`_catalogue`).
"""

from __future__ import annotations

import functools
import io
import math
import string
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

LANGUAGES = ("en", "ca", "es")
DEFAULT_LANGUAGE = "en"
DOMAIN = "grader"
LOCALE_DIR = Path(__file__).resolve().parent / "locale"


def check_language(lang: str) -> str:
    """`lang` if it is one of LANGUAGES; ValueError in a sentence otherwise."""
    if lang not in LANGUAGES:
        raise ValueError(f"unknown language {lang!r}; the languages are {', '.join(LANGUAGES)}")
    return lang


def N_(msgid: str) -> str:
    """Marks a constant for extraction; it is translated where it is rendered."""
    return msgid


class Message(str):
    """English text formatted from `msgid` with `params`, which remembers both. Besides
    str.format's, `{name!l}` writes a parameter with its first letter in lower case (a sentence
    that goes on after a colon)."""

    msgid: str
    params: dict[str, Any]

    def __new__(cls, msgid: str, /, **params: Any) -> Message:
        text = super().__new__(cls, ENGLISH._formatter.format(msgid, **params))
        text.msgid = msgid
        text.params = params
        return text

    def __reduce__(self) -> tuple[Any, ...]:  # pickled from the workers and deep-copied by asdict
        return (_message, (self.msgid, self.params))


def _message(msgid: str, params: dict[str, Any]) -> Message:
    return Message(msgid, **params)


class Joined(str):
    """Messages joined by a separator (the sentences of one check's feedback)."""

    sep: str
    parts: tuple[str, ...]

    def __new__(cls, sep: str, parts: Iterable[str]) -> Joined:
        parts = tuple(parts)
        text = super().__new__(cls, sep.join(parts))
        text.sep = sep
        text.parts = parts
        return text

    def __reduce__(self) -> tuple[Any, ...]:
        return (Joined, (self.sep, self.parts))


class Point(tuple[float, ...]):
    """Coordinates in prose: '(1.00, 0.00, 1.00)'; with a decimal comma, '(1,00; 0,00; 1,00)'."""

    def __format__(self, spec: str) -> str:
        return "(" + ", ".join(_coordinate(v, spec, str) for v in self) + ")"


def _coordinate(value: float, spec: str, number: Callable[[str], str]) -> str:
    """A coordinate with `spec` (2 decimals by default) through `number`; nan as 'nan'."""
    return "nan" if not math.isfinite(value) else number(format(value, spec or ".2f"))


class Translator:
    """One language's words: `text` says a report's string in it, `gettext` a renderer's own."""

    def __init__(self, lang: str = DEFAULT_LANGUAGE) -> None:
        self.lang = check_language(lang)
        self.english = lang == DEFAULT_LANGUAGE
        self._catalogue: Any = None if self.english else _catalogue(lang)
        self._formatter = _Formatter(self)
        self._matcher: Any = None
        self.decimal, self.group = (".", ",") if self.english else _symbols(lang)

    def gettext(self, msgid: str) -> str:
        return msgid if self._catalogue is None else self._catalogue.gettext(msgid)

    def say(self, msgid: str, /, **params: Any) -> str:
        """`msgid` in this language, formatted with `params` (translated where they are text)."""
        return self._formatter.format(self.gettext(msgid), **params)

    def text(self, value: str) -> str:
        """A report's string in this language; as it is where there is no translation."""
        if self.english or not value:
            return value
        if isinstance(value, Joined):
            return value.sep.join(self.text(part) for part in value.parts)
        if isinstance(value, Message):
            return self.say(value.msgid, **value.params)
        exact = self.gettext(value)
        return exact if exact != value else self._recovery().say(value)

    def _recovery(self) -> Any:
        """Plain text's matcher (`grader.i18n_match`), made once: for a report read back from JSON."""
        if self._matcher is None:
            from grader.i18n_match import Recovery

            # GNUTranslations keeps its messages in _catalog; plural entries are keyed by tuples.
            msgids = [m for m in self._catalogue._catalog if isinstance(m, str) and m]
            self._matcher = Recovery(msgids, self.gettext, self.localize, self.decimal == ",")
        return self._matcher

    def number(self, value: float, spec: str = "") -> str:
        """A number as this language writes it in prose."""
        return self.localize(format(value, spec))

    def localize(self, number: str) -> str:
        """A number formatted the English way ('21,000.5') as this language writes it."""
        if self.english:
            return number
        return number.replace(",", "\0").replace(".", self.decimal).replace("\0", self.group)

    def points(self, value: float) -> str:
        """Points as every output writes them (at most two decimals), in this language."""
        return self.number(round(value, 2), "g")


class _Formatter(string.Formatter):
    """str.format with numbers in the translator's language and text parameters translated."""

    def __init__(self, translator: Translator) -> None:
        self.translator = translator

    def convert_field(self, value: Any, conversion: str | None) -> Any:
        if conversion == "l":
            text = self.translator.text(value if isinstance(value, str) else str(value))
            return text[:1].lower() + text[1:]
        return super().convert_field(value, conversion)

    def format_field(self, value: Any, format_spec: str) -> str:
        tr = self.translator
        if isinstance(value, Message | Joined):
            return format(tr.text(value), format_spec)
        if isinstance(value, str):  # a constant of the catalogue, or a name, GLSL: as it is
            return format(tr.gettext(value), format_spec)
        if isinstance(value, bool):
            return format(value, format_spec)
        if isinstance(value, int | float):
            return tr.number(value, format_spec)
        if isinstance(value, Point) and not tr.english and tr.decimal == ",":
            return "(" + "; ".join(_coordinate(v, format_spec, tr.localize) for v in value) + ")"
        return format(value, format_spec)


ENGLISH = Translator()
"""English: the grader's own words, no catalogue."""


@functools.cache
def translator(lang: str = DEFAULT_LANGUAGE) -> Translator:
    """The translator of `lang` (one of LANGUAGES), its catalogue loaded once per process."""
    return ENGLISH if lang == DEFAULT_LANGUAGE else Translator(lang)


def pick_language(accept: str | None, default: str = DEFAULT_LANGUAGE) -> str:
    """The language an Accept-Language header prefers among LANGUAGES ('ca-ES,ca;q=0.9,en;q=0.5')."""
    ranked = []
    for position, item in enumerate((accept or "").split(",")):
        tag, _, params = item.strip().partition(";")
        quality = 1.0
        for param in params.split(";"):
            key, _, value = param.strip().partition("=")
            if key == "q":
                try:
                    quality = float(value)
                except ValueError:
                    quality = 0.0
        code = tag.strip().lower().split("-")[0]
        if code in LANGUAGES and quality > 0:
            ranked.append((-quality, position, code))
    return min(ranked)[2] if ranked else default


def _catalogue(lang: str) -> Any:
    """The compiled catalogue of `lang`: the .mo an install carries, or the .po compiled in memory
    (a checkout, an editable install) where the .mo is missing or older than it."""
    import gettext

    folder = LOCALE_DIR / lang / "LC_MESSAGES"
    po, mo = folder / f"{DOMAIN}.po", folder / f"{DOMAIN}.mo"
    if mo.exists() and (not po.exists() or mo.stat().st_mtime >= po.stat().st_mtime):
        with mo.open("rb") as compiled:
            return gettext.GNUTranslations(compiled)
    return gettext.GNUTranslations(io.BytesIO(compile_po(po)))


def compile_po(po: Path) -> bytes:
    """A .po file as .mo bytes, without fuzzy entries (Babel, only where a catalogue is compiled)."""
    from babel.messages.mofile import write_mo
    from babel.messages.pofile import read_po

    with po.open("rb") as source:
        catalog = read_po(source)
    out = io.BytesIO()
    write_mo(out, catalog)
    return out.getvalue()


def _symbols(lang: str) -> tuple[str, str]:
    """The decimal and group symbols of `lang` as CLDR has them (Babel's data)."""
    from babel.numbers import get_decimal_symbol, get_group_symbol

    return get_decimal_symbol(lang), get_group_symbol(lang)
