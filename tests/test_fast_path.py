"""The fast paths stay exact: compiled controller vs sympy, parallel vs serial video, clearance."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import sympy as sp

from controllers.robots.c_controller import native_controller
from patrolnav_mj.mujoco.controller_setup import python_controller
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.scenarios.files import builtin_names


def _reference_field(problem, point):
    """Every field output at ``point`` from the exact expressions, in 40-digit arithmetic."""
    from controllers.fields.symbolic_field import reference_outputs

    field = problem.field
    x, y = field.synthesis.variables
    values = {x: sp.Float(point[0], 40), y: sp.Float(point[1], 40)}
    return np.array([float(sp.N(e.subs(values), 40)) for e in reference_outputs(field)])


def _points(problem, count, seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-6, 7, size=(count * 3, 2))
    if problem.obstacles:
        clear = np.min([o.w(points) for o in problem.obstacles], axis=0) > 0.05
        points = points[clear]
    return points[:count]


@pytest.mark.parametrize("name", builtin_names())
def test_compiled_and_python_fields_equal_sympy(paper_problems, name):
    problem = paper_problems[name]
    compiled = native_controller(python_controller(problem))
    if compiled is None:
        pytest.skip("no C compiler: the Python controller is used")
    for point in _points(problem, 25, seed=3):
        reference = _reference_field(problem, point)
        python = np.array(problem.field.evaluate(*point))
        native = compiled.field_values(*point)
        scale = np.abs(reference) + 1e-300
        assert np.all(np.abs(python - reference) <= 1e-12 * scale + 1e-300)
        assert np.all(np.abs(native - reference) <= 1e-12 * scale + 1e-300)


@pytest.mark.parametrize("name", builtin_names())
def test_compiled_controller_equals_python_controller(paper_problems, name):
    problem = paper_problems[name]
    python = python_controller(problem)
    compiled = native_controller(python_controller(problem))
    if compiled is None:
        pytest.skip("no C compiler: the Python controller is used")
    rng = np.random.default_rng(8)
    compared = 0
    for point in _points(problem, 400, seed=5):
        theta = rng.uniform(-np.pi, np.pi)
        python.reset()
        compiled.reset()
        expected = np.array(python.wheel_command(point[0], point[1], theta))
        got = np.array(compiled.wheel_command(point[0], point[1], theta))
        if not np.isclose(expected[2], got[2], rtol=1e-12, atol=1e-12):
            # only allowed on a decision boundary (a comparison decided by the last bit)
            values = problem.field.values(point)
            assert abs(values.phi) < 1e-9 * (1 + np.linalg.norm(values.grad_phi))
            continue
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
        compared += 1
    assert compared > 300


def test_chassis_clearance_equals_the_all_geoms_minimum(paper_problems, mujoco_runs):
    from patrolnav_mj.mujoco.contacts import CLEARANCE_RANGE
    from patrolnav_mj.mujoco.contacts import clearance as _clearance

    result = mujoco_runs["paper-fig4"]
    model, scene = result.scene.model, result.scene
    data = mujoco.MjData(model)
    for qpos in result.qpos[::200]:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        every = min(
            mujoco.mj_geomDistance(model, data, g, o, CLEARANCE_RANGE, None)
            for g in scene.robot_geoms
            for o in scene.obstacle_geoms
        )
        assert _clearance(model, data, scene) == pytest.approx(every, abs=1e-9)


def test_parallel_render_gives_the_serial_frames(paper_problems, tmp_path):
    from patrolnav_mj.scenarios.render_settings import RenderSettings
    from patrolnav_mj.video import gl
    from patrolnav_mj.video.render import render_video
    from tests.test_render import decode

    if not gl.probe("egl") and not gl.probe("osmesa"):
        pytest.skip("no OpenGL backend")
    problem = paper_problems["paper-fig2"]
    result = rollout(problem, duration=5.0, record_states=True)
    settings = RenderSettings(width=160, height=120, fps=30)
    render_video(problem, tmp_path / "serial.mp4", settings, rollout_result=result, workers=1)
    render_video(problem, tmp_path / "parallel.mp4", settings, rollout_result=result, workers=2)
    _, serial = decode(tmp_path / "serial.mp4")
    _, parallel = decode(tmp_path / "parallel.mp4")
    assert len(serial) == len(parallel) == 150
    difference = np.abs(serial.astype(int) - parallel.astype(int)).mean(axis=(1, 2, 3))
    assert difference.max() < 2.0  # encoder noise only
    # order: every parallel frame is closest to the serial frame of the same index
    for k in range(0, 150, 15):
        distances = [
            np.abs(parallel[k].astype(int) - serial[j].astype(int)).mean() for j in range(150)
        ]
        assert int(np.argmin(distances)) in (k - 1, k, k + 1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["parallel.mp4", "serial.mp4"]


@pytest.mark.parametrize("index", [0, 9, 20, 33, 46])
def test_compiled_and_python_rollouts_are_bit_identical(index):
    """Same field program, same arithmetic: sliding-heavy runs end alike, bit for bit.

    (The C and the Python controllers were only equal to 1e-12 per command; the
    rounding differences grew along sliding runs until one ended stuck and the other
    not. Negative control: the 15-digit floats of sympy's own Python printer give a
    field that differs from the C one.)
    """
    from patrolnav_mj.scenarios.families import sliding_trap_family
    from patrolnav_mj.scenarios.validation import validated_problem

    scene = sliding_trap_family(duration_s=8.0)[index]
    problem = validated_problem(scene, source=scene.name)
    compiled = (
        rollout(problem, native=True) if native_controller(python_controller(problem)) else None
    )
    if compiled is None:
        pytest.skip("no C compiler: the Python controller is used")
    python = rollout(problem, native=False)
    assert np.array_equal(compiled.positions, python.positions)
    assert np.array_equal(compiled.wheel_commands, python.wheel_commands)
    native = native_controller(python_controller(problem))
    field = problem.field
    rng = np.random.default_rng(index)
    points = rng.uniform(-3, 6, size=(300, 2))
    exact = [np.array_equal(np.array(field.evaluate(*q)), native.field_values(*q)) for q in points]
    assert all(exact)
    from controllers.fields.symbolic_field import reference_outputs

    lambdified = sp.lambdify(field.synthesis.variables, reference_outputs(field), "math")
    assert not all(
        np.array_equal(np.array(lambdified(*q)), native.field_values(*q)) for q in points
    )
