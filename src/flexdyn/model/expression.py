"""A safe expression of time ``t``, with analytic first and second derivatives.

Grammar (recursive descent, no ``eval``, no attribute access, no names but the whitelist)::

    expr    := term   (('+' | '-') term)*
    term    := unary  (('*' | '/') unary)*
    unary   := ('+' | '-') unary | power
    power   := atom ('^' unary)?            # right-associative, binds tighter than unary minus
                                            # on its left: -t^2 = -(t^2)
    atom    := NUMBER | 't' | 'pi' | 'e' | FUNC '(' expr (',' expr)* ')' | '(' expr ')'

Functions: ``sin cos tan exp log sqrt abs`` (one argument) and ``min max`` (two or more).
``**`` is accepted as a synonym of ``^``.

Evaluation propagates second-order jets ``(f, f', f'')`` through every operation (chain rule),
so the derivatives are exact, not finite differences. Limits keep hostile input harmless: at
most `MAX_LENGTH` characters, `MAX_NODES` nodes and `MAX_DEPTH` levels of nesting; any breach,
syntax error or unknown name raises `ModelError` naming the field, the position and the rule.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError

FloatArray = NDArray[np.float64]
Jet = tuple[FloatArray, FloatArray, FloatArray]

MAX_LENGTH = 500
MAX_DEPTH = 40
MAX_NODES = 400

UNARY_FUNCTIONS = ("sin", "cos", "tan", "exp", "log", "sqrt", "abs")
VARIADIC_FUNCTIONS = ("min", "max")
CONSTANTS = {"pi": math.pi, "e": math.e}

_TOKEN = re.compile(
    r"\s*(?:(?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z_0-9]*)"
    r"|(?P<op>\*\*|[-+*/^(),]))"
)


@dataclass(frozen=True, slots=True)
class _Token:
    kind: str  # "number", "name", "op", "end"
    text: str
    position: int


@dataclass(frozen=True, slots=True)
class Node:
    """A node of the parsed expression: ``op`` is ``num``, ``t``, ``neg``, ``+ - * / ^`` or a function."""

    op: str
    args: tuple[Node, ...] = ()
    value: float = 0.0


def tokenize(text: str, field: str = "expression") -> list[_Token]:
    """Split ``text`` into tokens; raise `ModelError` at the first character that fits none."""
    tokens: list[_Token] = []
    pos = 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        match = _TOKEN.match(text, pos)
        if match is None or match.end() == pos:
            start = pos + len(text[pos:]) - len(text[pos:].lstrip())
            raise ModelError(f"{field}: unexpected character {text[start]!r} at position {start} in {text!r}")
        kind = match.lastgroup or "op"
        tokens.append(_Token(kind, match.group(kind), match.start(kind)))
        pos = match.end()
    tokens.append(_Token("end", "", len(text)))
    return tokens


class _Parser:
    def __init__(self, text: str, field: str) -> None:
        self.text = text
        self.field = field
        self.tokens = tokenize(text, field)
        self.index = 0
        self.nodes = 0

    def fail(self, message: str, token: _Token | None = None) -> ModelError:
        tok = token or self.tokens[self.index]
        where = "end of input" if tok.kind == "end" else f"{tok.text!r} at position {tok.position}"
        return ModelError(f"{self.field}: {message} ({where} in {self.text!r})")

    def peek(self) -> _Token:
        return self.tokens[self.index]

    def take(self) -> _Token:
        tok = self.tokens[self.index]
        self.index += 1
        return tok

    def expect(self, op: str) -> None:
        tok = self.peek()
        if tok.kind != "op" or tok.text != op:
            raise self.fail(f"expected {op!r}")
        self.index += 1

    def node(self, op: str, args: tuple[Node, ...] = (), value: float = 0.0) -> Node:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise self.fail(f"expression has more than {MAX_NODES} terms")
        return Node(op, args, value)

    def check_depth(self, depth: int) -> None:
        if depth > MAX_DEPTH:
            raise self.fail(f"expression nests deeper than {MAX_DEPTH} levels")

    def parse(self) -> Node:
        tree = self.expr(0)
        if self.peek().kind != "end":
            raise self.fail("unexpected token")
        return tree

    def expr(self, depth: int) -> Node:
        self.check_depth(depth)
        left = self.term(depth + 1)
        while self.peek().kind == "op" and self.peek().text in "+-":
            op = self.take().text
            left = self.node(op, (left, self.term(depth + 1)))
        return left

    def term(self, depth: int) -> Node:
        self.check_depth(depth)
        left = self.unary(depth + 1)
        while self.peek().kind == "op" and self.peek().text in ("*", "/"):
            op = self.take().text
            left = self.node(op, (left, self.unary(depth + 1)))
        return left

    def unary(self, depth: int) -> Node:
        self.check_depth(depth)
        tok = self.peek()
        if tok.kind == "op" and tok.text in "+-":
            self.take()
            operand = self.unary(depth + 1)
            return operand if tok.text == "+" else self.node("neg", (operand,))
        return self.power(depth + 1)

    def power(self, depth: int) -> Node:
        self.check_depth(depth)
        base = self.atom(depth + 1)
        tok = self.peek()
        if tok.kind == "op" and tok.text in ("^", "**"):
            self.take()
            return self.node("^", (base, self.unary(depth + 1)))
        return base

    def atom(self, depth: int) -> Node:
        self.check_depth(depth)
        tok = self.take()
        if tok.kind == "number":
            value = float(tok.text)
            if not math.isfinite(value):
                raise self.fail("number is not finite", tok)
            return self.node("num", value=value)
        if tok.kind == "name":
            name = tok.text
            if name == "t":
                return self.node("t")
            if name in CONSTANTS:
                return self.node("num", value=CONSTANTS[name])
            if name in UNARY_FUNCTIONS or name in VARIADIC_FUNCTIONS:
                self.expect("(")
                args = [self.expr(depth + 1)]
                while self.peek().kind == "op" and self.peek().text == ",":
                    self.take()
                    args.append(self.expr(depth + 1))
                self.expect(")")
                if name in UNARY_FUNCTIONS and len(args) != 1:
                    raise self.fail(f"function {name} takes one argument, got {len(args)}", tok)
                if name in VARIADIC_FUNCTIONS and len(args) < 2:
                    raise self.fail(f"function {name} takes two or more arguments, got {len(args)}", tok)
                return self.node(name, tuple(args))
            allowed = ", ".join(("t", *CONSTANTS, *UNARY_FUNCTIONS, *VARIADIC_FUNCTIONS))
            raise self.fail(f"unknown name {name!r}; allowed: {allowed}", tok)
        if tok.kind == "op" and tok.text == "(":
            inner = self.expr(depth + 1)
            self.expect(")")
            return inner
        raise self.fail("expected a number, t, a constant, a function or '('", tok)


def parse(text: str, field: str = "expression") -> Node:
    """Parse ``text`` into a tree of `Node`; raise `ModelError` on any problem."""
    if not isinstance(text, str):
        raise ModelError(f"{field}: expected a string expression of t, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ModelError(f"{field}: expression is {len(text)} characters long; at most {MAX_LENGTH} allowed")
    if text.strip() == "":
        raise ModelError(f"{field}: expression is empty")
    return _Parser(text, field).parse()


def _const(value: float, like: FloatArray) -> Jet:
    return np.full_like(like, value), np.zeros_like(like), np.zeros_like(like)


def _chain(u: Jet, f: FloatArray, df: FloatArray, ddf: FloatArray) -> Jet:
    """Jet of f(u) given f, f', f'' evaluated at u's value."""
    return f, df * u[1], ddf * u[1] ** 2 + df * u[2]


def _evaluate(node: Node, t: FloatArray) -> Jet:
    op = node.op
    if op == "num":
        return _const(node.value, t)
    if op == "t":
        return t.copy(), np.ones_like(t), np.zeros_like(t)
    args = [_evaluate(a, t) for a in node.args]
    if op == "neg":
        u = args[0]
        return -u[0], -u[1], -u[2]
    if op in ("+", "-"):
        u, v = args
        s = 1.0 if op == "+" else -1.0
        return u[0] + s * v[0], u[1] + s * v[1], u[2] + s * v[2]
    if op == "*":
        u, v = args
        return u[0] * v[0], u[1] * v[0] + u[0] * v[1], u[2] * v[0] + 2 * u[1] * v[1] + u[0] * v[2]
    if op == "/":
        u, v = args
        r = 1.0 / v[0]
        rec = (r, -v[1] * r**2, -v[2] * r**2 + 2 * v[1] ** 2 * r**3)
        return u[0] * rec[0], u[1] * rec[0] + u[0] * rec[1], u[2] * rec[0] + 2 * u[1] * rec[1] + u[0] * rec[2]
    if op == "^":
        u, v = args
        if not np.any(v[1]) and not np.any(v[2]):
            c = v[0]
            f = u[0] ** c
            df = c * u[0] ** (c - 1)
            ddf = c * (c - 1) * u[0] ** (c - 2)
            # u^0 has no derivative even where u = 0 (0 * inf would give nan)
            df = np.where(c == 0, 0.0, df)
            ddf = np.where((c == 0) | (c == 1), 0.0, ddf)
            return _chain(u, f, df, ddf)
        # general power: exp(v log u), defined for u > 0
        lu = _chain(u, np.log(u[0]), 1 / u[0], -1 / u[0] ** 2)
        prod = (v[0] * lu[0], v[1] * lu[0] + v[0] * lu[1], v[2] * lu[0] + 2 * v[1] * lu[1] + v[0] * lu[2])
        ex = np.exp(prod[0])
        return _chain(prod, ex, ex, ex)
    if op == "sin":
        u = args[0]
        return _chain(u, np.sin(u[0]), np.cos(u[0]), -np.sin(u[0]))
    if op == "cos":
        u = args[0]
        return _chain(u, np.cos(u[0]), -np.sin(u[0]), -np.cos(u[0]))
    if op == "tan":
        u = args[0]
        tn = np.tan(u[0])
        sec2 = 1 + tn**2
        return _chain(u, tn, sec2, 2 * tn * sec2)
    if op == "exp":
        u = args[0]
        ex = np.exp(u[0])
        return _chain(u, ex, ex, ex)
    if op == "log":
        u = args[0]
        return _chain(u, np.log(u[0]), 1 / u[0], -1 / u[0] ** 2)
    if op == "sqrt":
        u = args[0]
        root = np.sqrt(u[0])
        return _chain(u, root, 0.5 / root, -0.25 / root**3)
    if op == "abs":
        u = args[0]
        sign = np.sign(u[0])
        return np.abs(u[0]), sign * u[1], sign * u[2]
    if op in ("min", "max"):
        best = args[0]
        for other in args[1:]:
            pick = other[0] < best[0] if op == "min" else other[0] > best[0]
            best = (np.where(pick, other[0], best[0]), np.where(pick, other[1], best[1]), np.where(pick, other[2], best[2]))
        return best
    raise AssertionError(f"unknown node {op!r}")  # pragma: no cover - the parser builds only known nodes


@dataclass(frozen=True, slots=True, kw_only=True)
class Expression:
    """A parsed, safe expression of time ``t`` (s); the result is in the SI unit of its use.

    Parameters
    ----------
    text
        The source, e.g. ``"0.2 + 0.05*sin(2*pi*t)"``.
    field
        Dotted name of the model field, used in messages.
    """

    text: str
    field: str = "expression"
    tree: Node = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        object.__setattr__(self, "tree", parse(self.text, self.field))

    def evaluate(self, t: FloatArray | float) -> Jet:
        """Value, first and second time derivative at the times ``t`` (s), same shape as ``t``."""
        times = np.atleast_1d(np.asarray(t, dtype=float))
        with np.errstate(all="ignore"):
            return _evaluate(self.tree, times)
