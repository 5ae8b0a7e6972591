"""Reading files that anyone could have put there: regular files only, bounded, never blocking.

The compiled-controller cache and a sweep's folder are read back by later runs;
junk in them (a link to ``/dev/zero``, a FIFO, a directory, a huge file) must
neither hang nor exhaust memory. :func:`read_regular` ``lstat``-s first, then opens
with ``O_NOFOLLOW | O_NONBLOCK``, checks the descriptor again and reads at most
``limit + 1`` bytes.
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

READ_FLAGS = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
"""Never through a link, never blocking on a FIFO."""


class UnreadableFileError(Exception):
    """The path is there but is not a regular file of at most the limit (the reason as text)."""


def read_regular(path: Path, limit: int) -> bytes:
    """The bytes of the regular file ``path`` (not a link) of at most ``limit`` bytes.

    Raises:
      FileNotFoundError: nothing is at ``path``.
      UnreadableFileError: a directory, FIFO, device, socket or link, larger than ``limit``,
        or an I/O error (the reason, without the path).
    """
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        raise
    except OSError as error:
        raise UnreadableFileError(f"cannot read: {error.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise UnreadableFileError("not a regular file")
    try:
        handle = os.open(path, READ_FLAGS)
    except OSError as error:
        raise UnreadableFileError(f"cannot read: {error.strerror}") from None
    try:
        if not stat.S_ISREG(os.fstat(handle).st_mode):
            raise UnreadableFileError("not a regular file")
        data = b""
        while len(data) <= limit:
            block = os.read(handle, limit + 1 - len(data))
            if not block:
                break
            data += block
    except OSError as error:
        raise UnreadableFileError(f"cannot read: {error.strerror}") from None
    finally:
        os.close(handle)
    if len(data) > limit:
        raise UnreadableFileError(f"larger than {limit} bytes")
    return data


def file_sha256(path: Path) -> str:
    """SHA-256 (hex) of the bytes of ``path`` (read whole, in 1 MiB blocks)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
