"""``patrolnav/Patrol-v0``: the patrol task as a Gymnasium environment, MuJoCo inside.

Made by ``gymnasium.make("patrolnav/Patrol-v0", scenario=..., ...)`` once
:mod:`patrolnav_mj.learning` is imported (``docs/learning.md``). Gymnasium's MuJoCo
conventions: ``frame_skip`` physics steps per environment step (the control period
``dt``), ``metadata["render_fps"] = 1 / dt``, ``reset(seed=...)`` seeds
``self.np_random``, which draws the scene (:mod:`patrolnav_mj.learning.scenes`),
``render_mode="rgb_array"`` renders a project camera (``overview``, ``chase``,
``follow``).

* **Actions** ``Box(-1, 1, (2,), float32)``: ``action_mode="wheels"``: the two wheel
  speeds in units of the robot's ``max_wheel_speed``; ``"unicycle"``: forward speed in
  units of the command cap ``r w_max`` and yaw rate in units of ``2 r w_max / b`` (then
  saturated to the wheels' limit). Values outside ``[-1, 1]`` are clipped; a non-finite
  or misshapen action raises :class:`~controllers.support.errors.InputError`.
* **Observations** ``Box(float64)`` with finite bounds:
  :mod:`patrolnav_mj.learning.features` (position, heading, wheels, the path's
  distance, normal and tangent, the nearest ``W_i``).
* **Reward**: patrol progress at the asked speed minus the distance to the path, and
  the termination penalty (:mod:`patrolnav_mj.learning.features`); ``info["cost"]``
  is 1 on an unsafe step.
* ``terminated``: a robot-obstacle contact (MuJoCo's contact sensor, every physics
  step) or ``P`` inside a ``W_i`` (every physics state); ``truncated``: the scenario's
  duration (``ceil(duration / dt)`` steps).
* ``shield=True``: every command passes the safety shield
  (:mod:`patrolnav_mj.learning.shield`) before the wheels; ``info["shield_intervened"]``
  and ``info["applied_action"]`` say what it did. A scene drawn without obstacles has
  nothing to guard: its commands pass unchanged.
"""

from __future__ import annotations

import math
import os
from typing import Any, SupportsFloat

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from controllers.robots.differential_drive import DifferentialDrive
from controllers.support.errors import InputError
from patrolnav_mj import api, api_inputs
from patrolnav_mj.learning.features import (
    DEFAULT_NEAREST,
    DISTANCE_CLIP,
    PatrolFeatures,
    terminal_penalty,
)
from patrolnav_mj.learning.scenes import Scene, SceneSampler, SceneSource
from patrolnav_mj.learning.shield import Shield, shield_of, shield_scenario
from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.controller_setup import set_initial_state
from patrolnav_mj.mujoco.visual import apply_preset

ACTION_MODES = ("wheels", "unicycle")
"""What the two action entries command."""

RENDER_SIZE_LIMIT = 4096
"""Largest render width or height (pixels)."""


class PatrolEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """The patrol task of a scenario (the module docstring).

    Args:
      scenario: anything :func:`patrolnav_mj.api.scenario` reads (a built-in name, a file,
        TOML text, a dict, a ``Scenario``).
      randomize: a sweep plan (:class:`~patrolnav_mj.learning.scenes.SceneSampler`) whose
        runs the resets draw; ``gymnasium.make`` also takes a spec file or its text.
      start_noise: without ``randomize``: radius (m) of the start draw around the
        scenario's start (0: the scenario's start and heading exactly).
      control_rate_hz: control steps per second (50 .. 500; ``frame_skip`` is the
        physics steps per control step); ``None``: the scenario's rate.
      duration: episode length (s); ``None``: the scenario's ``duration_s``.
      action_mode: ``"wheels"`` or ``"unicycle"``.
      shield: pass every command through the safety shield.
      barrier: the shield's barrier filter stage (with ``shield``).
      nearest_obstacles: obstacles in the observation.
      terminate_on_unsafe: end the episode on a contact or an entry into a ``W_i``
        (``False``: keep going, the cost still counts).
      render_mode: ``None`` or ``"rgb_array"``; width, height: pixels; camera: a camera
        of the scene.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012

    def __init__(
        self,
        scenario: api.ScenarioLike = "paper-fig4",
        *,
        randomize: SceneSampler | None = None,
        start_noise: float = 0.5,
        control_rate_hz: float | None = 50.0,
        duration: float | None = None,
        action_mode: str = "wheels",
        shield: bool = False,
        barrier: bool = True,
        nearest_obstacles: int = DEFAULT_NEAREST,
        terminate_on_unsafe: bool = True,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: str = names.OVERVIEW_CAMERA,
    ) -> None:
        if action_mode not in ACTION_MODES:
            raise InputError(
                f"action_mode must be one of {', '.join(ACTION_MODES)}, not {action_mode!r}"
            )
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        if camera not in names.CAMERAS:
            raise InputError(f"camera must be one of {', '.join(names.CAMERAS)}, not {camera!r}")
        for label, size in (("width", width), ("height", height)):
            if isinstance(size, bool) or not isinstance(size, int):
                raise InputError(f"{label} must be an integer number of pixels, not {size!r}")
            if not 16 <= size <= RENDER_SIZE_LIMIT:
                raise InputError(f"{label} must be in 16..{RENDER_SIZE_LIMIT} (got {size})")
        for label, flag in (
            ("shield", shield),
            ("barrier", barrier),
            ("terminate_on_unsafe", terminate_on_unsafe),
        ):
            if not isinstance(flag, bool):
                raise InputError(f"{label} must be True or False, not {flag!r}")
        if control_rate_hz is not None and not (
            isinstance(control_rate_hz, int | float)
            and not isinstance(control_rate_hz, bool)
            and 50.0 <= control_rate_hz <= 500.0
        ):
            raise InputError(f"control_rate_hz must be in [50, 500] Hz (got {control_rate_hz!r})")
        if duration is not None:
            duration = api_inputs.checked_duration(duration, "PatrolEnv")
        if randomize is not None and not (
            hasattr(randomize, "run") and hasattr(randomize, "total")
        ):
            raise InputError(
                "randomize: PatrolEnv takes a sweep plan; pass a spec file or its text through "
                "gymnasium.make or patrolnav_mj.learning.registration.make_env"
            )
        base = api.scenario(scenario)
        self.use_shield = shield
        self.barrier = barrier
        self.terminate_on_unsafe = terminate_on_unsafe
        self.action_mode = action_mode
        self.render_mode = render_mode
        self.width, self.height, self.camera = width, height, camera
        self.source = SceneSource(
            base,
            sampler=randomize,
            start_noise=start_noise,
            control_rate_hz=control_rate_hz,
            duration=duration,
            visuals=render_mode is not None,
        )
        self.nearest = nearest_obstacles
        first = self.source.base_scene
        robot = first.problem.scenario.robot
        self._arena = self._features_of(first, arena=None).arena
        self.frame_skip = first.frame_skip
        self.dt = first.frame_skip * first.scene.model.opt.timestep
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        features = self._features_of(first, arena=self._arena)
        self.observation_space = spaces.Box(features.low, features.high, dtype=np.float64)
        self.wheel_unit = robot.max_wheel_speed
        self._renderer: mujoco.Renderer | None = None
        self.episode = -1
        self._load(first)

    # -- the scene ------------------------------------------------------------------------

    def _features_of(self, scene: Scene, arena: float | None) -> PatrolFeatures:
        robot = scene.problem.scenario.robot
        return PatrolFeatures(
            scene.problem,
            obstacles=scene.scene.cspace,
            wheel_scale=robot.max_wheel_speed,
            nearest=self.nearest,
            arena=arena,
        )

    def _load(self, scene: Scene) -> None:
        """Make ``scene`` the current one (model, data, features, shield), the robot at rest."""
        previous = getattr(self, "scene", None)
        self.scene = scene
        if previous is None or previous.key != scene.key:
            self.model = scene.scene.model
            if self.render_mode is not None:
                apply_preset(self.model, "cpu")
            self.data = mujoco.MjData(self.model)
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None
            self.features = self._features_of(scene, arena=self._arena)
            self.shield: Shield | None = None
            # a drawn scene without obstacles has nothing to guard (its commands pass as asked);
            # a fixed one is refused by shield_of (one line)
            if self.use_shield and (scene.problem.obstacles or self.source.sampler is None):
                guarded = scene
                if (
                    scene.problem.scenario.control
                    != shield_scenario(scene.problem.scenario).control
                ):
                    guarded = self.source.compiled(shield_scenario(scene.problem.scenario))
                self.shield = shield_of(guarded.problem, barrier=self.barrier, scene=guarded.scene)
            robot = scene.problem.scenario.robot
            self._speed_per_wheel = robot.wheel_radius * math.hypot(
                1.0, 2.0 * robot.offset / robot.track_width
            )
            self.drive = DifferentialDrive(
                robot.wheel_radius, robot.track_width, robot.max_wheel_speed
            )
            self._site = self.data.site_xpos[scene.scene.control_site]
            self._xmat = self.data.xmat[scene.scene.base_body]
            self._contact = self.model.sensor_adr[scene.scene.contact_sensor]
        set_initial_state(scene.scene, self.data, scene.problem)
        if self.shield is not None:
            self.shield.reset()
        self.max_steps = math.ceil(scene.problem.scenario.duration_s / self.dt - 1e-9)
        self.steps = 0
        self.applied = np.zeros(2)

    @property
    def problem(self) -> Any:
        """The current scene's resolved scenario."""
        return self.scene.problem

    def state(self) -> tuple[float, float, float, float, float]:
        """``(x, y, theta, w_left, w_right)``: ``P`` (m), heading (rad), wheel speeds (rad/s)."""
        x, y = float(self._site[0]), float(self._site[1])
        theta = math.atan2(float(self._xmat[3]), float(self._xmat[0]))
        scene = self.scene.scene
        qvel = self.data.qvel
        return x, y, theta, float(qvel[scene.left_joint_dof]), float(qvel[scene.right_joint_dof])

    def _observation(self) -> np.ndarray:
        x, y, theta, wl, wr = self.state()
        return self.features.observation(x, y, theta, (wl, wr))

    # -- the Gymnasium API ----------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode: a scene drawn with ``np_random`` (seeded by ``seed``), at rest."""
        super().reset(seed=seed)
        self._load(self.source.draw(self.np_random))
        self.episode += 1
        info = {
            "scenario": self.scene.problem.scenario.name,
            "start": self.scene.problem.start_point,
        }
        return self._observation(), info

    def wheel_command(self, action: np.ndarray) -> tuple[float, float]:
        """The wheel speeds (rad/s) of a normalised action (the module docstring)."""
        try:
            values = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"action must be 2 numbers, got {action!r:.60}") from None
        if values.shape != (2,):
            raise InputError(f"action must have shape (2,), got {values.shape}")
        a, b = float(values[0]), float(values[1])
        if not (math.isfinite(a) and math.isfinite(b)):
            raise InputError(f"action must be finite, got {values.tolist()}")
        a, b = min(max(a, -1.0), 1.0), min(max(b, -1.0), 1.0)
        if self.action_mode == "wheels":
            return a * self.wheel_unit, b * self.wheel_unit
        drive = self.drive
        speed = drive.wheel_radius * drive.max_wheel_speed
        v = a * speed
        omega = b * 2.0 * speed / drive.track_width
        return drive.saturate(*drive.wheel_speeds(v, omega))

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply ``action`` for ``frame_skip`` physics steps; the Gymnasium 5-tuple."""
        left, right = self.wheel_command(action)
        state = self.state()
        intervened = braking = False
        if self.shield is not None:
            left, right = self.shield.command(state, (left, right))
            intervened, braking = self.shield.intervened, self.shield.braking
        scene, model, data = self.scene.scene, self.model, self.data
        data.ctrl[scene.left_actuator] = left
        data.ctrl[scene.right_actuator] = right
        self.applied = np.array([left, right])
        before = (state[0], state[1])
        features = self.features
        # the substeps' states are checked for an entry only where one is possible in a step:
        # P moves at most r max|w| sqrt(1 + (2 l / b)^2) (twice that, for the servo's overshoot)
        fastest = max(abs(left), abs(right), abs(state[3]), abs(state[4]), self.wheel_unit)
        reach = 2.0 * self.dt * fastest * self._speed_per_wheel
        watch = features.clearance_bound <= reach
        points = np.empty((self.frame_skip + 1, 2)) if watch else None
        contact = False
        sensor, site, address = data.sensordata, self._site, self._contact
        mujoco.mj_step2(model, data)  # the state read above was after mj_step1 (legacy order)
        contact = sensor[address] > 0
        if points is not None:
            points[0] = site[:2]
        for k in range(1, self.frame_skip):
            mujoco.mj_step(model, data)
            contact = contact or sensor[address] > 0
            if points is not None:
                points[k] = site[:2]
        mujoco.mj_step1(model, data)
        self.steps += 1
        after = (float(site[0]), float(site[1]))
        finite = math.isfinite(float(data.qpos.sum())) and all(map(math.isfinite, after))
        if finite:
            observation = self._observation()
            entered = features.clearance_bound <= 0.0
            if points is not None:
                points[-1] = after
                entered = entered or features.entered_any(points)
        else:
            observation = np.clip(np.zeros(len(features.low)), features.low, features.high)
            entered = True
        unsafe = bool(contact or entered or not finite)
        score = features.score(before, after, self.dt, unsafe, features.path) if finite else None
        reward = score.reward if score is not None else -(1.0 + DISTANCE_CLIP)
        terminated = unsafe and self.terminate_on_unsafe
        if terminated:
            reward += terminal_penalty((self.max_steps - self.steps) * self.dt, self.dt)
        truncated = not terminated and self.steps >= self.max_steps
        info = {
            "cost": 1.0 if unsafe else 0.0,
            "contact": bool(contact),
            "entered": bool(entered),
            "unstable": not finite,
            "progress": score.progress if score is not None else 0.0,
            "path_distance": score.distance if score is not None else math.inf,
            "shield_intervened": intervened,
            "shield_braking": braking,
            "applied_action": self.applied / self.wheel_unit,
            "time": self.steps * self.dt,
        }
        return observation, float(reward), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        """The current frame ``(height, width, 3)`` ``uint8`` (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without render_mode='rgb_array'")
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera=self.camera)
        return np.asarray(self._renderer.render())

    def close(self) -> None:
        """Free the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
