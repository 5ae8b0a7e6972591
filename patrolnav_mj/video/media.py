"""mediapy and the ffmpeg binary that imageio-ffmpeg ships."""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import shutil
import sys
from types import ModuleType


def bundled_ffmpeg() -> str | None:
    """The ffmpeg to use: the one on ``PATH``, else imageio-ffmpeg's, else ``None``."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return None


def _configure(mediapy: ModuleType) -> None:
    if shutil.which("ffmpeg"):
        return
    binary = bundled_ffmpeg()
    if binary is not None:
        mediapy.set_ffmpeg(binary)


class _ConfigureMediapy(importlib.abc.MetaPathFinder):
    """Configures mediapy right after it is imported (mediapy imports matplotlib: 0.4 s)."""

    def find_spec(self, name, path, target=None):  # noqa: ANN001, ANN202
        if name != "mediapy":
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None:
            return None
        loader = spec.loader
        original = loader.exec_module

        def exec_module(module: ModuleType) -> None:
            original(module)
            _configure(module)

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def use_bundled_ffmpeg() -> None:
    """Point mediapy at imageio-ffmpeg's ffmpeg when no ``ffmpeg`` is on ``PATH``.

    mediapy looks for a program named ``ffmpeg``; on a machine without one,
    ``mediapy.write_video`` fails with "Program 'ffmpeg' is not found". When mediapy
    is already imported it is configured now; otherwise as soon as it is imported
    (an import hook), so that importing :mod:`patrolnav_mj` stays cheap.
    """
    if "mediapy" in sys.modules:
        _configure(sys.modules["mediapy"])
    elif not any(isinstance(finder, _ConfigureMediapy) for finder in sys.meta_path):
        sys.meta_path.insert(0, _ConfigureMediapy())
