"""The barrier-certificate baseline in MuJoCo and kinematically, as :class:`FleetResult`.

The fleet's scene (:func:`~patrolnav_mj.fleets.scene.build_fleet_scene`), stepped in a
Python loop: ``mj_step1`` (the state's kinematics and contacts), at every control step
(the scenario's control rate, :func:`~patrolnav_mj.mujoco.governor_setup.control_decimation`)
each robot's certified command from one snapshot of the controlled points
(:class:`~controllers.fleet.certificates.CertificateFleet`), its wheel speeds by
point-offset feedback linearization and one saturation factor
(:meth:`~controllers.robots.differential_drive.DifferentialDrive.command_wheels`, the
chain of every baseline law), then ``mj_step2``. Every physics step MuJoCo's contact list
is read with the scene's owner table (:meth:`~patrolnav_mj.fleets.scene.FleetScene.owners`),
as the fleet's C step does: a contact between a robot and an obstacle or two robots is a
logged pair ``(physics step, geom, geom, dist)``. The log is a
:class:`~patrolnav_mj.fleets.rollout.FleetLog`, so
:func:`~patrolnav_mj.fleets.result.fleet_result` gives the same per-robot verdicts and fleet
figures as the paper's fleet. A run whose QPs fell back to a stop says so in the result's
``message`` (:meth:`~controllers.fleet.certificates.CertificateStats.summary`). Units: m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from controllers.fleet.certificates import (
    CertificateFleet,
    CertificateSettings,
    CertificateStats,
    CertificateTrace,
    run_certificate_kinematic,
)
from controllers.fleet.kinematic import CONTROL_RATE_HZ
from controllers.fleet.members import Fleet
from controllers.robots.c_layout import (
    LOG_COLUMNS,
    LOG_HEADING,
    LOG_POSITION,
    LOG_SIGMA,
    LOG_WHEELS,
)
from controllers.robots.differential_drive import DifferentialDrive
from controllers.support.errors import InputError
from patrolnav_mj.fleets.kinematic_result import kinematic_fleet_result
from patrolnav_mj.fleets.result import FleetResult, fleet_result
from patrolnav_mj.fleets.rollout import CHUNK_STEPS, FleetLog
from patrolnav_mj.fleets.scene import FleetScene, build_fleet_scene
from patrolnav_mj.mujoco.c_step import OBSTACLE_OWNER
from patrolnav_mj.mujoco.controller_setup import set_initial_state
from patrolnav_mj.mujoco.governor_setup import control_decimation
from patrolnav_mj.mujoco.run_checks import instability

MAX_DECIMATION = 10
"""At most this many physics steps per control step (50 Hz at MuJoCo's 2 ms step)."""


@dataclass(frozen=True)
class CertificateRun:
    """A MuJoCo run of the baseline: its verdicts, its log and scene, the certificates' counters."""

    result: FleetResult
    log: FleetLog
    scene: FleetScene
    stats: CertificateStats


def _pairs_of(geoms: np.ndarray, owners: np.ndarray) -> np.ndarray:
    """Which contacts ``(ncon, 2)`` of geoms are logged pairs (the C step's rule)."""
    o1, o2 = owners[geoms[:, 0]], owners[geoms[:, 1]]
    return (
        ((o1 >= 0) & (o2 == OBSTACLE_OWNER))
        | ((o2 >= 0) & (o1 == OBSTACLE_OWNER))
        | ((o1 >= 0) & (o2 >= 0) & (o1 != o2))
    )


def certificate_rollout(
    fleet: Fleet,
    *,
    duration: float | None = None,
    settings: CertificateSettings | None = None,
    scene: FleetScene | None = None,
) -> CertificateRun:
    """Simulate the baseline in MuJoCo (module docstring).

    Raises:
      InputError: the scenario's control rate is below 50 Hz (more than
        :data:`MAX_DECIMATION` physics steps per control step).
    """
    scene = scene or build_fleet_scene(fleet, visuals=False)
    model = scene.model
    data = mujoco.MjData(model)
    if scene.single is not None:  # a fleet of one: the single robot's start
        set_initial_state(scene.single, data, fleet.members[0].problem)
    mujoco.mj_forward(model, data)
    duration = fleet.scenario.duration_s if duration is None else duration
    dt = model.opt.timestep
    steps = max(1, round(duration / dt))
    decimation = control_decimation(fleet.members[0].problem, model)
    if decimation > MAX_DECIMATION:
        raise InputError(
            f"control.control_rate_hz: the barrier certificates run at 50 Hz or faster "
            f"({decimation} physics steps of {dt:g} s per control step)"
        )
    period = decimation * dt
    controller = CertificateFleet(fleet, period, settings)
    n = fleet.size
    drives = []
    offsets = []
    for member in fleet.members:
        sizes = member.problem.scenario.robot
        drives.append(
            DifferentialDrive(sizes.wheel_radius, sizes.track_width, sizes.max_wheel_speed)
        )
        offsets.append(sizes.offset)
    owners = scene.owners()
    capacity = -(-steps // decimation)
    log = np.zeros((capacity + 1, n, len(LOG_COLUMNS)))
    factors = np.ones((capacity + 1, n))
    positions = np.zeros((n, 2))
    headings = np.zeros(n)
    wheels = np.zeros((n, 2))
    pairs: list[tuple[float, float, float, float]] = []
    contact_steps = 0
    status, message, done, controls = "ok", "", 0, 0

    def read_state() -> None:
        for j, robot in enumerate(scene.robots):
            site, xmat = data.site_xpos[robot.control_site], data.xmat[robot.base_body]
            positions[j] = site[0], site[1]
            headings[j] = math.atan2(xmat[3], xmat[0])

    for k in range(steps):
        mujoco.mj_step1(model, data)
        if k % decimation == 0:
            read_state()
            commands = controller.virtual_commands(positions, k * dt)
            for j, robot in enumerate(scene.robots):
                ux, uy = float(commands[j, 0]), float(commands[j, 1])
                left, right = drives[j].command_wheels(ux, uy, float(headings[j]), offsets[j])
                data.ctrl[robot.left_actuator] = left
                data.ctrl[robot.right_actuator] = right
                wheels[j] = left, right
            log[controls, :, LOG_POSITION] = positions
            log[controls, :, LOG_HEADING] = headings
            log[controls, :, LOG_SIGMA] = 1.0  # no branch
            log[controls, :, LOG_WHEELS] = wheels
            factors[controls] = controller.factors
            controls += 1
        if data.ncon:
            geoms = np.asarray(data.contact.geom[: data.ncon])
            found = np.flatnonzero(_pairs_of(geoms, owners))
            if len(found):
                contact_steps += 1
                dist = data.contact.dist
                pairs.extend(
                    (float(k), float(geoms[i, 0]), float(geoms[i, 1]), float(dist[i]))
                    for i in found
                )
        mujoco.mj_step2(model, data)
        done = k + 1
        if done % CHUNK_STEPS == 0 or done == steps:
            problem = instability(model, data)
            if problem:
                status, message = "unstable", f"by t = {done * dt:.3f} s: {problem}"
                break
    # the state after the last step closes the log (as the paper's fleet's does)
    mujoco.mj_kinematics(model, data)
    read_state()
    log[controls] = log[controls - 1]
    log[controls, :, LOG_POSITION] = positions
    log[controls, :, LOG_HEADING] = headings
    factors[controls] = factors[controls - 1]
    t = np.arange(controls + 1) * period
    if done % decimation:  # the last control period was cut short
        t[-1] = done * dt
    end = FleetLog(
        t,
        log[: controls + 1].copy(),
        factors[: controls + 1].copy(),
        np.array(pairs, dtype=float).reshape(-1, 4),
        contact_steps,
        done,
        status,
        message,
        dt,
        period,
    )
    stats = controller.stats()
    result = _reported(fleet_result(fleet, end, scene), stats)
    return CertificateRun(result, end, scene, stats)


def _reported(result: FleetResult, stats: CertificateStats) -> FleetResult:
    """The result with the certificates' fallbacks (if any) in its message."""
    note = stats.summary()
    if not note:
        return result
    return replace(result, message="; ".join(m for m in (result.message, note) if m))


def run_certificate_fleet(
    fleet: Fleet,
    *,
    duration: float | None = None,
    settings: CertificateSettings | None = None,
) -> FleetResult:
    """The baseline's MuJoCo run's verdicts (:func:`certificate_rollout`)."""
    return certificate_rollout(fleet, duration=duration, settings=settings).result


def certificate_kinematic(
    fleet: Fleet,
    *,
    duration: float | None = None,
    rate_hz: float = CONTROL_RATE_HZ,
    settings: CertificateSettings | None = None,
    stopped: tuple[int, ...] = (),
) -> tuple[FleetResult, CertificateTrace]:
    """The baseline's kinematic run: its verdicts and its trace (commands, counters)."""
    trace = run_certificate_kinematic(
        fleet, duration=duration, rate_hz=rate_hz, settings=settings, stopped=stopped
    )
    return _reported(kinematic_fleet_result(fleet, trace.trace), trace.stats), trace


def run_certificate_fleet_kinematic(
    fleet: Fleet,
    *,
    duration: float | None = None,
    rate_hz: float = CONTROL_RATE_HZ,
    settings: CertificateSettings | None = None,
) -> FleetResult:
    """The baseline's kinematic run's verdicts (``kinematic_fleet_result``)."""
    return certificate_kinematic(fleet, duration=duration, rate_hz=rate_hz, settings=settings)[0]
