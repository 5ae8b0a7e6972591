"""A cheap model of the physical differential-drive robot: ``patrolnav validate --predict``.

The robot of a MuJoCo run, reduced to what decides whether the controller's commands
are followed: a rigid base on two wheels that roll without slipping, each driven by
a velocity servo of gain ``k_v`` whose torque saturates at ``tau_max``, with joint
damping ``d``; the controller is the run's own sampled controller (the same
compiled or Python :class:`~controllers.robots.differential_drive.PatrolController`,
governor included) called every ``decimation`` physics steps with the measured
wheel speeds, exactly as the MuJoCo control callback calls it.

Equations (wheel speeds ``q = (w_l, w_r)`` in rad/s, ``v = r (w_l + w_r) / 2``,
``omega = r (w_r - w_l) / b``):

* kinetic energy ``m (v^2 + c^2 omega^2) / 2 + I_c omega^2 / 2 + J_w |q|^2 / 2`` with
  the centre of mass ``c`` ahead of the axle (signed; ``I_z = I_c + m c^2`` about
  the axle centre), so the mass matrix is
  ``M = J_w 1 + (m r^2 / 4) [[1, 1], [1, 1]] + (I_z r^2 / b^2) [[1, -1], [-1, 1]]``;
* the velocity-product forces of the offset centre of mass (Fierro and Lewis's
  model: ``m (dv/dt - c omega^2) = F``, ``I_z domega/dt + m c v omega = T``), in wheel
  coordinates ``Q = (r m c omega^2 / 2 +- r m c v omega / b)``;
* the torque of wheel ``i``: ``clip(k_v (u_i - w_i), +-tau_max) - d w_i``.

Stepped as MuJoCo's ``implicitfast`` integrator steps it: the servo's and the
damping's velocity derivatives implicit (where the servo is not saturated), the
velocity-product forces explicit, then the pose from the new velocities. Not in
the model: tyre slip, the casters, pitching, contacts (the prediction has no
obstacles to touch: it reports the controlled point's entries into ``W_i``).
Units: m, s, kg, rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

WheelCommand = Callable[[float, float, float, tuple[float, float]], tuple[float, float, float]]
"""``(x, y, theta, (w_l, w_r)) -> (u_l, u_r, sigma)``: a controller's ``wheel_command``."""


@dataclass(frozen=True)
class DriveModel:
    """The robot's drive and body (the module docstring's symbols).

    Attributes:
      wheel_radius: ``r`` (m).
      track_width: ``b`` (m), between the wheel centres.
      offset: ``l`` (m), the controlled point ahead of the axle centre.
      mass: ``m`` (kg), the whole robot.
      yaw_inertia: ``I_z`` (kg m^2), about the vertical through the axle centre.
      wheel_inertia: ``J_w`` (kg m^2), about the hinge, armature included.
      com_offset: ``c`` (m), signed, along the heading (negative: behind the axle).
      torque_limit: ``tau_max`` (N m).
      servo_gain: ``k_v`` (N m s/rad).
      damping: ``d`` (N m s/rad).
      timestep: the physics step (s).
    """

    wheel_radius: float
    track_width: float
    offset: float
    mass: float
    yaw_inertia: float
    wheel_inertia: float
    com_offset: float
    torque_limit: float
    servo_gain: float
    damping: float
    timestep: float

    def mass_matrix(self) -> np.ndarray:
        """``M`` ``(2, 2)`` (kg m^2) in wheel speeds."""
        r, b = self.wheel_radius, self.track_width
        common = self.mass * r * r / 4.0
        turning = self.yaw_inertia * r * r / (b * b)
        return np.array(
            [
                [self.wheel_inertia + common + turning, common - turning],
                [common - turning, self.wheel_inertia + common + turning],
            ]
        )

    def simulate(
        self,
        command: WheelCommand,
        start: tuple[float, float, float],
        steps: int,
        decimation: int,
    ) -> DriveLog:
        """Run the controller on the model for ``steps`` physics steps from rest.

        Args:
          command: the controller's ``wheel_command`` (called with the measured wheel
            speeds every ``decimation`` steps, from step 0).
          start: the controlled point ``(x, y)`` (m) and heading (rad) at rest.
          steps: physics steps.
          decimation: physics steps per control step (>= 1).

        Returns the log of every step (before the step, as a MuJoCo rollout logs).
        """
        r, b, h = self.wheel_radius, self.track_width, self.timestep
        kv, d, limit = self.servo_gain, self.damping, self.torque_limit
        coupling = self.mass * self.com_offset
        m = self.mass_matrix()
        m11, m12 = float(m[0, 0]), float(m[0, 1])
        x, y, theta = start
        base_x = x - self.offset * math.cos(theta)
        base_y = y - self.offset * math.sin(theta)
        left = right = 0.0
        u_left = u_right = 0.0
        sigma = 1.0
        log = np.empty((steps, 6))
        for k in range(steps):
            cos_t, sin_t = math.cos(theta), math.sin(theta)
            px, py = base_x + self.offset * cos_t, base_y + self.offset * sin_t
            if k % decimation == 0:
                u_left, u_right, sigma = command(px, py, theta, (left, right))
            log[k] = (px, py, theta, sigma, u_left, u_right)
            v = 0.5 * r * (left + right)
            omega = r * (right - left) / b
            centripetal = 0.5 * r * coupling * omega * omega
            gyroscopic = r * coupling * v * omega / b
            # per wheel: the implicit gain (servo unless saturated, plus damping) and force
            servo_l, servo_r = kv * (u_left - left), kv * (u_right - right)
            gain_l, force_l = (
                (kv + d, kv * u_left)
                if abs(servo_l) <= limit
                else (
                    d,
                    math.copysign(limit, servo_l),
                )
            )
            gain_r, force_r = (
                (kv + d, kv * u_right)
                if abs(servo_r) <= limit
                else (
                    d,
                    math.copysign(limit, servo_r),
                )
            )
            # (M + h G) q' = M q + h (f + Q), with G = diag(gain) (f holds k_v u, not -k_v q)
            a11, a12, a22 = m11 + h * gain_l, m12, m11 + h * gain_r
            rhs_l = m11 * left + m12 * right + h * (force_l + centripetal + gyroscopic)
            rhs_r = m12 * left + m11 * right + h * (force_r + centripetal - gyroscopic)
            det = a11 * a22 - a12 * a12
            left, right = (rhs_l * a22 - a12 * rhs_r) / det, (a11 * rhs_r - a12 * rhs_l) / det
            v = 0.5 * r * (left + right)
            theta += h * r * (right - left) / b
            base_x += h * v * math.cos(theta)
            base_y += h * v * math.sin(theta)
        return DriveLog(log, h)


@dataclass(frozen=True)
class DriveLog:
    """A model run's log: ``values`` ``(K, 6)`` = ``(x, y, theta, sigma, u_l, u_r)`` per step.

    The controlled point (m), heading (rad), the law's branch ``sigma`` and the wheel
    commands (rad/s) before step ``k``; ``timestep`` (s) between rows.
    """

    values: np.ndarray
    timestep: float

    @property
    def t(self) -> np.ndarray:
        """Sample times ``(K,)`` (s)."""
        return np.arange(len(self.values)) * self.timestep
