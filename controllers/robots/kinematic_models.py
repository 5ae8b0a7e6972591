"""How a virtual-integrator command ``u`` (eq. (4)) moves a robot's state.

* :class:`PointLift`: the virtual single integrator (4) itself, ``xdot = u``.
* :class:`UnicycleLift`: the unicycle (2) driven by point-offset feedback
  linearization. The controlled point is ``P = (X, Y) + l (cos theta, sin theta)``,
  a distance ``l`` ahead of the wheel axle centre ``(X, Y)``. Since

      Pdot = [[cos th, -l sin th], [sin th, l cos th]] [v, omega]',

  choosing ``(v, omega)`` = :func:`point_offset_linearization` ``(u, theta, l)``
  gives ``Pdot = u`` exactly: the offset point follows the virtual orbit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np


def point_offset_linearization(
    ux: float, uy: float, theta: float, offset: float
) -> tuple[float, float]:
    """``(v, omega)`` that make the offset point move with velocity ``(ux, uy)``.

    Args:
      ux: desired x velocity of the offset point (m/s or path units per time unit).
      uy: desired y velocity of the offset point.
      theta: heading of the unicycle (rad).
      offset: ``l > 0``, distance of the controlled point ahead of the axle (m).

    Returns:
      ``v = ux cos(theta) + uy sin(theta)`` (m/s) and
      ``omega = (-ux sin(theta) + uy cos(theta)) / l`` (rad/s).
    """
    c, s = math.cos(theta), math.sin(theta)
    return ux * c + uy * s, (-ux * s + uy * c) / offset


class Lift(Protocol):
    """A robot model driven by the virtual command ``u``."""

    @property
    def dimension(self) -> int:
        """Length of a state."""
        ...

    def initial_state(self, x: float, y: float, theta: float) -> np.ndarray:
        """A state whose controlled point is ``(x, y)``, heading ``theta`` (rad)."""
        ...

    def position(self, state: np.ndarray) -> tuple[float, float]:
        """The controlled point of a state."""
        ...

    def rates(self, state: np.ndarray, ux: float, uy: float) -> np.ndarray:
        """``d state / dt`` under command ``u``."""
        ...

    def heading(self, state: np.ndarray, ux: float, uy: float) -> float:
        """Heading angle (rad) to report for a state."""
        ...


@dataclass(frozen=True)
class PointLift:
    """The virtual single integrator (4): the state is the controlled point."""

    dimension: int = 2

    def initial_state(self, x: float, y: float, theta: float) -> np.ndarray:
        """State whose controlled point is ``(x, y)``."""
        return np.array([x, y], dtype=float)

    def position(self, state: np.ndarray) -> tuple[float, float]:
        """The controlled point (the state itself)."""
        return float(state[0]), float(state[1])

    def rates(self, state: np.ndarray, ux: float, uy: float) -> np.ndarray:
        """``xdot = u``."""
        return np.array([ux, uy])

    def heading(self, state: np.ndarray, ux: float, uy: float) -> float:
        """Direction of motion."""
        return math.atan2(uy, ux)


@dataclass(frozen=True)
class UnicycleLift:
    """The unicycle (2) with the controlled point ``offset`` ahead of the axle.

    State: ``(X, Y, theta)`` of the axle centre (path units, rad).
    """

    offset: float
    dimension: int = 3

    def __post_init__(self) -> None:
        if not self.offset > 0:
            raise ValueError(f"offset must be > 0, got {self.offset}")

    def initial_state(self, x: float, y: float, theta: float) -> np.ndarray:
        """Axle state whose offset point is ``(x, y)`` with heading ``theta``."""
        return np.array(
            [x - self.offset * math.cos(theta), y - self.offset * math.sin(theta), theta]
        )

    def position(self, state: np.ndarray) -> tuple[float, float]:
        """The offset point ``P``."""
        theta = state[2]
        return (
            float(state[0] + self.offset * math.cos(theta)),
            float(state[1] + self.offset * math.sin(theta)),
        )

    def rates(self, state: np.ndarray, ux: float, uy: float) -> np.ndarray:
        """Eq. (2) with ``(v, omega)`` from point-offset feedback linearization."""
        theta = state[2]
        v, omega = point_offset_linearization(ux, uy, theta, self.offset)
        return np.array([v * math.cos(theta), v * math.sin(theta), omega])

    def heading(self, state: np.ndarray, ux: float, uy: float) -> float:
        """The unicycle's heading."""
        return float(state[2])
