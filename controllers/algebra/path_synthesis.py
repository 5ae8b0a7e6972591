"""What the closed loop reads of a path's synthesis: one interface, two constructions.

A planar path ``V = {p = 0}`` reaches the supervisory field
(:class:`controllers.fields.supervisory.SupervisoryField`), the path geometry
(:class:`controllers.geometry.path.PathGeometry`), the start checks and
validation through this interface. Two objects provide it:

* :class:`controllers.algebra.algorithm1.Synthesis`: Algorithm 1 for a
  polynomial ``p`` (module Groebner bases);
* :class:`controllers.algebra.star_paths.StarSynthesis`: a star-shaped curve
  ``|x - c| = r(theta)`` patrolled through the radial map of Proposition 1
  (the unit circle's fields pulled back; ``docs/paths.md``).

Both give exact sympy expressions in the path variables, with
``dp/dx . g = 0`` (``g`` tangent to every level set of ``p``) and
``dp/dx . f = -Lambda p`` (``Lambda >= 0``), which is all the closed loop (17)
needs for its law ``dp/dt = -F_SCALE delta Lambda p``.
"""

from __future__ import annotations

from typing import Protocol

import sympy as sp

from controllers.algebra.singular_set import DomainCertificate, SingularSet


class PathSynthesis(Protocol):
    """The fields of one planar path (``n = 2``, ``s = 1``), read-only.

    Attributes:
      variables: the two symbols ``(x, y)`` (path units).
      p: ``(p,)``: the path function, ``V = {p = 0}`` (dimensionless or path units^k).
      f: ``2 x 1`` Matrix with ``dp/dx f = -Lambda p`` (Algorithm 1's representative;
        the closed loop uses ``F_SCALE f``).
      g: ``2 x 1`` Matrix, ``dp/dx g = 0``: tangent, counterclockwise around ``{p < 0}``.
      Lambda: ``1 x 1`` Matrix, ``Lambda >= 0``.
      singular: where the field vanishes (``dp/dx`` loses rank, or the centre of the
        radial map).
      domain: the certified region ``D_V = {p^2 < c}``.
    """

    @property
    def variables(self) -> tuple[sp.Symbol, ...]:
        """The path variables."""
        ...

    @property
    def p(self) -> tuple[sp.Expr, ...]:
        """The path functions ``(p,)``."""
        ...

    @property
    def f(self) -> sp.Matrix:
        """The attracting field (``2 x 1``)."""
        ...

    @property
    def g(self) -> sp.Matrix:
        """The tangent field (``2 x 1``)."""
        ...

    @property
    def Lambda(self) -> sp.Matrix:
        """The decay matrix of ``p`` (``1 x 1``)."""
        ...

    @property
    def singular(self) -> SingularSet:
        """Where the field vanishes."""
        ...

    @property
    def domain(self) -> DomainCertificate:
        """The certified region of attraction ``D_V``."""
        ...

    @property
    def n(self) -> int:
        """Number of variables (2)."""
        ...

    @property
    def s(self) -> int:
        """Number of path functions (1)."""
        ...
