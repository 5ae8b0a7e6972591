"""The feedback laws a scenario can select (``[control] law``): one registry, read everywhere.

In the spirit of dm_control's ``@SUITE.add``: a baseline law is one builder function
plus one registry entry::

    from controllers.scenario.law_registry import LAWS, LawSetting

    @LAWS.add("straight", description="drive straight at the nearest path point")
    def straight(setting: LawSetting) -> VirtualLaw:
        return Straight(setting.problem.geometry, setting.speed)

The builder gets a :class:`LawSetting` (the resolved scenario, the patrol speed every
law is asked for, the patrol direction, the speed cap) and returns a
:class:`~controllers.fields.baseline_laws.VirtualLaw`: ``command(x, y) -> (ux, uy)``
(m/s) at the controlled point. Everything that takes a law name reads this registry
(scenario validation, ``patrolnav run`` kinematic and MuJoCo, sweeps' ``control.law``
axis, ``bench compare``), and every baseline runs on the one differential-drive chain
of :class:`~controllers.robots.law_controller.LawController`.

``"paper"`` is the paper's own law (the closed loop (17) with ``[control] rule``,
compiled to C): it is registered with ``builder = None`` because its controller is
the supervisory field's chain, not a ``VirtualLaw``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, overload

from controllers.support.errors import InputError

if TYPE_CHECKING:
    from controllers.fields.baseline_laws import VirtualLaw
    from controllers.scenario.resolved import ResolvedScenario

PAPER_LAW = "paper"
"""The paper's law: the name of the one entry without a builder."""


@dataclass(frozen=True)
class LawSetting:
    """What a baseline's builder is given.

    Attributes:
      problem: the resolved scenario.
      speed: the patrol speed (m/s) asked of every law: the paper's on this path
        (:func:`controllers.scenario.laws.requested_speed`), capped at ``cap``.
      direction: ``+1`` when ``(dp/dy, -dp/dx)`` points along the paper's ``g``, else ``-1``.
      cap: the command speed cap (m/s) of the run, or ``None`` (uncapped).
    """

    problem: ResolvedScenario
    speed: float
    direction: int
    cap: float | None


LawBuilder = Callable[[LawSetting], "VirtualLaw"]
"""A baseline's builder: ``setting -> law``."""

_BUILT_IN_MODULE = "controllers.scenario.laws"
"""Where the built-in baselines register (imported on first use of the registry)."""


@dataclass(frozen=True)
class LawEntry:
    """One registered law: its name, one line of description, its builder (``None``: paper)."""

    name: str
    description: str
    builder: LawBuilder | None


class LawRegistry(Sequence[str]):
    """The registered law names, in registration order (a live sequence of strings).

    ``name in LAWS``, ``", ".join(LAWS)`` and iteration see laws registered at any time;
    :meth:`entry` gives a law's :class:`LawEntry`.
    """

    def __init__(self) -> None:
        self._entries: dict[str, LawEntry] = {}
        self._loaded = False

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True
            importlib.import_module(_BUILT_IN_MODULE)  # registers the baselines

    def add(self, name: str, *, description: str) -> Callable[[LawBuilder], LawBuilder]:
        """Register ``name`` with the decorated builder (a name may be registered once)."""
        if not name or not name.replace("-", "").replace("_", "").isalnum():
            raise ValueError(f"a law name is letters, digits, '-' and '_' (got {name!r})")

        def register(builder: LawBuilder) -> LawBuilder:
            self._insert(LawEntry(name, description, builder))
            return builder

        return register

    def add_paper(self, description: str) -> None:
        """Register the paper's law (no builder)."""
        self._insert(LawEntry(PAPER_LAW, description, None))

    def _insert(self, entry: LawEntry) -> None:
        if entry.name in self._entries:
            raise ValueError(f"law {entry.name!r} is already registered")
        self._entries[entry.name] = entry

    def remove(self, name: str) -> None:
        """Unregister ``name`` (a test's own law; the built-in laws stay)."""
        self._load()
        if name == PAPER_LAW:
            raise ValueError("the paper's law cannot be removed")
        self._entries.pop(name, None)

    def entry(self, name: str) -> LawEntry:
        """The entry of ``name``; :class:`InputError` naming the choices for an unknown one."""
        self._load()
        found = self._entries.get(name)
        if found is None:
            raise InputError(f"unknown law {name!r} (choose from {', '.join(self)})")
        return found

    def runtime_entries(self) -> tuple[LawEntry, ...]:
        """The laws registered outside the package (a user's, a test's), in order."""
        self._load()
        return tuple(
            entry
            for entry in self._entries.values()
            if entry.builder is not None and entry.builder.__module__ != _BUILT_IN_MODULE
        )

    def adopt(self, entries: Sequence[LawEntry]) -> None:
        """Register ``entries`` not registered yet (a worker process taking its parent's laws)."""
        self._load()
        for entry in entries:
            if entry.name not in self._entries:
                self._insert(entry)

    def baselines(self) -> tuple[str, ...]:
        """Every registered law but the paper's, in order."""
        return tuple(name for name in self if name != PAPER_LAW)

    def __iter__(self) -> Iterator[str]:
        self._load()
        return iter(tuple(self._entries))

    def __len__(self) -> int:
        self._load()
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._entries

    @overload
    def __getitem__(self, index: int) -> str: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[str]: ...

    def __getitem__(self, index: int | slice) -> str | Sequence[str]:
        self._load()
        return tuple(self._entries)[index]


LAWS = LawRegistry()
"""Every law a scenario can select; the baselines register in :mod:`controllers.scenario.laws`."""

LAWS.add_paper("the paper's closed loop (17) with the scenario's switching rule")
