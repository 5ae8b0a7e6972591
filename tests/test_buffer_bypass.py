"""A path through the robust rule's buffer (issue 22, item 4): bypassed when the point
model patrols it, refused with the measured quantity when it does not.

The buffer's edge is a level set of ``w_i``, so at the tips of an elongated ellipse it
reaches ``(k - 1) a_i`` beyond ``W_i`` (``k = 1 + buffer / b_i``). Before 0.4.1 every
path crossing it was refused; 8 of 10 such refusals in the independent family had the
path 6-12 cm from the obstacle. Safety does not depend on it (the filter keeps
``h <= 1`` wherever the path runs), liveness does: these tests show both sides, in the
point model and in MuJoCo.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.sim.outcome import outcome
from controllers.support.errors import InputError
from patrolnav_mj.cli.parser import main
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.scenarios.buffer_bypass import BufferBypassNote

TIP = """
name = "tip"
duration_s = 25.0
[path]
expressions = ["x^2 + y^2 - 4"]
[start]
x = -3.5
y = 0.0
[control]
speed = 0.8
rule = "{rule}"
[[obstacles]]
name = "T1"
center = [{cx}, 0.0]
semi_axes = [0.9, 0.12]
space = "physical"
"""
SHALLOW = 3.24  # the C-space tip 8.4 cm outside the path: the edge bulges 10 cm inwards
DEEP = 3.18  # 2.4 cm: the edge crosses the path steeply, and the point model stalls


def test_a_shallow_crossing_is_accepted_with_a_note_and_the_robot_goes_round(tmp_path, capsys):
    path = tmp_path / "tip.toml"
    path.write_text(TIP.format(rule="robust", cx=SHALLOW))
    assert main(["validate", str(path)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("patrolnav: note: ")
    assert "lies inside the robust rule's safety buffer" in err and "'T1' 0.0841 m" in err
    with pytest.warns(BufferBypassNote):
        problem = pn.validate(path)
    result = rollout(problem)
    assert outcome(result.metrics).name == "ok"
    assert result.metrics.contact_steps == 0 and result.metrics.min_w > 0
    # it left the path at the tip (the edge is 10 cm inside it there) and came back
    xy = np.asarray(result.positions)[:, :2]
    radius = np.hypot(xy[:, 0], xy[:, 1])
    at_tip = (xy[:, 0] > 1.8) & (np.abs(xy[:, 1]) < 0.2)
    elsewhere = np.asarray(result.t) > result.metrics.time_to_path_s + 5.0
    elsewhere &= (xy[:, 0] < 0) & (np.abs(xy[:, 1]) < 0.5)
    assert at_tip.any() and elsewhere.any()
    assert 2.0 - radius[at_tip].min() > 0.05
    assert np.abs(radius[elsewhere] - 2.0).max() < 0.02


def test_a_steep_crossing_is_refused_with_the_point_models_verdict(tmp_path, capsys):
    path = tmp_path / "tip.toml"
    path.write_text(TIP.format(rule="robust", cx=DEEP))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "lies inside the robust rule's safety buffer" in err and "'T1' 0.0241 m" in err
    assert "the point model does not patrol it (not patrolling" in err


def test_negative_controls_rule14_says_nothing_and_an_overlap_is_still_refused(tmp_path):
    path = tmp_path / "tip.toml"
    path.write_text(TIP.format(rule="rule14", cx=SHALLOW))
    with warnings.catch_warnings():
        warnings.simplefilter("error", BufferBypassNote)
        pn.validate(path)  # no buffer under rule (14) alone: no crossing, no note
    path.write_text(TIP.format(rule="robust", cx=2.9))  # the ellipse meets the path
    with pytest.raises(InputError, match="Assumption 1"):
        pn.validate(path)
