"""The verdict of a run and its exit status (the table of ``docs/exit-status.md``).

A run succeeds only when the robot did its job safely: it never touched an
obstacle (MuJoCo contacts), its controlled point never entered a C-space
ellipse ``W_i``, the simulation neither got stuck nor went unstable, the path
was reached, and the patrol afterwards ran at a real fraction of the speed the
law asks for. Anything else is a failure with its own exit status, so that
``patrolnav run`` in a CI job fails the job.
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers.sim.metrics import Metrics

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_COLLISION = 3
EXIT_CSPACE_ENTRY = 4
EXIT_STUCK = 5
EXIT_UNSTABLE = 6
EXIT_PATH_NOT_REACHED = 7
EXIT_NOT_PATROLLING = 8
EXIT_INTERRUPTED = 130

PATROL_SPEED_FRACTION = 0.5
"""A run whose patrol speed is below this fraction of what the law asks is not patrolling."""

EXIT_TABLE = (
    (EXIT_OK, "ok", "safe and successful: path reached and patrolled, no contact, no entry"),
    (EXIT_BAD_INPUT, "bad input", "a bad scenario, expression or option (nothing simulated)"),
    (EXIT_COLLISION, "collision", "the robot touched an obstacle (MuJoCo contact)"),
    (EXIT_CSPACE_ENTRY, "entered W_i", "the controlled point entered a C-space ellipse W_i"),
    (EXIT_STUCK, "stuck", "the controlled point stopped making progress (a deadlock)"),
    (EXIT_UNSTABLE, "unstable", "MuJoCo warned, the state turned non-finite, or the solver failed"),
    (EXIT_PATH_NOT_REACHED, "path not reached", "the run ended before reaching the path"),
    (EXIT_NOT_PATROLLING, "not patrolling", "on the path, but far slower than the law asks"),
    (EXIT_INTERRUPTED, "interrupted", "Ctrl-C (SIGTERM: 143, SIGHUP: 129)"),
)
"""``(status, name, meaning)`` rows, in order of precedence for the failures."""


@dataclass(frozen=True)
class Outcome:
    """A run's verdict.

    Attributes:
      name: ``"ok"`` or the failure's name (the second column of :data:`EXIT_TABLE`).
      exit_status: the process exit status for it.
      message: one line saying what happened and when (empty when ``ok``).
    """

    name: str
    exit_status: int
    message: str

    @property
    def ok(self) -> bool:
        """True for a safe, successful run."""
        return self.exit_status == EXIT_OK


def outcome(metrics: Metrics) -> Outcome:
    """The verdict of a finished run, the first failure of :data:`EXIT_TABLE` that applies."""
    unit = "time units" if metrics.mode == "kinematic" else "s"
    if metrics.mode == "mujoco" and metrics.collided:
        where = ""
        if metrics.first_contact_geoms is not None:
            where = f" ({metrics.first_contact_geoms[0]} - {metrics.first_contact_geoms[1]})"
        return Outcome(
            "collision",
            EXIT_COLLISION,
            f"collision at t = {metrics.first_contact_s:.4g} {unit}{where}, "
            f"{metrics.contact_steps} contact steps",
        )
    entered = metrics.entered_obstacle or (metrics.mode == "kinematic" and metrics.collided)
    if entered:
        when = metrics.first_entry_s if metrics.first_entry_s is not None else None
        when = metrics.first_contact_s if when is None else when
        name = f" {metrics.first_entry_obstacle}" if metrics.first_entry_obstacle else ""
        return Outcome(
            "entered W_i",
            EXIT_CSPACE_ENTRY,
            f"the controlled point entered the C-space obstacle{name} at t = {when:.4g} {unit}"
            + (f" (min w = {metrics.min_w:.4g})" if metrics.min_w is not None else ""),
        )
    if metrics.status == "unstable":
        return Outcome("unstable", EXIT_UNSTABLE, f"unstable: {metrics.message}")
    if metrics.status == "stuck":
        return Outcome("stuck", EXIT_STUCK, f"stuck: {metrics.message}")
    if metrics.status not in ("ok",):
        return Outcome(metrics.status, EXIT_UNSTABLE, f"{metrics.status}: {metrics.message}")
    if not metrics.reached_path:
        return Outcome(
            "path not reached",
            EXIT_PATH_NOT_REACHED,
            f"the path was not reached in {metrics.duration_s:g} {unit}",
        )
    asked = metrics.patrol_speed_expected
    speed = metrics.patrol_speed_mean
    if asked is not None and speed is not None and abs(speed) < PATROL_SPEED_FRACTION * asked:
        return Outcome(
            "not patrolling",
            EXIT_NOT_PATROLLING,
            f"patrol speed {abs(speed):.3g} is below {PATROL_SPEED_FRACTION:g} x the "
            f"{asked:.3g} the law asks (from t = {metrics.time_to_path_s:.4g} {unit})",
        )
    return Outcome("ok", EXIT_OK, "")
