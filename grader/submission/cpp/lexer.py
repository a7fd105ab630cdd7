"""C++ source in: bytes -> text (or a sentence saying why it is none) -> tokens, with comments,
`#if 0` blocks and preprocessor lines taken out and object-like `#define`s expanded.

Students' files are untrusted, so every step is linear in the size of the file: one anchored
regular expression per token (no alternative can backtrack over another), comment ends found
with `str.find`, and macros expanded a bounded number of levels.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import NamedTuple

from grader.i18n import Message


class Token(NamedTuple):
    kind: str  # "id", "num", "str", "chr" or "op"
    text: str
    file: str
    line: int


class Unreadable(Exception):
    """A source file that is no C++ text; the message says why, for the student."""


_TOKEN = re.compile(
    r"""(?P<space>[ \t\f\v]+)
      | (?P<newline>\n)
      | (?P<line_comment>//[^\n]*)
      | (?P<block_comment>/\*)
      | (?P<str>"(?:[^"\\\n]|\\.)*")
      | (?P<chr>'(?:[^'\\\n]|\\.)*')
      | (?P<num>0[xX][0-9a-fA-F]+[uUlL]*|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?[fFlLuU]*)
      | (?P<id>[A-Za-z_]\w*)
      | (?P<op>::|->|\+\+|--|<<=|>>=|[-+*/%&|^]=|<<|>>|<=|>=|==|!=|&&|\|\||\.\.\.|.)""",
    re.VERBOSE | re.ASCII,
)
_DEFINE = re.compile(r"define\s+([A-Za-z_]\w*)(\(?)(.*)", re.ASCII | re.DOTALL)
_CONDITION = re.compile(r"(ifdef|ifndef|if|elif|else|endif)\b\s*(.*)", re.ASCII | re.DOTALL)
_MAX_EXPANSION = 8
_MAX_GROWTH = 4  # expanded tokens per token of the file, beyond which macros are refused


def decode(data: bytes, name: str, max_bytes: int) -> str:
    """The text of a C++ file; raises Unreadable for what cannot be one. Comments in Latin-1
    (Catalan written on Windows) are common and harmless, so bytes that are not UTF-8 are read
    as Latin-1; UTF-16 is read where its byte-order mark says so."""
    if len(data) > max_bytes:
        raise Unreadable(
            Message("{name} is larger than the limit of {limit} bytes", name=name, limit=max_bytes)
        )
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        try:
            text = data.decode("utf-16")
        except UnicodeDecodeError:
            raise Unreadable(Message("{name} says it is UTF-16 but is not", name=name)) from None
    elif b"\x00" in data:
        raise Unreadable(Message("{name} is a binary file, not C++ source text", name=name))
    else:
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            text = data.decode("latin-1")
    if not text.strip():
        raise Unreadable(Message("{name} is empty", name=name))
    return text.replace("\r\n", "\n").replace("\r", "\n")


@dataclass
class _Branches:
    """One `#if` ... `#endif`: whether its enclosing text is kept, and whether a branch was."""

    outer: bool
    taken: bool
    active: bool


class Lexed(NamedTuple):
    tokens: list[Token]
    defines: dict[str, tuple[list[Token], int]]
    """Object-like macros: name -> (body, line)."""


def lex(text: str, file: str, known: Iterable[str] = ()) -> Lexed:
    """The tokens of one file. `known` are macro names defined elsewhere (for `#ifdef`)."""
    tokens: list[Token] = []
    defines: dict[str, tuple[list[Token], int]] = {}
    defined = set(known)
    stack: list[_Branches] = []
    pos, line, line_start = 0, 1, True
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        assert match is not None  # the last alternative matches any character but a newline
        kind, value = match.lastgroup, match.group()
        if kind == "newline":
            line, line_start, pos = line + 1, True, match.end()
            continue
        if kind == "block_comment":
            end = text.find("*/", match.end())
            end = len(text) if end < 0 else end + 2
            line += text.count("\n", pos, end)
            pos = end
            continue
        if kind == "op" and value == "#" and line_start:
            directive, end = _directive(text, match.end())
            _preprocess(directive, file, line, stack, defines, defined)
            line += text.count("\n", pos, end)
            pos, line_start = end, True
            continue
        pos = match.end()
        if kind in ("space", "line_comment"):
            continue
        line_start = False
        if not stack or stack[-1].active:
            tokens.append(Token(kind, value, file, line))  # type: ignore[arg-type]
    return Lexed(tokens, defines)


def _directive(text: str, start: int) -> tuple[str, int]:
    """A preprocessor line from `start`, joined across backslash-newlines, less comments; and
    where it ends (at its newline, which the caller counts)."""
    parts = []
    pos = start
    while True:
        end = text.find("\n", pos)
        end = len(text) if end < 0 else end
        piece = text[pos:end]
        if piece.endswith("\\"):
            parts.append(piece[:-1])
            pos = end + 1
            continue
        parts.append(piece)
        break
    return _uncommented(" ".join(parts)).strip(), end


def _uncommented(directive: str) -> str:
    """A directive less its comments (a `/*` left open ends it)."""
    kept, pos = [], 0
    while True:
        block, line = directive.find("/*", pos), directive.find("//", pos)
        if block < 0 and line < 0:
            kept.append(directive[pos:])
            return " ".join(kept)
        if line >= 0 and (block < 0 or line < block):
            kept.append(directive[pos:line])
            return " ".join(kept)
        kept.append(directive[pos:block])
        end = directive.find("*/", block + 2)
        if end < 0:
            return " ".join(kept)
        pos = end + 2


def _preprocess(
    directive: str,
    file: str,
    line: int,
    stack: list[_Branches],
    defines: dict[str, tuple[list[Token], int]],
    defined: set[str],
) -> None:
    active = not stack or stack[-1].active
    condition = _CONDITION.match(directive)
    if condition is not None:
        word, rest = condition[1], condition[2].strip()
        if word in ("if", "ifdef", "ifndef"):
            keep = active and _holds(word, rest, defined)
            stack.append(_Branches(active, keep, keep))
        elif not stack:
            return  # an #else or #endif with no #if: the compiler refuses it; nothing to skip
        elif word == "endif":
            stack.pop()
        else:
            branch = stack[-1]
            keep = branch.outer and not branch.taken and (word == "else" or _holds("if", rest, defined))
            branch.active, branch.taken = keep, branch.taken or keep
        return
    if not active:
        return
    define = _DEFINE.match(directive)
    if define is not None:
        defined.add(define[1])
        if not define[2]:  # an object-like macro; function-like ones are left as calls
            body = [t._replace(line=line) for t in lex(define[3], file).tokens]
            defines[define[1]] = (body, line)
    elif directive.startswith("undef"):
        name = directive[5:].strip()
        defined.discard(name)
        defines.pop(name, None)


def _holds(word: str, rest: str, defined: set[str]) -> bool:
    """Whether an `#if` branch is compiled: literal 0 and 1, `defined` of a macro of the
    project; any other condition is taken as true (the project's code is in that branch)."""
    if word == "ifdef":
        return rest in defined
    if word == "ifndef":
        return rest not in defined
    negated = rest.startswith("!")
    rest = rest.lstrip("!").strip()
    match = re.fullmatch(r"defined\s*\(?\s*([A-Za-z_]\w*)\s*\)?", rest, re.ASCII)
    if match is not None:
        return (match[1] in defined) != negated
    if rest in ("0", "false"):
        return negated
    return not negated


def expand(tokens: list[Token], defines: dict[str, tuple[list[Token], int]]) -> list[Token]:
    """`tokens` with object-like macros replaced by their bodies (at the place of use)."""
    if not defines:
        return tokens
    out: list[Token] = []
    most = _MAX_GROWTH * len(tokens) + 10_000

    def put(token: Token, depth: int, using: frozenset[str], at: Token) -> None:
        body = defines.get(token.text) if token.kind == "id" else None
        if body is None or token.text in using or depth >= _MAX_EXPANSION:
            out.append(token._replace(file=at.file, line=at.line))
            if len(out) > most:
                raise Unreadable(
                    Message("{file}'s macros expand to more than {most} tokens", file=at.file, most=most)
                )
            return
        for inner in body[0]:
            put(inner, depth + 1, using | {token.text}, at)

    for token in tokens:
        put(token, 0, frozenset(), token)
    return out
