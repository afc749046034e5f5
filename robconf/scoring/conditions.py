"""A restricted evaluator for the conditions of a task spec (docs/method.md §4.1).

``enabled_when`` and ``when`` are boolean expressions over observation names and numbers:
comparisons (``<``, ``<=``, ``>``, ``>=``, ``==``, ``!=``, chained as in Python), ``and``,
``or``, ``not``, parentheses and unary minus, with Python's precedence. They are parsed by a
small tokenizer and recursive-descent parser into an AST of a handful of node types,
compiled once into closures that evaluate vectorised over numpy arrays (a whole log) or on
Python floats (one online step, :meth:`Condition.evaluate_step`) with the same results;
Python's ``eval`` is never involved, so anything
else (calls, attribute access, subscripts, strings, arithmetic) is a :class:`SpecError`.

NaN semantics: a comparison with a NaN operand is false (``!=`` included); a bare name is
true where its value is non-zero and not NaN.
"""

from __future__ import annotations

import operator
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import SpecError

__all__ = ["Condition", "parse_condition"]

_MAX_LENGTH = 2000
_MAX_DEPTH = 50

_TOKEN = re.compile(
    r"""
    (?P<ws>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op><=|>=|==|!=|<|>|\(|\)|-|\+)
    """,
    re.VERBOSE,
)
_KEYWORDS = {"and", "or", "not"}
_COMPARE = {"<", "<=", ">", ">=", "==", "!="}
#: characters that users might try, with what the language says about them
_FORBIDDEN = {
    ".": "attribute access is not allowed",
    "[": "subscripts are not allowed",
    "]": "subscripts are not allowed",
    "'": "strings are not allowed",
    '"': "strings are not allowed",
    ",": "commas are not allowed",
    "*": "arithmetic is not allowed",
    "/": "arithmetic is not allowed",
    "%": "arithmetic is not allowed",
    "=": "assignment is not allowed (use == to compare)",
    "&": "use 'and'",
    "|": "use 'or'",
    "!": "use 'not'",
}


# --------------------------------------------------------------------------- AST
@dataclass(frozen=True)
class Num:
    value: float


@dataclass(frozen=True)
class Name:
    name: str


@dataclass(frozen=True)
class Neg:
    operand: Node


@dataclass(frozen=True)
class Not:
    operand: Node


@dataclass(frozen=True)
class BoolOp:
    op: str  # "and" | "or"
    operands: tuple[Node, ...]


@dataclass(frozen=True)
class Compare:
    operands: tuple[Node, ...]  # len(ops) + 1
    ops: tuple[str, ...]


Node = Num | Name | Neg | Not | BoolOp | Compare


# --------------------------------------------------------------------------- tokenizer
@dataclass(frozen=True)
class _Tok:
    kind: str  # number | name | op | kw | end
    text: str
    col: int  # 1-based column


_CALL = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\s*\(")


def _tokenize(text: str, where: str) -> list[_Tok]:
    call = _CALL.search(text)
    if call and text[call.start():call.end() - 1].strip() not in _KEYWORDS:
        raise _error(text, where, f"function calls are not allowed (column {call.start() + 1})")
    out: list[_Tok] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            ch = text[pos]
            why = _FORBIDDEN.get(ch, f"unexpected character {ch!r}")
            raise _error(text, where, f"{why} (column {pos + 1})")
        kind = m.lastgroup or ""  # every alternative of _TOKEN is a named group
        if kind != "ws":
            tok = m.group()
            if kind == "name" and tok in _KEYWORDS:
                kind = "kw"
            out.append(_Tok(kind, tok, pos + 1))
        pos = m.end()
    out.append(_Tok("end", "", len(text) + 1))
    return out


def _error(text: str, where: str, why: str) -> SpecError:
    return SpecError(f"invalid condition {text!r}: {why}", where,
                     "conditions use observation names, numbers, comparisons, and/or/not, parentheses")


# --------------------------------------------------------------------------- parser
class _Parser:
    """Recursive descent with Python's precedence: or < and < not < comparison < unary minus."""

    def __init__(self, text: str, where: str):
        self.text = text
        self.where = where
        self.toks = _tokenize(text, where)
        self.i = 0
        self.depth = 0

    def peek(self) -> _Tok:
        return self.toks[self.i]

    def take(self) -> _Tok:
        tok = self.toks[self.i]
        self.i += 1
        return tok

    def fail(self, tok: _Tok, why: str | None = None) -> SpecError:
        if why is None:
            why = "unexpected end" if tok.kind == "end" else f"unexpected {tok.text!r}"
        return _error(self.text, self.where, f"{why} (column {tok.col})")

    def parse(self) -> Node:
        if self.peek().kind == "end":
            raise _error(self.text, self.where, "empty condition")
        node = self.or_()
        tok = self.peek()
        if tok.kind != "end":
            if tok.text == "(":
                raise self.fail(tok, "function calls are not allowed")
            raise self.fail(tok)
        return node

    def _enter(self, tok: _Tok) -> None:
        self.depth += 1
        if self.depth > _MAX_DEPTH:
            raise self.fail(tok, "nested too deeply")

    def or_(self) -> Node:
        parts = [self.and_()]
        while self.peek().kind == "kw" and self.peek().text == "or":
            self.take()
            parts.append(self.and_())
        return parts[0] if len(parts) == 1 else BoolOp("or", tuple(parts))

    def and_(self) -> Node:
        parts = [self.not_()]
        while self.peek().kind == "kw" and self.peek().text == "and":
            self.take()
            parts.append(self.not_())
        return parts[0] if len(parts) == 1 else BoolOp("and", tuple(parts))

    def not_(self) -> Node:
        tok = self.peek()
        if tok.kind == "kw" and tok.text == "not":
            self.take()
            self._enter(tok)
            node = Not(self.not_())
            self.depth -= 1
            return node
        return self.comparison()

    def comparison(self) -> Node:
        operands = [self.unary()]
        ops = []
        while self.peek().kind == "op" and self.peek().text in _COMPARE:
            ops.append(self.take().text)
            operands.append(self.unary())
        return operands[0] if not ops else Compare(tuple(operands), tuple(ops))

    def unary(self) -> Node:
        tok = self.peek()
        if tok.kind == "op" and tok.text in "-+" and tok.text:
            self.take()
            self._enter(tok)
            inner = self.unary()
            self.depth -= 1
            if tok.text == "+":
                return inner
            return Num(-inner.value) if isinstance(inner, Num) else Neg(inner)
        return self.atom()

    def atom(self) -> Node:
        tok = self.take()
        if tok.kind == "number":
            return Num(float(tok.text))
        if tok.kind == "name":
            nxt = self.peek()
            if nxt.text == "(":
                raise self.fail(nxt, "function calls are not allowed")
            return Name(tok.text)
        if tok.kind == "op" and tok.text == "(":
            self._enter(tok)
            node = self.or_()
            self.depth -= 1
            close = self.take()
            if close.text != ")":
                raise self.fail(close, "expected ')'" if close.kind != "end" else "missing ')'")
            return node
        if tok.kind == "kw":
            raise self.fail(tok, f"{tok.text!r} needs an operand before it")
        raise self.fail(tok)


# --------------------------------------------------------------------------- evaluation
def _names(node: Node, out: list[str]) -> None:
    if isinstance(node, Name):
        if node.name not in out:
            out.append(node.name)
    elif isinstance(node, (Neg, Not)):
        _names(node.operand, out)
    elif isinstance(node, (BoolOp, Compare)):
        for child in node.operands:
            _names(child, out)


# The evaluator is compiled once per condition into nested closures. The operations are
# chosen to mean the same on Python floats (one online step) and on numpy arrays (a whole
# log): comparisons, ``&``, ``|``, ``^ True`` for "not", ``v == v`` for "not NaN" and
# ``b * 1.0`` for a boolean as a number; so one compiled condition serves both.
def _nonzero(v):
    return (v != 0) & (v == v)


def _ne(a, b):
    # "!=" is true for NaN in IEEE arithmetic; the spec says false
    return (a != b) & (a == a) & (b == b)


_COMPARE_FN = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq, "!=": _ne,
}


def _compile_value(node: Node) -> Callable[[Mapping[str, Any]], Any]:
    """Numeric value of a node (booleans become 1.0 / 0.0)."""
    if isinstance(node, Num):
        value = node.value
        return lambda env: value
    if isinstance(node, Name):
        return operator.itemgetter(node.name)
    if isinstance(node, Neg):
        inner = _compile_value(node.operand)
        return lambda env: -inner(env)
    truth = _compile_truth(node)
    return lambda env: truth(env) * 1.0


def _compile_truth(node: Node) -> Callable[[Mapping[str, Any]], Any]:
    """Boolean value of a node, with the NaN semantics of docs/method.md §4.1."""
    if isinstance(node, (Num, Name, Neg)):
        value = _compile_value(node)
        return lambda env: _nonzero(value(env))
    if isinstance(node, Not):
        inner = _compile_truth(node.operand)
        return lambda env: inner(env) ^ True
    if isinstance(node, BoolOp):
        parts = [_compile_truth(c) for c in node.operands]
        combine = operator.and_ if node.op == "and" else operator.or_

        def boolop(env):
            out = parts[0](env)
            for p in parts[1:]:
                out = combine(out, p(env))
            return out

        return boolop
    values = [_compile_value(c) for c in node.operands]
    ops = [_COMPARE_FN[op] for op in node.ops]
    if len(ops) == 1:  # the common case (``mu < 0.08``): no loop
        a, b = values
        op = ops[0]
        return lambda env: op(a(env), b(env))

    def chain(env):
        vals = [v(env) for v in values]  # every operand evaluated, as over arrays
        out = ops[0](vals[0], vals[1])
        for i in range(1, len(ops)):
            out = out & ops[i](vals[i], vals[i + 1])
        return out

    return chain


@dataclass(frozen=True)
class Condition:
    """A parsed condition.

    Attributes
    ----------
    text : str
        The source text.
    tree : Node
        The AST.
    names : tuple of str
        The observation names it reads, in order of first appearance.
    compiled : callable
        The evaluator compiled from ``tree``: ``compiled(env)`` over a mapping of names to
        numpy arrays (a bool array) or to Python floats (a bool).
    """

    text: str
    tree: Node
    names: tuple[str, ...]
    compiled: Callable[[Mapping[str, Any]], Any] = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "compiled", _compile_truth(self.tree))

    def __reduce__(self):
        # the compiled closures do not pickle; rebuild them from the tree
        return (Condition, (self.text, self.tree, self.names))

    def evaluate_step(self, env: Mapping[str, float]) -> bool:
        """Evaluate at one step: ``env`` maps names to Python floats (the online path).

        The same compiled evaluator as :meth:`evaluate`, without numpy: a few hundred ns.
        """
        return bool(self.compiled(env))

    def evaluate(self, env: Mapping[str, np.ndarray], n: int | None = None) -> np.ndarray:
        """Evaluate over arrays.

        Parameters
        ----------
        env : mapping of str to ndarray
            The observations by name, each of shape (K,) (or scalars).
        n : int, optional
            Length to broadcast a constant result to.

        Returns
        -------
        ndarray of bool
        """
        env = {name: np.asarray(env[name], dtype=np.float64) for name in self.names}
        with np.errstate(invalid="ignore"):
            out = np.asarray(self.compiled(env))
        if n is not None:
            out = np.broadcast_to(out, (n,)).copy() if out.ndim == 0 or out.shape[0] != n else out
        return out


def parse_condition(text: str, where: str = "condition") -> Condition:
    """Parse a condition without evaluating anything.

    Parameters
    ----------
    text : str
        E.g. ``"blasting > 0.5 and not (mu < 0.02)"``.
    where : str
        The place in the spec, used in error messages.

    Raises
    ------
    SpecError
        Syntax outside the restricted language, naming the column.
    """
    if not isinstance(text, str):
        raise SpecError("must be a string", where)
    if len(text) > _MAX_LENGTH:
        raise SpecError(f"condition is longer than {_MAX_LENGTH} characters", where)
    tree = _Parser(text, where).parse()
    names: list[str] = []
    _names(tree, names)
    return Condition(text, tree, tuple(names))
