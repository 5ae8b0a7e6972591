"""The one progress-bar factory: tqdm on stderr, only when stderr is a terminal.

Used by rollouts (physics steps), videos (frames), sweeps and comparisons (runs): the
bars show the rate and the time left, and never reach a log file or a pipe.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tqdm import tqdm


def progress_bar(
    total: int, *, unit: str, label: str, enabled: bool = True, leave: bool = True
) -> tqdm | None:
    """A bar over ``total`` items of ``unit`` (``None`` when ``enabled`` is false).

    Args:
      total: the number of items.
      unit: what an item is (``"step"``, ``"frame"``, ``"run"``).
      label: the text before the bar.
      enabled: ``False`` returns ``None`` (``-q``).
      leave: keep the finished bar on screen.
    """
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit=unit,
        desc=label,
        file=sys.stderr,
        leave=leave,
        dynamic_ncols=True,
        disable=not sys.stderr.isatty(),
    )
