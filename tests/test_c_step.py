"""The chunked loop of ``patrolnav_mj.mujoco.c_step`` stops where the step-by-step loop stops.

A small MuJoCo model with a Python control callback that sends one NaN command at a
chosen step (MuJoCo's one-off ``BADCTRL`` warning) drives ``run_chunks`` with a stub
C step; the reference is the step-by-step loop with the rollout's own check. The
family covers the steps around the check and chunk boundaries, for several chunk
sizes. (A review found that a warning raised in the unchecked tail of a replayed
chunk was erased by the next rollback, and the run finished "ok".)
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from patrolnav_mj.mujoco import c_chunks, c_step
from patrolnav_mj.mujoco.run_checks import WARNING_CHECK_EVERY, instability

XML = """<mujoco><option timestep="0.002"/><worldbody><body><joint name="j" type="slide"
axis="1 0 0"/><geom size="0.1" mass="1"/></body></worldbody><actuator><motor joint="j"/>
</actuator></mujoco>"""


class _Compiled:
    rollout_state = (np.zeros(2), np.zeros(2))


class _Step:
    """The C step's interface, without C: the callback below is the controller."""

    context = np.zeros(4)
    compiled = _Compiled()

    def results(self):
        return (0, 0, 0, False, 0.0)

    def clear_stuck_flag(self):
        pass


@pytest.fixture
def one_nan_at(request):
    model = mujoco.MjModel.from_xml_string(XML)
    bad = [-1]

    def control(m, d):
        k = round(d.time / m.opt.timestep)
        d.ctrl[0] = np.nan if k == bad[0] else 0.1

    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(control)
    try:
        yield model, bad
    finally:
        mujoco.set_mjcb_control(previous)


def _stepwise(model, steps):
    data = mujoco.MjData(model)
    for k in range(steps):
        mujoco.mj_step(model, data)
        if k % WARNING_CHECK_EVERY == 0 and instability(model, data):
            return k + 1, instability(model, data)
    return steps, ""


def _chunked(model, steps, check_enabled=True):
    data = mujoco.MjData(model)
    stops = []

    def check(k):
        text = instability(model, data) if check_enabled else ""
        if text:
            stops.append(text)
        return bool(text)

    done = c_chunks.run_chunks(model, data, _Step(), steps, check, WARNING_CHECK_EVERY)
    return done, stops[0] if stops else ""


@pytest.mark.parametrize("chunk", [2000, 977, 50])
def test_a_one_off_warning_stops_the_chunked_loop_where_the_stepwise_loop_stops(
    one_nan_at, monkeypatch, tmp_path, chunk
):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    monkeypatch.setattr(c_step, "CHUNK_STEPS", chunk)
    model, bad = one_nan_at
    steps = 4100
    for bad[0] in (10, 1949, 1950, 1951, 1970, 1999, 2000, 2001, 2049, 3999, 4090):
        expected = _stepwise(model, steps)
        assert _chunked(model, steps) == expected, bad[0]
        if bad[0] < 4050:  # the reference itself stops (not a vacuous comparison)
            assert expected[0] < steps and "BADCTRL (x1)" in expected[1]
    # negative control: without the loop's check, nothing stops the chunked run
    bad[0] = 1970
    assert _chunked(model, steps, check_enabled=False) == (steps, "")


def test_a_run_with_more_contact_pairs_than_the_log_holds_keeps_every_pair(monkeypatch):
    """The C step's pair log is bounded: a run that fills it is redone in Python, whole."""
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    if c_step.step_library() is None:
        pytest.skip("no C compiler: rollout steps in Python")
    problem = validated_problem(load_builtin("paper-fig4"), avoidance=False)  # collides
    expected = rollout(problem, duration=4.0, loop="python")
    assert len(expected.contacts) > 1
    fitting = rollout(problem, duration=4.0)
    assert fitting.contacts == expected.contacts and fitting.metrics == expected.metrics
    monkeypatch.setattr(c_step, "PAIRS_PER_STEP", 0)  # no room: every pair overflows
    full = rollout(problem, duration=4.0)
    assert full.contacts == expected.contacts and full.metrics == expected.metrics
    # negative control: the C step alone would have lost the pairs
    calls = []
    original = c_step.BoundStep.results

    def seen(self):
        found = original(self)
        calls.append((found[2], len(self.pairs)))
        return found

    monkeypatch.setattr(c_step.BoundStep, "results", seen)
    rollout(problem, duration=4.0)
    assert any(pairs > room for pairs, room in calls)
