"""What the controller is doing at each logged step, in words a viewer reads without the paper.

The closed loop (17) is ``u = F0 + sigma K`` with ``F0 = delta f + u_p g`` (reach and
patrol the path) and ``K = beta p^2 g`` (the switching term of the obstacles). At
each step of a MuJoCo rollout :func:`narrate` picks one of

* ``heading for the path``: ``F0`` dominates (``|K| < AVOIDING_SHARE |F0|``);
* ``avoiding: turning left around W2`` (or right): the switching term matters; the
  obstacle is the one with the largest barrier term ``1 / w_i``, and left/right is
  the sense in which the robot actually goes round its centre (counterclockwise:
  left);
* ``sliding along the switching curve``: the Filippov sliding mode (``|sigma| < 1``);
* ``patrolling the path (counterclockwise)``: after the path is reached;
* ``COLLISION: touching W2``: the robot touches an obstacle (a MuJoCo contact), and
  ``INSIDE W2: entered the C-space obstacle``: the controlled point is inside a ``W_i``.
  These two override every other state, are never merged away however short, and
  stay on the caption ``ALERT_HOLD_S`` after the last step that showed them.

States shorter than ``MIN_STATE_S`` are merged into the one before, so the caption
does not flicker where the controller hovers at a threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.fields.switching_law import Out

HEADING, AVOIDING, SLIDING, PATROLLING, INSIDE, CONTACT = 0, 1, 2, 3, 4, 5
"""State codes of :attr:`Narration.state`."""

ALERTS = (INSIDE, CONTACT)
"""The states that report a failure (the caption, the marker and the trail turn red)."""

ALERT_HOLD_S = 0.5
"""How long a contact or an entry stays on the caption after it ends (s)."""

AVOIDING_SHARE = 0.25
"""The switching term counts as avoiding above this fraction of ``|F0|``."""

MIN_STATE_S = 0.3
"""Shortest state shown (s)."""

SPEED_WINDOW_S = 0.05
"""Half-width of the central difference that gives the speed (s)."""


@dataclass(frozen=True)
class Narration:
    """Per logged step ``(K,)``: what the caption says.

    Attributes:
      state: one of ``HEADING, AVOIDING, SLIDING, PATROLLING``.
      obstacle: index of the obstacle being avoided, touched or entered (-1 when none).
      turn: +1 left (counterclockwise round it), -1 right, 0 none.
      speed: the controlled point's speed (m/s).
      names: the obstacles' names.
      patrol_turn: +1 when the patrol goes counterclockwise, -1 clockwise, 0 unknown.
    """

    state: np.ndarray
    obstacle: np.ndarray
    turn: np.ndarray
    speed: np.ndarray
    names: tuple[str, ...]
    patrol_turn: int

    def words(self, step: int) -> str:
        """The caption's description of logged step ``step``."""
        state = int(self.state[step])
        if state == CONTACT:
            return f"COLLISION: touching {self.names[int(self.obstacle[step])]}"
        if state == INSIDE:
            return f"INSIDE {self.names[int(self.obstacle[step])]}: entered the C-space obstacle"
        if state == SLIDING:
            return "sliding along the switching curve"
        if state == PATROLLING:
            sense = {1: " (counterclockwise)", -1: " (clockwise)"}.get(self.patrol_turn, "")
            return f"patrolling the path{sense}"
        if state == AVOIDING and self.obstacle[step] >= 0:
            side = "left" if self.turn[step] > 0 else "right"
            return f"avoiding: turning {side} around {self.names[int(self.obstacle[step])]}"
        return "heading for the path"

    def alert(self, step: int) -> bool:
        """Whether logged step ``step`` shows a collision or an entry into a ``W_i``."""
        return int(self.state[step]) in ALERTS

    def phrases(self) -> list[str]:
        """Every description this run uses (to size the caption's font)."""
        seen = {self.words(int(step)) for step in self._changes()}
        return sorted(seen)

    def _changes(self) -> np.ndarray:
        key = self.state * 4096 + (self.obstacle + 1) * 4 + (self.turn + 1)
        return np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))


def speeds(t: np.ndarray, positions: np.ndarray, window_s: float = SPEED_WINDOW_S) -> np.ndarray:
    """Speed ``(K,)`` (m/s) of ``positions`` ``(K, 2)`` at times ``t`` ``(K,)`` (s).

    A central difference over ``+- window_s`` (one-sided at the ends).
    """
    count = len(t)
    if count < 2:
        return np.zeros(count)
    dt = float(np.median(np.diff(t)))
    half = max(1, round(window_s / dt)) if dt > 0 else 1
    index = np.arange(count)
    low = np.clip(index - half, 0, count - 1)
    high = np.clip(index + half, 0, count - 1)
    span = t[high] - t[low]
    span = np.where(span > 0, span, 1.0)
    return np.linalg.norm(positions[high] - positions[low], axis=1) / span


def _merge_short(key: np.ndarray, t: np.ndarray, shortest: float) -> np.ndarray:
    """``key`` with every run shorter than ``shortest`` (s) replaced by the run before."""
    key = key.copy()
    starts = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    ends = np.concatenate([starts[1:], [len(key)]])
    for start, end in zip(starts[1:], ends[1:], strict=True):
        duration = t[end - 1] - t[start] if end < len(key) else np.inf
        if duration < shortest:
            key[start:end] = key[start - 1]
    return key


def narrate(
    field_values: np.ndarray,
    t: np.ndarray,
    positions: np.ndarray,
    sigma: np.ndarray,
    centres: np.ndarray,
    names: tuple[str, ...],
    barrier_terms: np.ndarray,
    reached_at: float | None,
    path_centre: np.ndarray,
    touching: np.ndarray | None = None,
    inside: np.ndarray | None = None,
) -> Narration:
    """The caption's states of a recorded run.

    Args:
      field_values: the closed loop's outputs at ``positions`` ``(K, len(Out))``
        (:meth:`SupervisoryField.batch`, indexed by :class:`Out`).
      t: logged times ``(K,)`` (s).
      positions: the controlled point ``(K, 2)`` (m).
      sigma: the branch in force ``(K,)`` (``|sigma| < 1`` while sliding).
      centres: the obstacles' centres ``(n, 2)`` (m).
      names: their names.
      barrier_terms: ``1 / w_i`` at ``positions`` ``(K, n)``.
      reached_at: when the path was reached (s), or ``None``.
      path_centre: a point inside the path (m), for the patrol's sense.
      touching: ``(K,)`` the obstacle the robot touches at each step (-1: none).
      inside: ``(K,)`` the ``W_i`` the controlled point is inside at each step (-1: none).
    """
    count = len(t)
    speed = speeds(t, positions)
    f0 = np.hypot(field_values[:, Out.F0X], field_values[:, Out.F0Y])
    k = np.hypot(field_values[:, Out.KX], field_values[:, Out.KY])
    state = np.full(count, HEADING, dtype=np.int64)
    obstacle = np.full(count, -1, dtype=np.int64)
    turn = np.zeros(count, dtype=np.int64)
    velocity = np.gradient(positions, t, axis=0) if count > 1 else np.zeros_like(positions)
    if len(names):
        nearest = np.argmax(barrier_terms, axis=1)
        avoiding = k > AVOIDING_SHARE * f0
        state[avoiding] = AVOIDING
        obstacle[avoiding] = nearest[avoiding]
        relative = positions - centres[nearest]
        cross = relative[:, 0] * velocity[:, 1] - relative[:, 1] * velocity[:, 0]
        turn[avoiding] = np.where(cross[avoiding] >= 0, 1, -1)
    state[np.abs(sigma) < 1 - 1e-9] = SLIDING
    patrol_turn = 0
    if reached_at is not None:
        after = t >= reached_at
        state[after] = PATROLLING
        obstacle[after], turn[after] = -1, 0
        relative = positions[after] - path_centre
        cross = relative[:, 0] * velocity[after, 1] - relative[:, 1] * velocity[after, 0]
        if len(cross):
            patrol_turn = 1 if float(np.mean(cross)) >= 0 else -1
    obstacle[state != AVOIDING] = -1
    turn[state != AVOIDING] = 0
    key = _merge_short(state * 4096 + (obstacle + 1) * 4 + (turn + 1), t, MIN_STATE_S)
    state, rest = np.divmod(key, 4096)
    obstacle, turn = np.divmod(rest, 4)
    obstacle, turn = obstacle - 1, turn - 1
    for code, which in ((INSIDE, inside), (CONTACT, touching)):  # contact wins: last
        if which is None:
            continue
        held = _held(np.asarray(which, dtype=np.int64), t, ALERT_HOLD_S)
        alert = held >= 0
        state[alert], obstacle[alert], turn[alert] = code, held[alert], 0
    return Narration(state, obstacle, turn, speed, tuple(names), patrol_turn)


def _held(which: np.ndarray, t: np.ndarray, hold_s: float) -> np.ndarray:
    """``which`` ``(K,)`` (an index, -1 for none) kept on for ``hold_s`` after each on step."""
    on = np.flatnonzero(which >= 0)
    held = np.full(len(which), -1, dtype=np.int64)
    if len(on) == 0:
        return held
    # the last on step at or before each step, and whether it is recent enough
    last = np.searchsorted(on, np.arange(len(which)), side="right") - 1
    recent = last >= 0
    recent[recent] = t[recent] - t[on[last[recent]]] <= hold_s
    held[recent] = which[on[last[recent]]]
    return held
