r"""Star-shaped closed paths, patrolled through the radial map of Proposition 1.

A curve ``C = {c + r(theta) (cos theta, sin theta)}`` with a smooth, positive,
``2 pi``-periodic radius

    r(theta) = a_0 + sum_{k=1}^{M} (a_k cos k theta + b_k sin k theta)     (path units)

about a centre ``c`` is closed, simple (one point per ray from ``c``) and regular
(``|dx/dtheta|^2 = r^2 + r'^2 > 0``). The radial map

    Phi(x) = (x - c) / r(theta(x)),      theta(x) = atan2(y - c_y, x - c_x),

is a homeomorphism of the plane, a diffeomorphism of ``R^2 \ {c}`` onto
``R^2 \ {0}``, and maps ``C`` onto the unit circle: the diffeomorphism of the
paper's Proposition 1, explicitly. The unit circle's fields of eq. (12) (Algorithm
1's representatives, ``f_alg = -X (|X|^2 - 1) / 2``, ``g = (-Y, X)``) pulled back by
``Phi`` (``f = DPhi^{-1} f_alg(Phi)``, ``g = DPhi^{-1} g(Phi)``) are, with
``X = x - c``, ``R^2 = |X|^2 / r^2``:

    p      = |X|^2 / r(theta)^2 - 1                  (= |Phi|^2 - 1, the circle's p pulled back)
    f      = -X p / 2                                (radial: theta stays, R'  = -R (R^2 - 1) / 2)
    g      = J X + (r'(theta) / r(theta)) X          (theta' = 1, R stays: J = [[0, -1], [1, 0]])
    Lambda = |X|^2 / r(theta)^2                      (= |Phi|^2, the circle's Lambda)

so that ``dp/dx . g = 0`` and ``dp/dx . f = -Lambda p`` hold identically (checked
symbolically by the tests), and along the closed loop (17) ``dp/dt = -2 delta
Lambda p``: for ``delta = 1`` exactly the circle's law
``p(t) = p_0 / ((1 + p_0) e^{2t} - p_0)`` (``Lambda = p + 1``). The obstacles stay
ellipses in the user's coordinates: only the path's fields are pulled back.
``c`` is the only point where the field vanishes (``g = f = 0``): the
singular set, like the origin for the circle; the domain of attraction is
``R^2 \ {c}``.

The expressions hold ``theta = atan2(Y, X)`` and the radius and its
derivatives as *program functions* ``r^(n)(theta)``
(:class:`~controllers.algebra.programs.ProgramFunction`, made by
:func:`radius_function`): sympy differentiates them by ``fdiff`` (``r^(n)' =
r^(n+1)``), so the symbolic work does not grow with ``M``; numerically each sums
its ``M`` harmonics by the rotation recurrence ``(cos (k+1)t, sin (k+1)t) =
(cos kt cos t - sin kt sin t, sin kt cos t + cos kt sin t)`` (one ``cos`` and one
``sin`` per call), in Python, numpy and C alike.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mpmath
import numpy as np
import sympy as sp

from controllers.algebra.programs import ProgramFunction
from controllers.algebra.singular_set import DomainCertificate, SingularSet


@dataclass(frozen=True)
class FourierRadius:
    """A star-shaped closed curve ``|x - c| = r(theta)`` (path units, radians).

    Attributes:
      center: ``c = (c_x, c_y)``.
      a0: the mean radius ``a_0``.
      cos: ``(a_1, ..., a_M)``.
      sin: ``(b_1, ..., b_M)`` (same length).
    """

    center: tuple[float, float]
    a0: float
    cos: tuple[float, ...]
    sin: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.cos) != len(self.sin):
            raise ValueError("FourierRadius: as many sine as cosine coefficients")

    @property
    def harmonics(self) -> int:
        """``M``, the highest harmonic."""
        return len(self.cos)

    def radius(self, theta: np.typing.ArrayLike, order: int = 0) -> np.ndarray:
        """``d^order r / dtheta^order`` at angles ``theta`` (any shape; rad -> path units)."""
        theta = np.asarray(theta, dtype=float)
        total = np.full(theta.shape, self.a0 if order == 0 else 0.0)
        for k, (a, b) in enumerate(zip(self.cos, self.sin, strict=True), start=1):
            # d^n/dt^n cos(k t) = k^n cos(k t + n pi / 2), likewise sin
            phase = k * theta + order * math.pi / 2
            total = total + k**order * (a * np.cos(phase) + b * np.sin(phase))
        return total

    def bound(self, order: int = 0) -> float:
        """An upper bound of ``|d^order r / dtheta^order|`` over all angles (coefficient sums)."""
        total = abs(self.a0) if order == 0 else 0.0
        for k, (a, b) in enumerate(zip(self.cos, self.sin, strict=True), start=1):
            total += k**order * (abs(a) + abs(b))
        return total

    def speed_bound(self) -> float:
        """An upper bound of ``|dx/dtheta| = sqrt(r^2 + r'^2)`` over the curve (path units/rad)."""
        return math.hypot(self.bound(0), self.bound(1))

    def points(self, theta: np.typing.ArrayLike) -> np.ndarray:
        """Points of the curve at angles ``theta`` ``(K,)`` -> ``(K, 2)``."""
        theta = np.asarray(theta, dtype=float)
        r = self.radius(theta)
        return np.stack(
            [self.center[0] + r * np.cos(theta), self.center[1] + r * np.sin(theta)], axis=-1
        )

    def samples(self, count: int) -> np.ndarray:
        """``count`` points of the curve at equally spaced angles from 0, ``(count, 2)``."""
        return self.points(np.linspace(0.0, 2.0 * math.pi, count, endpoint=False))

    def angles_of(self, points: np.ndarray) -> np.ndarray:
        """``theta`` of points ``(K, 2)`` seen from the centre, in ``(-pi, pi]``."""
        d = np.asarray(points, dtype=float) - np.asarray(self.center)
        return np.arctan2(d[:, 1], d[:, 0])

    def expression(self, theta: sp.Expr, order: int = 0) -> sp.Expr:
        """``d^order r / dtheta^order`` as a sympy expression of the angle ``theta``."""
        terms: list[sp.Expr] = [_number(self.a0)] if order == 0 and self.a0 != 0 else []
        quarter = order % 4
        for k, (a, b) in enumerate(zip(self.cos, self.sin, strict=True), start=1):
            cos_k, sin_k = sp.cos(k * theta), sp.sin(k * theta)
            # d^n/dt^n cos(k t) = k^n cos(k t + n pi/2), d^n/dt^n sin(k t) = k^n sin(k t + n pi/2)
            shifted_cos = (cos_k, -sin_k, -cos_k, sin_k)[quarter]
            shifted_sin = (sin_k, cos_k, -sin_k, -cos_k)[quarter]
            scale = k**order
            if a != 0:
                terms.append(_number(a * scale) * shifted_cos)
            if b != 0:
                terms.append(_number(b * scale) * shifted_sin)
        return sp.Add(*terms) if terms else sp.Integer(0)


def derivative_coefficients(
    radius: FourierRadius, order: int
) -> tuple[float, tuple[float, ...], tuple[float, ...]]:
    """``(c, alpha, beta)``: ``r^(order)(t) = c + sum_k alpha_k cos kt + beta_k sin kt``.

    ``d^n/dt^n (a cos kt + b sin kt)`` is ``k^n`` times ``(a, b)`` turned by ``n`` quarter
    turns: ``(b, -a)``, ``(-a, -b)``, ``(-b, a)``.
    """
    alpha, beta = [], []
    for k, (a, b) in enumerate(zip(radius.cos, radius.sin, strict=True), start=1):
        turned = ((a, b), (b, -a), (-a, -b), (-b, a))[order % 4]
        scale = float(k**order)
        alpha.append(turned[0] * scale)
        beta.append(turned[1] * scale)
    return (radius.a0 if order == 0 else 0.0), tuple(alpha), tuple(beta)


_RADIUS_FUNCTIONS: dict[tuple[str, int], type[ProgramFunction]] = {}
"""The program functions made so far, by curve digest and order (one class each)."""


def _digest(radius: FourierRadius) -> str:
    text = repr((radius.center, radius.a0, radius.cos, radius.sin))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def radius_function(radius: FourierRadius, order: int = 0) -> type[ProgramFunction]:
    """The program function ``t -> d^order r / dt^order (t)`` of a curve (made once).

    Its Python, numpy and C implementations sum the harmonics by the same rotation
    recurrence; ``fdiff`` is the function of the next order; ``evalf`` sums the
    series with mpmath at the requested precision (for reference computations).
    """
    key = (_digest(radius), order)
    if key in _RADIUS_FUNCTIONS:
        return _RADIUS_FUNCTIONS[key]
    constant, alpha, beta = derivative_coefficients(radius, order)
    name = f"star_r{order}_{key[0]}"
    python = _python_sum(constant, alpha, beta)
    vector = _vector_sum(constant, alpha, beta)
    source = _c_sum(name, constant, alpha, beta)

    def fdiff(self: ProgramFunction, argindex: int = 1) -> sp.Expr:
        return radius_function(radius, order + 1)(self.args[0])

    def _eval_evalf(self: ProgramFunction, prec: int) -> sp.Expr | None:
        argument = self.args[0].evalf(prec)
        if not argument.is_number:
            return None
        with mpmath.workprec(prec):
            t = mpmath.mpf(argument)
            total = mpmath.mpf(constant)
            for k, (a, b) in enumerate(zip(alpha, beta, strict=True), start=1):
                total += mpmath.mpf(a) * mpmath.cos(k * t) + mpmath.mpf(b) * mpmath.sin(k * t)
            return sp.Float(total, precision=prec)

    def reduce_ex(self: ProgramFunction, protocol: object) -> tuple[object, ...]:
        # the class is made at run time: pickle the curve and the order, not the class
        return (_applied, (radius, order, self.args))

    function = type(
        name,
        (ProgramFunction,),
        {
            "python": staticmethod(python),
            "vector": staticmethod(vector),
            "c_source": source,
            "fdiff": fdiff,
            "_eval_evalf": _eval_evalf,
            "__reduce_ex__": reduce_ex,
            "is_real": True,
            "__module__": __name__,
        },
    )
    _RADIUS_FUNCTIONS[key] = function
    return function


def _applied(radius: FourierRadius, order: int, arguments: tuple[sp.Expr, ...]) -> sp.Expr:
    """``r^(order)(arguments)``, rebuilt (unpickling an expression of a star-shaped path)."""
    return radius_function(radius, order)(*arguments)


def _python_sum(
    constant: float, alpha: tuple[float, ...], beta: tuple[float, ...]
) -> Callable[[float], float]:
    pairs = tuple(zip(alpha, beta, strict=True))
    cos, sin = math.cos, math.sin

    def value(t: float) -> float:
        c1, s1 = cos(t), sin(t)
        ck, sk = c1, s1
        total = constant
        for a, b in pairs:
            total = total + (a * ck + b * sk)
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        return total

    return value


def _vector_sum(
    constant: float, alpha: tuple[float, ...], beta: tuple[float, ...]
) -> Callable[[np.ndarray], np.ndarray]:
    pairs = tuple(zip(alpha, beta, strict=True))

    def value(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        c1, s1 = np.cos(t), np.sin(t)
        ck, sk = c1, s1
        total = np.full(t.shape, constant)
        for a, b in pairs:
            total = total + (a * ck + b * sk)
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        return total

    return value


def _c_sum(name: str, constant: float, alpha: tuple[float, ...], beta: tuple[float, ...]) -> str:
    count = len(alpha)
    if count == 0:
        return f"static double {name}(double t) {{ (void)t; return {constant!r}; }}\n"
    listed_a = ", ".join(repr(float(v)) for v in alpha)
    listed_b = ", ".join(repr(float(v)) for v in beta)
    return (
        f"static double {name}(double t) {{\n"
        f"  static const double alpha[{count}] = {{{listed_a}}};\n"
        f"  static const double beta[{count}] = {{{listed_b}}};\n"
        "  const double c1 = cos(t), s1 = sin(t);\n"
        f"  double ck = c1, sk = s1, total = {constant!r};\n"
        f"  for (int k = 0; k < {count}; k++) {{\n"
        "    total = total + (alpha[k] * ck + beta[k] * sk);\n"
        "    const double next = ck * c1 - sk * s1;\n"
        "    sk = sk * c1 + ck * s1;\n"
        "    ck = next;\n"
        "  }\n"
        "  return total;\n"
        "}\n"
    )


def _number(value: float) -> sp.Expr:
    """An exact integer when the float is one, else the float (printed exactly)."""
    return sp.Integer(int(value)) if float(value).is_integer() else sp.Float(value)


@dataclass(frozen=True)
class StarSynthesis:
    """The fields of a star-shaped path (the interface of Algorithm 1's ``Synthesis``).

    The attributes the closed loop reads
    (:class:`controllers.algebra.path_synthesis.PathSynthesis`); see the module docstring
    for the formulas.

    Attributes:
      variables: ``(x, y)``.
      p: ``(|X|^2 / r^2 - 1,)``.
      jacobian: ``dp/dx``, ``1 x 2``.
      Lambda: ``1 x 1``: ``|X|^2 / r^2``.
      f: ``2 x 1``: ``-X p / 2``.
      g: ``2 x 1``: ``J X + (r'/r) X``.
      singular: the centre ``c``.
      domain: ``D_V = {p^2 < 1}`` (exact: ``Lambda`` vanishes only at ``c``, where ``p = -1``).
      radius: the curve.
    """

    variables: tuple[sp.Symbol, ...]
    p: tuple[sp.Expr, ...]
    jacobian: sp.Matrix
    Lambda: sp.Matrix
    f: sp.Matrix
    g: sp.Matrix
    singular: SingularSet
    domain: DomainCertificate
    radius: FourierRadius

    @property
    def n(self) -> int:
        """Number of variables (2)."""
        return len(self.variables)

    @property
    def s(self) -> int:
        """Number of path functions (1)."""
        return len(self.p)


def star_synthesis(radius: FourierRadius, variables: Sequence[sp.Symbol]) -> StarSynthesis:
    """The pulled-back circle fields of a star-shaped curve (module docstring).

    Args:
      radius: the curve ``|x - c| = r(theta)`` (``r > 0`` is checked by its builder,
        :mod:`controllers.geometry.closed_curves`).
      variables: the two path symbols.
    """
    variables = tuple(variables)
    if len(variables) != 2:
        raise ValueError("a star-shaped path lives in the plane: two variables")
    x, y = variables
    cx, cy = radius.center
    X = x - _number(cx)
    Y = y - _number(cy)
    theta = sp.atan2(Y, X)
    r = radius_function(radius, 0)(theta)
    r1 = radius_function(radius, 1)(theta)
    squared = X**2 + Y**2
    p = squared / r**2 - 1
    ratio = r1 / r
    g = sp.Matrix([-Y + ratio * X, X + ratio * Y])
    f = sp.Matrix([-X * p / 2, -Y * p / 2])
    Lambda = sp.Matrix([[squared / r**2]])
    jacobian = sp.Matrix([[sp.diff(p, x), sp.diff(p, y)]])
    centre = (float(cx), float(cy))
    singular = SingularSet(
        equations=(X, Y),
        zero_dimensional=True,
        real_points=(centre,),
        exact_points=((_number(cx), _number(cy)),),
        description=(
            f"the centre ({cx:.6g}, {cy:.6g}) of the radial map (Proposition 1), where g, f "
            "and Lambda vanish"
        ),
    )
    domain = DomainCertificate(
        sp.Integer(1),
        1.0,
        "exact",
        "Lambda = |Phi|^2 vanishes only at the centre, where p = -1: D_V = {p^2 < 1}; "
        "every start but the centre converges (dp/dt = -2 delta Lambda p)",
    )
    return StarSynthesis(
        variables=variables,
        p=(p,),
        jacobian=jacobian,
        Lambda=Lambda,
        f=f,
        g=g,
        singular=singular,
        domain=domain,
        radius=radius,
    )
