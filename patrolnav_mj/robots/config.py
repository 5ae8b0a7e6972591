"""A scenario's ``[robot] mjcf``: the inferred sizes in its :class:`RobotConfig`.

:func:`configured` (called when a scenario file is read) reads the model once and writes
``wheel_radius``, ``track_width``, ``footprint_radius`` and ``max_wheel_speed`` from it, and
``offset = R / 2`` unless the file gives one (a skid-steer's ``track_width`` is the
effective track its calibration rollout measures, :mod:`patrolnav_mj.robots.calibration`);
the path, the geometry, the controller and the governor then see the user's robot like the
shipped one. :func:`layout_of` gives the
model's :class:`~patrolnav_mj.robots.inference.DriveLayout` again (cached per file
version and hints), for the scene.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from pathlib import Path

from controllers.scenario.config import RobotConfig
from controllers.support.errors import InputError
from patrolnav_mj.robots.calibration import Calibration, calibrate
from patrolnav_mj.robots.inference import DriveLayout, infer

INFERRED = ("wheel_radius", "track_width", "footprint_radius", "max_wheel_speed")
"""The sizes read from a robot's MJCF (a scenario with ``mjcf`` may not set them)."""


@functools.lru_cache(maxsize=32)
def _cached(
    path: str,
    version: tuple[int, int],
    base_body: str | None,
    left: tuple[str, ...] | None,
    right: tuple[str, ...] | None,
    forward: str | None,
    where: str,
) -> DriveLayout:
    del version  # part of the key only: an edited file is read again
    return infer(
        path,
        base_body=base_body,
        left_wheels=left,
        right_wheels=right,
        forward=forward,
        where=where,
    )


@functools.lru_cache(maxsize=32)
def calibration_of(layout: DriveLayout) -> Calibration:
    """:func:`~patrolnav_mj.robots.calibration.calibrate`, once per layout."""
    return calibrate(layout)


def layout_of(robot: RobotConfig, where: str = "robot") -> DriveLayout:
    """The drive of ``robot.mjcf`` (an absolute path) with the config's hints.

    ``where`` starts its error messages (the scenario file and the section).
    """
    if robot.mjcf is None:
        raise InputError("robot.mjcf: not set")
    try:
        stat = os.stat(robot.mjcf)
        version = (stat.st_mtime_ns, stat.st_size)
    except OSError:
        version = (0, 0)  # infer() reports the missing file
    return _cached(
        robot.mjcf,
        version,
        robot.base_body,
        robot.left_wheels,
        robot.right_wheels,
        robot.forward,
        where,
    )


def configured(
    robot: RobotConfig, *, folder: Path | None, given: set[str], where: str = "robot"
) -> RobotConfig:
    """``robot`` with the sizes of its ``mjcf`` (relative to ``folder``, or the cwd).

    ``given``: the ``[robot]`` keys the file set; one of :data:`INFERRED` among them is
    refused (the model is the source of truth).
    """
    if robot.mjcf is None:
        return robot
    for key in INFERRED:
        if key in given:
            raise InputError(f"{where}.{key}: read from robot.mjcf; do not set it as well")
    path = Path(robot.mjcf).expanduser()
    if not path.is_absolute():
        path = (folder or Path.cwd()) / path
    robot = dataclasses.replace(robot, mjcf=os.fspath(path.resolve()))
    layout = layout_of(robot, where)
    footprint = layout.footprint_radius
    track = layout.track_width
    if layout.skid_steer:  # the wheels slide in a turn: the track the robot turns with
        track = calibration_of(layout).effective_track
    return dataclasses.replace(
        robot,
        wheel_radius=layout.wheel_radius,
        track_width=track,
        footprint_radius=footprint,
        max_wheel_speed=layout.max_wheel_speed,
        offset=robot.offset if "offset" in given else footprint / 2,
    )
