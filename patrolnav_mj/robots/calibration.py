"""A short calibration rollout of a robot on a bare floor: what it really does with a command.

The robot (:func:`patrolnav_mj.robots.attach.attach_robot`) on a plane with the shipped
floor's friction, its own ``<option>``, starting at rest, is driven twice for
:data:`LEG_S` seconds, both wheels' commands ramped over the first :data:`RAMP_S`:

* **straight** at ``w_max`` on both sides: the top speed ``v_top`` (m/s) is the axle
  centre's mean speed over the second half of the leg;
* **spin** at ``-w, +w`` with ``w = SPIN_SHARE w_max``: the yaw rate ``omega`` (rad/s) over
  the second half; the effective track ``b_eff = 2 r w / omega`` (m). For a two-wheel drive
  it is about the geometric track; a skid-steer's wheels slide sideways in a turn, so its
  ``b_eff`` is larger, and the controller uses it (``docs/robots.md``).

Work: ``2 LEG_S / timestep`` physics steps; deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from patrolnav_mj.robots.attach import attach_robot
from patrolnav_mj.robots.inference import DriveLayout

LEG_S = 2.0
"""Seconds each calibration leg runs."""

RAMP_S = 0.5
"""Seconds over which a leg's commands are ramped up from zero."""

SPIN_SHARE = 0.5
"""The spin's wheel speed as a share of ``w_max``."""

FLOOR_FRICTION = (1.0, 0.005, 0.0001)
"""The shipped scene's floor friction (``models/scene.xml``)."""


@dataclass(frozen=True)
class Calibration:
    """What the calibration measured (the module docstring).

    Attributes:
      top_speed: ``v_top`` (m/s). spin_rate: ``omega`` (rad/s) at ``(-w, w)``.
      spin_wheel_speed: ``w`` (rad/s). effective_track: ``b_eff`` (m).
    """

    top_speed: float
    spin_rate: float
    spin_wheel_speed: float
    effective_track: float


def _leg(layout: DriveLayout, left: float, right: float) -> tuple[float, float]:
    """``(mean speed (m/s), mean yaw rate (rad/s))`` over the second half of one leg."""
    spec = mujoco.MjSpec()
    floor = spec.worldbody.add_geom()
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [0.0, 0.0, 0.05]
    floor.friction = list(FLOOR_FRICTION)
    floor.contype = floor.conaffinity = layout.collision_bits | 1
    names = attach_robot(spec, layout, 0.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    free = model.joint(names.free_joint)
    data.qpos[free.qposadr[0] + 2] = layout.wheel_radius
    mujoco.mj_forward(model, data)
    body = model.body(names.root).id
    left_id, right_id = (
        model.actuator(names.left_actuator).id,
        model.actuator(names.right_actuator).id,
    )
    steps = round(LEG_S / model.opt.timestep)
    ramp = max(1, round(RAMP_S / model.opt.timestep))
    half = steps // 2
    start_xy = np.zeros(2)
    start_yaw = 0.0
    yaw, previous = 0.0, 0.0
    for k in range(steps):
        share = min(1.0, (k + 1) / ramp)
        data.ctrl[left_id], data.ctrl[right_id] = share * left, share * right
        mujoco.mj_step(model, data)
        heading = math.atan2(data.xmat[body][3], data.xmat[body][0])
        yaw += math.remainder(heading - previous, 2 * math.pi)
        previous = heading
        if k == half:
            start_xy, start_yaw = data.xpos[body, :2].copy(), yaw
    span = (steps - 1 - half) * model.opt.timestep
    speed = float(np.hypot(*(data.xpos[body, :2] - start_xy))) / span
    return speed, (yaw - start_yaw) / span


def calibrate(layout: DriveLayout) -> Calibration:
    """Run the two legs (the module docstring) for the robot of ``layout``."""
    top = layout.max_wheel_speed
    speed, _ = _leg(layout, top, top)
    spin = SPIN_SHARE * top
    _, rate = _leg(layout, -spin, spin)
    track = 2.0 * layout.wheel_radius * spin / rate if rate > 0 else math.inf
    return Calibration(
        top_speed=speed, spin_rate=rate, spin_wheel_speed=spin, effective_track=track
    )
