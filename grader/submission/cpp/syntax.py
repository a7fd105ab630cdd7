"""The C++ the lab's programs are written in, as a tree: expressions and statements of a
function body, parsed by recursive descent from `lexer` tokens.

A statement that cannot be parsed (a lambda's body, a template, broken code) becomes
`Unparsed`, holding the names it mentions so that the reader can say those values are unknown
rather than guess them. Brackets are matched once up front, so recovery is a jump, and nesting
is bounded, so a hostile file cannot exhaust the stack.
"""

from __future__ import annotations

from dataclasses import dataclass

from grader.i18n import N_, Message
from grader.submission.cpp.lexer import Token

Where = tuple[str, int, int]
"""A statement's file, first line and last line."""


@dataclass(frozen=True, slots=True)
class Num:
    value: float
    integer: bool


@dataclass(frozen=True, slots=True)
class Str:
    text: str


@dataclass(frozen=True, slots=True)
class Name:
    parts: tuple[str, ...]

    @property
    def last(self) -> str:
        return self.parts[-1]


@dataclass(frozen=True, slots=True)
class Call:
    func: Expr
    args: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class Index:
    obj: Expr
    index: Expr


@dataclass(frozen=True, slots=True)
class Member:
    obj: Expr
    name: str


@dataclass(frozen=True, slots=True)
class Unary:
    op: str
    operand: Expr


@dataclass(frozen=True, slots=True)
class Postfix:
    op: str
    operand: Expr


@dataclass(frozen=True, slots=True)
class Binary:
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class Assign:
    op: str
    target: Expr
    value: Expr


@dataclass(frozen=True, slots=True)
class Ternary:
    test: Expr
    then: Expr
    other: Expr


@dataclass(frozen=True, slots=True)
class Braces:
    items: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class Cast:
    type: str
    operand: Expr


@dataclass(frozen=True, slots=True)
class Opaque:
    """What is parsed over but not followed (`new`, `sizeof`, a lambda)."""

    why: str


Expr = (
    Num
    | Str
    | Name
    | Call
    | Index
    | Member
    | Unary
    | Postfix
    | Binary
    | Assign
    | Ternary
    | Braces
    | Cast
    | Opaque
)


@dataclass(frozen=True, slots=True)
class Declarator:
    name: str
    array: bool = False
    size: Expr | None = None
    init: Expr | None = None
    args: tuple[Expr, ...] | None = None
    """Constructor arguments: `glm::vec3 amb(0, 0, 0.2)`."""
    ref: bool = False


@dataclass(frozen=True, slots=True)
class Block:
    body: tuple[Stmt, ...]
    where: Where


@dataclass(frozen=True, slots=True)
class ExprStmt:
    exprs: tuple[Expr, ...]
    where: Where


@dataclass(frozen=True, slots=True)
class Decl:
    type: str
    names: tuple[Declarator, ...]
    where: Where


@dataclass(frozen=True, slots=True)
class If:
    test: Expr
    then: Stmt
    other: Stmt | None
    where: Where


@dataclass(frozen=True, slots=True)
class Loop:
    """`for`, `while` and `do`; a range-for has no test (`ranged`)."""

    init: Stmt | None
    test: Expr | None
    step: tuple[Expr, ...]
    body: Stmt
    where: Where
    test_first: bool = True
    ranged: bool = False


@dataclass(frozen=True, slots=True)
class Switch:
    value: Expr
    body: tuple[Stmt, ...]
    where: Where


@dataclass(frozen=True, slots=True)
class Case:
    value: Expr | None  # None: default
    where: Where


@dataclass(frozen=True, slots=True)
class Jump:
    kind: str  # "break" or "continue"
    where: Where


@dataclass(frozen=True, slots=True)
class Return:
    value: Expr | None
    where: Where


@dataclass(frozen=True, slots=True)
class Unparsed:
    names: frozenset[str]
    why: str
    where: Where


Stmt = Block | ExprStmt | Decl | If | Loop | Switch | Case | Jump | Return | Unparsed


class ParseError(Exception):
    pass


_BINARY = {
    **dict.fromkeys(("*", "/", "%"), 13),
    **dict.fromkeys(("+", "-"), 12),
    **dict.fromkeys(("<<", ">>"), 11),
    **dict.fromkeys(("<", ">", "<=", ">="), 10),
    **dict.fromkeys(("==", "!="), 9),
    "&": 8,
    "^": 7,
    "|": 6,
    "&&": 5,
    "||": 4,
}
_ASSIGN = {"=", "+=", "-=", "*=", "/=", "%=", "&=", "|=", "^=", "<<=", ">>="}
BUILTIN_TYPES = {
    "void", "bool", "char", "short", "int", "long", "float", "double", "unsigned", "signed", "auto",
    "size_t", "GLfloat", "GLdouble", "GLint", "GLuint", "GLboolean", "GLsizei", "GLenum", "GLsizeiptr",
    "qreal", "uint",
}  # fmt: skip
SPECIFIERS = {
    "const", "static", "constexpr", "volatile", "inline", "register", "mutable", "typename", "struct",
}  # fmt: skip
KEYWORDS = {
    "if", "else", "for", "while", "do", "switch", "case", "default", "break", "continue", "return",
    "goto", "try", "catch", "throw", "new", "delete", "emit", "using", "typedef", "operator", "template",
    "namespace", "class", "public", "private", "protected", "sizeof", "this", "true", "false",
}  # fmt: skip
_CASTS = {"static_cast", "const_cast", "reinterpret_cast", "dynamic_cast"}
MAX_DEPTH = 100


def brackets(tokens: list[Token]) -> list[int]:
    """For each opening bracket, the index of its partner; -1 elsewhere and where unmatched."""
    partner = [-1] * len(tokens)
    stack: list[int] = []
    pairs = {")": "(", "]": "[", "}": "{"}
    for i, token in enumerate(tokens):
        if token.kind != "op":
            continue
        if token.text in "([{" and len(token.text) == 1:
            stack.append(i)
        elif token.text in pairs and len(token.text) == 1:
            # A stray closer closes nothing; one that closes a different kind drops the opener.
            while stack and tokens[stack[-1]].text != pairs[token.text]:
                stack.pop()
            if stack:
                partner[stack.pop()] = i
    return partner


class Parser:
    """A cursor over one file's tokens that parses expressions and statements."""

    def __init__(self, tokens: list[Token]) -> None:
        self.tokens = tokens
        self.partner = brackets(tokens)
        self.pos = 0
        self.depth = 0
        file = tokens[0].file if tokens else ""
        self._end = Token("op", "", file, tokens[-1].line if tokens else 0)

    # -- the cursor --------------------------------------------------------------------------

    def peek(self, ahead: int = 0) -> Token:
        i = self.pos + ahead
        return self.tokens[i] if i < len(self.tokens) else self._end

    def next(self) -> Token:
        token = self.peek()
        self.pos += 1
        return token

    def at(self, text: str, ahead: int = 0) -> bool:
        token = self.peek(ahead)
        return token.text == text and token.kind in ("op", "id")

    def expect(self, text: str) -> None:
        if not self.at(text):
            token = self.peek()
            raise ParseError(
                Message(
                    "expected {text} at line {line}, found {found}",
                    text=repr(text),
                    line=token.line,
                    found=repr(token.text),
                )
            )
        self.pos += 1

    def skip_group(self) -> None:
        """Past the bracketed group that starts here."""
        end = self.partner[self.pos] if self.pos < len(self.tokens) else -1
        if end < 0:
            raise ParseError(
                Message("unmatched {text} at line {line}", text=repr(self.peek().text), line=self.peek().line)
            )
        self.pos = end + 1

    def where(self, start: int) -> Where:
        first = self.tokens[min(start, len(self.tokens) - 1)]
        last = self.tokens[max(min(self.pos, len(self.tokens)) - 1, start)]
        return (first.file, first.line, max(first.line, last.line))

    def deeper(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ParseError(
                Message("nested more than {most} deep at line {line}", most=MAX_DEPTH, line=self.peek().line)
            )

    # -- expressions -------------------------------------------------------------------------

    def expression(self, least: int = 2) -> Expr:
        self.deeper()
        left = self.unary()
        while (token := self.peek()).kind == "op":
            op = token.text
            if op in _ASSIGN and least <= 2:
                self.pos += 1
                left = Assign(op, left, self.expression(2))
            elif op == "?" and least <= 3:
                self.pos += 1
                then = self.expression(2)
                self.expect(":")
                left = Ternary(left, then, self.expression(3))
            elif (prec := _BINARY.get(op)) is not None and prec >= least:
                self.pos += 1
                left = Binary(op, left, self.expression(prec + 1))
            else:
                break
        self.depth -= 1
        return left

    def unary(self) -> Expr:
        token = self.peek()
        if token.kind == "op" and token.text in ("-", "+", "!", "~", "&", "*", "++", "--"):
            self.pos += 1
            self.deeper()
            operand = self.unary()
            self.depth -= 1
            return Unary(token.text, operand)
        if token.kind == "op" and token.text == "(" and self._cast_ahead():
            self.pos += 1
            words = []
            while not self.at(")"):
                words.append(self.next().text)
            self.pos += 1
            return Cast(" ".join(w for w in words if w not in ("const", "*")), self.unary())
        if token.kind == "id" and token.text in ("new", "sizeof", "throw", "delete"):
            self.pos += 1
            self._skip_operand()
            return Opaque(f"`{token.text}`")
        return self.postfix(self.primary())

    def _cast_ahead(self) -> bool:
        """Whether the `(` here opens a C-style cast to a builtin type: `(float) x`."""
        end = self.partner[self.pos]
        if end < 0:
            return False
        inside = self.tokens[self.pos + 1 : end]
        words = [t.text for t in inside if t.text not in ("const", "*")]
        after = self.tokens[end + 1] if end + 1 < len(self.tokens) else self._end
        starts_operand = after.kind != "op" or after.text in ("(", "&", "-", "!", "*")
        return bool(words) and all(w in BUILTIN_TYPES for w in words) and starts_operand

    def _skip_operand(self) -> None:
        """Past the operand of `new` / `sizeof`: a name with template arguments and a group."""
        while self.peek().kind == "id" or self.at("::"):
            self.pos += 1
        if self.at("<"):
            self._skip_template()
        if self.at("(") or self.at("[") or self.at("{"):
            self.skip_group()

    def _skip_template(self) -> None:
        """Past `<...>` holding only a type's tokens."""
        depth, i = 0, self.pos
        while i < len(self.tokens) and i - self.pos < 64:
            text = self.tokens[i].text
            if text == "<":
                depth += 1
            elif text == ">":
                depth -= 1
            elif text == ">>":
                depth -= 2
            elif self.tokens[i].kind not in ("id", "num") and text not in ("::", ",", "*", "&"):
                raise ParseError(Message("not template arguments at line {line}", line=self.tokens[i].line))
            i += 1
            if depth <= 0:
                self.pos = i
                return
        raise ParseError(Message("unclosed template arguments at line {line}", line=self.peek().line))

    def template_ahead(self) -> bool:
        """Whether `<...>(` follows: `std::max<float>(a, b)`, not a comparison."""
        saved = self.pos
        try:
            self._skip_template()
            return self.at("(") or self.at("{") or self.peek().kind == "id"
        except ParseError:
            return False
        finally:
            self.pos = saved

    def primary(self) -> Expr:
        token = self.next()
        if token.kind == "num":
            return number(token.text)
        if token.kind == "str":
            text = token.text[1:-1]
            while self.peek().kind == "str":
                text += self.next().text[1:-1]
            return Str(text)
        if token.kind == "chr":
            body = token.text[1:-1]
            escapes = {"\\n": 10, "\\t": 9, "\\0": 0, "\\\\": 92, "\\'": 39}
            return Num(float(escapes.get(body, ord(body[0]) if len(body) == 1 else 0)), True)
        if token.kind == "id":
            return self._named(token)
        if token.text == "(":
            inner = self.expression(2)
            self.expect(")")
            return inner
        if token.text == "{":
            self.pos -= 1
            return self.braces()
        if token.text == "[":  # a lambda: its capture, parameters and body
            self.pos -= 1
            self.skip_group()
            while not self.at("{") and self.pos < len(self.tokens) and not self.at(";"):
                if self.at("("):
                    self.skip_group()
                else:
                    self.pos += 1
            if self.at("{"):
                self.skip_group()
            return Opaque(N_("a lambda"))
        if token.text == "::":
            return self._named(self.next())
        raise ParseError(Message("unexpected {text} at line {line}", text=repr(token.text), line=token.line))

    def _named(self, token: Token) -> Expr:
        word = token.text
        if word in ("true", "false"):
            return Num(1.0 if word == "true" else 0.0, True)
        if word in ("nullptr", "NULL"):
            return Num(0.0, True)
        if word in _CASTS:
            start = self.pos
            self._skip_template()
            type_text = " ".join(t.text for t in self.tokens[start + 1 : self.pos - 1])
            self.expect("(")
            inner = self.expression(2)
            self.expect(")")
            return Cast(type_text, inner)
        if word in KEYWORDS and word != "this":
            raise ParseError(Message("unexpected {text} at line {line}", text=repr(word), line=token.line))
        parts = [word]
        while self.at("::") and self.peek(1).kind == "id":
            parts.append(self.peek(1).text)
            self.pos += 2
        if self.at("<") and self.template_ahead():
            self._skip_template()
        name = Name(tuple(parts))
        if self.at("{") and (parts[-1] in BUILTIN_TYPES or parts[-1].startswith(("vec", "mat"))):
            return Call(name, self.braces().items)
        return name

    def braces(self) -> Braces:
        self.expect("{")
        items = []
        while not self.at("}"):
            items.append(self.expression(2))
            if not self.at("}"):
                self.expect(",")
        self.pos += 1
        return Braces(tuple(items))

    def postfix(self, expr: Expr) -> Expr:
        while self.peek().kind == "op":
            text = self.peek().text
            if text == "(":
                self.pos += 1
                expr = Call(expr, self.arguments(")"))
            elif text == "[":
                self.pos += 1
                index = self.expression(2)
                self.expect("]")
                expr = Index(expr, index)
            elif text in (".", "->"):
                self.pos += 1
                if self.at("template"):
                    self.pos += 1
                name = self.next()
                if name.kind != "id":
                    raise ParseError(Message("expected a member name at line {line}", line=name.line))
                expr = Member(expr, name.text)
            elif text in ("++", "--"):
                self.pos += 1
                expr = Postfix(text, expr)
            else:
                break
        return expr

    def arguments(self, closer: str) -> tuple[Expr, ...]:
        """Comma-separated expressions up to `closer`, which is consumed."""
        args = []
        while not self.at(closer):
            args.append(self.expression(2))
            if not self.at(closer):
                self.expect(",")
        self.pos += 1
        return tuple(args)


def number(text: str) -> Num:
    """A C++ numeric literal: `100` is an int, `0.2f`, `1.`, `.5`, `1e-3` are floating."""
    body = text.rstrip("fFlLuU")
    if body.lower().startswith("0x"):
        return Num(float(int(body, 16)), True)
    is_float = any(c in body for c in ".eE") or "f" in text.lower()[len(body) :]
    return Num(float(body), not is_float)
