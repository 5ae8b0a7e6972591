"""Your own robot (issue 25): ``[robot] mjcf``, the inference, the scene, the runs, the errors.

The three test robots of ``tests/robots/`` were written for these tests, independently of
``models/robot.xml`` (their headers list how they differ and their known values).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from controllers.scenario.config import RobotConfig, Scenario
from controllers.sim.outcome import outcome
from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.mujoco.scene import build_scene
from patrolnav_mj.robots.config import configured
from patrolnav_mj.robots.inference import infer
from patrolnav_mj.scenarios.files import dump_scenario, load_builtin, load_scenario, parse_scenario
from patrolnav_mj.scenarios.validation import validated_problem

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "tests" / "robots"
SHIPPED = ROOT / "models" / "robot.xml"

# file, hints, known: radius, track, footprint R, wheel-speed limit, heading in the base frame
KNOWN = {
    "sideways": (
        {"forward": "-y"},
        (0.05, 0.24, math.hypot(0.135, 0.05), 20.0, (0.0, -1.0, 0.0)),
    ),
    "backwards": ({}, (0.045, 0.22, 0.13, 35.0, (0.0, 1.0, 0.0))),
    "skid4": ({}, (0.035, 0.2, 0.035 + math.hypot(0.06, 0.1), 30.0, (1.0, 0.0, 0.0))),
    "motorbot": ({}, (0.038, 0.18, math.hypot(0.12, 0.1), 25.0, (1.0, 0.0, 0.0))),
}


def own(name: str) -> RobotConfig:
    """The test robot ``name`` as a configured ``[robot]`` section."""
    hints, _ = KNOWN[name]
    robot = RobotConfig(mjcf=str(ROBOTS / f"{name}.xml"), **hints)
    return configured(robot, folder=None, given=set())


def with_robot(scene: str, robot: RobotConfig, **changes: object) -> Scenario:
    return dataclasses.replace(load_builtin(scene), robot=robot, **changes)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_inference_matches_the_known_values(name: str) -> None:
    hints, (radius, track, footprint, limit, forward) = KNOWN[name]
    layout = infer(str(ROBOTS / f"{name}.xml"), **hints)  # type: ignore[arg-type]
    assert layout.wheel_radius == pytest.approx(radius, abs=1e-12)
    assert layout.track_width == pytest.approx(track, abs=1e-12)
    assert layout.footprint_radius == pytest.approx(footprint, rel=1e-4)
    assert layout.footprint_radius >= footprint - 1e-12  # sampled reaches are padded outwards
    assert layout.max_wheel_speed == pytest.approx(limit)
    assert layout.forward == pytest.approx(forward, abs=1e-12)
    assert not layout.canonical
    assert layout.skid_steer == (name == "skid4")


def test_the_known_conventions_are_read() -> None:
    sideways = infer(str(ROBOTS / "sideways.xml"), forward="-y")
    assert [(w.joint, w.flip, w.gear) for w in sideways.wheels] == [
        ("port_axle", False, 2.0),
        ("starboard_axle", True, 2.0),
    ]
    assert (sideways.timestep, sideways.integrator) == (0.005, "euler")
    assert sideways.axle_centre == pytest.approx((0.0, 0.01, 0.0))
    backwards = infer(str(ROBOTS / "backwards.xml"))
    assert all(w.flip and w.gear == -1.0 for w in backwards.wheels)
    assert [w.joint for w in backwards.left] == ["hinge_b"]  # -x is left when heading +y
    skid = infer(str(ROBOTS / "skid4.xml"))
    assert [w.joint for w in skid.left] == ["fl_j", "rl_j"]
    assert [w.joint for w in skid.right] == ["fr_j", "rr_j"]
    motors = infer(str(ROBOTS / "motorbot.xml"))
    assert all(w.motor for w in motors.wheels)
    for w in motors.wheels:  # the loop: J_eff / (4 dt), the motor's own torque limit
        wheel_inertia = 0.12 * (3 * 0.038**2 + 4 * 0.038 * 0.008) / 12 + 0.0001  # approx.
        effective = 1.78 * 0.038**2 / 2 + wheel_inertia
        assert w.kv == pytest.approx(effective / (4 * 0.002), rel=0.05)
        assert w.force_limit == 0.3


def test_a_torque_motor_runs_behind_its_stated_wheel_speed_loop() -> None:
    scene = build_scene(validated_problem(with_robot("paper-fig2", own("motorbot"))))
    model, actuator = scene.model, scene.left_actuator
    layout = infer(str(ROBOTS / "motorbot.xml"))
    k = layout.left[0].kv
    assert model.actuator_biastype[actuator] == mujoco.mjtBias.mjBIAS_AFFINE
    assert model.actuator_gainprm[actuator, 0] == pytest.approx(k)
    assert model.actuator_biasprm[actuator, 2] == pytest.approx(-k)
    assert list(model.actuator_forcerange[actuator]) == [-0.3, 0.3]
    assert list(model.actuator_ctrlrange[actuator]) == [-25.0, 25.0]


def test_the_shipped_robot_is_inferred_exactly() -> None:
    layout = infer(str(SHIPPED))
    shipped = RobotConfig()
    assert layout.canonical
    assert layout.wheel_radius == shipped.wheel_radius
    assert layout.track_width == shipped.track_width
    assert layout.footprint_radius == shipped.footprint_radius
    assert layout.max_wheel_speed == shipped.max_wheel_speed
    robot = configured(RobotConfig(mjcf=str(SHIPPED)), folder=None, given=set())
    assert dataclasses.replace(robot, mjcf=None) == shipped


def test_the_shipped_robot_through_the_new_path_is_bit_for_bit() -> None:
    base = load_builtin("paper-fig4")
    robot = configured(RobotConfig(mjcf=str(SHIPPED)), folder=None, given=set())
    problems = [
        validated_problem(dataclasses.replace(base, duration_s=3.0)),
        validated_problem(dataclasses.replace(base, duration_s=3.0, robot=robot)),
    ]
    scenes = [build_scene(p, visuals=False) for p in problems]
    for field in ("body_mass", "geom_size", "geom_pos", "actuator_gainprm", "dof_damping"):
        assert np.array_equal(getattr(scenes[0].model, field), getattr(scenes[1].model, field))
    runs = [rollout(p) for p in problems]
    for field in ("t", "positions", "headings", "wheel_commands", "sigma", "min_w"):
        assert np.array_equal(getattr(runs[0], field), getattr(runs[1], field)), field
    assert runs[0].metrics == dataclasses.replace(runs[1].metrics)


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_each_robot_patrols_paper_fig4_without_contact(name: str) -> None:
    result = rollout(validated_problem(with_robot("paper-fig4", own(name))))
    assert result.metrics.contact_steps == 0
    assert not result.metrics.collided
    verdict = outcome(result.metrics)
    assert verdict.ok, verdict.message


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["paper-fig1", "paper-fig2", "paper-fig3", "paper-fig4"])
@pytest.mark.parametrize("name", sorted(KNOWN))
def test_each_robot_patrols_the_paper_scenes(name: str, scene: str) -> None:
    result = rollout(validated_problem(with_robot(scene, own(name))))
    assert result.metrics.contact_steps == 0
    assert outcome(result.metrics).ok


def test_the_scene_carries_the_robot_and_its_collision_bits(tmp_path: Path) -> None:
    text = (ROBOTS / "backwards.xml").read_text()
    file = tmp_path / "bits.xml"
    file.write_text(
        text.replace(
            'name="drum" type="cylinder"', 'name="drum" contype="2" conaffinity="2" type="cylinder"'
        )
    )
    robot = configured(RobotConfig(mjcf=str(file)), folder=None, given=set())
    scene = build_scene(validated_problem(with_robot("paper-fig2", robot)), visuals=False)
    model = scene.model
    for geom in scene.obstacle_geoms:
        assert model.geom_contype[geom] & 2 and model.geom_conaffinity[geom] & 2
    assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, scene.robot_geoms[0]) == "robot/drum"
    assert model.opt.timestep == 0.004
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICIT
    skid = build_scene(validated_problem(with_robot("paper-fig2", own("skid4"))), visuals=False)
    assert skid.model.actuator_trntype[skid.left_actuator] == mujoco.mjtTrn.mjTRN_TENDON
    assert skid.model.neq == 2  # each side's wheels turn together


def test_a_scenario_file_names_its_robot_relative_to_itself(tmp_path: Path) -> None:
    (tmp_path / "bot.xml").write_text((ROBOTS / "backwards.xml").read_text())
    text = dump_scenario(load_builtin("paper-fig2"))
    start = text.index("[robot]")
    end = text.index("[render]")
    file = tmp_path / "mine.toml"
    file.write_text(text[:start] + '[robot]\nmjcf = "bot.xml"\noffset = 0.05\n\n' + text[end:])
    scenario = load_scenario(str(file))
    assert scenario.robot.mjcf == str((tmp_path / "bot.xml").resolve())
    assert (scenario.robot.wheel_radius, scenario.robot.offset) == (0.045, 0.05)
    assert parse_scenario(dump_scenario(scenario)) == scenario  # absolute path written back


def _variant(tmp_path: Path, name: str, old: str, new: str) -> str:
    text = (ROBOTS / f"{name}.xml").read_text()
    assert old in text
    file = tmp_path / f"{name}-variant.xml"
    file.write_text(text.replace(old, new))
    return str(file)


def test_patrolnav_robot_prints_what_it_inferred_and_measured(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["robot", str(ROBOTS / "skid4.xml")]) == 0
    out = capsys.readouterr().out
    assert "radius r = 0.035 m, track b = 0.2 m (skid-steer)" in out
    assert "effective track" in out and "guarantee:  in paper-fig4" in out
    assert main(["robot", str(ROBOTS / "sideways.xml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ambiguous heading" in err
    assert main(["robot", str(ROBOTS / "sideways.xml"), "--forward=-y"]) == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(KNOWN))
def test_each_robot_in_a_generated_family_never_touches_an_obstacle(name: str) -> None:
    """Eight random scenarios (``random_scenarios``, 20 s): no contact, no W_i entered, and
    every run that is not ok was predicted so by ``validate --predict``'s drive model.

    Measured (0.4.1): every run ok, but motorbot on seed 0: the path not reached in 20 s,
    no contact, and predicted so. The cause is the law, not the robot: far from the path
    the paper's avoidance term ``K`` (15x ``F0`` at the start) turns every robot round the
    level set ``p ~ 230`` until ``phi`` changes sign (the built-in robot too, for 8 s;
    it reaches the path at 11.7 s); motorbot, 0.7 m/s at the top, arrives at 20 s.
    """
    from patrolnav_mj.mujoco.robot_prediction import predicted_robot_metrics
    from patrolnav_mj.scenarios.random_scenarios import random_scenario

    robot = own(name)
    verdicts = []
    for seed in range(8):
        scenario = dataclasses.replace(random_scenario(seed, duration_s=20.0), robot=robot)
        try:
            problem = validated_problem(scenario)
        except InputError as error:
            verdicts.append(f"refused: {error}")
            continue
        metrics = rollout(problem).metrics
        assert metrics.contact_steps == 0 and not metrics.entered_obstacle, (name, seed)
        verdict = outcome(metrics).name
        if verdict != "ok":  # explained in advance: the drive model says the same
            assert outcome(predicted_robot_metrics(problem)).name == verdict, (name, seed)
        verdicts.append(verdict)
    assert verdicts.count("ok") >= 7, verdicts


def test_a_mesh_file_is_found_beside_the_robot_wherever_the_scene_is_built(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "hood.obj").write_text(
        "v -0.06 -0.05 0\nv 0.06 -0.05 0\nv 0 0.06 0\nv 0 0 0.03\n"
        "f 1 2 3\nf 1 2 4\nf 2 3 4\nf 3 1 4\n"
    )
    path = _variant(
        tmp_path,
        "sideways",
        'vertex="-0.06 -0.05 0  0.06 -0.05 0  0 0.06 0  0 0 0.03"',
        'file="hood.obj"',
    )
    Path(path).write_text(
        Path(path)
        .read_text()
        .replace(
            '<mujoco model="sideways">', '<mujoco model="sideways">\n  <compiler meshdir="parts"/>'
        )
    )
    monkeypatch.chdir(ROOT)  # not the robot's folder
    robot = configured(RobotConfig(mjcf=path, forward="-y"), folder=None, given=set())
    model = build_scene(validated_problem(with_robot("paper-fig1", robot))).model
    mesh = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MESH, "robot/hood")
    assert mesh >= 0 and model.mesh_vertnum[mesh] == 4


def test_the_dm_control_environment_reads_an_own_robot_by_name() -> None:
    from patrolnav_mj.mujoco.env import load, paper_policy

    environment = load(with_robot("paper-fig4", own("sideways"), duration_s=2.0))
    policy = paper_policy(environment)
    time_step = environment.reset()
    for _ in range(100):
        time_step = environment.step(policy(time_step))
    physics = environment.physics
    scene = physics.scene
    data = physics.data
    x, y, theta = physics.pose()
    assert (x, y) == tuple(data.site_xpos[scene.control_site][:2])
    xmat = data.xmat[scene.base_body]
    assert theta == pytest.approx(math.atan2(xmat[3], xmat[0]), abs=1e-12)
    speeds = (data.qvel[scene.left_joint_dof], data.qvel[scene.right_joint_dof])
    assert tuple(physics.wheel_speeds()) == speeds
    assert environment.action_spec().shape == (2,)


def test_a_config_built_in_python_gets_its_sizes_from_the_model(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(ROOT)
    scenario = with_robot("paper-fig4", RobotConfig(mjcf="tests/robots/backwards.xml", offset=0.07))
    robot = validated_problem(scenario).scenario.robot
    assert (robot.wheel_radius, robot.track_width, robot.max_wheel_speed) == (0.045, 0.22, 35.0)
    assert robot.offset == 0.07 and robot.mjcf == str(ROBOTS / "backwards.xml")


def test_a_sweep_over_a_folder_of_scenarios_runs_each_with_its_robot(tmp_path: Path) -> None:
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for name in ("backwards", "skid4"):
        text = dump_scenario(load_builtin("paper-fig4"))
        text = text.replace('name = "paper-fig4"', f'name = "{name}"', 1)
        start, end = text.index("[robot]"), text.index("[render]")
        robot = f'[robot]\nmjcf = "{ROBOTS / name}.xml"\n\n'
        (scenes / f"{name}.toml").write_text(text[:start] + robot + text[end:])
    spec = tmp_path / "spec.toml"
    spec.write_text('name = "robots"\nscenarios = "scenes/"\nduration_s = 3.0\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 0
    import pyarrow.parquet as pq

    rows = pq.read_table(next((tmp_path / "out").glob("part-*.parquet"))).to_pydict()
    assert 2 not in rows["exit_status"]  # both valid and run (3 s: not yet on the path)
    assert rows["contact_steps"] == [0, 0]
