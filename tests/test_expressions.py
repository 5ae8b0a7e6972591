"""The whitelisting expression parser: hostile input is rejected with its own message."""

from __future__ import annotations

import pytest
import sympy as sp

from controllers.algebra.expressions import (
    ExpressionError,
    default_variables,
    parse_polynomial,
    parse_variables,
)

X, Y = parse_variables("x,y")

# (text, a fragment the message must contain)
HOSTILE = [
    ("__import__('os').system('echo pwned')", "function calls are not allowed"),
    ("x.__class__", "attribute access is not allowed"),
    ("x[0]", "subscripts are not allowed"),
    ("(lambda: 1)", "lambda expressions are not allowed"),
    ("'abc'", "string literals are not allowed"),
    ("b'abc'", "string literals are not allowed"),
    ("x**y", "exponent must be an integer literal"),
    ("x**-2", "negative exponents are not allowed"),
    ("x**0.5", "exponent 0.5 is not an integer"),
    ("x**1000", "exponent 1000 is too large"),
    ("x" * 3000, "expression too long"),
    ("(" * 200 + "x" + ")" * 200, "nested too deeply"),
    ("-" * 100 + "x", "nested too deeply"),
    ("z + 1", "unknown name 'z'"),
    ("sin", "unknown name 'sin'"),
    ("x < y", "comparisons are not allowed"),
    ("x and y", "'and'/'or' are not allowed"),
    ("x if y else 1", "conditional expressions are not allowed"),
    ("(x := 2)", "assignment expressions"),
    ("x, y", "a tuple is not an expression"),
    ("[x]", "lists are not allowed"),
    ("{x: 1}", "dictionaries are not allowed"),
    ("[i for i in x]", "comprehensions are not allowed"),
    ("f'{x}'", "f-strings are not allowed"),
    ("x // 2", "operator '//' is not allowed"),
    ("x % 2", "operator '%' is not allowed"),
    ("x & y", "operator '&' is not allowed"),
    ("x / y", "division by a non-constant"),
    ("x / 0", "division by zero"),
    ("1j * x", "complex numbers are not allowed"),
    ("True * x", "True is not a number"),
    ("None", "None is not a number"),
    ("~x", "'~' is not allowed"),
    ("not x", "'not' is not allowed"),
    ("x +", "syntax error"),
    ("", "empty expression"),
    ("   ", "empty expression"),
    ("x\x00", "NUL character"),
    ("(x+y)**32*(x+y)**32*(x+y)", "degree too high"),
    ("x ^^ 2", "syntax error"),
    ("...", "Ellipsis is not a number"),
]


@pytest.mark.parametrize(("text", "fragment"), HOSTILE, ids=[f"h{i}" for i in range(len(HOSTILE))])
def test_hostile_expression_is_rejected_with_its_message(text, fragment):
    with pytest.raises(ExpressionError) as caught:
        parse_polynomial(text, (X, Y))
    message = str(caught.value)
    assert fragment in message
    assert "\n" not in message


def test_hostile_messages_are_specific():
    # "each rejected with its own message": the table covers many distinct reasons.
    messages = set()
    for text, _ in HOSTILE:
        with pytest.raises(ExpressionError) as caught:
            parse_polynomial(text, (X, Y))
        messages.add(str(caught.value).split(" (")[0].split(" at column")[0])
    assert len(messages) >= 25


VALID = [
    ("x^2 + y^2 - 1", X**2 + Y**2 - 1),
    ("x**2 + y**2 - 1", X**2 + Y**2 - 1),
    (
        "0.5*(x-3.5)^2 + 0.25*y^2 - 1",
        sp.Rational(1, 2) * (X - sp.Rational(7, 2)) ** 2 + Y**2 / 4 - 1,
    ),
    ("x^2/4 + y^2 - 1", X**2 / 4 + Y**2 - 1),
    ("-x + +y", -X + Y),
    ("((x-1)^2 + y^2)*((x+1)^2 + y^2) - 2", ((X - 1) ** 2 + Y**2) * ((X + 1) ** 2 + Y**2) - 2),
    ("1e-3*x", X / 1000),
    ("0.1*x", X / 10),
    ("1_000*x", 1000 * X),
    ("x^0", sp.Integer(1)),
    ("2^3*x", 8 * X),
    ("x/(2*3)", X / 6),
    ("(x)", X),
]


@pytest.mark.parametrize(("text", "expected"), VALID)
def test_valid_forms_are_accepted_exactly(text, expected):
    parsed = parse_polynomial(text, (X, Y))
    assert sp.expand(parsed - expected) == 0
    for coefficient in sp.Poly(parsed, X, Y).coeffs():
        assert coefficient.is_Rational  # exact, never a float


def test_caret_binds_as_power_not_xor():
    # x^2 + 1 must be (x**2) + 1, not x ^ (2 + 1)
    assert sp.expand(parse_polynomial("x^2 + 1", (X, Y)) - (X**2 + 1)) == 0


@pytest.mark.parametrize(
    ("names", "fragment"),
    [
        ("", "empty"),
        ("x,x", "declared twice"),
        ("x,1y", "bad variable name"),
        ("x,lambda", "Python keyword"),
        ("x,__import__", "bad variable name"),
        ("a,b,c,d,e,f,g", "too many variables"),
    ],
)
def test_bad_variable_lists_are_rejected(names, fragment):
    with pytest.raises(ExpressionError, match=fragment):
        parse_variables(names)


def test_default_variables_add_z_only_when_used():
    assert [str(v) for v in default_variables(["x^2+y^2-1"])] == ["x", "y"]
    assert [str(v) for v in default_variables(["x^2+y^2-1", "z"])] == ["x", "y", "z"]
    assert [str(v) for v in default_variables(["x + zeta"])] == ["x", "y"]
