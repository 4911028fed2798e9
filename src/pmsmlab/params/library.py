"""The motors shipped with pmsmlab, usable by name wherever a motor file goes.

Each is a motor TOML file in the package's ``motors/`` folder: a ``[motor]`` table (the
fields of :class:`~pmsmlab.params.MotorParams` or :class:`~pmsmlab.params.SalientMotorParams`,
all given) and an ``[about]`` table (``title``, ``source``) that cites where the numbers come
from; the file's comments give the details. :func:`load_motor` reads a shipped name or any
motor file (its ``[about]`` table, if any, is description only).
"""

from __future__ import annotations

import tomllib
from importlib.resources import files
from pathlib import Path
from typing import Any

from pmsmlab.errors import PmsmlabError
from pmsmlab.params.motor import Motor, MotorParams
from pmsmlab.params.toml_io import load_toml


def motor_library() -> dict[str, Path]:
    """The shipped motor files by name (the file's stem), sorted.

    Returns
    -------
    dict of str to Path
        E.g. ``{"motulator-ipmsm-2kw": .../motors/motulator-ipmsm-2kw.toml, ...}``.
    """
    folder = Path(str(files("pmsmlab") / "motors"))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def is_file_reference(ref: str) -> bool:
    """Whether ``ref`` names a file (a ``.toml`` suffix or a path separator) rather than a
    shipped motor.

    Parameters
    ----------
    ref : str
        A ``--motor`` value.
    """
    return ref.endswith(".toml") or "/" in ref or "\\" in ref


def load_motor(ref: str | Path) -> Motor:
    """The motor a ``--motor`` value names: a shipped motor (:func:`motor_library`) or a
    TOML file.

    Parameters
    ----------
    ref : str or Path
        A shipped name (``"motulator-ipmsm-2kw"``) or a path.

    Raises
    ------
    PmsmlabError
        An unknown name (naming the valid ones), or a file that cannot be read or does not
        validate (:func:`pmsmlab.params.load_toml`).
    """
    text = str(ref)
    if not isinstance(ref, Path) and not is_file_reference(text):
        shipped = motor_library()
        if text not in shipped:
            if not Path(text).exists():
                raise PmsmlabError(
                    f"motor: unknown {text!r} (shipped: {', '.join(shipped)}; or a FILE.toml)"
                )
        else:
            ref = shipped[text]
    return load_toml(ref, MotorParams, "motor", ignore=("about",))


def about(path: Path) -> dict[str, Any]:
    """The ``[about]`` table of a motor file (``title``, ``source``), empty if none.

    Parameters
    ----------
    path : Path
        A motor TOML file.
    """
    with open(path, "rb") as f:
        data = tomllib.load(f)
    table = data.get("about", {})
    return dict(table) if isinstance(table, dict) else {}
