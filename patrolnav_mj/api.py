"""The Python API: what rollout, video and test authors reach for.

Every function takes a scenario in any of these forms (:func:`scenario`): a
built-in name (``"paper-fig4"``), the path of a TOML file (``str`` or
``Path``), TOML text, a dict shaped like the TOML file, a
:class:`~controllers.scenario.config.Scenario`, or a resolved
:class:`~controllers.scenario.config.ResolvedScenario`. Bad input raises
:class:`controllers.support.errors.InputError` (a ``ValueError``), one line; a
scenario's problem reads as the command line prints it, a bad argument is named as
the function's own (``render(camera='drone'): ...``), never as a command-line flag.
Every argument is checked before any work: ``duration`` is a real number of
seconds in ``(0, 3600]`` (not a string, not a bool, not NaN), the frames that
:func:`render` returns are bounded in memory (:data:`MAX_FRAME_BYTES`).

Units: metres, seconds, radians; wheel speeds in rad/s.

    >>> import patrolnav_mj as pn
    >>> result = pn.rollout("paper-fig4", duration=2.0)
    >>> result.positions.shape      # (K, 2): the controlled point at every 2 ms step
    (1001, 2)
    >>> pn.assert_safe(result, require_path=False)

Rollouts are reentrant: any number of them may run in threads of one process
and each gives exactly its serial result (:mod:`patrolnav_mj.mujoco.rollout`).

Importing this module chooses MuJoCo's offscreen OpenGL backend when none is set
and there is no display (:func:`patrolnav_mj.video.gl.default_backend`: EGL, else
OSMesa), before any function of it imports ``mujoco``.
"""

from __future__ import annotations

import dataclasses
import numbers
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from controllers.scenario.config import Scenario
from controllers.scenario.resolved import ResolvedScenario
from controllers.support.errors import InputError
from patrolnav_mj.api_inputs import (
    MAX_FRAME_BYTES,
    check_plain_document,
    checked_duration,
    checked_flag,
    shown,
)
from patrolnav_mj.video.gl import default_backend

if TYPE_CHECKING:
    import numpy as np
    from dm_control.rl import control

    from controllers.sim.kinematic import KinematicRun
    from patrolnav_mj.learning.shield import Shield
    from patrolnav_mj.mujoco.rollout import RolloutResult

from patrolnav_mj.api_fleet import fleet
from patrolnav_mj.api_safety import assert_safe

__all__ = [
    "assert_safe",
    "export_mjcf",
    "fleet",
    "kinematic",
    "load",
    "render",
    "rollout",
    "scenario",
    "shield",
    "validate",
]

# MuJoCo reads MUJOCO_GL once, when it is imported, and the API's functions import it:
# choose the offscreen backend now, so that a rollout followed by a render works headless.
default_backend()

ScenarioLike = Scenario | ResolvedScenario | str | os.PathLike[str] | Mapping[str, Any]
"""Anything the API accepts as a scenario."""


def scenario(source: ScenarioLike) -> Scenario:
    """The :class:`Scenario` of any accepted form (parsed and type-checked, not validated).

    A string is a built-in name, else TOML text when it holds a newline or ``=``,
    else a file path.
    """
    from patrolnav_mj.scenarios.files import load_scenario, parse_scenario, scenario_from_document

    if isinstance(source, ResolvedScenario):
        return source.scenario
    if isinstance(source, Scenario):
        return source
    if isinstance(source, Mapping):
        check_plain_document(source)
        return scenario_from_document(dict(source), source="<dict>")
    if isinstance(source, os.PathLike):
        return load_scenario(os.fspath(source))
    if isinstance(source, str):
        if "\n" in source or "=" in source:
            return parse_scenario(source, source="<text>")
        return load_scenario(source)
    kind = type(source).__name__
    raise InputError(f"a scenario is a name, a path, TOML text, a dict or a Scenario (got {kind})")


def validate(
    source: ScenarioLike, *, rule: str | None = None, avoidance: bool | None = None
) -> ResolvedScenario:
    """Run every check of ``patrolnav validate`` and resolve the scenario.

    Args:
      source: the scenario.
      rule: override ``[control] rule`` (``"robust"`` or ``"rule14"``; the old
        ``"paper"`` still works, with a ``RenamedWarning``).
      avoidance: override ``[control] avoidance`` (``False``: the negative control).

    Returns:
      The resolved problem (Algorithm 1's fields, the C-space obstacles, the closed loop).
    """
    from patrolnav_mj.scenarios.validation import validated_problem

    if avoidance is not None:
        checked_flag(avoidance, "avoidance", "validate")
    if isinstance(source, ResolvedScenario) and rule is None and avoidance is None:
        return source
    config = scenario(source)
    if config.robots:
        raise InputError(
            f"{config.name}: a fleet ([[robots]]): run it with fleet() (docs/fleet.md)"
        )
    if rule is not None:
        config = dataclasses.replace(config, control=dataclasses.replace(config.control, rule=rule))
    return validated_problem(config, avoidance=avoidance, source=config.name)


def rollout(
    source: ScenarioLike,
    *,
    duration: float | None = None,
    rule: str | None = None,
    record_states: bool = False,
    progress: bool = False,
) -> RolloutResult:
    """A MuJoCo rollout of the scenario (the robot, its contacts, the metrics).

    Args:
      source: the scenario.
      duration: simulated seconds (default: the scenario's ``duration_s``).
      rule: override the switching rule.
      record_states: also keep ``qpos``/``qvel`` (``(K, nq)``, ``(K, nv)``) for rendering.
      progress: a progress bar on stderr.

    Raises:
      InputError: a bad scenario, or a bad argument (named: ``rollout(duration=-1.0): ...``).

    Returns:
      :class:`patrolnav_mj.mujoco.rollout.RolloutResult`: ``t (K,)`` s, ``positions (K, 2)``
      (the controlled point, m), ``headings (K,)`` rad, ``pose (K, 3)`` (axle centre and
      heading), ``sigma (K,)``, ``wheel_commands (K, 2)`` rad/s, ``min_w (K,)``,
      ``contacts`` (time, robot geom, obstacle geom, distance), ``metrics`` and
      ``outcome`` (the verdict and exit status of the command line).
    """
    seconds = checked_duration(duration, "rollout")
    record = checked_flag(record_states, "record_states", "rollout")
    bar = checked_flag(progress, "progress", "rollout")
    problem = validate(source, rule=rule)
    from patrolnav_mj.mujoco.rollout import rollout as simulate

    return simulate(problem, duration=seconds, record_states=record, progress=bar)


def kinematic(
    source: ScenarioLike,
    *,
    duration: float | None = None,
    model: str = "integrator",
    rule: str | None = None,
) -> KinematicRun:
    """The kinematic run (closed loop (17), Filippov-exact) of the scenario.

    Args:
      source: the scenario.
      duration: simulated time (default: the scenario's ``duration_s``).
      model: ``"integrator"`` (eq. (4)) or ``"unicycle"`` (eq. (2) with point-offset
        feedback linearization).
      rule: override the switching rule.

    Raises:
      InputError: a bad scenario, or a bad argument (named).

    Returns:
      :class:`controllers.sim.kinematic.KinematicRun`: ``t (K,)``, ``positions (K, 2)``,
      ``headings (K,)``, ``metrics`` and ``outcome`` as for :func:`rollout`; its
      ``trajectory`` also has ``modes (K,)``, ``velocities (K, 2)`` and a dense output
      ``state_at(times)``.
    """
    seconds = checked_duration(duration, "kinematic")
    if model not in ("integrator", "unicycle"):
        raise InputError(
            f"kinematic(model={shown(model)}): model must be 'integrator' or 'unicycle'"
        )
    from controllers.sim.kinematic import run_kinematic

    return run_kinematic(validate(source, rule=rule), duration=seconds, model=model)


def render(
    source: ScenarioLike | RolloutResult,
    output: str | os.PathLike[str] | None = None,
    *,
    camera: str | None = None,
    width: int | None = None,
    height: int | None = None,
    fps: int | None = None,
    duration: float | None = None,
    inset: bool = True,
    legend: bool = True,
) -> Path | np.ndarray:
    """A video of a MuJoCo rollout: written to ``output`` (.mp4), or returned as frames.

    Args:
      source: the scenario, or a rollout made with ``record_states=True``.
      output: the .mp4 to write (atomically); ``None`` returns the frames instead,
        an array ``(N, height, width, 3)`` of ``uint8`` that ``mediapy.show_video(frames,
        fps=fps)`` shows in a notebook.
      camera: ``overview`` (framed on the path, the obstacles and the whole trajectory),
        ``chase`` (behind the robot, turning with it) or ``follow`` (tracks the robot
        from a fixed bearing); default: the scenario's.
      width: pixels (default: the scenario's).
      height: pixels (default: the scenario's).
      fps: frames per simulated second (default: the scenario's).
      duration: simulated seconds, when ``source`` is a scenario.
      inset: with the overview, a close-up of the robot in a free corner.
      legend: the caption bar (time, speed, what the controller does) and the legend.

    Raises:
      InputError: a bad scenario or argument (named: ``render(camera='drone'): ...``),
        returned frames beyond :data:`MAX_FRAME_BYTES` (checked before any work), or
        :class:`patrolnav_mj.video.gl.RenderError` (no OpenGL context).

    Returns:
      The path written, or the frames.
    """
    import numpy as np

    from patrolnav_mj.video.gl import select_backend

    select_backend()
    from patrolnav_mj.mujoco.rollout import RolloutResult
    from patrolnav_mj.mujoco.rollout import rollout as simulate
    from patrolnav_mj.scenarios.render_settings import (
        render_problem,
        settings_from_scenario,
        video_target,
    )
    from patrolnav_mj.video.frames import FrameRenderer, RecordedRun, frame_steps
    from patrolnav_mj.video.render import render_video

    seconds = checked_duration(duration, "render")
    for name, value in (("inset", inset), ("legend", legend)):
        checked_flag(value, name, "render")
    if isinstance(source, RolloutResult):
        if seconds is not None:
            raise InputError(
                "render(duration=...): a rollout has its own duration; pass the scenario "
                "to render another"
            )
        if source.problem is None:
            raise InputError("render(source): this rollout does not carry its scenario")
        if source.qpos is None:
            raise InputError(
                "render(source): this rollout was made without record_states=True; "
                "rollout(..., record_states=True) keeps what rendering needs"
            )
        problem = source.problem
    else:
        problem = validate(source)
    defaults = problem.scenario.render
    chosen = {
        "width": defaults.width if width is None else width,
        "height": defaults.height if height is None else height,
        "fps": defaults.fps if fps is None else fps,
        "camera": defaults.camera if camera is None else camera,
    }
    wrong = render_problem(*chosen.values(), key="")
    if wrong is not None:
        name = wrong.split(" ", 1)[0].rstrip(":")
        raise InputError(f"render({name}={shown(chosen.get(name))}): {wrong}")
    target = None if output is None else video_target(output)
    settings = settings_from_scenario(problem, inset=inset, legend=legend, **chosen)
    if target is None:
        if isinstance(source, RolloutResult):
            count = len(frame_steps(source.t, settings.fps))
        else:
            count = max(1, round((seconds or problem.scenario.duration_s) * settings.fps))
        size = count * settings.width * settings.height * 3
        if size > MAX_FRAME_BYTES:
            raise InputError(
                f"render(duration={seconds or problem.scenario.duration_s:g}, fps={settings.fps},"
                f" {settings.width}x{settings.height}): {count} frames would hold "
                f"{size / 2**30:.3g} GiB in memory, more than the {MAX_FRAME_BYTES / 2**30:g} GiB "
                "allowed; pass output='video.mp4' (streamed to the file) or shorten the video"
            )
    result = (
        source
        if isinstance(source, RolloutResult)
        else simulate(problem, duration=seconds, record_states=True)
    )
    if target is not None:
        return render_video(problem, target, settings, rollout_result=result).path
    run = RecordedRun.of(problem, result)
    renderer = FrameRenderer(run, settings)
    try:
        frames = [renderer.render(int(step)) for step in frame_steps(result.t, settings.fps)]
    finally:
        renderer.close()
    return np.stack(frames)


def load(
    source: ScenarioLike, *, avoidance: bool | None = None, **kwargs: Any
) -> control.Environment:
    """The dm_control environment of the scenario (see :func:`patrolnav_mj.mujoco.env.load`).

    ``avoidance`` overrides ``[control] avoidance`` (``False``: the negative control);
    the other keywords go to :func:`patrolnav_mj.mujoco.env.load`.
    """
    from patrolnav_mj.mujoco.env import load as environment

    return environment(validate(source, avoidance=avoidance), **kwargs)


def shield(
    source: ScenarioLike, *, control_rate_hz: float | None = None, barrier: bool = True
) -> Shield:
    """The safety shield of the scenario's robot: ``pn.shield(s)(state, command) -> command``.

    ``state = (x, y, theta, w_left, w_right)`` (m, rad, rad/s), ``command = (w_left,
    w_right)`` (rad/s): the answer (``(2,)``, rad/s) is the nearest command the braking
    governor's certificate covers (``docs/safety.md``, "The shield for any policy"). Call
    it once per control period, ``1 / control_rate_hz`` s (default the scenario's
    ``[control] control_rate_hz``, else every 2 ms physics step), apply its answer for the
    period and call ``.reset()`` when the robot is put back at rest. The shield guards
    every ``W_i`` under the robust rule's checks, whatever the scenario's own rule.
    ``barrier=False`` leaves out the barrier-filter stage.
    """
    from patrolnav_mj.learning.shield import shield_of, shield_scenario

    parsed = scenario(source)
    checked_flag(barrier, "barrier", "shield")
    if control_rate_hz is not None:
        if isinstance(control_rate_hz, bool) or not isinstance(control_rate_hz, numbers.Real):
            raise InputError(f"shield(control_rate_hz={shown(control_rate_hz)}): not a number")
        control = dataclasses.replace(parsed.control, control_rate_hz=float(control_rate_hz))
        parsed = dataclasses.replace(parsed, control=control)
    return shield_of(validate(shield_scenario(parsed)), barrier=barrier)


def export_mjcf(source: ScenarioLike, output: str | os.PathLike[str]) -> Path:
    """Write the scenario's complete, self-contained MJCF (robot and obstacles).

    The file opens in MuJoCo's viewer and in ``mujoco.MjModel.from_xml_path``, and
    steps exactly like the rollout's model. Written atomically; the target is checked
    like every output of the command line.
    """
    from patrolnav_mj.mujoco.scene import scene_xml
    from patrolnav_mj.support.atomic import check_output_target, write_text_atomic

    target = check_output_target(Path(output))
    write_text_atomic(target, scene_xml(validate(source)))
    return target
