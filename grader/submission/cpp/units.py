"""A file's top level: the classes it declares (bases, members with their initial values, inline
methods), the functions it defines (`MyGLWidget::keyPressEvent`, free helpers) and its globals
(`const float STEP = 0.1f;`). What is neither is skipped: includes, `using`, templates, enums."""

from __future__ import annotations

from dataclasses import dataclass, field

from grader.i18n import N_, Message
from grader.submission.cpp.lexer import Token
from grader.submission.cpp.statements import Statements
from grader.submission.cpp.syntax import BUILTIN_TYPES, KEYWORDS, Block, Decl, Expr, ParseError, Where

_ACCESS = {"public", "protected", "private", "signals", "slots", "Q_SIGNALS", "Q_SLOTS"}
_SKIPPED = {"using", "typedef", "enum", "template", "static_assert", "friend", "extern"}
_QUALIFIERS = {"const", "override", "final", "noexcept", "volatile", "Q_DECL_OVERRIDE", "&", "&&"}


@dataclass(frozen=True)
class Param:
    name: str | None
    type: str
    ref: bool


@dataclass(frozen=True)
class Function:
    cls: str | None
    name: str
    params: tuple[Param, ...]
    body: Block
    inits: tuple[tuple[str, tuple[Expr, ...]], ...]
    """A constructor's initializer list: `: BL3GLWidget(parent), step(0.1f)`."""
    where: Where


@dataclass
class ClassInfo:
    name: str
    bases: tuple[str, ...]
    where: Where
    fields: list[Decl] = field(default_factory=list)
    methods: list[Function] = field(default_factory=list)


@dataclass
class Unit:
    """What one file declares and defines."""

    functions: list[Function] = field(default_factory=list)
    classes: list[ClassInfo] = field(default_factory=list)
    globals: list[Decl] = field(default_factory=list)


def parse_unit(tokens: list[Token]) -> Unit:
    unit = Unit()
    parser = _Units(tokens)
    parser.items(len(tokens), unit, None)
    return unit


class _Units(Statements):
    def items(self, end: int, unit: Unit, cls: ClassInfo | None) -> None:
        while self.pos < end:
            start = self.pos
            try:
                self._item(end, unit, cls)
            except ParseError:
                self.pos = start
                self._skip_item(end)
            self.pos = max(self.pos, start + 1)

    def _skip_item(self, end: int) -> None:
        """Past the declaration here: to its `;`, or past its `{...}` (and a `;` after it)."""
        while self.pos < end:
            text = self.peek().text
            if text == ";":
                self.pos += 1
                return
            if text in ("(", "[", "{"):
                close = self.partner[self.pos]
                self.pos = end if close < 0 else close + 1
                if text == "{":
                    if self.at(";"):
                        self.pos += 1
                    return
                continue
            self.pos += 1

    def _item(self, end: int, unit: Unit, cls: ClassInfo | None) -> None:
        token = self.peek()
        if token.text == ";":
            self.pos += 1
        elif cls is not None and token.text in _ACCESS:
            while self.pos < end and not self.at(":"):
                self.pos += 1
            self.pos += 1
        elif token.kind == "id" and token.text.startswith("Q_") and not self.at("(", 1):
            self.pos += 1  # Q_OBJECT and its kin, with no `;`
        elif token.text == "namespace" or (token.text == "extern" and self.at("{", 2)):
            while self.pos < end and not self.at("{") and not self.at(";"):
                self.pos += 1
            if self.at("{"):
                close = self.partner[self.pos]
                if close < 0:
                    raise ParseError(N_("an unclosed namespace"))
                self.pos += 1
                self.items(close, unit, cls)
                self.pos = close + 1
        elif token.text in _SKIPPED:
            self._skip_item(end)
        elif token.text in ("class", "struct", "union"):
            self._class(end, unit)
        else:
            self._member(end, unit, cls)

    def _member(self, end: int, unit: Unit, cls: ClassInfo | None) -> None:
        """A function (definition or declaration) or a variable, at file scope or in a class."""
        paren = self._function_paren(end)
        if paren is not None:
            close = self.partner[paren]
            after = self._past_qualifiers(close + 1)
            if after < len(self.tokens) and self.tokens[after].text in ("{", ":"):
                unit_function = self._function(paren, cls)
                (cls.methods if cls is not None else unit.functions).append(unit_function)
                return
            first = self.tokens[paren + 1] if paren + 1 < close else None
            # In a class, `name(...)` declares a method; at file scope a variable built from
            # literals (`glm::vec3 posFocus(1, 1, 1);`) is told from a function's prototype.
            literal = first is not None and (first.kind in ("num", "str") or first.text in ("-", "+", "."))
            if cls is not None or not literal:
                self._skip_item(end)
                return
        if not self.declaration_ahead():
            self._skip_item(end)
            return
        decl = self.declaration()
        (cls.fields if cls is not None else unit.globals).append(decl)

    def _function_paren(self, end: int) -> int | None:
        """The first `(` at this level that follows a name, before the item's `;`, `{` or `=`."""
        i = self.pos
        while i < end:
            token = self.tokens[i]
            if token.text in (";", "{", "=") and token.kind == "op":
                return None
            if token.text == "(" and token.kind == "op":
                before = self.tokens[i - 1] if i > self.pos else None
                if before is not None and before.kind == "id" and before.text not in KEYWORDS:
                    return i if self.partner[i] > 0 else None
                return None
            if token.text == "[" and token.kind == "op" and self.partner[i] > 0:
                i = self.partner[i]
            i += 1
        return None

    def _past_qualifiers(self, i: int) -> int:
        while i < len(self.tokens) and self.tokens[i].text in _QUALIFIERS:
            i += 1
        if i < len(self.tokens) and self.tokens[i].text == "throw" and self.partner[i + 1] > 0:
            i = self.partner[i + 1] + 1
        return i

    def _function(self, paren: int, cls: ClassInfo | None) -> Function:
        start = self.pos
        parts = [self.tokens[paren - 1].text]
        j = paren - 2
        if j >= start and self.tokens[j].text == "~":
            parts[0] = "~" + parts[0]
            j -= 1
        while j - 1 >= start and self.tokens[j].text == "::" and self.tokens[j - 1].kind == "id":
            parts.insert(0, self.tokens[j - 1].text)
            j -= 2
        owner = parts[-2] if len(parts) > 1 else (cls.name if cls is not None else None)
        close = self.partner[paren]
        params = _params(self.tokens[paren + 1 : close])
        self.pos = self._past_qualifiers(close + 1)
        inits = []
        if self.at(":"):
            self.pos += 1
            while not self.at("{"):
                name = self.next().text
                while self.at("::"):
                    self.pos += 1
                    name = self.next().text
                opener = self.next().text
                if opener not in ("(", "{"):
                    raise ParseError(Message("an odd initializer list at line {line}", line=self.peek().line))
                inits.append((name, self.arguments(")" if opener == "(" else "}")))
                if self.at(","):
                    self.pos += 1
        body = self.block()
        return Function(owner, parts[-1], params, body, tuple(inits), self.where(start))

    def _class(self, end: int, unit: Unit) -> None:
        start = self.pos
        self.pos += 1
        names = []
        while self.pos < end and self.peek().text not in (":", "{", ";"):
            names.append(self.next().text)
        bases: list[str] = []
        if self.at(":"):
            self.pos += 1
            while self.pos < end and not self.at("{") and not self.at(";"):
                token = self.next()
                if token.kind != "id" or token.text in ("public", "protected", "private", "virtual"):
                    continue
                name = token.text
                while self.at("::") and self.peek(1).kind == "id":
                    name += "::" + self.peek(1).text
                    self.pos += 2
                bases.append(name.rsplit("::", 1)[-1])
        if not self.at("{") or not names:
            self._skip_item(end)  # a forward declaration, or not a class at all
            return
        close = self.partner[self.pos]
        if close < 0:
            raise ParseError(N_("an unclosed class"))
        info = ClassInfo(names[-1], tuple(bases), self.where(start))
        self.pos += 1
        self.items(close, unit, info)
        self.pos = close + 1
        unit.classes.append(info)
        self._skip_item(end)  # `} instance;` or just `};`


def _params(tokens: list[Token]) -> tuple[Param, ...]:
    """A parameter list's names and types (defaults dropped)."""
    groups: list[list[Token]] = [[]]
    depth = 0
    for token in tokens:
        if token.text in ("(", "[", "{", "<"):
            depth += 1
        elif token.text in (")", "]", "}", ">"):
            depth -= 1
        if token.text == "," and depth == 0:
            groups.append([])
        else:
            groups[-1].append(token)
    params = []
    for group in groups:
        cut = next((i for i, t in enumerate(group) if t.text in ("=", "[")), len(group))
        words = group[:cut]  # less a default value and array brackets
        texts = [t.text for t in words]
        if not texts or texts == ["void"]:
            continue
        named = len(words) > 1 and words[-1].kind == "id" and texts[-1] not in BUILTIN_TYPES
        kept = [t for t in (texts[:-1] if named else texts) if t not in ("const", "*", "&", "&&")]
        params.append(
            Param(
                texts[-1] if named else None,
                "".join(kept) if "::" in kept else " ".join(kept),
                "&" in texts or "&&" in texts,
            )
        )
    return tuple(params)
