"""Benchmark: what ``patrolnav validate --predict`` adds to ``validate``.

Timed in one process, interleaved, medians: the checks alone
(:func:`patrolnav_mj.scenarios.validation.validated_problem`), the kinematic
prediction (:func:`controllers.sim.kinematic.kinematic_outcome_metrics`) and the
robot's drive-model prediction
(:func:`patrolnav_mj.mujoco.robot_prediction.predicted_robot_metrics`, target < 0.5 s
for a 20 s scene), on the paper's seven-obstacle scenario and on the README's
sliding-trap example.
"""

from __future__ import annotations

import statistics
import time

from bench.timing import table

README_EXAMPLE = """
name = "ellipse-patrol"
duration_s = 20.0
[path]
expressions = ["x^2/4 + y^2 - 1"]
[[obstacles]]
name = "W1"
w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"
[[obstacles]]
name = "crate"
center = [-0.5, 2.4]
semi_axes = [0.6, 0.3]
angle_deg = 30.0
space = "physical"
[start]
x = 5.0
y = 0.0
theta_deg = 180.0
"""


def run(quick: bool) -> str:
    """Seconds of ``validate`` and of ``validate --predict``, and their ratio."""
    from controllers.sim.kinematic import kinematic_outcome_metrics
    from patrolnav_mj.mujoco.robot_prediction import predicted_robot_metrics
    from patrolnav_mj.scenarios.files import load_builtin, parse_scenario
    from patrolnav_mj.scenarios.validation import validated_problem

    scenarios = {
        "paper-fig4": load_builtin("paper-fig4"),
        "README example": parse_scenario(README_EXAMPLE),
    }
    repeats = 1 if quick else 5
    rows = []
    for label, scenario in scenarios.items():
        checks, kinematic, robot = [], [], []
        for _ in range(repeats):
            begin = time.perf_counter()
            problem = validated_problem(scenario)
            middle = time.perf_counter()
            kinematic_outcome_metrics(problem)
            later = time.perf_counter()
            predicted_robot_metrics(problem)
            end = time.perf_counter()
            checks.append(middle - begin)
            kinematic.append(later - middle)
            robot.append(end - later)
        check_s = statistics.median(checks)
        kinematic_s, robot_s = statistics.median(kinematic), statistics.median(robot)
        total = check_s + kinematic_s + robot_s
        rows.append(
            (
                label,
                f"{scenario.duration_s:g}",
                f"{check_s:.3f}",
                f"{kinematic_s:.3f}",
                f"{robot_s:.3f}",
                f"{total / check_s:.2f}",
            )
        )
    return "validate vs validate --predict (seconds, in process)\n" + table(
        rows,
        ("scenario", "sim s", "validate", "+ kinematic", "+ robot model", "--predict / validate"),
    )
