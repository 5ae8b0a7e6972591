"""The field (17) from the path program and the scenario's data.

Independent checks: the exact sympy field (``beta = sum 1/w_i`` differentiated by
sympy, :mod:`controllers.fields.symbolic_field`) evaluated with 30 digits; central
differences of the field's own scalar outputs; the compiled C composition bit for
bit. Negative controls: an obstacle moved by 1e-6 in the data, a gradient of the
wrong sign, a program built for another path.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp

from controllers.algebra.algorithm1 import synthesize
from controllers.algebra.star_paths import star_synthesis
from controllers.fields import path_program as programs
from controllers.fields.field_composition import FIELD_HEADER, FIELD_OUTPUTS, scalar_field
from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import Out
from controllers.fields.symbolic_field import reference_outputs
from controllers.geometry.closed_curves import curve_from_waypoints
from controllers.geometry.obstacles import Ellipse

X, Y = sp.symbols("x y", real=True)
WAYPOINTS = [(3, 0), (2, 2), (0, 2.5), (-2, 1.5), (-3, -0.5), (-1, -2), (1.5, -1.5)]


def _syntheses():
    polynomials = {
        "circle": X**2 + Y**2 - 1,
        "ellipse": X**2 / 9 + Y**2 / 4 - 1,
        "quartic": X**4 / 16 + Y**4 - 1,
    }
    found = {name: synthesize([p], (X, Y)) for name, p in polynomials.items()}
    found["waypoints"] = star_synthesis(curve_from_waypoints(WAYPOINTS, None), (X, Y))
    return found


@pytest.fixture(scope="module")
def syntheses():
    return _syntheses()


def _obstacles(rng, count):
    found = []
    for index in range(count):
        a, b = sorted(rng.uniform(0.2, 0.7, 2), reverse=True)
        center = rng.uniform(-3.5, 3.5, 2)
        found.append(Ellipse.from_axes(f"W{index}", center, (a, b), rng.uniform(-3, 3)))
    found.append(Ellipse.from_expression("Wexact", "(x - 4)^2/0.25 + (y + 1)^2/0.09 - 1", (X, Y)))
    return found


OPTIONS = {
    "paper": {"u_p": 1.0},
    "reverse": {"u_p": -0.7, "delta": 2.5},
    "speed": {"speed": 1.3},
    "polynomial delta": {"u_p": 0.5, "delta": "1 + x^2/10"},
    "paper rule": {"u_p": 1.0, "rule": "rule14"},
    "no avoidance": {"u_p": 1.0, "avoidance": False},
}


def _points(field, rng, count):
    points = rng.uniform(-4.5, 4.5, (count * 4, 2))
    clear = np.min([o.w(points) for o in field.obstacles], axis=0) > 0.05
    return points[clear][:count]


def _exact(field, point):
    expressions = reference_outputs(field)
    values = {X: sp.Float(point[0], 30), Y: sp.Float(point[1], 30)}
    return np.array([float(sp.N(e.subs(values), 30)) for e in expressions])


@pytest.mark.parametrize("path", ["circle", "ellipse", "quartic", "waypoints"])
@pytest.mark.parametrize("option", list(OPTIONS))
def test_the_composed_field_is_the_exact_symbolic_field(syntheses, path, option):
    rng = np.random.default_rng(abs(hash((path, option))) % 2**32)
    obstacles = _obstacles(rng, 2)
    field = SupervisoryField(syntheses[path], obstacles, **OPTIONS[option])
    for point in _points(field, rng, 4):
        exact = _exact(field, point)
        found = np.array(field.evaluate(*point))
        assert np.all(np.abs(found - exact) <= 1e-10 * (1 + np.abs(exact))), dict(
            zip(FIELD_OUTPUTS, found - exact, strict=True)
        )
    # negative control: an obstacle moved by 1e-6 in the data is seen
    if field.shield_weights:
        moved = field.data.copy()
        moved[len(FIELD_HEADER)] += 1e-6  # the first obstacle's centre
        point = _points(field, rng, 1)[0]
        exact = _exact(field, point)
        shifted = np.array(scalar_field(field.program, moved)(*point))
        assert np.any(np.abs(shifted - exact) > 1e-10 * (1 + np.abs(exact)))


@pytest.mark.parametrize("path", ["ellipse", "waypoints"])
def test_the_gradients_are_central_differences_of_the_values(syntheses, path):
    rng = np.random.default_rng(4)
    field = SupervisoryField(syntheses[path], _obstacles(rng, 3), u_p=1.0)
    pairs = [
        (Out.PHI, Out.DPHI_X, Out.DPHI_Y),
        (Out.BETA, Out.DBETA_X, Out.DBETA_Y),
        (Out.SHIELD, Out.DSHIELD_X, Out.DSHIELD_Y),
        (Out.P, Out.DP_X, Out.DP_Y),
    ]
    step = 1e-6
    for x, y in _points(field, rng, 10):
        here = field.evaluate(x, y)
        for value, dx, dy in pairs:
            numeric_x = (
                field.evaluate(x + step, y)[value] - field.evaluate(x - step, y)[value]
            ) / (2 * step)
            numeric_y = (
                field.evaluate(x, y + step)[value] - field.evaluate(x, y - step)[value]
            ) / (2 * step)
            scale = 1 + abs(here[dx]) + abs(here[dy])
            assert abs(numeric_x - here[dx]) <= 1e-5 * scale
            assert abs(numeric_y - here[dy]) <= 1e-5 * scale
            # negative control: the wrong sign is caught (where the gradient is not tiny)
            if abs(here[dx]) > 1e-3 * scale:
                assert abs(numeric_x + here[dx]) > 1e-5 * scale


def test_the_vector_evaluation_is_the_scalar_one(syntheses):
    rng = np.random.default_rng(9)
    for options in OPTIONS.values():
        field = SupervisoryField(syntheses["quartic"], _obstacles(rng, 3), **options)
        points = _points(field, rng, 50)
        batch = field.batch(points)
        scalar = np.array([field.evaluate(*point) for point in points])
        np.testing.assert_allclose(batch, scalar, rtol=1e-13, atol=1e-300)


def test_one_program_per_path_whatever_the_obstacles_and_gains(syntheses):
    rng = np.random.default_rng(2)
    synthesis = syntheses["ellipse"]
    fields = [
        SupervisoryField(synthesis, _obstacles(rng, count), **options)
        for count, options in [(1, {}), (3, {"u_p": -2.0, "delta": 3.0}), (2, {"speed": 0.5})]
    ]
    fields.append(SupervisoryField(synthesis, (), u_p=1.0, rule="rule14"))
    assert len({id(field.program) for field in fields}) == 1
    # the same path synthesised again (a new object) finds the program by its text
    again = synthesize([X**2 / 9 + Y**2 / 4 - 1], (X, Y))
    assert again is not synthesis
    assert SupervisoryField(again, (), u_p=1.0).program is fields[0].program
    # negative controls: a polynomial delta and another path are other programs
    polynomial = SupervisoryField(synthesis, (), u_p=1.0, delta="1 + y^2")
    other = SupervisoryField(syntheses["circle"], (), u_p=1.0)
    assert polynomial.program is not fields[0].program
    assert other.program is not fields[0].program
    assert other.program.key != fields[0].program.key


def test_the_program_cache_is_bounded(syntheses, monkeypatch):
    monkeypatch.setattr(programs, "CACHE_SIZE", 2)
    monkeypatch.setattr(programs, "_CACHE", type(programs._CACHE)())
    monkeypatch.setattr(programs, "_BY_OBJECT", type(programs._BY_OBJECT)())
    for name in ("circle", "ellipse", "quartic"):
        programs.path_program(syntheses[name])
    assert len(programs._CACHE) == 2 and len(programs._BY_OBJECT) == 2
    first = programs.path_program(syntheses["circle"])  # evicted: built again, still right
    assert math.isclose(first.compiled.scalar(1.0, 0.0)[8], 0.0, abs_tol=1e-15)


def test_the_compiled_composition_is_the_python_one_bit_for_bit(syntheses):
    from controllers.robots.c_controller import native_controller
    from controllers.robots.differential_drive import DifferentialDrive, PatrolController

    rng = np.random.default_rng(6)
    libraries = {}
    for path in ("ellipse", "waypoints"):
        for name, options in OPTIONS.items():
            field = SupervisoryField(syntheses[path], _obstacles(rng, 2), **options)
            controller = PatrolController(
                field, DifferentialDrive(0.05, 0.3, 40.0), offset=0.1, speed_cap=1.5
            )
            native = native_controller(controller)
            if native is None:
                pytest.skip("no C compiler")
            libraries[path, name] = native.library._name
            for x, y in rng.uniform(-4, 4, (200, 2)):
                assert np.array_equal(native.field_values(x, y), np.array(field.evaluate(x, y)))
    # one library per path program: the options other than a polynomial delta share it
    for path in ("ellipse", "waypoints"):
        shared = {libraries[path, name] for name in OPTIONS if name != "polynomial delta"}
        assert len(shared) == 1
        assert libraries[path, "polynomial delta"] not in shared
    assert libraries["ellipse", "paper"] != libraries["waypoints", "paper"]


def test_a_sweep_on_one_path_runs_algorithm1_once(monkeypatch):
    from controllers.scenario import resolved
    from patrolnav_mj.scenarios.files import load_builtin

    calls = []
    original = resolved.synthesize

    def counted(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(resolved, "synthesize", counted)
    monkeypatch.setattr(resolved, "_PATHS", type(resolved._PATHS)())
    base = load_builtin("paper-fig4")
    problems = [
        resolved.resolve(
            dataclasses.replace(base, control=dataclasses.replace(base.control, u_p=u_p))
        )
        for u_p in (0.5, 1.0, 2.0)
    ]
    assert len(calls) == 1
    assert problems[0].synthesis is problems[2].synthesis
    assert problems[0].field.program is problems[2].field.program
    # negative control: another path is synthesised
    path = dataclasses.replace(base.path, expressions=("x^2/4 + y^2 - 1",))
    resolved.resolve(dataclasses.replace(base, path=path, obstacles=()))
    assert len(calls) == 2


def test_long_coefficients_read_the_same_double_in_python_and_c():
    """A coefficient of 19 digits is a rational beyond 2^53: both programs read one double.

    (An adversarial probe found the C printer's ``p.0/q.0`` rounding p, q and the quotient
    while Python divides the integers exactly: 2000 of 2000 points differed.)
    """
    from controllers.algebra.programs import number_literal
    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.controller_setup import python_controller
    from patrolnav_mj.scenarios.files import scenario_from_document
    from patrolnav_mj.scenarios.validation import validated_problem

    p, q = 3333333333333333333, 10**19  # 0.3333333333333333333 in lowest terms
    # negative control: dividing the rounded integers is not the rounded quotient
    assert float(p) / float(q) != float(sp.Rational(p, q))
    assert float(number_literal(sp.Rational(p, q))) == float(sp.Rational(p, q))
    assert number_literal(sp.Rational(1, 3)) == repr(1 / 3)
    assert number_literal(sp.Integer(7)) is None  # small integers print as themselves
    document = {
        "name": "long",
        "path": {"expressions": ["0.1234567890123456789*x^2 + 0.3333333333333333333*y^2 - 1"]},
        "control": {"u_p": 1.0},
        "start": {"x": 5.0, "y": 0.0},
    }
    problem = validated_problem(scenario_from_document(document))
    native = native_controller(python_controller(problem))
    if native is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-8, 8, (500, 2)):
        assert np.array_equal(np.array(problem.field.evaluate(x, y)), native.field_values(x, y))


@pytest.mark.parametrize(
    ("where", "point", "options"),
    [
        ("on the boundary of W1 (w = 0)", (3.0, 0.0), {}),
        ("far away", (1e154, 0.0), {}),
        ("at the singular point, speed law", (0.0, 0.0), {"speed": 1.0}),
    ],
)
def test_special_points_give_ieee_values_not_exceptions(where, point, options):
    """Python raised ZeroDivisionError/OverflowError where the C gives inf or nan."""
    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.controller_setup import python_controller
    from patrolnav_mj.scenarios.files import scenario_from_document
    from patrolnav_mj.scenarios.validation import validated_problem

    document = {
        "name": "special",
        "path": {"expressions": ["x^2 + y^2 - 1"]},
        "control": options or {"u_p": 1.0},
        "start": {"x": 2.0, "y": 2.0},
        "obstacles": [{"name": "W1", "w": "(x-3.5)^2 + y^2 - 0.25"}],
    }
    problem = validated_problem(scenario_from_document(document))
    values = np.array(problem.field.evaluate(*point))  # no exception
    assert not np.isfinite(values).all(), where
    controller = python_controller(problem)
    controller.wheel_command(point[0], point[1], 0.0)  # no exception either
    native = native_controller(python_controller(problem))
    if native is not None:
        compiled = native.field_values(*point)
        assert np.array_equal(np.isfinite(values), np.isfinite(compiled)), where
        finite = np.isfinite(values)
        np.testing.assert_allclose(values[finite], compiled[finite], rtol=1e-12)
