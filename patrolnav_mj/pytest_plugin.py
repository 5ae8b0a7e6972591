"""A pytest plugin for users' own test suites: assert that a robot never touches anything.

Registered through the ``pytest11`` entry point of the package, so it is active
wherever patrolnav is installed. It gives:

* the fixture ``patrolnav``: ``patrolnav.rollout(scenario, ...)``,
  ``patrolnav.kinematic(scenario, ...)`` and ``patrolnav.fleet(scenario, ...)`` (the
  :mod:`patrolnav_mj.api` functions, scenario files resolved relative to the test file),
  and ``patrolnav.assert_safe(result)`` (a fleet's names the robots and the pair that
  touched, and when);
* the marker ``@pytest.mark.patrolnav_scenario("file.toml", duration=None,
  require_path=True, kinematic=False)``: the scenario is run before the test's
  body, which fails with a readable message (the first contact's time, the geoms,
  the clearance, the entry into a ``W_i``) when the run was not safe; the body
  gets the finished run as the ``patrolnav_run`` fixture. ``rule=`` overrides the
  switching rule, ``model=`` the kinematic model (with ``kinematic=True``). A fleet
  scenario (``[[robots]]``) runs as a fleet (``duration`` and ``kinematic`` only).

A marker with a bad argument (an unknown keyword, ``duration=-5``, ``kinematic="yes"``)
or a scenario the checks refuse makes the test an error, with one line naming the
argument (``patrolnav_scenario(duration=-5): ...``), before anything is simulated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

MARKER_KEYWORDS = ("duration", "require_path", "kinematic", "rule", "model")
"""The keyword arguments of ``@pytest.mark.patrolnav_scenario``."""


def pytest_configure(config: pytest.Config) -> None:
    """Register the ``patrolnav_scenario`` marker."""
    config.addinivalue_line(
        "markers",
        "patrolnav_scenario(scenario, duration=None, require_path=True, kinematic=False): "
        "run the scenario (MuJoCo, or kinematic) and fail unless it is safe; the run is "
        "the patrolnav_run fixture",
    )


class PatrolnavHelper:
    """What the ``patrolnav`` fixture gives a test (see the module docstring)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def resolve(self, scenario: Any) -> Any:
        """A relative ``.toml`` path is taken from the test file's folder."""
        if isinstance(scenario, str | Path) and str(scenario).endswith(".toml"):
            path = Path(scenario)
            if not path.is_absolute():
                return self.folder / path
        return scenario

    def rollout(self, scenario: Any, **options: Any) -> Any:
        """:func:`patrolnav_mj.api.rollout`."""
        from patrolnav_mj import api

        return api.rollout(self.resolve(scenario), **options)

    def fleet(self, scenario: Any, **options: Any) -> Any:
        """:func:`patrolnav_mj.api.fleet` (a scenario with ``[[robots]]``)."""
        from patrolnav_mj import api

        return api.fleet(self.resolve(scenario), **options)

    def is_fleet(self, scenario: Any) -> bool:
        """Whether the scenario has ``[[robots]]`` (the marker then runs :meth:`fleet`)."""
        from patrolnav_mj import api

        return bool(api.scenario(self.resolve(scenario)).robots)

    def kinematic(self, scenario: Any, **options: Any) -> Any:
        """:func:`patrolnav_mj.api.kinematic`."""
        from patrolnav_mj import api

        return api.kinematic(self.resolve(scenario), **options)

    @staticmethod
    def assert_safe(result: Any, *, require_path: bool = True) -> None:
        """:func:`patrolnav_mj.api.assert_safe`."""
        from patrolnav_mj import api

        api.assert_safe(result, require_path=require_path)


@pytest.fixture
def patrolnav(request: pytest.FixtureRequest) -> PatrolnavHelper:
    """Rollouts and the safety assertion, scenario files relative to the test file."""
    return PatrolnavHelper(Path(str(request.node.path)).parent)


@pytest.fixture(autouse=True)
def patrolnav_run(request: pytest.FixtureRequest, patrolnav: PatrolnavHelper) -> Any:
    """The run of the test's ``patrolnav_scenario`` marker, already checked safe.

    Used automatically by every test: ``None`` for a test without the marker.
    """
    marker = request.node.get_closest_marker("patrolnav_scenario")
    if marker is None:
        return None
    scenario, options, require_path, kinematic = _marker_arguments(marker)
    from controllers.support.errors import InputError

    try:
        if patrolnav.is_fleet(scenario):  # a fleet: every robot, the pair that touched
            extra = sorted(set(options) - {"duration"})
            if extra:
                pytest.fail(f"{_shown(marker)}: {extra[0]}: not for a fleet", pytrace=False)
            run = patrolnav.fleet(scenario, kinematic=kinematic, **options)
        else:
            run = (patrolnav.kinematic if kinematic else patrolnav.rollout)(scenario, **options)
    except InputError as error:  # the API names the argument; say it was the marker's
        pytest.fail(f"{_shown(marker)}: {error}", pytrace=False)
    try:
        patrolnav.assert_safe(run, require_path=require_path)
    except AssertionError as error:
        request.node.stash[_UNSAFE] = str(error)  # fails the test's call (pytest_runtest_call)
    return run


_UNSAFE = pytest.StashKey[str]()


def _shown(marker: pytest.Mark) -> str:
    """The marker as written: ``patrolnav_scenario('x.toml', duration=-5)``."""
    arguments = [repr(a) for a in marker.args] + [f"{k}={v!r}" for k, v in marker.kwargs.items()]
    text = ", ".join(arguments)
    return f"patrolnav_scenario({text if len(text) <= 80 else text[:77] + '...'})"


def _marker_arguments(marker: pytest.Mark) -> tuple[Any, dict[str, Any], bool, bool]:
    """``(scenario, API keywords, require_path, kinematic)`` of a marker, checked.

    Fails the test (one line naming the argument) for a missing or extra positional
    argument, an unknown keyword, a ``require_path`` or ``kinematic`` that is not a
    bool, and ``model`` without ``kinematic=True``; the values the API takes
    (``duration``, ``rule``, ``model``) are checked by the API itself.
    """
    shown = _shown(marker)
    if len(marker.args) != 1:
        pytest.fail(
            f"{shown}: takes one scenario (a file, a built-in name, TOML text or a dict), "
            f"got {len(marker.args)} positional arguments",
            pytrace=False,
        )
    unknown = [key for key in marker.kwargs if key not in MARKER_KEYWORDS]
    if unknown:
        pytest.fail(
            f"{shown}: unknown argument {unknown[0]!r} (allowed: {', '.join(MARKER_KEYWORDS)})",
            pytrace=False,
        )
    options = dict(marker.kwargs)
    require_path = options.pop("require_path", True)
    kinematic = options.pop("kinematic", False)
    for name, value in (("require_path", require_path), ("kinematic", kinematic)):
        if not isinstance(value, bool):
            pytest.fail(f"{shown}: {name} must be True or False, got {value!r}", pytrace=False)
    if "model" in options and not kinematic:
        pytest.fail(
            f"{shown}: model chooses the kinematic model: add kinematic=True", pytrace=False
        )
    return marker.args[0], options, require_path, kinematic


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_call(item: pytest.Item) -> None:
    """Fail a marked test whose run was unsafe, before its body runs (a failure, not an error)."""
    message = item.stash.get(_UNSAFE, None)
    if message is not None:
        pytest.fail(message, pytrace=False)
