"""Statements of a function body: declarations, expressions, `if`, loops, `switch` and jumps.
Each is parsed within the brackets that enclose it, so that a statement that cannot be parsed
is skipped to its `;` (or its block) and kept as `Unparsed` without disturbing the next."""

from __future__ import annotations

from grader.errors import said
from grader.i18n import Message
from grader.submission.cpp.syntax import (
    BUILTIN_TYPES,
    KEYWORDS,
    SPECIFIERS,
    Block,
    Case,
    Decl,
    Declarator,
    Expr,
    ExprStmt,
    If,
    Jump,
    Loop,
    ParseError,
    Parser,
    Return,
    Stmt,
    Switch,
    Unparsed,
)

_MAX_NAMES = 64
_POINTERS = ("*", "&", "&&", "const")


class Statements(Parser):
    def block(self) -> Block:
        """The `{ ... }` here."""
        start = self.pos
        end = self.partner[self.pos] if self.at("{") else -1
        if end < 0:
            raise ParseError(Message("expected a block at line {line}", line=self.peek().line))
        self.pos += 1
        body = []
        while self.pos < end:
            body.append(self.statement(end))
        self.pos = end + 1
        return Block(tuple(body), self.where(start))

    def statement(self, end: int) -> Stmt:
        """One statement, or `Unparsed` up to its end (never past `end`, the enclosing `}`)."""
        start, depth = self.pos, self.depth
        try:
            stmt = self._statement()
            if self.pos > end:
                raise ParseError(
                    Message("a statement runs past its block at line {line}", line=self.tokens[start].line)
                )
            return stmt
        except ParseError as exc:
            self.depth = depth
            return self._recover(start, end, said(exc))

    def _recover(self, start: int, end: int, why: str) -> Unparsed:
        self.pos = start
        while self.pos < end:
            text = self.tokens[self.pos].text
            if text == ";":
                self.pos += 1
                break
            if text in ("(", "[", "{"):
                close = self.partner[self.pos]
                self.pos = end if close < 0 or close >= end else close + 1
                if text == "{" and self.pos < end and self.tokens[self.pos].text not in (";", ",", ")"):
                    break  # a block ends the statement: `foreach (...) { ... }`
                continue
            self.pos += 1
        names = {t.text for t in self.tokens[start : self.pos] if t.kind == "id" and t.text not in KEYWORDS}
        return Unparsed(frozenset(sorted(names)[:_MAX_NAMES]), why, self.where(start))

    def _statement(self) -> Stmt:
        start = self.pos
        token = self.peek()
        if token.kind == "op" and token.text == "{":
            return self.block()
        if token.kind == "op" and token.text == ";":
            self.pos += 1
            return Block((), self.where(start))
        if token.kind == "id":
            if token.text == "emit":  # Qt's signal keyword: what follows is a call
                self.pos += 1
                return self._statement()
            keyword = {
                "if": self._if,
                "for": self._for,
                "while": self._while,
                "do": self._do,
                "switch": self._switch,
                "case": self._case,
                "default": self._case,
                "break": self._jump,
                "continue": self._jump,
                "return": self._return,
                "try": self._try,
            }.get(token.text)
            if keyword is not None:
                return keyword()
            if self.declaration_ahead():
                return self.declaration()
        exprs = self.expressions(";")
        return ExprStmt(exprs, self.where(start))

    def expressions(self, closer: str) -> tuple[Expr, ...]:
        """Comma-separated expressions up to `closer`, which is consumed."""
        exprs = [self.expression(2)]
        while self.at(","):
            self.pos += 1
            exprs.append(self.expression(2))
        self.expect(closer)
        return tuple(exprs)

    def condition(self) -> Expr:
        self.expect("(")
        test = self.expression(2)
        self.expect(")")
        return test

    def _if(self) -> Stmt:
        start = self.pos
        self.pos += 1
        if self.at("constexpr"):
            self.pos += 1
        test = self.condition()
        then = self._statement()
        other = None
        if self.at("else"):
            self.pos += 1
            other = self._statement()
        return If(test, then, other, self.where(start))

    def _for(self) -> Stmt:
        start = self.pos
        self.pos += 1
        if not self.at("("):
            raise ParseError(Message("expected '(' after for at line {line}", line=self.peek().line))
        close = self.partner[self.pos]
        inside = self.tokens[self.pos + 1 : close] if close > 0 else []
        colon = next((t for t in inside if t.text in (":", ";") and t.kind == "op"), None)
        if colon is not None and colon.text == ":":  # for (auto x : things)
            self.skip_group()
            return Loop(None, None, (), self._statement(), self.where(start), ranged=True)
        self.pos += 1
        init: Stmt | None = None
        if self.at(";"):
            self.pos += 1
        elif self.declaration_ahead():
            init = self.declaration()
        else:
            init = ExprStmt(self.expressions(";"), self.where(self.pos))
        test = None if self.at(";") else self.expression(2)
        self.expect(";")
        step = () if self.at(")") else self.expressions(")")
        if not step:
            self.expect(")")
        return Loop(init, test, step, self._statement(), self.where(start))

    def _while(self) -> Stmt:
        start = self.pos
        self.pos += 1
        test = self.condition()
        return Loop(None, test, (), self._statement(), self.where(start))

    def _do(self) -> Stmt:
        start = self.pos
        self.pos += 1
        body = self._statement()
        self.expect("while")
        test = self.condition()
        self.expect(";")
        return Loop(None, test, (), body, self.where(start), test_first=False)

    def _switch(self) -> Stmt:
        start = self.pos
        self.pos += 1
        value = self.condition()
        block = self.block()
        return Switch(value, block.body, self.where(start))

    def _case(self) -> Stmt:
        start = self.pos
        value = None
        if self.next().text == "case":
            value = self.expression(4)
        self.expect(":")
        return Case(value, self.where(start))

    def _jump(self) -> Stmt:
        start = self.pos
        kind = self.next().text
        self.expect(";")
        return Jump(kind, self.where(start))

    def _return(self) -> Stmt:
        start = self.pos
        self.pos += 1
        value = None if self.at(";") else self.expression(2)
        self.expect(";")
        return Return(value, self.where(start))

    def _try(self) -> Stmt:
        self.pos += 1
        body = self.block()
        while self.at("catch"):
            self.pos += 1
            self.skip_group()
            self.block()
        return body

    # -- declarations ------------------------------------------------------------------------

    def type_end(self) -> int | None:
        """Where the type at the cursor ends (specifiers, a qualified name or builtin words,
        template arguments, `*` and `&`), or None when no type starts here."""
        saved = self.pos
        try:
            while self.peek().text in SPECIFIERS:
                self.pos += 1
            token = self.peek()
            if token.kind != "id" or token.text in KEYWORDS:
                return None
            if token.text in BUILTIN_TYPES:
                while self.peek().text in BUILTIN_TYPES or self.peek().text in SPECIFIERS:
                    self.pos += 1
            else:
                self.pos += 1
                while self.at("::") and self.peek(1).kind == "id":
                    self.pos += 2
                if self.at("<"):
                    self._skip_template()
            while self.peek().text in _POINTERS:
                self.pos += 1
            return self.pos
        except ParseError:
            return None
        finally:
            self.pos = saved

    def declaration_ahead(self) -> bool:
        end = self.type_end()
        if end is None or end >= len(self.tokens) - 1:
            return False
        name, after = self.tokens[end], self.tokens[end + 1]
        return (
            name.kind == "id"
            and name.text not in KEYWORDS
            and after.text in ("=", "(", "[", "{", ";", ",", "::")
        )

    def declaration(self) -> Decl:
        """`Type a = ..., b(...), c[12] = {...};`, the `;` consumed."""
        start = self.pos
        end = self.type_end()
        assert end is not None
        type_tokens = self.tokens[self.pos : end]
        ref = any(t.text in ("&", "&&") for t in type_tokens)
        words = [t.text for t in type_tokens if t.text not in SPECIFIERS and t.text not in _POINTERS]
        self.pos = end
        names = [self.declarator(ref)]
        while self.at(","):
            self.pos += 1
            names.append(self.declarator(ref))
        self.expect(";")
        return Decl("".join(words) if "::" in words else " ".join(words), tuple(names), self.where(start))

    def declarator(self, ref: bool) -> Declarator:
        while self.peek().text in _POINTERS:
            ref = ref or self.peek().text in ("&", "&&")
            self.pos += 1
        token = self.next()
        if token.kind != "id":
            raise ParseError(Message("expected a name at line {line}", line=token.line))
        name = token.text
        while self.at("::") and self.peek(1).kind == "id":  # `const float MyGLWidget::STEP = 0.1f;`
            name = self.peek(1).text
            self.pos += 2
        array, size = False, None
        while self.at("["):
            self.pos += 1
            dimension = None if self.at("]") else self.expression(2)
            if not array:
                array, size = True, dimension
            self.expect("]")
        init: Expr | None = None
        args: tuple[Expr, ...] | None = None
        if self.at("="):
            self.pos += 1
            init = self.braces() if self.at("{") else self.expression(2)
        elif self.at("("):
            self.pos += 1
            args = self.arguments(")")
        elif self.at("{"):
            items = self.braces()
            init, args = (items, None) if array else (None, items.items)
        return Declarator(name, array, size, init, args, ref)
