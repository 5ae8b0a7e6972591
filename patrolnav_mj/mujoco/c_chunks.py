"""The C loop's chunks: ``mj_step(nstep)`` between snapshots, replayed where a check fails.

:func:`run_chunks` is the loop of :mod:`patrolnav_mj.mujoco.c_step`'s module docstring
("The GIL is free for the whole chunk ..."): each chunk starts from a :class:`Snapshot`
and a chunk that ends with a warning, a non-finite state or the stuck flag is rolled
back and replayed one check interval at a time.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from patrolnav_mj.mujoco import c_step
from patrolnav_mj.mujoco.c_step import BoundStep


class Snapshot:
    """What a chunk changes, to roll it back.

    MuJoCo's integration state, its warning counters (not part of the state), the C
    step's and the controller's contexts and the branch state.
    """

    SPEC = mujoco.mjtState.mjSTATE_INTEGRATION

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, step: BoundStep) -> None:
        self._model, self._data, self._step = model, data, step
        self._state = np.empty(mujoco.mj_stateSize(model, self.SPEC))
        warning = data.warning
        self._arrays = (
            warning.number,
            warning.lastinfo,
            step.context,
            *step.compiled.rollout_state,
        )
        self._saved = tuple(np.empty_like(array) for array in self._arrays)

    def take(self) -> None:
        """Remember the present."""
        mujoco.mj_getState(self._model, self._data, self._state, self.SPEC)
        for saved, array in zip(self._saved, self._arrays, strict=True):
            saved[:] = array

    def restore(self) -> None:
        """Return to the remembered present."""
        mujoco.mj_setState(self._model, self._data, self._state, self.SPEC)
        for saved, array in zip(self._saved, self._arrays, strict=True):
            array[:] = saved


def run_chunks(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    step: BoundStep,
    steps: int,
    check: Callable[[int], bool],
    check_every: int,
    on_progress: Callable[[int], None] | None = None,
) -> int:
    """Step ``steps`` times in chunks; returns how many steps ran (fewer: a check stopped it).

    ``check(k)`` is the step-by-step loop's check after step ``k`` (``True``: stop). Every
    chunk but the last ends on a check step, so a chunk whose checks all pass ends
    clean (no warning: they are cumulative) and the next one starts from a state the
    loop would also have continued from. A chunk that ends with a warning, a
    non-finite state or the stuck flag is replayed from its snapshot one check
    interval at a time, calling ``check`` at each check step.
    """
    snapshot = Snapshot(model, data, step)
    warnings, qpos, qvel = data.warning.number, data.qpos, data.qvel
    done = 0
    while done < steps:
        # the chunk's last step is the first check step at least CHUNK_STEPS on
        last = ((done + c_step.CHUNK_STEPS) // check_every) * check_every
        end = min(steps, last + 1)
        snapshot.take()
        mujoco.mj_step(model, data, nstep=end - done)
        flagged = step.results()[3]
        clean = not warnings.any() and np.isfinite(qpos).all() and np.isfinite(qvel).all()
        if clean and not flagged:
            done = end
            if on_progress is not None:
                on_progress(done)
            continue
        snapshot.restore()
        while done < end:
            # the next step the loop checks after: a multiple of check_every, or the last
            target = min(end - 1, -(-done // check_every) * check_every)
            mujoco.mj_step(model, data, nstep=target - done + 1)
            done = target + 1
            if target % check_every == 0 and check(target):
                return done
        step.clear_stuck_flag()  # a false alarm of the screen: the loop's own test passed
        if on_progress is not None:
            on_progress(done)
    return done
