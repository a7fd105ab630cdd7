"""Follows the widget's code as Qt would run it: statements, and calls into the project's own
methods (virtual ones from the most derived class); expressions are `evaluate`'s, GL and
library calls `calls`'.

Branches, loops and switches whose condition is known are taken; the others are followed both
ways and joined (see `state`). A budget of steps and a limit on call depth keep a hostile
program from running the reader for long.
"""

from __future__ import annotations

from grader.i18n import N_, Message
from grader.submission.cpp.evaluate import Evaluator, TooComplex
from grader.submission.cpp.state import Flow, State, join, join_values, place
from grader.submission.cpp.syntax import (
    Block,
    Case,
    Decl,
    Expr,
    ExprStmt,
    If,
    Jump,
    Loop,
    Return,
    Stmt,
    Switch,
    Unparsed,
    Where,
)
from grader.submission.cpp.units import Function
from grader.submission.cpp.values import Num, Unknown, Value, converted, truth

MAX_DEPTH = 32
MAX_ITERATIONS = 4096


class Machine(Evaluator):
    # -- statements --------------------------------------------------------------------------

    def run(self, stmt: Stmt, state: State, flow: Flow) -> State | None:
        """`state` after `stmt`, or None when every path left it early (return, break)."""
        self.tick()
        if isinstance(stmt, Block):
            return self.block(stmt.body, state, flow)
        if isinstance(stmt, ExprStmt):
            for expr in stmt.exprs:
                self.eval(expr, state, stmt.where)
            return state
        if isinstance(stmt, Decl):
            self.declare(stmt, state, state.scopes[-1] if state.scopes else state.globals)
            return state
        if isinstance(stmt, If):
            return self._if(stmt, state, flow)
        if isinstance(stmt, Loop):
            return self._loop(stmt, state, flow)
        if isinstance(stmt, Switch):
            return self._switch(stmt, state, flow)
        if isinstance(stmt, Jump):
            exits = flow.breaks if stmt.kind == "break" else flow.continues
            if exits is None:
                return state
            exits.append(state)
            return None
        if isinstance(stmt, Return):
            value = (
                Unknown(N_("returns nothing"))
                if stmt.value is None
                else self.eval(stmt.value, state, stmt.where)
            )
            flow.returns.append((state, value))
            return None
        if isinstance(stmt, Unparsed):
            self._unparsed(stmt, state)
        return state  # a Case label is only a place to enter a switch

    def block(self, body: tuple[Stmt, ...], state: State, flow: Flow) -> State | None:
        state.scopes.append({})
        for stmt in body:
            after = self.run(stmt, state, flow)
            if after is None:
                return None
            state = after
        state.scopes.pop()
        return state

    def _unparsed(self, stmt: Unparsed, state: State) -> None:
        why = Message("{where} cannot be read ({why})", where=place(stmt.where), why=stmt.why)
        for name in stmt.names:
            for scope in (*state.scopes, state.members, state.globals):
                if name in scope:
                    scope[name] = Unknown(why)

    def _if(self, stmt: If, state: State, flow: Flow) -> State | None:
        test = self.eval(stmt.test, state, stmt.where)
        holds = truth(test)
        if holds is not None:
            chosen = stmt.then if holds else stmt.other
            return state if chosen is None else self.run(chosen, state, flow)
        paths = [self.run(stmt.then, state.copy(), flow)]
        paths.append(state if stmt.other is None else self.run(stmt.other, state.copy(), flow))
        alive = [p for p in paths if p is not None]
        return join(alive, self.undecided(test, stmt.where)) if alive else None

    def _loop(self, stmt: Loop, state: State, flow: Flow) -> State | None:
        depth = len(state.scopes)
        state.scopes.append({})
        if stmt.init is not None:
            state = self.run(stmt.init, state, flow) or state
        inner = Flow(flow.returns, [], [])
        exits: list[State] = []
        for count in range(MAX_ITERATIONS + 1):
            test = (
                None
                if stmt.test is None or (count == 0 and not stmt.test_first)
                else self.eval(stmt.test, state, stmt.where)
            )
            holds = True if test is None else truth(test)
            if stmt.ranged or holds is None or count == MAX_ITERATIONS:
                why = Message(
                    "it changes in a loop at {where} whose count cannot be told", where=place(stmt.where)
                )
                once = self._iteration(stmt, state.copy(), inner, depth + 1)
                exits.append(join([state, *([once] if once else []), *inner.breaks], why))  # type: ignore[misc]
                inner.breaks = []
                break
            if not holds:
                exits.append(state)
                break
            after = self._iteration(stmt, state, inner, depth + 1)
            if after is None:
                break
            state = after
        for s in (*exits, *(inner.breaks or [])):
            s.truncate(depth)
        alive = [*exits, *(inner.breaks or [])]
        return (
            join(alive, Message("it depends on how the loop at {where} ends", where=place(stmt.where)))
            if alive
            else None
        )

    def _iteration(self, stmt: Loop, state: State, inner: Flow, depth: int) -> State | None:
        after = self.run(stmt.body, state, inner)
        paths = [p.truncate(depth) for p in (*([after] if after else []), *(inner.continues or []))]
        inner.continues = []
        if not paths:
            return None
        state = join(
            paths, Message("it depends on a path through the loop at {where}", where=place(stmt.where))
        )
        for expr in stmt.step:
            self.eval(expr, state, stmt.where)
        return state

    def _switch(self, stmt: Switch, state: State, flow: Flow) -> State | None:
        value = self.eval(stmt.value, state, stmt.where)
        labels = [(i, s.value) for i, s in enumerate(stmt.body) if isinstance(s, Case)]
        default = next((i for i, v in labels if v is None), None)
        known = {i: self.eval(v, state, stmt.where) for i, v in labels if v is not None}
        if isinstance(value, Num) and all(isinstance(v, Num) for v in known.values()):
            entry = next((i for i, v in known.items() if v.x == value.x), default)  # type: ignore[union-attr]
            entries: list[int | None] = [entry]
        else:
            entries = [*known, default]  # each way in, or past it all when no label matches
        paths = []
        for entry in entries:
            start = state if len(entries) == 1 else state.copy()
            paths.extend(self._enter(stmt, start, entry, flow))
        return join(paths, self.undecided(value, stmt.where)) if paths else None

    def _enter(self, stmt: Switch, state: State, entry: int | None, flow: Flow) -> list[State]:
        """The states leaving a switch entered at `entry` (None: no label matches)."""
        if entry is None:
            return [state]
        depth = len(state.scopes)
        inner = Flow(flow.returns, [], flow.continues)
        end = self.block(stmt.body[entry:], state, inner)
        return [s.truncate(depth) for s in (*([end] if end else []), *(inner.breaks or []))]

    # -- calls into the project --------------------------------------------------------------

    def invoke(
        self,
        functions: list[Function],
        args: list[Value],
        exprs: tuple[Expr, ...],
        state: State,
        where: Where,
    ) -> Value:
        """Calls one of the project's functions; two definitions (a program that does not
        build) are both followed and joined, so that only what they agree on is known."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise TooComplex(
                Message("calls nest more than {most} deep at {where}", most=MAX_DEPTH, where=place(where))
            )
        saved_scopes, saved_types = state.scopes, self.local_types
        ends: list[State] = []
        results: list[Value] = []
        for function in functions:
            start = state.copy() if len(functions) > 1 else state
            start.scopes = [self.bind(function, args)]
            self.local_types = {p.name: p.type for p in function.params if p.name}
            flow = Flow([])
            end = self.block(function.body.body, start, flow)
            finished = [(end, Unknown(Message("{name} returns nothing", name=function.name)))] if end else []
            self.local_types = saved_types
            for path, value in finished + flow.returns:
                self._back_in_caller(function, exprs, path, saved_scopes, where)
                ends.append(path)
                results.append(value)
        self.depth -= 1
        if len(functions) > 1:
            why = Message(
                "{name} is defined twice ({first} and {second})",
                name=functions[0].name,
                first=place(functions[0].where),
                second=place(functions[1].where),
            )
        else:
            why = Message("it depends on the path taken through {name}", name=functions[0].name)
        if ends:
            state.become(join(ends, why))
        else:
            state.scopes = saved_scopes
        return join_values(results, why) if results else Unknown(why)

    def bind(self, function: Function, args: list[Value]) -> dict[str, Value]:
        """The parameters' values in a call of `function`."""
        params: dict[str, Value] = {}
        for i, p in enumerate(function.params):
            if p.name is not None:
                value = (
                    args[i]
                    if i < len(args)
                    else Unknown(Message("{name} takes its default value", name=p.name))
                )
                params[p.name] = converted(value, p.type)
        return params

    def _back_in_caller(
        self,
        function: Function,
        exprs: tuple[Expr, ...],
        path: State,
        caller: list[dict[str, Value]],
        where: Where,
    ) -> None:
        """`path` back in the caller's scopes, where reference parameters (`glm::vec3 &pos`)
        change the variables passed."""
        refs = [(p.name, e) for p, e in zip(function.params, exprs, strict=False) if p.ref and p.name]
        values = [
            path.scopes[0].get(name, Unknown(Message("{name} is never set", name=name))) for name, _ in refs
        ]
        path.scopes = [dict(s) for s in caller]
        for (_, expr), value in zip(refs, values, strict=True):
            self.assign(expr, value, path, where)
