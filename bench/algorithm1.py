"""Benchmark: Algorithm 1 (synthesis with sympy) per input, median of repeats."""

from __future__ import annotations

from bench.timing import median_seconds, table

INPUTS = {
    "unit circle": (["x^2 + y^2 - 1"], "x,y"),
    "ellipse x^2/4 + y^2 - 1": (["x^2/4 + y^2 - 1"], "x,y"),
    "x^4 + y^4 - 1": (["x^4 + y^4 - 1"], "x,y"),
    "Cassini oval": (["((x-1)^2 + y^2)*((x+1)^2 + y^2) - 2"], "x,y"),
    "3-D circle (x^2+y^2-1, z)": (["x^2 + y^2 - 1", "z"], "x,y,z"),
}


def run(quick: bool) -> str:
    """Time each input; returns the printed table."""
    from sympy.core.cache import clear_cache

    from controllers.algebra.algorithm1 import synthesize
    from controllers.algebra.expressions import parse_polynomial, parse_variables

    repeats = 1 if quick else 5
    rows = []
    for label, (texts, names) in INPUTS.items():
        variables = parse_variables(names)
        polynomials = [parse_polynomial(t, variables) for t in texts]

        def once(p: list = polynomials, v: tuple = variables) -> None:
            clear_cache()  # time the computation, not sympy's memo of the previous repeat
            synthesize(p, v)

        seconds = median_seconds(once, repeats)
        rows.append((label, f"{seconds * 1e3:.1f} ms", str(repeats)))
    return "Algorithm 1 (sympy), median wall time per input\n" + table(
        rows, ("input", "time", "repeats")
    )
