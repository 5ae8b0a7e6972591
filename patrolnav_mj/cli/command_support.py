"""What the ``patrolnav`` command handlers share: output folders, verdicts, exit statuses.

:func:`output_folder` (and :func:`creates_output_folder`, the decorator for a command
whose ``-o`` names a file) creates a command's missing output folders and removes
them again when it fails; :func:`outcome` and :func:`failed_run_metrics` import their
``controllers`` functions when first needed; :func:`with_rule` applies ``--rule``;
:func:`exit_status` turns a run's verdict into the exit status. Used by
:mod:`patrolnav_mj.cli.commands` and the handlers beside it.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from controllers.support.errors import InputError

if TYPE_CHECKING:
    from controllers.scenario.config import Scenario
    from controllers.scenario.resolved import ResolvedScenario
    from controllers.sim.metrics import Metrics
    from controllers.sim.outcome import Outcome


def outcome(metrics: Metrics) -> Outcome:
    """:func:`controllers.sim.outcome.outcome` (imported when first needed)."""
    from controllers.sim.outcome import outcome as verdict

    return verdict(metrics)


def failed_run_metrics(problem: ResolvedScenario, status: str, message: str) -> Metrics:
    """:func:`controllers.sim.metrics.failed_run_metrics` (imported when first needed)."""
    from controllers.sim.metrics import failed_run_metrics as record

    return record(problem, status, message)


@contextlib.contextmanager
def output_folder(folder: str | os.PathLike[str] | None) -> Iterator[None]:
    """Create ``folder`` and its missing parents for a command's output; undo it on failure.

    A user's ``-o runs/obstacles/x.mp4`` (or ``-o runs/obstacles`` for a sweep, whose
    parent is passed here) needs no ``mkdir``. The folders this creates are removed
    again, deepest first and only while empty, when the command fails (bad input,
    Ctrl-C): a refused command leaves nothing behind. A folder that cannot be
    created is one line (``InputError``); a name the output checks refuse anyway
    (empty, a NUL character, an existing file) creates nothing and is left to them.
    """
    created: list[Path] = []
    text = os.fspath(folder) if folder is not None else ""
    if isinstance(text, str) and text.strip() and "\x00" not in text:
        missing = []
        current = Path(text)
        try:
            while not current.exists() and not current.is_symlink():
                missing.append(current)
                if current.parent == current:
                    break
                current = current.parent
        except (OSError, ValueError):
            missing = []
        for path in reversed(missing):
            try:
                path.mkdir()
            except FileExistsError:
                continue
            except OSError as error:
                _remove_empty(created)
                raise InputError(f"{text}: cannot create folder {path}: {error.strerror}") from None
            created.append(path)
    try:
        yield
    except BaseException:
        _remove_empty(created)
        raise


def _remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (created in this order) deepest first, each only while empty."""
    for path in reversed(folders):
        with contextlib.suppress(OSError):
            path.rmdir()


Handler = Callable[[argparse.Namespace], int]


def creates_output_folder(handler: Handler) -> Handler:
    """A command whose ``-o`` names a file (or a sweep's folder): its parents are created.

    :func:`output_folder` around the whole command, for ``Path(args.output).parent``.
    """

    @functools.wraps(handler)
    def command(args: argparse.Namespace) -> int:
        output = getattr(args, "output", None)
        with output_folder(Path(output).parent if output else None):
            return handler(args)

    return command


def with_rule(scenario: Scenario, rule: str | None) -> Scenario:
    """The scenario with ``[control] rule`` replaced by a command-line ``--rule``."""
    if rule is None:
        return scenario
    return dataclasses.replace(scenario, control=dataclasses.replace(scenario.control, rule=rule))


def exit_status(verdict: Outcome, *, exit_zero: bool, stream_message: bool = True) -> int:
    """The exit status of a completed run, with its one line on stderr when it failed."""
    if verdict.ok:
        return 0
    if stream_message:
        print(f"patrolnav: run failed ({verdict.name}): {verdict.message}", file=sys.stderr)
    return 0 if exit_zero else verdict.exit_status
