"""The Python API's argument checks: one-line :class:`InputError` for a bad argument.

Used by :mod:`patrolnav_mj.api`: durations, flags, a scenario dict's keys and depth,
and the limits the API keeps (the longest run, the memory of returned frames).
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import Any

from controllers.support.errors import InputError

MAX_DURATION_S = 3600.0
"""The longest run the API simulates (s, or paper time units kinematically), as the CLI."""

MAX_FRAME_BYTES = 2 * 2**30
"""The most memory :func:`render` fills with returned frames (bytes, 2 GiB: 77 s of
640x480 at 30 fps); longer videos are streamed to a file (``output=``)."""

MAX_DOCUMENT_DEPTH = 32
"""How deeply a scenario dict may nest (a scenario file needs 3 levels)."""


def shown(value: object) -> str:
    """``repr(value)``, cut to 40 characters."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def checked_duration(value: object, function: str) -> float | None:
    """``duration`` checked: ``None``, or a real number in ``(0, MAX_DURATION_S]``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(
            f"{function}(duration={shown(value)}): duration must be a number "
            f"(simulated seconds), not {type(value).__name__}"
        )
    number = float(value)
    if not 0 < number <= MAX_DURATION_S:  # NaN fails too
        raise InputError(
            f"{function}(duration={number!r}): duration must be in (0, {MAX_DURATION_S:g}] "
            "simulated seconds"
        )
    return number


def checked_flag(value: object, name: str, function: str) -> bool:
    """A keyword that must be ``True`` or ``False`` (not 0, 1 or a string)."""
    if not isinstance(value, bool):
        raise InputError(f"{function}({name}={shown(value)}): {name} must be True or False")
    return value


def check_plain_document(document: Mapping[Any, Any]) -> None:
    """A scenario dict's keys are strings at every level, and it nests at most 32 deep."""
    pending: list[tuple[object, str, int]] = [(document, "", 1)]
    while pending:
        value, where, depth = pending.pop()
        if depth > MAX_DOCUMENT_DEPTH:
            raise InputError(
                f"scenario dict: nested more than {MAX_DOCUMENT_DEPTH} levels deep at {where}"
            )
        if isinstance(value, Mapping):
            for key, item in value.items():
                if not isinstance(key, str):
                    raise InputError(
                        f"scenario dict: keys must be strings, got {shown(key)} "
                        f"({type(key).__name__}) at {where or 'the top level'}"
                    )
                pending.append((item, f"{where}.{key}" if where else key, depth + 1))
        elif isinstance(value, list | tuple):
            pending.extend((item, f"{where}[{i}]", depth + 1) for i, item in enumerate(value))
