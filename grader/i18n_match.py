"""A report's English text read back from JSON (a stored class job, a report's file), where the
`Message`s that made it are plain strings again: its pieces are matched to the catalogue's
messages, a constant by its text and a formatted one by its template, so that the text can still
be said in another language. Used only by a non-English `grader.i18n.Translator`, for text that
is not a constant of the catalogue; what matches nothing stays as it is."""

from __future__ import annotations

import re
import string
from collections.abc import Callable, Iterable
from dataclasses import dataclass

_FIELDS = string.Formatter()
_SEPARATORS = (". ", "; ", ", ")
"""Where text made of several messages is cut: sentences, then clauses."""
_NUMBER = re.compile(r"-?\d[\d,]*(?:\.\d+)?%?")
_QUANTITY = r"-?\d[\d,]*(?:\.\d+)?%?|\([^()]*\)"
"""What a field with a number's format, or a count's name, holds: a number or a point."""
_CLAUSE = r"(?:e\.g\. |(?!\. ).)+?"
"""Any other field's text, within one sentence ("e.g. " does not end one)."""
_NAME = r"[^\s,;]+"
_NAMES = frozenset({"material", "file", "variant"})
"""Fields that hold one word (a material of the model, a file's path, a variant)."""
_COUNTS = frozenset(
    "index number count line size limit n ms seconds times draws most code kb position step shin "
    "memory terms angle x y full passed some total done".split()
)
_POINT = re.compile(r"\((?:-?\d+\.\d+|nan)(?:, (?:-?\d+\.\d+|nan))*\)")


@dataclass(frozen=True)
class _Template:
    msgid: str
    prefix: str
    """The English text before its first field: most templates are ruled out by it at once."""
    pattern: re.Pattern[str]
    words: int
    """How much of its text is its own: the template that says more is tried first. One of
    punctuation only ("{file}: {status}") would match any text: it is taken only where it has at
    most two values and one of them is a message of the catalogue."""


def _template(msgid: str) -> _Template | None:
    """The pattern of a formatted message's English text; None for a constant."""
    parts = list(_FIELDS.parse(msgid))
    literal = "".join(text for text, *_ in parts)
    if all(name is None for _, name, _, _ in parts):
        return None
    pattern, seen = "", set()
    for text, name, spec, _ in parts:
        pattern += re.escape(text)
        if name is not None:
            what = _QUANTITY if spec or name in _COUNTS else _NAME if name in _NAMES else _CLAUSE
            pattern += f"(?P={name})" if name in seen else f"(?P<{name}>{what})"
            seen.add(name)
    return _Template(
        msgid, parts[0][0], re.compile(pattern + r"\Z", re.DOTALL), sum(c.isalpha() for c in literal)
    )


class Recovery:
    """Plain English text said in a catalogue's language. `gettext` is the catalogue's, `number`
    writes an English-formatted number in its language; `decimal_comma` says whether a point's
    coordinates are then parted by semicolons."""

    def __init__(
        self,
        msgids: Iterable[str],
        gettext: Callable[[str], str],
        number: Callable[[str], str],
        decimal_comma: bool,
    ) -> None:
        self.gettext, self.number, self.decimal_comma = gettext, number, decimal_comma
        found = [t for t in map(_template, msgids) if t is not None]
        self.templates = sorted(found, key=lambda t: -t.words)

    def say(self, text: str) -> str:
        """`text` in the catalogue's language, as far as its pieces are messages of it."""
        said = self._whole(text)
        return text if said is None else said

    def _whole(self, text: str) -> str | None:
        """`text` as one message, or as messages joined; None where nothing of it matches."""
        said = self._one(text)
        if said is None:
            sep = next((sep for sep in _SEPARATORS if sep in text), None)
            said = None if sep is None else self._pieces(text, sep)
        return said

    def _one(self, text: str) -> str | None:
        """`text` as one message of the catalogue (a constant, or a template's text); else None."""
        exact = self.gettext(text)
        if exact != text:
            return exact
        template = next((t for t in self.templates if self._fits(t, text)), None)
        return None if template is None else self._filled(template, text)

    def _fits(self, template: _Template, text: str) -> bool:
        if not text.startswith(template.prefix) or (found := template.pattern.match(text)) is None:
            return False
        if template.words >= 3:
            return True
        values = found.groupdict().values()
        return len(values) <= 2 and any(self._one(v) is not None for v in values)

    def _pieces(self, text: str, sep: str) -> str | None:
        """`text` cut at `sep` (a sentence keeps its full stop): from the start, the longest run of
        pieces that is one message, else the next piece cut finer; None where nothing matches."""
        pieces = text.split(sep)
        units = [p + "." for p in pieces[:-1]] + pieces[-1:] if sep == ". " else pieces
        joiner = " " if sep == ". " else sep
        out, start, matched = [], 0, False
        while start < len(units):
            end, said = next(
                (
                    (end, said)
                    for end in range(len(units) - (start == 0), start, -1)  # the whole: tried already
                    if (said := self._run(units[start:end], joiner))
                ),
                (start + 1, None),
            )
            if said is None and end - start == 1 and len(units) > 1:
                said = self._whole(units[start])  # one piece, cut at the next separator
            out.append(units[start] if said is None else said)
            matched, start = matched or said is not None, end
        return joiner.join(out) if matched else None

    def _run(self, units: list[str], joiner: str) -> str | None:
        """Pieces as one message; a sentence made of a title and its full stop too (tried before
        a template, whose last value would otherwise take the full stop)."""
        run = joiner.join(units)
        exact = self.gettext(run)
        if exact != run:
            return exact
        if joiner == " " and run.endswith(".") and (title := self._one(run[:-1])) is not None:
            return title + "."
        return self._one(run)

    def _filled(self, template: _Template, text: str) -> str:
        """The translated template with the English text's values, each said in turn."""
        found = template.pattern.match(text)
        assert found is not None
        values = found.groupdict()
        out = []
        for literal, name, _, conversion in _FIELDS.parse(self.gettext(template.msgid)):
            out.append(literal)
            if name is not None:
                value = self._value(values[name])
                out.append(value[:1].lower() + value[1:] if conversion == "l" else value)
        return "".join(out)

    def _value(self, value: str) -> str:
        if _NUMBER.fullmatch(value):
            return self.number(value)
        if _POINT.fullmatch(value):
            sep = "; " if self.decimal_comma else ", "
            return "(" + sep.join(self.number(v) for v in value[1:-1].split(", ")) + ")"
        return self.say(value)
