"""A Qt project's widget code as one program: every file read, lexed and parsed, their classes,
methods, helpers and globals put together, and the widget class the form shows (MyGLWidget)
chosen, with its chain of base classes (BL3GLWidget) when the project has one."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from grader.errors import said
from grader.i18n import Message
from grader.submission.cpp.lexer import Token, Unreadable, decode, expand, lex
from grader.submission.cpp.syntax import Decl
from grader.submission.cpp.units import ClassInfo, Function, parse_unit

# Methods Qt calls on the widget: the class that defines them (or inherits them) is the widget.
LIFECYCLE = ("initializeGL", "paintGL", "keyPressEvent")
_MAX_CHAIN = 8


@dataclass
class Program:
    classes: dict[str, ClassInfo] = field(default_factory=dict)
    methods: dict[tuple[str, str], list[Function]] = field(default_factory=dict)
    functions: dict[str, list[Function]] = field(default_factory=dict)
    globals: list[Decl] = field(default_factory=list)
    ambiguous_macros: dict[str, str] = field(default_factory=dict)
    """Macros #defined twice with different bodies: name -> the reason a use is unknown."""
    problems: list[str] = field(default_factory=list)
    """Files that could not be read, in words."""
    files: tuple[str, ...] = ()

    def chain(self, cls: str) -> list[str]:
        """`cls` and its bases among the project's classes, most derived first."""
        out: list[str] = []
        todo = [cls]
        while todo and len(out) < _MAX_CHAIN:
            name = todo.pop(0)
            if name in out:
                continue
            out.append(name)
            info = self.classes.get(name)
            todo.extend(b for b in (info.bases if info else ()) if b in self.classes or self._owns(b))
        return out

    def _owns(self, cls: str) -> bool:
        return any(owner == cls for owner, _ in self.methods)

    def external_bases(self, cls: str) -> list[str]:
        """Bases of the chain that the project does not define (Qt's, or a missing BL3GLWidget)."""
        chain = self.chain(cls)
        return [
            b for c in chain for b in (self.classes[c].bases if c in self.classes else ()) if b not in chain
        ]

    def defines(self, cls: str, name: str) -> bool:
        return any((c, name) in self.methods for c in self.chain(cls))

    def widget(self) -> str | None:
        """The class Qt runs: one that defines (or inherits) initializeGL, paintGL or
        keyPressEvent and that no other such class derives from; MyGLWidget among several."""
        owners = dict.fromkeys([*self.classes, *(owner for owner, _ in self.methods)])
        alive = [c for c in owners if any(self.defines(c, m) for m in LIFECYCLE)]
        leaves = [c for c in alive if not any(c in self.chain(o)[1:] for o in alive)]
        if len(leaves) == 1:
            return leaves[0]
        named = [c for c in leaves if c.lower() == "myglwidget"]
        return named[0] if named else None

    def member_types(self, cls: str) -> dict[str, str]:
        types: dict[str, str] = {}
        for c in reversed(self.chain(cls)):
            for decl in self.classes[c].fields if c in self.classes else ():
                types.update((d.name, decl.type + ("[]" if d.array else "")) for d in decl.names)
        return types


def read_program(sources: Mapping[str, bytes], max_bytes: int) -> Program:
    """The program of a project's C++ files (path in the submission -> bytes). A header's macros
    are known to every source (they include it); a source's own, to itself alone."""
    program = Program(files=tuple(sources))
    headers = [p for p in sorted(sources) if p.lower().endswith((".h", ".hpp", ".hh"))]
    shared: dict[str, tuple[list[Token], str]] = {}
    lexed: list[tuple[list[Token], dict[str, tuple[list[Token], str]]]] = []
    for path in [*headers, *(p for p in sorted(sources) if p not in headers)]:
        try:
            result = lex(decode(sources[path], path, max_bytes), path, shared)
        except Unreadable as exc:
            program.problems.append(said(exc))
            continue
        defines = shared if path in headers else dict(shared)
        for name, (body, line) in result.defines.items():
            _define(program, defines, name, body, f"{path}:{line}")
        lexed.append((result.tokens, defines))
    for tokens, defines in lexed:
        usable = {n: (b, 0) for n, (b, _) in defines.items() if n not in program.ambiguous_macros}
        try:
            unit = parse_unit(expand(tokens, usable))
        except Unreadable as exc:
            program.problems.append(said(exc))
            continue
        _add(program, unit.classes, unit.functions, unit.globals)
    return program


def _define(
    program: Program, defines: dict[str, tuple[list[Token], str]], name: str, body: list[Token], where: str
) -> None:
    """Adds a macro; one defined again with another body depends on where it is used: unknown."""
    earlier = defines.get(name)
    if earlier is not None and [t.text for t in earlier[0]] != [t.text for t in body]:
        program.ambiguous_macros[name] = Message(
            "{name} is #defined twice, differently ({first} and {second})",
            name=name,
            first=earlier[1],
            second=where,
        )
    defines.setdefault(name, (body, where))


def _add(program: Program, classes: list[ClassInfo], functions: list[Function], globals_: list[Decl]) -> None:
    for info in classes:
        program.classes.setdefault(info.name, info)
        for method in info.methods:
            program.methods.setdefault((info.name, method.name), []).append(method)
    for function in functions:
        if function.cls is None:
            program.functions.setdefault(function.name, []).append(function)
        else:
            program.methods.setdefault((function.cls, function.name), []).append(function)
    program.globals.extend(globals_)
