"""The differential-drive chain after a virtual command, shared by every feedback law.

``u = law.command(P)`` (m/s) -> the speed cap -> point-offset feedback linearization
``(v, omega)`` -> wheel speeds -> one common saturation factor; the same chain as the
paper's :class:`~controllers.robots.differential_drive.PatrolController`, without its
switching state, so a baseline law and the paper's law drive the same robot the
same way (``python -m bench compare``).
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers.fields.baseline_laws import VirtualLaw
from controllers.fields.switching_law import capped
from controllers.robots.differential_drive import DifferentialDrive


@dataclass
class LawController:
    """A :class:`VirtualLaw` on the differential-drive robot.

    Args:
      law: the virtual-integrator law.
      drive: wheel geometry and limit.
      offset: ``l`` (m), the controlled point ahead of the axle.
      speed_cap: largest ``|u|`` (m/s).
    """

    law: VirtualLaw
    drive: DifferentialDrive
    offset: float
    speed_cap: float

    def reset(self) -> None:
        """Forget the law's state (its optional ``reset()``) when a rollout starts."""
        reset = getattr(self.law, "reset", None)
        if callable(reset):
            reset()

    def virtual_command(self, x: float, y: float) -> tuple[float, float, float]:
        """``(ux, uy, sigma)``: the capped command (m/s); ``sigma = 1`` (no branch)."""
        ux, uy = self.law.command(x, y)
        ux, uy = capped(ux, uy, self.speed_cap)
        return ux, uy, 1.0

    def wheel_command(
        self,
        x: float,
        y: float,
        theta: float,
        wheels: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[float, float, float]:
        """``(w_left, w_right, sigma)`` (rad/s) for ``P = (x, y)`` and heading ``theta``.

        ``wheels`` (the measured wheel speeds) is not read: a baseline law has no governor.
        """
        ux, uy, sigma = self.virtual_command(x, y)
        return (*self.drive.command_wheels(ux, uy, theta, self.offset), sigma)
