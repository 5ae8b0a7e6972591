"""Text and JSON renderings of an Algorithm 1 result (used by ``patrolnav synth``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import sympy as sp

from controllers.algebra.algorithm1 import Synthesis
from controllers.support.budget import TooHardError, run_with_time_limit, scaled


def _text(expression: sp.Expr) -> str:
    """Exact string that sympy's parser reads back to the same expression."""
    return sp.sstr(expression, order="lex")


def synthesis_to_json(result: Synthesis) -> dict[str, Any]:
    """The ``synth --json`` document (docs/paper.md, "Contracts"): exact strings throughout."""
    singular = result.singular
    domain = result.domain
    return {
        "vars": [str(v) for v in result.variables],
        "p": [_text(q) for q in result.p],
        "Lambda": [[_text(e) for e in row] for row in result.Lambda.tolist()],
        "f": [_text(e) for e in result.f],
        "g": [[_text(e) for e in result.g[:, k]] for k in range(result.g.cols)],
        "groebner_basis": [[_text(e) for e in c] for c in result.basis],
        "nu": list(result.nu),
        "syzygies": [[_text(e) for e in gen] for gen in result.syzygies],
        "singular_set": {
            "description": singular.description,
            "equations": [_text(e) for e in singular.equations],
            "finite": singular.zero_dimensional,
            "real_points": (
                None
                if singular.real_points is None
                else [list(point) for point in singular.real_points]
            ),
            "real_points_exact": (
                None
                if singular.exact_points is None
                else [[_text(v) for v in point] for point in singular.exact_points]
            ),
        },
        "D_V": {
            "c": domain.c_float,
            "c_exact": None if domain.c is None else _text(domain.c),
            "method": domain.method,
            "detail": domain.detail,
        },
    }


def synthesis_to_text(result: Synthesis) -> str:
    """A human-readable report of every step of Algorithm 1."""
    names = ", ".join(str(v) for v in result.variables)
    lines = [
        f"Algorithm 1 in variables ({names}), s = {result.s}, n = {result.n}",
        "",
        "Path V = V(p):",
    ]
    lines += [f"  p{i} = {_text(q)}" for i, q in enumerate(result.p, start=1)]
    order = " > ".join(f"e{i}" for i in range(1, result.s + 1))
    lex = " > ".join(names.split(", "))
    lines += [
        "",
        "Step 1: reduced monic Groebner basis of <dp/dx>"
        f" (position over term, {order}; lex {lex}):",
    ]
    lines += [
        f"  c{j} = ({', '.join(_text(e) for e in c)})" for j, c in enumerate(result.basis, start=1)
    ]
    shown = _factored_all(
        [
            *result.Lambda,
            *result.f,
            *[result.g[i, k] for k in range(result.g.cols) for i in range(result.n)],
        ]
    )
    factored = iter(shown.texts)
    lines += [f"Step 2: nu = {tuple(result.nu)}", "Steps 3-4: Lambda (s x s) ="]
    lines += [f"  [{', '.join(next(factored) for _ in range(result.s))}]" for _ in range(result.s)]
    lines += ["", "Step 5: Syz(dp/dx, Lambda p) gives h = g u_a + f, eq. (1):"]
    lines += [f"  f{i} = {next(factored)}" for i in range(1, result.n + 1)]
    if result.g.cols == 0:
        lines.append("  g: none (Syz(dp/dx) = 0, no tangent direction)")
    for k in range(result.g.cols):
        column = ", ".join(next(factored) for _ in range(result.n))
        lines.append(f"  g[:, {k + 1}] = ({column})")
    if shown.note:
        lines.append(f"  ({shown.note})")
    lines += [
        "  (f is one representative: any f + g a works; see controllers.algebra.algorithm1)",
        "",
        f"Singular set (dp/dx loses rank, the field vanishes): {result.singular.description}",
    ]
    domain = result.domain
    if domain.c_float is None:
        lines.append(f"D_V: {domain.detail}")
    else:
        level = _text(domain.c) if domain.c is not None else f"{domain.c_float:.6g}"
        lines.append(f"D_V = {{sum p_i^2 < {level}}}  ({domain.method}: {domain.detail})")
    return "\n".join(lines)


FACTOR_SECONDS = 1.0
"""CPU seconds for factoring the displayed expressions (else they are shown expanded).

sympy's ``factor`` took 97 s on the fields of ``(x^2 + y^2)^30 - 1``.
"""


@dataclass(frozen=True)
class _Shown:
    texts: list[str]
    note: str


def _factored_all(expressions: list[sp.Expr]) -> _Shown:
    """Factored display forms (for people; JSON keeps the expanded exact form), within budget."""
    try:
        texts = run_with_time_limit(
            _factor_texts, (tuple(expressions),), FACTOR_SECONDS, "factoring the report"
        )
        return _Shown(texts, "")
    except TooHardError:
        return _Shown(
            [_text(e) for e in expressions],
            f"shown expanded: factoring them takes more than {scaled(FACTOR_SECONDS):g} s",
        )


def _factor_texts(expressions: tuple[sp.Expr, ...]) -> list[str]:
    return [sp.sstr(sp.factor(e)) for e in expressions]
