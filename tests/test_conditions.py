"""The restricted condition evaluator (docs/method.md §4.1): grammar, precedence, NaN semantics, safety."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.exceptions import SpecError
from robconf.scoring.conditions import parse_condition

NAN = float("nan")
ENV = {"a": np.array([0.0, 1.0, NAN, 2.0, -1.0]), "b": np.array([1.0, 0.0, 1.0, NAN, 3.0])}


def ev(text: str) -> list[bool]:
    return parse_condition(text).evaluate(ENV, 5).tolist()


@pytest.mark.parametrize("text, expected", [
    ("a > 0.5", [False, True, False, True, False]),
    ("a", [False, True, False, True, True]),                     # non-zero and not NaN
    ("not a", [True, False, True, False, False]),
    ("a != 1", [True, False, False, True, True]),               # NaN operand: false, != included
    ("a == a", [True, True, False, True, True]),
    ("not (a > 1)", [True, True, True, False, True]),
    ("a > 0 or b > 0", [True, True, True, True, True]),
    ("a > 0 and b > 0", [False, False, False, False, False]),
    ("0 < a <= 2", [False, True, False, True, False]),          # chained like Python
    ("-a > -2", [True, True, False, False, True]),
    ("a >= -1e0 and not b", [False, True, False, True, False]),
    ("(a)", [False, True, False, True, True]),
    ("1", [True] * 5),
    ("0", [False] * 5),
])
def test_semantics(text, expected):
    assert ev(text) == expected


def test_precedence_matches_python():
    # not binds tighter than and, and tighter than or: "x or y and not z" == x or (y and (not z))
    x, y, z = np.array([True, False, False, False]), np.array([False, True, True, False]), np.array([False, False, True, False])
    env = {"x": x.astype(float), "y": y.astype(float), "z": z.astype(float)}
    got = parse_condition("x or y and not z").evaluate(env, 4)
    np.testing.assert_array_equal(got, x | (y & ~z))
    got = parse_condition("not x == 1 and y").evaluate(env, 4)  # not (x == 1) and y
    np.testing.assert_array_equal(got, ~x & y)


@pytest.mark.parametrize("text, why", [
    ("__import__('os')", "function calls are not allowed"),
    ("a.real > 0", "attribute access is not allowed"),
    ("a[0] > 1", "subscripts are not allowed"),
    ("a > 'x'", "strings are not allowed"),
    ("a * 2 > 1", "arithmetic is not allowed"),
    ("a = 1", "assignment is not allowed"),
    ("a && b", "use 'and'"),
    ("open(a)", "function calls are not allowed"),
    ("(a > 1", "missing ')'"),
    ("a >", "unexpected end"),
    ("and a", "needs an operand"),
    ("a b", "unexpected 'b'"),
    ("", "empty condition"),
    ("lambda: 1", "unexpected character"),
])
def test_rejects_everything_else(text, why):
    with pytest.raises(SpecError) as info:
        parse_condition(text, "components.x.enabled_when")
    assert why in info.value.what
    assert info.value.where == "components.x.enabled_when"


def test_deep_nesting_is_refused():
    with pytest.raises(SpecError, match="nested too deeply"):
        parse_condition("(" * 200 + "a" + ")" * 200)
    with pytest.raises(SpecError, match="nested too deeply"):
        parse_condition("not " * 200 + "a")


def test_names_reported():
    assert parse_condition("x > 1 and (not y or x < z)").names == ("x", "y", "z")


# property: on NaN-free values the evaluator agrees with Python's own semantics of the same text
_OPS = ["<", "<=", ">", ">=", "==", "!="]


@st.composite
def expr(draw, depth=0):
    kind = draw(st.sampled_from(["cmp", "cmp", "name", "not", "and", "or", "chain"] if depth < 3 else ["cmp", "name"]))
    if kind == "cmp":
        return f"{draw(st.sampled_from(['p', 'q', '0.5', '-1']))} {draw(st.sampled_from(_OPS))} {draw(st.sampled_from(['p', 'q', '0', '1.5']))}"
    if kind == "chain":
        return f"-1 {draw(st.sampled_from(_OPS))} p {draw(st.sampled_from(_OPS))} q"
    if kind == "name":
        return draw(st.sampled_from(["p", "q"]))
    if kind == "not":
        return f"not {draw(expr(depth + 1))}"
    return f"({draw(expr(depth + 1))}) {kind} {draw(expr(depth + 1))}"


@settings(max_examples=200, deadline=None)
@given(expr(), st.lists(st.sampled_from([-1.0, 0.0, 0.5, 1.5, 2.0]), min_size=2, max_size=2))
def test_agrees_with_python_semantics_without_nan(text, values):
    p, q = values
    got = bool(parse_condition(text).evaluate({"p": np.array([p]), "q": np.array([q])}, 1)[0])
    # the reference: Python's own evaluation of the same (test-generated) text
    expected = bool(eval(text, {"__builtins__": {}}, {"p": p, "q": q}))  # noqa: S307 - test oracle only
    assert got == expected, text
