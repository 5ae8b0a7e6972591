"""Safe parsing of polynomial expressions typed by a user or read from a file.

Text never reaches ``eval``, ``sympify`` or ``parse_expr``: it is parsed with
Python's own ``ast`` module and every node is checked against a whitelist
(numbers, the declared variables, ``+ - * / **``, ``^`` as power, parentheses,
unary minus and plus). The result is a sympy polynomial expression with exact
rational coefficients: a decimal literal is converted from its *text*, so
``0.5`` becomes ``1/2`` and ``0.1`` becomes ``1/10`` (not the nearest binary
float).
"""

from __future__ import annotations

import ast
import keyword
import math
import re
import unicodedata
from collections.abc import Sequence
from fractions import Fraction

import sympy as sp

from controllers.support.errors import InputError

MAX_EXPRESSION_LENGTH = 2000
"""Longest accepted expression, in characters."""

MAX_NESTING_DEPTH = 40
"""Deepest accepted syntax tree (operators and parentheses)."""

MAX_EXPONENT = 32
"""Largest accepted literal exponent."""

MAX_DEGREE = 64
"""Largest accepted total degree of the polynomial (checked before expanding)."""

MAX_VARIABLES = 6
"""Most variables a path may be declared in."""

MAX_MAGNITUDE_EXPONENT = 150
"""Every coefficient of the expanded polynomial lies in [1e-150, 1e150] in magnitude (or is 0):
well inside double precision, with room for the squares the controller takes."""

MAX_LITERAL_EXPONENT = 400
"""Largest ``|e|`` accepted in a literal ``1.5e<e>`` (checked before the exact conversion)."""

MAX_NUMBER_BITS = 4096
"""Largest numerator or denominator (bits) a constant power may produce while parsing."""

_EXPONENT_PART = re.compile(r"[eE]([+-]?[0-9_]+)$")

_VARIABLE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,15}")


class ExpressionError(InputError):
    """A polynomial expression or a variable list was rejected; the message says why."""


def parse_variables(names: str | Sequence[str]) -> tuple[sp.Symbol, ...]:
    """Validate variable names (``"x,y"`` or ``["x", "y"]``) and return real sympy symbols.

    Raises:
      ExpressionError: empty list, bad identifier, Python keyword, duplicate, or
        more than ``MAX_VARIABLES`` names.
    """
    if isinstance(names, str):
        items = [item.strip() for item in names.split(",")]
    else:
        items = [str(item).strip() for item in names]
    if not items or items == [""]:
        raise ExpressionError("the variable list is empty")
    if len(items) > MAX_VARIABLES:
        raise ExpressionError(f"too many variables ({len(items)} > {MAX_VARIABLES})")
    seen: set[str] = set()
    for item in items:
        check_ascii(item, "variable name", hint="ASCII letters, digits and _")
        if not _VARIABLE_NAME.fullmatch(item):
            raise ExpressionError(
                f"bad variable name {item!r}: use a letter followed by letters, digits or _"
                " (at most 16 characters)"
            )
        if keyword.iskeyword(item) or keyword.issoftkeyword(item):
            raise ExpressionError(f"bad variable name {item!r}: it is a Python keyword")
        if item in seen:
            raise ExpressionError(f"variable {item!r} is declared twice")
        seen.add(item)
    return tuple(sp.Symbol(item, real=True) for item in items)


def default_variables(texts: Sequence[str]) -> tuple[sp.Symbol, ...]:
    """The variables assumed when none are declared: ``x, y``, plus ``z`` if a text uses it."""
    uses_z = any(re.search(r"(?<![A-Za-z0-9_])z(?![A-Za-z0-9_])", text) for text in texts)
    return parse_variables("x,y,z" if uses_z else "x,y")


def parse_polynomial(text: str, variables: Sequence[sp.Symbol]) -> sp.Expr:
    """Parse ``text`` into an expanded sympy polynomial in ``variables`` with rational coefficients.

    Args:
      text: the expression, e.g. ``"0.5*(x-3.5)^2 + 0.25*y^2 - 1"``.
      variables: the declared symbols; any other name is rejected.

    Returns:
      The expanded expression (exact ``sympy.Rational`` coefficients).

    Raises:
      ExpressionError: with a one-line message naming the offending construct.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression as text, got {type(text).__name__}")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise ExpressionError(
            f"expression too long ({len(text)} > {MAX_EXPRESSION_LENGTH} characters)"
        )
    if "\x00" in text:
        raise ExpressionError("expression contains a NUL character")
    check_ascii(text, "expression")
    if not text.strip():
        raise ExpressionError("empty expression")
    if _parenthesis_depth(text) > MAX_NESTING_DEPTH:
        raise ExpressionError(f"expression nested too deeply (> {MAX_NESTING_DEPTH} levels)")
    # '^' has the precedence of XOR in Python; as a power it must bind like '**'.
    source = text.replace("^", "**")
    try:
        tree = ast.parse(source.strip(), mode="eval")
    except SyntaxError as error:
        where = f" at column {error.offset}" if error.offset else ""
        raise ExpressionError(f"syntax error{where} in {_clip(text)!r}") from None
    except (RecursionError, MemoryError, ValueError):
        raise ExpressionError("expression nested too deeply") from None
    builder = _PolynomialBuilder(source.strip(), {str(v): v for v in variables})
    expression = sp.expand(builder.build(tree.body, depth=0))
    _check_coefficients(expression)
    return expression


def check_ascii(
    text: str, what: str, *, hint: str = "ASCII letters, digits and + - * / ^ ( ) ."
) -> None:
    """Refuse anything but printable ASCII (and blanks) in ``text``, naming the character.

    Python's parser reads identifiers after NFKC normalisation, so a fullwidth ``ｘ``
    or a mathematical ``𝑥`` would silently become ``x``: such text is refused instead.
    """
    for position, char in enumerate(text, start=1):
        if char.isascii() and (char.isprintable() or char in " \t\n\r"):
            continue
        name = unicodedata.name(char, "control character")
        raise ExpressionError(
            f"{what}: character {char!r} (U+{ord(char):04X} {name}) at position {position} "
            f"is not allowed: use {hint}"
        )


def _log10(value: sp.Rational) -> float:
    return math.log10(abs(int(value.p))) - math.log10(int(value.q))


def _check_coefficients(expression: sp.Expr) -> None:
    """Refuse coefficients outside ``10**(+-MAX_MAGNITUDE_EXPONENT)`` (they overflow floats)."""
    for coefficient in expression.as_coefficients_dict().values():
        if not coefficient.is_Rational or coefficient == 0:
            continue
        magnitude = _log10(coefficient)
        if abs(magnitude) > MAX_MAGNITUDE_EXPONENT:
            raise ExpressionError(
                f"a coefficient of about 1e{magnitude:+.0f} is out of range: the "
                f"coefficients must lie within 1e-{MAX_MAGNITUDE_EXPONENT} .. "
                f"1e{MAX_MAGNITUDE_EXPONENT} in magnitude"
            )


def _parenthesis_depth(text: str) -> int:
    """Deepest bracket nesting (ast keeps no node for parentheses, so count them)."""
    depth = deepest = 0
    for char in text:
        if char in "([{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in ")]}":
            depth -= 1
    return deepest


def _clip(text: str, width: int = 60) -> str:
    one_line = " ".join(text.split())
    return one_line if len(one_line) <= width else one_line[: width - 3] + "..."


_REJECTED_NODES: dict[type, str] = {
    ast.Call: "function calls are not allowed",
    ast.Attribute: "attribute access is not allowed",
    ast.Subscript: "subscripts are not allowed",
    ast.Lambda: "lambda expressions are not allowed",
    ast.Compare: "comparisons are not allowed",
    ast.BoolOp: "'and'/'or' are not allowed",
    ast.IfExp: "conditional expressions are not allowed",
    ast.NamedExpr: "assignment expressions (:=) are not allowed",
    ast.Tuple: "a tuple is not an expression (give one polynomial per argument)",
    ast.List: "lists are not allowed",
    ast.Set: "sets are not allowed",
    ast.Dict: "dictionaries are not allowed",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "generator expressions are not allowed",
    ast.JoinedStr: "f-strings are not allowed",
    ast.Starred: "starred expressions are not allowed",
    ast.Await: "await is not allowed",
    ast.Yield: "yield is not allowed",
    ast.YieldFrom: "yield is not allowed",
    ast.Slice: "slices are not allowed",
}

_BINARY_OPERATOR_NAMES: dict[type, str] = {
    ast.FloorDiv: "'//'",
    ast.Mod: "'%'",
    ast.MatMult: "'@'",
    ast.BitAnd: "'&'",
    ast.BitOr: "'|'",
    ast.LShift: "'<<'",
    ast.RShift: "'>>'",
}


class _PolynomialBuilder:
    """Walks a whitelisted ``ast`` tree and builds the sympy expression bottom-up."""

    def __init__(self, source: str, symbols: dict[str, sp.Symbol]) -> None:
        self._source = source
        self._symbols = symbols

    def build(self, node: ast.AST, depth: int) -> sp.Expr:
        expression, _degree = self._visit(node, depth)
        return expression

    def _visit(self, node: ast.AST, depth: int) -> tuple[sp.Expr, int]:
        """Return (expression, an upper bound of its total degree)."""
        if depth > MAX_NESTING_DEPTH:
            raise ExpressionError(f"expression nested too deeply (> {MAX_NESTING_DEPTH} levels)")
        if isinstance(node, ast.Constant):
            return self._constant(node), 0
        if isinstance(node, ast.Name):
            if node.id not in self._symbols:
                declared = ", ".join(self._symbols) or "none"
                raise ExpressionError(f"unknown name {node.id!r} (declared variables: {declared})")
            return self._symbols[node.id], 1
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                operand, degree = self._visit(node.operand, depth + 1)
                return -operand, degree
            if isinstance(node.op, ast.UAdd):
                return self._visit(node.operand, depth + 1)
            if isinstance(node.op, ast.Not):
                raise ExpressionError("'not' is not allowed")
            raise ExpressionError("'~' is not allowed")
        if isinstance(node, ast.BinOp):
            return self._binary(node, depth)
        for node_type, message in _REJECTED_NODES.items():
            if isinstance(node, node_type):
                raise ExpressionError(message)
        raise ExpressionError(f"{type(node).__name__} is not allowed in an expression")

    def _constant(self, node: ast.Constant) -> sp.Rational:
        value = node.value
        if isinstance(value, bool) or value is None or value is Ellipsis:
            raise ExpressionError(f"{value!r} is not a number")
        if isinstance(value, str | bytes):
            raise ExpressionError("string literals are not allowed")
        if isinstance(value, complex):
            raise ExpressionError("complex numbers are not allowed")
        if isinstance(value, int):
            return sp.Integer(value)
        if isinstance(value, float):
            literal = ast.get_source_segment(self._source, node) or repr(value)
            exponent = _EXPONENT_PART.search(literal)
            if exponent and abs(int(exponent.group(1).replace("_", ""))) > MAX_LITERAL_EXPONENT:
                raise ExpressionError(
                    f"number {_clip(literal, 30)!r} is out of range "
                    f"(exponent beyond +-{MAX_LITERAL_EXPONENT})"
                )
            try:
                exact = Fraction(literal.replace("_", ""))
            except (ValueError, ZeroDivisionError):
                raise ExpressionError(f"bad number {literal!r}") from None
            return sp.Rational(exact.numerator, exact.denominator)
        raise ExpressionError(f"unsupported literal {value!r}")

    def _binary(self, node: ast.BinOp, depth: int) -> tuple[sp.Expr, int]:
        op = node.op
        if type(op) in _BINARY_OPERATOR_NAMES:
            raise ExpressionError(f"operator {_BINARY_OPERATOR_NAMES[type(op)]} is not allowed")
        if isinstance(op, ast.BitXor):  # only reachable through '**' misuse such as 'x ^^ 2'
            raise ExpressionError("operator '^' must be followed by an exponent")
        if isinstance(op, ast.Pow):
            base, base_degree = self._visit(node.left, depth + 1)
            exponent = self._exponent(node.right)
            if base.is_Rational and base != 0:
                bits = max(abs(int(base.p)).bit_length(), int(base.q).bit_length())
                if bits * exponent > MAX_NUMBER_BITS:
                    raise ExpressionError(
                        f"number too large: a constant to the power {exponent} "
                        f"(more than {MAX_NUMBER_BITS} bits)"
                    )
            degree = base_degree * exponent
            self._check_degree(degree)
            return base**exponent, degree
        left, left_degree = self._visit(node.left, depth + 1)
        right, right_degree = self._visit(node.right, depth + 1)
        if isinstance(op, ast.Add):
            return left + right, max(left_degree, right_degree)
        if isinstance(op, ast.Sub):
            return left - right, max(left_degree, right_degree)
        if isinstance(op, ast.Mult):
            degree = left_degree + right_degree
            self._check_degree(degree)
            return left * right, degree
        if isinstance(op, ast.Div):
            divisor = sp.expand(right)
            if not divisor.is_number:
                raise ExpressionError("division by a non-constant expression is not allowed")
            if divisor == 0:
                raise ExpressionError("division by zero")
            return left / divisor, left_degree
        raise ExpressionError(f"operator {type(op).__name__} is not allowed")

    def _exponent(self, node: ast.AST) -> int:
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            raise ExpressionError("negative exponents are not allowed")
        if not isinstance(node, ast.Constant) or isinstance(node.value, bool):
            raise ExpressionError("an exponent must be an integer literal")
        if not isinstance(node.value, int):
            raise ExpressionError(f"exponent {node.value!r} is not an integer")
        if node.value > MAX_EXPONENT:
            raise ExpressionError(f"exponent {node.value} is too large (> {MAX_EXPONENT})")
        return node.value

    @staticmethod
    def _check_degree(degree: int) -> None:
        if degree > MAX_DEGREE:
            raise ExpressionError(f"polynomial degree too high (> {MAX_DEGREE})")
