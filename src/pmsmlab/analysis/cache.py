"""The one on-disk cache: finished sweep points (an interrupted sweep resumes where it stopped)
and drawn figures (a rerun skips a figure whose data and code are unchanged).

Each point is a JSON-able dict of *all* the settings that determine its result: a sweep
point's settings, or a figure's name and the digest of the data it shows
(:func:`figure_point`); the figure's "result" is the list of files it wrote, and it counts
as fresh only while they all exist (:meth:`PointCache.fresh`). Its key is
the SHA-256 of the canonical JSON of ``{"point": point, "version": version}``: keys sorted,
no insignificant whitespace, floats written with :func:`repr` (the shortest string that
reads back as the same double, so the key is exact: 0.1 and 0.1000000000000001 differ).
Numbers keep their JSON type, so ``1`` and ``1.0`` are different settings. ``version`` is a
string given to :class:`PointCache`; change it when a code change alters results and every
old entry becomes a miss.

One file per point, ``<key>.json``, holding the point, the version and the result. Files are
written atomically (:func:`pmsmlab.files.atomic_write_text`): to a temporary file in the same
directory (``.<key>.json.<random>.tmp``), flushed and fsynced, then renamed over the final
name with :func:`os.replace`. A run killed
at any moment therefore leaves either the whole entry or none (at most a stray ``*.tmp``
file, which is never read). A file that is unreadable, is not valid JSON or does not hold
the expected point and version is treated as a miss and overwritten by the next
:meth:`PointCache.put`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Sequence
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

import pmsmlab
from pmsmlab.errors import ParameterError
from pmsmlab.files import atomic_write_text, to_builtin

__all__ = ["PointCache", "array_digest", "canonical_json", "figure_point", "to_jsonable"]


def canonical_json(obj: Any) -> str:
    """Serialize ``obj`` to its canonical JSON text.

    Parameters
    ----------
    obj : JSON-able
        Dicts with string keys, lists/tuples, str, int, float, bool, None; NumPy scalars and
        arrays are converted to their Python equivalents.

    Returns
    -------
    str
        Keys sorted, separators ``","`` and ``":"``, ASCII only, floats by :func:`repr`
        (NaN and ±inf as ``NaN``/``Infinity``, as Python's :mod:`json` reads them).

    Raises
    ------
    TypeError
        If ``obj`` holds something that is not JSON-able.
    """
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=to_builtin)


def to_jsonable(obj: Any) -> Any:
    """Return ``obj`` as it reads back from JSON (tuples become lists, NumPy becomes Python).

    Parameters
    ----------
    obj : JSON-able
        As for :func:`canonical_json`.

    Returns
    -------
    object
        ``json.loads(canonical_json(obj))``.
    """
    return json.loads(canonical_json(obj))


class PointCache:
    """A directory of finished sweep points keyed by their full settings.

    Parameters
    ----------
    directory : str or os.PathLike
        Where the entries live; created if missing.
    version : str, optional
        Mixed into every key (default ``""``). Change it when results of the same settings
        change (new code), so old entries are no longer used.

    Raises
    ------
    ParameterError
        If ``directory`` exists and is not a directory or cannot be created.
    """

    def __init__(self, directory: str | os.PathLike[str], version: str = "") -> None:
        if not isinstance(version, str):
            raise ParameterError("version", f"must be a string, got {version!r}")
        self.directory = Path(directory)
        self.version = version
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError("cache", f"cannot use {str(self.directory)!r}: {exc}") from exc

    def __repr__(self) -> str:
        return f"PointCache({str(self.directory)!r}, version={self.version!r})"

    def key(self, point: dict[str, Any]) -> str:
        """Return the SHA-256 hex digest that names ``point``'s entry.

        Parameters
        ----------
        point : dict
            The full, JSON-able settings of the point.

        Returns
        -------
        str
            64 lowercase hex digits.
        """
        text = canonical_json({"point": point, "version": self.version})
        return hashlib.sha256(text.encode("ascii")).hexdigest()

    def path(self, point: dict[str, Any]) -> Path:
        """Return the file that holds (or will hold) ``point``'s entry.

        Parameters
        ----------
        point : dict
            The full, JSON-able settings of the point.

        Returns
        -------
        pathlib.Path
            ``directory / (key + ".json")``.
        """
        return self.directory / f"{self.key(point)}.json"

    def get(self, point: dict[str, Any]) -> dict[str, Any] | None:
        """Return the cached result of ``point``, or None on a miss.

        Parameters
        ----------
        point : dict
            The full, JSON-able settings of the point.

        Returns
        -------
        dict or None
            The stored result; None if there is no entry or the entry is unreadable,
            corrupt, partial, or holds another point or version.
        """
        path = self.path(point)
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError):
            return None
        if (
            not isinstance(entry, dict)
            or entry.get("version") != self.version
            or not isinstance(entry.get("result"), dict)
            or canonical_json(entry.get("point")) != canonical_json(point)
        ):
            return None
        return entry["result"]

    def put(self, point: dict[str, Any], result: dict[str, Any]) -> None:
        """Store ``result`` for ``point`` atomically, replacing any previous entry.

        Parameters
        ----------
        point : dict
            The full, JSON-able settings of the point.
        result : dict
            The JSON-able result.

        Raises
        ------
        TypeError
            If ``point`` or ``result`` is not JSON-able.
        OSError
            If the entry cannot be written (e.g. disk full); no partial entry is left.
        """
        text = canonical_json({"point": point, "result": result, "version": self.version})
        atomic_write_text(self.path(point), text)
        self._fsync_directory()

    def fresh(self, point: dict[str, Any], outputs: Sequence[str | os.PathLike[str]]) -> bool:
        """True if ``point`` has an entry and every file it produced still exists.

        Parameters
        ----------
        point : dict
            The full, JSON-able settings (for a figure: :func:`figure_point`).
        outputs : sequence of path
            The files derived from it (a figure's PNG and SVG).

        Returns
        -------
        bool
            Whether the files can be kept instead of being made again.
        """
        return self.get(point) is not None and all(Path(p).exists() for p in outputs)

    def _fsync_directory(self) -> None:
        """Make the rename itself durable (POSIX); a no-op where directories cannot be opened."""
        try:
            dir_fd = os.open(self.directory, os.O_RDONLY)
        except OSError:
            return
        try:
            with contextlib.suppress(OSError):
                os.fsync(dir_fd)
        finally:
            os.close(dir_fd)


def code_version(root: str | os.PathLike[str] | None = None) -> str:
    """``"<pmsmlab version>+<sha256 of the source>"``: a cache version that changes whenever
    any module under ``root`` (default: the installed pmsmlab package) changes, so results
    computed by older code are never served as current (reading ~70 small files takes a few
    milliseconds). Settings such as the interval integrator are in the points themselves.

    Parameters
    ----------
    root : str or os.PathLike, optional
        The source tree hashed (default: the installed pmsmlab package).
    """
    root = Path(root) if root is not None else Path(pmsmlab.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return f"{pmsmlab.__version__}+{h.hexdigest()[:16]}"


def array_digest(*arrays: Any) -> str:
    """SHA-256 of the float64 bytes of ``arrays`` in order: a short, exact stand-in for
    large numeric data in a cache point.

    Parameters
    ----------
    *arrays : array_like
        Numbers of any shape.

    Returns
    -------
    str
        64 lowercase hex digits.
    """
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes())
    return h.hexdigest()


def figure_point(name: str, data: Any) -> dict[str, Any]:
    """The cache point of a figure: its name, the digest of the data it shows and the
    matplotlib version that draws it (the code that draws is in the cache's version).

    Parameters
    ----------
    name : str
        The figure's key, e.g. ``"bode"`` or ``"tracking/pi-1"``.
    data : JSON-able
        Everything the figure shows (use :func:`array_digest` for long arrays).

    Returns
    -------
    dict
        ``{"figure", "data", "matplotlib"}``.
    """
    digest = hashlib.sha256(canonical_json(data).encode("ascii")).hexdigest()
    return {"figure": name, "data": digest, "matplotlib": version("matplotlib")}
