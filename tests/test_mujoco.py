"""MuJoCo rollouts: contacts from MuJoCo's own data, reaching, patrolling, determinism, stops."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from controllers.scenario.resolved import resolve
from controllers.sim.kinematic import run_kinematic
from patrolnav_mj.mujoco.rollout import rollout
from tests.helpers import orbit_distance

PAPER = ["paper-fig1", "paper-fig2", "paper-fig3", "paper-fig4"]
ORBIT_BOUND_M = 0.25
"""Stated bound: MuJoCo's controlled point stays this close to the kinematic orbit (m)."""


def _replayed_contacts(result):
    """Robot-obstacle contacts found by replaying every recorded state through mj_forward
    and reading MuJoCo's contact list by geom *name* (independent of the rollout's table)."""
    model = result.scene.model
    data = mujoco.MjData(model)
    found = 0
    for qpos in result.qpos:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        for contact in data.contact[: data.ncon]:
            pair = {
                mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or ""
                for g in contact.geom
            }
            if any(n.startswith("obstacle_") for n in pair) and pair & {
                "chassis", "left_wheel_tyre", "right_wheel_tyre", "front_caster", "rear_caster"
            }:  # fmt: skip
                found += 1
    return found


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_in_mujoco(mujoco_runs, paper_runs, name):
    result = mujoco_runs[name]
    metrics = result.metrics
    assert metrics.status == "ok", metrics.message
    assert not metrics.collided and metrics.contact_steps == 0 and result.contacts == []
    assert _replayed_contacts(result) == 0
    assert metrics.reached_path
    assert metrics.patrol_speed_mean == pytest.approx(1.0, rel=0.05)
    kinematic = paper_runs[name].trajectory
    times = np.union1d(np.linspace(0, 2e-3, 20_000), np.linspace(0, 20, 100_000))
    times = np.union1d(times, [e.t for e in kinematic.events])
    assert orbit_distance(result.positions, kinematic.state_at(times), spacing=2e-3) < ORBIT_BOUND_M


def test_negative_control_without_avoidance_produces_contacts(paper_problems):
    problem = resolve(paper_problems["paper-fig2"].scenario, avoidance=False)
    result = rollout(problem, duration=6.0, record_states=True)
    assert result.metrics.collided and result.metrics.contact_steps > 0
    assert result.metrics.first_contact_s is not None and result.metrics.first_contact_s < 2.0
    assert result.contacts[0][1:3] in {
        (a, "obstacle_W1")
        for a in ("chassis", "left_wheel_tyre", "right_wheel_tyre", "front_caster")
    } | {
        ("obstacle_W1", b)
        for b in ("chassis", "left_wheel_tyre", "right_wheel_tyre", "front_caster")
    }
    assert _replayed_contacts(result) > 0  # the independent replay sees them too


def test_two_rollouts_are_bit_identical(paper_problems):
    problem = paper_problems["paper-fig4"]
    first = rollout(problem, duration=3.0, record_states=True)
    second = rollout(problem, duration=3.0, record_states=True)
    assert np.array_equal(first.qpos, second.qpos)
    assert np.array_equal(first.positions, second.positions)
    assert first.metrics == second.metrics


def test_dm_control_environment_matches_the_fast_loop_bit_for_bit(paper_problems):
    from patrolnav_mj.mujoco.env import load, paper_policy

    problem = paper_problems["paper-fig4"]
    environment = load(problem)
    policy = paper_policy(environment)
    time_step = environment.reset()
    positions = [environment.physics.control_point()]
    for _ in range(750):
        time_step = environment.step(policy(time_step))
        positions.append(environment.physics.control_point())
    fast = rollout(problem, duration=1.5)
    assert np.array_equal(np.array(positions), fast.positions)


def test_environment_spec_observations_and_reward(paper_problems):
    from patrolnav_mj.mujoco.env import load

    environment = load(paper_problems["paper-fig2"])
    spec = environment.action_spec()
    assert spec.shape == (2,) and spec.maximum[0] == 50.0
    time_step = environment.reset()
    observation = time_step.observation
    assert set(observation) == {
        "position",
        "heading",
        "p",
        "beta",
        "wheel_speeds",
        "path",
        "obstacles",
    }
    np.testing.assert_allclose(observation["position"], [5.0, 0.0], atol=1e-6)
    assert observation["p"][0] == pytest.approx(24.0, abs=1e-4)
    assert observation["beta"][0] == pytest.approx(8.0, rel=1e-3)  # 1 / w1(5, 0) = 1 / 0.125
    time_step = environment.step(np.zeros(2))
    # reward: progress (0 at rest, off the path) minus min(distance, 2): the first-order
    # distance |r^2 - 1| / (2 r) = 2.4 m at r = 5 (docs/learning.md)
    assert time_step.reward == pytest.approx(-2.0)
    assert environment.physics.robot_obstacle_contacts() == []
    assert environment.physics.clearance() > 0


def test_stuck_robot_is_reported(paper_problems):
    scenario = paper_problems["paper-fig1"].scenario
    slow = dataclasses.replace(
        scenario, robot=dataclasses.replace(scenario.robot, max_wheel_speed=0.2)
    )
    result = rollout(resolve(slow), duration=6.0)
    assert result.metrics.status == "stuck"
    assert "moved" in result.metrics.message
    assert result.t[-1] < 6.0  # stopped early


def test_unstable_simulation_is_reported(paper_problems, monkeypatch, tmp_path):
    from controllers.robots.differential_drive import PatrolController

    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here

    def broken(self, x, y, theta, wheels=(0.0, 0.0)):
        return float("nan"), float("nan"), 1.0

    monkeypatch.setattr(PatrolController, "wheel_command", broken)
    result = rollout(paper_problems["paper-fig1"], duration=2.0, native=False)
    assert result.metrics.status == "unstable"
    assert "MuJoCo warning" in result.metrics.message or "non-finite" in result.metrics.message


def test_invalid_starts_end_the_run_with_a_reason(paper_problems):
    scenario = paper_problems["paper-fig2"].scenario
    inside = dataclasses.replace(scenario, start=dataclasses.replace(scenario.start, x=3.5, y=0.0))
    result = rollout(resolve(inside))
    assert (
        result.metrics.status == "invalid_start"
        and "inside obstacle 'W1'" in result.metrics.message
    )
    singular = dataclasses.replace(
        scenario, start=dataclasses.replace(scenario.start, x=0.0, y=0.001)
    )
    result = rollout(resolve(singular))
    assert result.metrics.status == "invalid_start" and "singular set" in result.metrics.message


def test_mujoco_orbit_matches_kinematic_unicycle_heading_convention(paper_problems):
    # the robot starts facing along the initial field (auto heading)
    problem = paper_problems["paper-fig3"]
    run = run_kinematic(problem, duration=0.001)
    ux, uy = run.trajectory.velocities[0]
    assert problem.start_heading == pytest.approx(np.arctan2(uy, ux))


def test_compiled_and_python_controllers_give_the_same_run(paper_problems):
    # the two implementations agree to 1e-12 per command; over a run the orbit matches closely
    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.controller_setup import python_controller

    problem = paper_problems["paper-fig4"]
    if native_controller(python_controller(problem)) is None:
        pytest.skip("no C compiler: only the Python controller exists here")
    compiled = rollout(problem, duration=4.0, native=True)
    python = rollout(problem, duration=4.0, native=False)
    assert compiled.native and not python.native
    assert np.max(np.abs(compiled.positions - python.positions)) < 1e-6
    assert compiled.metrics.contact_steps == python.metrics.contact_steps == 0


def test_contact_sensor_agrees_with_the_contact_list(paper_problems):
    # the rollout counts collisions with MuJoCo's contact sensor; the negative control's
    # contact steps equal those found by scanning MuJoCo's contact list after every step
    from patrolnav_mj.mujoco.controller_setup import set_initial_state

    problem = resolve(paper_problems["paper-fig2"].scenario, avoidance=False)
    result = rollout(problem, duration=3.0, record_states=True)
    model = result.scene.model
    data = mujoco.MjData(model)
    set_initial_state(result.scene, data, problem)
    scanned = 0
    for k in range(len(result.t) - 1):
        data.qpos[:] = result.qpos[k]
        data.qvel[:] = result.qvel[k]
        data.ctrl[:] = result.wheel_commands[k]
        mujoco.mj_step(model, data)
        robot, obstacles = set(result.scene.robot_geoms), set(result.scene.obstacle_geoms)
        if any(
            (int(c.geom[0]) in robot and int(c.geom[1]) in obstacles)
            or (int(c.geom[1]) in robot and int(c.geom[0]) in obstacles)
            for c in data.contact[: data.ncon]
        ):
            scanned += 1
    assert scanned == result.metrics.contact_steps > 0


def test_environment_reads_the_model_sensors_and_they_match_the_state(paper_problems):
    """The sensors of models/robot.xml, read by name, equal MuJoCo's own state arrays."""
    import math

    from patrolnav_mj.mujoco.env import load, paper_policy

    environment = load(paper_problems["paper-fig2"])
    policy = paper_policy(environment)
    time_step = environment.reset()
    physics = environment.physics
    scene = physics.scene
    for _ in range(200):
        time_step = environment.step(policy(time_step))
    data = physics.data
    site = data.site_xpos[scene.control_site][:2]
    np.testing.assert_allclose(physics.control_point(), site, rtol=0, atol=1e-12)
    xmat = data.xmat[scene.base_body]
    assert physics.heading() == pytest.approx(math.atan2(xmat[3], xmat[0]), abs=1e-12)
    qvel = data.qvel
    expected = [qvel[scene.left_joint_dof], qvel[scene.right_joint_dof]]
    np.testing.assert_allclose(physics.wheel_speeds(), expected, rtol=0, atol=1e-12)
    # the base velocity sensor against a finite difference of the base position
    before = np.array(data.xpos[scene.base_body][:2])
    velocity = physics.base_velocity()
    environment.step(policy(time_step))
    after = np.array(data.xpos[scene.base_body][:2])
    dt = physics.model.opt.timestep
    np.testing.assert_allclose((after - before) / dt, velocity, atol=0.02)
    assert np.linalg.norm(velocity) > 0.1  # moving: the comparison is not 0 == 0
