"""What a shader expands to when compiled, estimated before the driver sees it: compile bombs are
short shaders the driver takes minutes and gigabytes to compile because it expands them first.
Measured on llvmpipe (shader cache off, GALLIVM_PERF=nopt, RLIMIT_AS 4 GB as in a worker), where
the lab's shaders compile in ~15 ms:

- functions that call the one before twice, inlined by the compiler: 2^12 copies compile in
  0.2 s, 2^13 in 0.9 s, 2^14 in 5 s, 2^15 in 30 s; 20 levels (under 1 KB) reach 4 GB in ~9 s and
  crash the worker (SIGSEGV: the driver does not check its allocations);
- a #define chain that doubles: 2^16 copies 1 s, 2^18 6 s and 0.8 GB, 2^20 23 s and 2.9 GB,
  2^21 crash at 4 GB; function-like macros that nest (A(x) = B(B(x))) do so within 10 s;
- array constructors, whose cost grows with the square of all the values listed: 2,000 in
  0.4 s, 5,000 in 4.6 s, 10 arrays of 1,000 in 8 s, 20,000 in minutes (with little memory);
- one expression 20,000 operations deep ('x+x+...', 40 KB) overflows the compiler's stack.

`estimate` expands the macros as cpp does (arguments first, rescanning, ##, #undef) within a
budget, each macro's size also estimated from those it uses (so that 2^(2^n) is named without
expanding it); then sizes the functions once main's calls are inlined (own size + calls x the
callee's), counts the values listed in array constructors and finds the deepest expression. The
bounds are far beyond any real shader (the corpus, the references and the known mistakes: at
least 100 times theirs). ~0.3 ms for a real shader, under 0.5 s for any source. The compile
stage (compile.py) refuses a source past them and bounds the driver's compile for what this
misses.
"""

from __future__ import annotations

import re
from collections import Counter, deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

EXPANSION_LIMIT = 60_000
"""Terms (names, numbers, symbols) the expansion of macros or of function calls may add to a
shader. The lab's shaders add under 200 and are under 600 in all (100 x 600 = 60,000); 2^12
nested calls add 39,000 and compile in 0.2 s, 2^13 add 78,000 (0.9 s), 2^14 156,000 (5 s). A
source of max_source_bytes that expands nothing (100,000 terms) compiles in ~0.6 s, so the
source itself is not bounded."""
ARRAY_VALUES_LIMIT = 2_000
"""Values listed in all the array constructors of a shader: the compiler's time grows with the
square of their number (2,000: 0.4 s, 4 arrays of 1,000: 1 s, 5,000: 4.6 s, 10 of 1,000: 8 s).
The lab's shaders list none."""
NESTING_LIMIT = 2_000
"""Operations chained in one expression ('x+x+...+x'): the compiler's recursion overflows the
stack past ~15,000 and the worker crashes. The lab's shaders chain under 20."""
REAL_TERMS = 600
"""What the lab's real shaders expand to at most (the corpus, references and mistakes: 524)."""


# ---------------------------------------------------------------------------------------------
# Terms, macros, functions, arrays, nesting

_TOKEN = re.compile(
    r"[A-Za-z_]\w*|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\w*|##|&&|\|\||\^\^|<<=?|>>=?|[-+*/%&|^=!<>]=|\+\+|--|\S"
)
_DEFINE = re.compile(r"#\s*define\s+([A-Za-z_]\w*)(\([^)]*\))?(.*)", re.DOTALL)
_COMMENT = re.compile(r"//[^\n]*|/\*.*?(?:\*/|\Z)", re.DOTALL)
_BINARY = frozenset(
    "+ - * / % < > & | ^ = ? && || ^^ << >> == != <= >= += -= *= /= %= &= |= ^= <<= >>=".split()
)
SIZE_CAP = 10**15
"""Sizes stop growing here: a chain of function-like macros may reach 2^(2^n)."""


@dataclass(frozen=True)
class _Macro:
    name: str
    params: tuple[str, ...] | None  # None for an object-like macro
    body: tuple[str, ...]
    line: int


@dataclass(frozen=True)
class Growth:
    """The biggest expansion of one kind, and how it gets there."""

    what: str
    """'macros', 'functions', 'arrays' or 'nesting'."""
    size: int
    """Terms of the whole shader once expanded (values listed for arrays, the deepest chain of
    operations for nesting)."""
    name: str
    """The macro or function that expands most (the array's type for arrays)."""
    line: int
    """Where it starts multiplying: the first macro or function that uses another several times."""
    chain: tuple[tuple[str, str, int], ...] = ()
    """(user, used, times) from `name` down: the links that multiply it."""
    count: int = 0
    """How many functions or macros take part (how many arrays for arrays)."""
    more: bool = False
    """`size` is where the expansion was stopped: it expands to more."""


@dataclass(frozen=True)
class Estimate:
    """What a source expands to when compiled."""

    lines: int
    terms: int
    """Terms of the source itself (directives and comments left out)."""
    macro_terms: int
    """Terms once every macro is expanded."""
    inlined_terms: int
    """Terms once, after the macros, every call in main is replaced by the function's body (the
    globals and the other functions counted too); 0 when the macros are past their bound."""
    array_values: int
    """Values listed in array constructors and initializer lists."""
    nesting: int
    """The most operations chained in one expression."""
    growth: tuple[Growth, ...] = field(default=())

    def past_bounds(self) -> Growth | None:
        """The first expansion past its bound, if any."""
        for g in self.growth:
            if g.what in ("macros", "functions") and g.size - self.terms > EXPANSION_LIMIT:
                return g
            if (g.what == "arrays" and g.size > ARRAY_VALUES_LIMIT) or (
                g.what == "nesting" and g.size > NESTING_LIMIT
            ):
                return g
        return None


def _lines(source: str) -> Iterator[tuple[int, str]]:
    """(line number, text) of each logical line, comments blanked and continuations joined."""
    text = _COMMENT.sub(lambda m: "\n" * m.group().count("\n") + " ", source)
    raw = text.split("\n")
    i = 0
    while i < len(raw):
        start, line = i + 1, raw[i]
        while line.endswith("\\") and i + 1 < len(raw):
            i += 1
            line = line[:-1] + " " + raw[i]
        yield start, line
        i += 1


_UNDEF = re.compile(r"#\s*undef\s+([A-Za-z_]\w*)")
# A #define (a _Macro) or an #undef (the name) and the index of the source's term it comes before.
_Directive = tuple[int, _Macro | str]


def _read(source: str) -> tuple[list[tuple[str, int]], list[_Directive], int]:
    """The source's terms (with their line) outside directives, its #define and #undef in order,
    and its line count. Conditionals are not evaluated: every branch counts."""
    tokens: list[tuple[str, int]] = []
    directives: list[_Directive] = []
    count = 0
    for number, line in _lines(source):
        count = number
        stripped = line.lstrip()
        if not stripped.startswith("#"):
            tokens.extend((t, number) for t in _TOKEN.findall(line))
            continue
        define, undef = _DEFINE.match(stripped), _UNDEF.match(stripped)
        if define:
            name, params, body = define.groups()
            names = tuple(p.strip() for p in params[1:-1].split(",") if p.strip()) if params else None
            directives.append((len(tokens), _Macro(name, names, tuple(_TOKEN.findall(body)), number)))
        elif undef:
            directives.append((len(tokens), undef.group(1)))
    return tokens, directives, count


def _post_order(graph: dict[str, Counter[str]], roots: list[str]) -> list[str]:
    """The nodes reachable from `roots`, each after those it uses (a cycle is cut where found),
    without recursion: chains of thousands are fine."""
    order: list[str] = []
    seen: set[str] = set()
    for root in roots:
        if root in seen:
            continue
        seen.add(root)
        stack = [(root, iter(graph.get(root, ())))]
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                order.append(node)
            elif child not in seen:
                seen.add(child)
                stack.append((child, iter(graph.get(child, ()))))
    return order


def _chain(uses: dict[str, Counter[str]], top: str, weight: dict[str, int]) -> list[tuple[str, str, int]]:
    """The links down from `top`, each to the used node that weighs most."""
    chain: list[tuple[str, str, int]] = []
    node, seen = top, {top}
    while uses.get(node):
        used, times = max(uses[node].items(), key=lambda u: u[1] * weight.get(u[0], 1))
        chain.append((node, used, times))
        if used in seen:
            break
        seen.add(used)
        node = used
    return chain


def _arguments(tokens: Any, start: int, pair: tuple[str, str] = ("(", ")")) -> tuple[list[list[str]], int]:
    """The arguments of the call whose '(' (pair[0]) is at `start`, and the index of its ')'."""
    args: list[list[str]] = [[]]
    depth = 0
    opening, closing = pair
    for i in range(start, len(tokens)):
        t = tokens[i]
        if t == opening:
            depth += 1
            if depth == 1:
                continue
        elif t == closing:
            depth -= 1
            if depth == 0:
                return args, i
        elif t == "," and depth == 1:
            args.append([])
            continue
        args[-1].append(t)
    return args, len(tokens) - 1


class _Overflow(Exception):
    """The expansion went past its bound of terms (the sizes: past their budget of work)."""


class _TooSlow(Exception):
    """The expansion took more steps than its budget, without going past its bound of terms:
    nested macro calls that cost cpp much work and output little. Not told."""


# A function-like macro's size as a linear form of its arguments' sizes: (base, per parameter).
_Form = tuple[int, tuple[int, ...]]


class _Macros:
    """The macros' expanded sizes, each from the sizes of those it uses (never expanding one)."""

    def __init__(self, macros: dict[str, _Macro], work: int = 1_000_000) -> None:
        self.macros = macros
        self.forms: dict[str, _Form] = {}
        self.work = work  # terms read, past which sizes are left unknown (a macro: one term)
        self.uses = {n: Counter(t for t in m.body if t in macros and t != n) for n, m in macros.items()}
        try:
            for name in _post_order(self.uses, list(macros)):
                m = macros[name]
                self.forms[name] = self.form(m.body, m.params or (), {name})
        except _Overflow:
            pass

    def form(self, tokens: Any, params: tuple[str, ...], active: set[str]) -> _Form:
        """The expanded size of `tokens` as a linear form of `params`' sizes. A macro being
        expanded is not expanded again (as in cpp), nor one whose size is not known yet (a cycle).
        Raises _Overflow past the work budget."""
        base, coeffs = 0, [0] * len(params)
        i = 0
        self.work -= len(tokens)
        if self.work < 0:
            raise _Overflow
        while i < len(tokens):
            t = tokens[i]
            macro = self.macros.get(t)
            if t in params:
                coeffs[params.index(t)] += 1
            elif macro is None or t in active or t not in self.forms:
                base += 1
            elif macro.params is None:
                base += self.forms[t][0]
            elif tokens[i + 1 : i + 2] == ["("] or tokens[i + 1 : i + 2] == ("(",):
                args, end = _arguments(tokens, i + 1)
                self.work -= end - i
                i = end
                used_base, used = self.forms[t]
                base += used_base
                for times, arg in zip(used, args, strict=False):
                    arg_base, arg_coeffs = self.form(arg, params, active)
                    base += times * arg_base
                    coeffs = [c + times * a for c, a in zip(coeffs, arg_coeffs, strict=True)]
            else:
                base += 1
            i += 1
        return min(base, SIZE_CAP), tuple(min(c, SIZE_CAP) for c in coeffs)

    def unit_size(self, name: str) -> int:
        """A macro's expanded size with arguments of one term each."""
        base, coeffs = self.forms.get(name, (1, ()))
        return min(base + sum(coeffs), SIZE_CAP)


def _macro_growth(macros: _Macros, total: int, more: bool) -> Growth | None:
    if not macros.macros:
        return None
    sizes = {n: macros.unit_size(n) for n in macros.macros}
    top = max(macros.macros, key=lambda n: (sizes[n], macros.macros[n].line))
    chain = _chain(macros.uses, top, sizes)
    at = next((a for a, _, t in chain if t > 1), top)
    count = len(_post_order(macros.uses, [top]))
    return Growth("macros", total, top, macros.macros[at].line, tuple(chain), count, more)


# A term of the expansion: its text, the macros it came out of (not expanded again in it, as in
# cpp's "hide sets"), and the source line it comes from.
_Term = tuple[str, frozenset[str], int]


class _Expander:
    """The source's terms with every macro expanded as cpp does it (arguments expanded first, the
    result rescanned with the text that follows it, ## pasting), within a budget of steps and
    of terms. `macros` is the table at the point reached: directives change it between runs."""

    def __init__(self, steps: int, terms: int) -> None:
        self.macros: dict[str, _Macro] = {}
        self.steps, self.terms = steps, terms
        self._hidden: dict[tuple[frozenset[str], frozenset[str]], frozenset[str]] = {}

    def _hide(self, hidden: frozenset[str], more: frozenset[str]) -> frozenset[str]:
        key = (hidden, more)
        found = self._hidden.get(key)
        if found is None:
            found = self._hidden[key] = hidden | more
        return found

    def run(self, terms: list[_Term]) -> list[_Term]:
        """`terms` expanded; raises _Overflow past the budget."""
        out: list[_Term] = []
        queue = deque(terms)
        while queue:
            self.steps -= 1
            if self.steps < 0:
                raise _TooSlow
            if len(out) > self.terms:
                raise _Overflow
            text, hidden, line = term = queue.popleft()
            macro = self.macros.get(text)
            if (
                macro is None
                or text in hidden
                or (macro.params is not None and (not queue or queue[0][0] != "("))
            ):
                out.append(term)
                continue
            given = self._take_arguments(queue) if macro.params is not None else []
            hide = self._hide(hidden, frozenset((text,)))
            queue.extendleft(reversed(self._substitute(macro, given, hide, line)))
        return out

    def _take_arguments(self, queue: deque[_Term]) -> list[list[_Term]]:
        """Takes a call's arguments off the front of `queue`, from its '(' to its ')'."""
        args: list[list[_Term]] = [[]]
        depth = 0
        while queue:
            self.steps -= 1
            if self.steps < 0:
                raise _TooSlow
            term = queue.popleft()
            if term[0] == "(":
                depth += 1
                if depth == 1:
                    continue
            elif term[0] == ")":
                depth -= 1
                if depth == 0:
                    break
            elif term[0] == "," and depth == 1:
                args.append([])
                continue
            args[-1].append(term)
        return args

    def _substitute(
        self, macro: _Macro, given: list[list[_Term]], hide: frozenset[str], line: int
    ) -> list[_Term]:
        """The macro's body with its arguments in: expanded, or as given next to ##."""
        params = macro.params or ()
        body: list[_Term] = []
        expanded: dict[int, list[_Term]] = {}
        paste = False
        for i, t in enumerate(macro.body):
            if t == "##":
                paste = bool(body)
                continue
            raw = paste or macro.body[i + 1 : i + 2] == ("##",)
            if t in params:
                k = params.index(t)
                arg = given[k] if k < len(given) else []
                if not raw:
                    arg = expanded[k] if k in expanded else expanded.setdefault(k, self.run(arg))
                part = [(a, self._hide(h, hide), line) for a, h, _ in arg]
            else:
                part = [(t, hide, line)]
            if paste and part:
                part[0] = (body.pop()[0] + part[0][0], hide, line)
            body.extend(part)
            paste = False
        return body


@dataclass
class _Function:
    name: str
    line: int
    own: int
    calls: Counter[str] = field(default_factory=Counter)


def _bodies(names: list[str]) -> list[tuple[int, int, int]]:
    """(name index, first, last token index) of each function body: a '{' after ')' at the top."""
    found: list[tuple[int, int, int]] = []
    depth, i = 0, 0
    while i < len(names):
        if names[i] == "{" and depth == 0 and i > 0 and names[i - 1] == ")":
            start, opened = i - 1, 0
            while start >= 0:  # back to the parameter list's "("
                opened += {")": 1, "(": -1}.get(names[start], 0)
                if opened == 0:
                    break
                start -= 1
            end, level = i, 0
            while end < len(names):
                level += {"{": 1, "}": -1}.get(names[end], 0)
                if level == 0:
                    break
                end += 1
            if start > 0 and names[start - 1][:1].isidentifier():
                found.append((start - 1, i + 1, end))
            i = end + 1
            continue
        depth += {"{": 1, "}": -1}.get(names[i], 0)
        i += 1
    return found


def _functions(tokens: list[tuple[str, int]]) -> dict[str, _Function]:
    """The functions defined in `tokens`, overloads merged (the biggest body, the most calls)."""
    names = [t for t, _ in tokens]
    bodies = _bodies(names)
    defined = {names[at] for at, _, _ in bodies}
    found: dict[str, _Function] = {}
    for at, first, last in bodies:
        calls = Counter(names[k] for k in range(first, last) if names[k] in defined and names[k + 1] == "(")
        function = found.setdefault(names[at], _Function(names[at], tokens[at][1], 0))
        function.own = max(function.own, last - first)
        function.calls = function.calls | calls
    return found


def _inlined(functions: dict[str, _Function], total: int) -> Growth | None:
    """The source's size once main's calls are inlined (the globals and the other functions
    counted too), and how it grows."""
    if not functions:
        return None
    graph = {n: f.calls for n, f in functions.items()}
    roots = ["main"] if "main" in functions else list(functions)
    order = _post_order(graph, roots)
    size: dict[str, int] = {}
    for name in order:
        f = functions[name]
        size[name] = min(f.own + sum(t * size.get(g, functions[g].own) for g, t in f.calls.items()), SIZE_CAP)
    top = max(roots, key=lambda n: size[n])
    chain = _chain(graph, top, size)
    at = next((a for a, _, t in chain if t > 1), top)
    grown = min(total - functions[top].own + size[top], SIZE_CAP)
    count = len([n for n in order if n != "main"])
    return Growth("functions", grown, top, functions[at].line, tuple(chain), count)


def _arrays(tokens: list[tuple[str, int]]) -> Growth:
    """The values listed in array constructors ('float[3](...)') and initializer lists ('= {...}'),
    in one pass."""
    total, count, biggest = 0, 0, (0, 0, "")
    open_: list[list[Any]] = []  # per open group: a list's?, commas, anything in it?, line, type
    previous, kind = "", ""
    for token, line in tokens:
        if token == "[":
            kind = previous
        if token in ("(", "{"):
            listed = (token == "(" and previous == "]") or (token == "{" and previous == "=")
            if open_ and not listed:
                open_[-1][2] = True
            open_.append([listed, 0, False, line, kind if token == "(" else ""])
        elif token in (")", "}") and open_:
            listed, commas, filled, start, what = open_.pop()
            if open_:
                open_[-1][2] = True
            if listed:
                values = commas + 1 if filled else 0
                total, count = total + values, count + 1
                biggest = max(biggest, (values, start, what))
        elif open_:
            if token == ",":
                open_[-1][1] += 1
            else:
                open_[-1][2] = True
        previous = token
    return Growth("arrays", total, biggest[2], biggest[1], (), count)


def _nesting(tokens: list[tuple[str, int]]) -> Growth:
    """The deepest expression: the operations chained at one level of parentheses, plus the
    deepest group within (a sum of 20,000 terms is 20,000 deep, a balanced tree of them 15)."""
    deepest, line = 0, 0
    stack = [[0, 0, 0]]  # per open group: operations, deepest group within, best of its items
    for token, number in tokens:
        level = stack[-1]
        if token in _BINARY:
            level[0] += 1
        elif token in ("(", "["):
            stack.append([0, 0, 0])
        elif token == ",":
            level[2] = max(level[2], level[0] + level[1])
            level[0] = level[1] = 0
        elif token in (")", "]") and len(stack) > 1:
            stack.pop()
            stack[-1][1] = max(stack[-1][1], max(level[2], level[0] + level[1]) + 1)
        elif token in (";", "{", "}"):
            depth = max(max(g[2], g[0] + g[1]) for g in stack)
            if depth > deepest:
                deepest, line = depth, number
            stack = [[0, 0, 0]]
    return Growth("nesting", deepest, "", line)


def estimate(source: str) -> Estimate | None:
    """What `source` expands to when compiled; None when its macros are nested too deeply to
    tell (the driver then decides, within COMPILE_LIMIT_S)."""
    try:
        return _estimate(source)
    except (RecursionError, _TooSlow):
        return None


_NONE: frozenset[str] = frozenset()


def _expand_macros(
    tokens: list[tuple[str, int]], directives: list[_Directive], macros: _Macros
) -> tuple[list[tuple[str, int]] | None, int]:
    """The source's terms with its macros expanded, and how many; past the bound, None and the
    sizes' estimate of their number, or where the expansion was stopped if that is more."""
    cap = len(tokens) + EXPANSION_LIMIT
    try:
        estimated = macros.form([t for t, _ in tokens], (), set())[0]
    except _Overflow:  # too much to size: the expansion tells
        estimated = 0
    once = len(macros.macros) == len(directives)  # each defined once, none undefined
    if estimated <= cap or not once:
        expander = _Expander(steps=20 * cap, terms=cap)
        out: list[_Term] = []
        start = 0
        try:
            for at, directive in [*directives, (len(tokens), "")]:
                out.extend(expander.run([(t, _NONE, line) for t, line in tokens[start:at]]))
                expander.terms = cap - len(out)
                start = at
                if isinstance(directive, _Macro):
                    expander.macros[directive.name] = directive
                else:
                    expander.macros.pop(directive, None)
            return [(t, line) for t, _, line in out], len(out)
        except _Overflow:
            pass
    return None, max(estimated, cap + 1)


def _estimate(source: str) -> Estimate:
    tokens, directives, lines = _read(source)
    macros = _Macros({d.name: d for _, d in directives if isinstance(d, _Macro)})
    if directives:
        expanded, macro_terms = _expand_macros(tokens, directives, macros)
    else:
        expanded, macro_terms = tokens, len(tokens)
    more = expanded is None and macro_terms == len(tokens) + EXPANSION_LIMIT + 1
    grown = _macro_growth(macros, macro_terms, more)
    if expanded is None:
        return Estimate(lines, len(tokens), macro_terms, 0, 0, 0, (grown,) if grown else ())
    inlined = _inlined(_functions(expanded), len(expanded))
    arrays, nesting = _arrays(expanded), _nesting(expanded)
    growth = tuple(g for g in (grown, inlined, arrays, nesting) if g is not None)
    terms = inlined.size if inlined else len(expanded)
    return Estimate(lines, len(tokens), macro_terms, terms, arrays.size, nesting.size, growth)
