"""The one way pmsmlab writes files: atomically, CSV by the :mod:`csv` module, JSON by one
encoder.

A bottom layer: it imports nothing from pmsmlab, so every layer (engine results, sweeps,
the report, the cache) writes through it.

Atomic
    :func:`atomic_write` writes to a temporary file beside the target (``.<name>.<random>
    .tmp``), flushes and fsyncs it, then renames it over the target with :func:`os.replace`:
    an interrupted run leaves the old file or the new one, never a truncated one (at most a
    stray ``*.tmp`` file).
CSV
    :func:`csv_rows_text` (rows of dicts), :func:`csv_text` (a numeric array) and
    :func:`stream_csv` (long numeric columns, written block by block): ``\\n``
    line ends, floats with 9 significant digits (``%.9g``), NaN as ``nan``, booleans as
    ``true``/``false``, None as an empty cell; quoting by :mod:`csv` (a cell with a comma,
    a quote or a line break is quoted, quotes doubled).
JSON
    :func:`json_text`: strict JSON (NaN and ±inf as ``null``), NumPy scalars and arrays as
    Python numbers and lists, paths as strings, UTF-8 (not ``\\u`` escapes), indented by 2,
    one trailing newline. :func:`to_builtin` is the ``default=`` hook of :func:`json.dumps`
    for the NumPy values alone (the cache's canonical keys use it).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "atomic_savefig",
    "atomic_write",
    "atomic_write_text",
    "csv_cell",
    "csv_rows_text",
    "csv_text",
    "json_text",
    "stream_csv",
    "jsonable",
    "to_builtin",
]


# ---------------------------------------------------------------- atomic
def atomic_write(path: str | Path, write: Callable[[str], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then move it into place.

    Parameters
    ----------
    path : str or Path
        The target; its folder is created if missing.
    write : callable
        ``write(tmp_path)`` writes the whole content to ``tmp_path`` (a ``str``).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, fsynced before the rename.

    Parameters
    ----------
    path : str or Path
        The target.
    text : str
        The whole content.

    Returns
    -------
    Path
        ``path``.
    """

    def _write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())

    return atomic_write(path, _write)


def atomic_savefig(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """``fig.savefig`` to ``path`` atomically (format from the suffix).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        The target; ``.png`` is written with zlib level 1 (3x faster, files ~2x larger).
    **kwargs
        Passed to ``savefig``.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    if fmt == "png":
        kwargs.setdefault("pil_kwargs", {"compress_level": 1})
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, **kwargs))


# ---------------------------------------------------------------- CSV
def csv_cell(value: Any) -> str:
    """The text of one CSV cell (module docstring), before quoting.

    Parameters
    ----------
    value : object
        A number, bool, None or anything with a ``str``.

    Returns
    -------
    str
        ``true``/``false``, ``%.9g`` for floats (``nan``, ``inf``), ``""`` for None.
    """
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, float | np.floating):
        return "nan" if math.isnan(value) else f"{float(value):.9g}"
    if value is None:
        return ""
    return str(value)


def csv_rows_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> str:
    """Rows (dicts) as CSV text.

    Parameters
    ----------
    rows : sequence of mapping
        One dict per row; a missing column is an empty cell.
    columns : sequence of str, optional
        The header; default: the first row's keys (no rows, no columns: an empty header).

    Returns
    -------
    str
        The header line and one line per row, each ending in ``\\n``.
    """
    buf = io.StringIO()
    cols = list(columns) if columns is not None else (list(rows[0]) if rows else [])
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for r in rows:
        writer.writerow([csv_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def csv_text(header: str, data: Any, fmt: str | list[str] = "%.9g") -> str:
    """Numeric rows as CSV text with a one-line ``header`` (no comment marker).

    Parameters
    ----------
    header : str
        The header line, comma-separated, without its newline.
    data : array_like
        2-D numbers, one row per line.
    fmt : str or list of str
        ``printf`` format of every column, or one per column.

    Returns
    -------
    str
        The header and the rows, each line ending in ``\\n``.
    """
    buf = io.StringIO()
    np.savetxt(buf, np.asarray(data), fmt=fmt, delimiter=",", header=header, comments="")
    return buf.getvalue()


def stream_csv(
    path: str | Path,
    header: str,
    columns: Sequence[Any],
    fmt: str | list[str],
    block: int = 100_000,
) -> Path:
    """Write numeric columns as CSV to ``path`` atomically, ``block`` rows at a time, so a
    long run never holds its whole text in memory.

    Parameters
    ----------
    path : str or Path
        The target file.
    header : str
        The header line, comma-separated, without its newline.
    columns : sequence of array_like
        1-D or 2-D arrays of equal length (rows), stacked side by side.
    fmt : str or list of str
        ``printf`` format of every column, or one per column.
    block : int
        Rows formatted at a time.

    Returns
    -------
    Path
        ``path``.
    """
    n = len(columns[0])

    def _write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(header + "\n")
            for a in range(0, n, block):
                rows = np.column_stack([np.asarray(c)[a : a + block] for c in columns])
                np.savetxt(fh, rows, fmt=fmt, delimiter=",")
            fh.flush()
            os.fsync(fh.fileno())

    return atomic_write(path, _write)


# ---------------------------------------------------------------- JSON
def to_builtin(obj: Any) -> Any:
    """The ``default=`` hook of :func:`json.dumps` for NumPy values.

    Parameters
    ----------
    obj : object
        What :mod:`json` cannot serialize by itself.

    Returns
    -------
    object
        ``bool``/``int``/``float`` for a NumPy scalar, a list for an array.

    Raises
    ------
    TypeError
        For anything else.
    """
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON-able")


def jsonable(obj: Any, default: Callable[[Any], Any] | None = None) -> Any:
    """``obj`` made of JSON types only: non-finite floats as None, NumPy as Python, paths
    and dict keys as strings, tuples as lists.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numbers, strings, NumPy values, paths.
    default : callable, optional
        Applied to any other object (e.g. ``str``); without it such an object raises.

    Returns
    -------
    object
        A structure :func:`json.dumps` writes with ``allow_nan=False``.

    Raises
    ------
    TypeError
        For an object of another type when ``default`` is None.
    """
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v, default) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v, default) for v in obj]
    if isinstance(obj, np.generic | np.ndarray):
        return jsonable(to_builtin(obj), default)
    if isinstance(obj, Path):
        return str(obj)
    if default is not None:
        return jsonable(default(obj))
    raise TypeError(f"{type(obj).__name__} is not JSON-able")


def json_text(obj: Any, default: Callable[[Any], Any] | None = None) -> str:
    """Strict, indented JSON text of ``obj`` (module docstring).

    Parameters
    ----------
    obj : object
        As for :func:`jsonable`.
    default : callable, optional
        As for :func:`jsonable`.

    Returns
    -------
    str
        The JSON text with one trailing newline.
    """
    return json.dumps(jsonable(obj, default), indent=2, allow_nan=False, ensure_ascii=False) + "\n"
