"""Reading a user's robot MJCF: one-line errors for a missing file, bad XML or a missing asset.

The asset files a model names (meshes, textures, height fields, skins) are checked before
MuJoCo reads them, relative to the model's folder and its ``meshdir`` / ``texturedir``, and
rewritten as absolute paths, so the robot compiles the same when attached into a scene
elsewhere.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco

from controllers.support.errors import InputError

MAX_MODEL_BYTES = 16 * 1024 * 1024
"""Largest robot MJCF file read (bytes)."""


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def robot_spec(path: str, where: str = "robot.mjcf") -> mujoco.MjSpec:
    """The robot's MJCF at ``path`` as an editable spec, its asset paths made absolute.

    Raises :class:`InputError` (one line, naming ``where``, the file and the element) for a
    missing or oversized file, invalid MJCF, or an asset file that does not exist.
    """
    file = Path(path)
    if not file.is_file():
        raise InputError(f"{where}: {path}: no such file")
    if file.stat().st_size > MAX_MODEL_BYTES:
        raise InputError(f"{where}: {path}: larger than {MAX_MODEL_BYTES} bytes")
    try:
        spec = mujoco.MjSpec.from_file(str(file))
    except Exception as error:  # mujoco raises ValueError with the XML parser's message
        raise InputError(f"{where}: {path}: not a valid MJCF model: {_one_line(error)}") from None
    folder = file.resolve().parent
    kinds = (
        ("mesh", spec.meshes, spec.meshdir),
        ("texture", spec.textures, spec.texturedir),
        ("hfield", spec.hfields, spec.meshdir),
        ("skin", spec.skins, spec.meshdir),
    )
    for kind, elements, subdir in kinds:
        for element in elements:
            name = getattr(element, "file", "")
            if not name:
                continue
            candidate = Path(name)
            if not candidate.is_absolute():
                candidate = folder / (subdir or "") / name
            if not candidate.is_file():
                label = element.name or name
                raise InputError(
                    f"{where}: {path}: {kind} '{label}': file '{name}' not found "
                    f"(looked for {candidate})"
                )
            element.file = os.fspath(candidate)
    spec.meshdir = ""
    spec.texturedir = ""
    return spec


def compiled(spec: mujoco.MjSpec, path: str, where: str = "robot.mjcf") -> mujoco.MjModel:
    """``spec.compile()`` with MuJoCo's error as one :class:`InputError` line."""
    try:
        return spec.compile()
    except Exception as error:
        raise InputError(f"{where}: {path}: MuJoCo cannot compile it: {_one_line(error)}") from None
