"""Algorithm 1's work, counted: the coefficient words through sympy's polynomial arithmetic.

Algorithm 1 spends its time in sympy's Groebner code: the module bases and
syzygies of steps 2-4 (``sympy.polys.distributedmodules``: every reduction is an
``sdm_add`` of an ``sdm_mul_term``) and the lex basis of the singular set
(``PolyElement.rem``, one ``leading_expv`` per reduction step). The cost of that
arithmetic is the size of the polynomials it produces, in terms and in the bits
of their rational coefficients, so that is what :class:`AlgebraWork` counts:

* each ``sdm_add`` / ``sdm_mul_term`` result adds, over its terms, one unit per
  started 64-bit word of the coefficient's numerator and denominator;
* each reduction step of ``PolyElement.rem`` adds the remainder's term count
  times the words of its leading coefficient.

The count is a function of the input only (no clock), so a verdict is the same on a
loaded machine as on a quiet one. :data:`ALGORITHM1_WORK` is set from measured
inputs (``tests/test_work_budgets.py`` checks them): the heaviest accepted path of
the tests, ``(x^2 + y^2)^30 - 1``, does 116 098 words (6 % of it; 3-4 CPU seconds,
mostly outside the metered arithmetic), every other path of the suite under 70 000,
while the refused ``(x^2+y^2-1)*(1 + (x^2 + y^2)^7/1000) + x^5*y^5/1000`` (over 200
CPU seconds unbounded) spends it in about 1.5 CPU seconds, and so does a quartic
with an offset centre, ``(x-1/2)^4/2 + (y+1/4)^4/3 + (x-1/2)^2 (y+1/4)^2 - 1``
(still running after 300 s unbounded: the lex module bases of offset quartics
blow up).

The meter patches the two sympy modules' functions for the duration of a
``with`` block; Algorithm 1 runs in a forked child (``run_with_time_limit``), so
the patch never outlives the computation it meters.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import sympy.polys.distributedmodules as distributed
from sympy.polys.rings import PolyElement

from controllers.support.budget import TooHardError, scaled

ALGORITHM1_WORK = 2_000_000
"""Coefficient words (64 bits) Algorithm 1 may produce (see the module docstring)."""

_WORD = 64


class AlgebraWork:
    """A budget of coefficient words for sympy's Groebner arithmetic (no clock)."""

    def __init__(self, limit: float, what: str) -> None:
        self.limit = int(scaled(limit))
        self.what = what
        self.done = 0

    def add(self, units: int) -> None:
        """Count ``units``; raise :class:`TooHardError` once the budget is spent."""
        self.done += units
        if self.done > self.limit:
            raise TooHardError(
                f"too hard to check within {self.limit} coefficient words of polynomial "
                f"arithmetic: {self.what}"
            )

    @contextlib.contextmanager
    def metering(self) -> Iterator[AlgebraWork]:
        """Count the work of sympy's module and ring Groebner code inside the block."""
        add, mul_term = distributed.sdm_add, distributed.sdm_mul_term
        leading = PolyElement.leading_expv

        def metered_add(f: Any, g: Any, order: Any, domain: Any) -> Any:
            result = add(f, g, order, domain)
            self.add(_words(result))
            return result

        def metered_mul_term(f: Any, term: Any, order: Any, domain: Any) -> Any:
            result = mul_term(f, term, order, domain)
            self.add(_words(result))
            return result

        def metered_leading(polynomial: PolyElement) -> Any:
            monomial = leading(polynomial)
            if monomial is not None:
                self.add(len(polynomial) * _coefficient_words(polynomial[monomial]))
            return monomial

        distributed.sdm_add = metered_add
        distributed.sdm_mul_term = metered_mul_term
        PolyElement.leading_expv = metered_leading
        try:
            yield self
        finally:
            distributed.sdm_add, distributed.sdm_mul_term = add, mul_term
            PolyElement.leading_expv = leading


def _coefficient_words(coefficient: Any) -> int:
    """Started 64-bit words of a coefficient (at least 1).

    A rational counts its numerator and denominator; a Gaussian rational (sympy's
    ``QQ_I``, met when the singular set has complex points) its two parts; any
    other domain element one word.
    """
    parts = getattr(coefficient, "x", None), getattr(coefficient, "y", None)
    if parts[0] is not None and parts[1] is not None:
        return _coefficient_words(parts[0]) + _coefficient_words(parts[1])
    numerator = getattr(coefficient, "numerator", coefficient)
    denominator = getattr(coefficient, "denominator", 1)
    if not isinstance(numerator, int) or not isinstance(denominator, int):
        try:
            numerator, denominator = int(numerator), int(denominator)
        except (TypeError, ValueError):
            return 1
    words = (abs(numerator).bit_length() + _WORD - 1) // _WORD
    return max(1, words + (abs(denominator).bit_length() + _WORD - 1) // _WORD)


def _words(module_polynomial: Any) -> int:
    """Coefficient words of a distributed module polynomial (a list of (monomial, c))."""
    return sum(_coefficient_words(c) for _, c in module_polynomial)
