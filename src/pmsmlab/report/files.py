"""Atomic file output: a file either appears whole or not at all."""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def atomic_write(path: str | Path, write: Callable[[str], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then move it into place.

    An interrupted run leaves at most a ``.tmp`` file, never a truncated ``path``.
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
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    def _write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
    return atomic_write(path, _write)


def atomic_savefig(fig, path: str | Path, **kwargs) -> Path:
    """``fig.savefig`` to ``path`` atomically (format from the suffix)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    if fmt == "png":
        kwargs.setdefault("pil_kwargs", {"compress_level": 1})  # 3x faster, files ~2x larger
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, **kwargs))


def csv_text(header: str, data, fmt: str | list[str] = "%.9g") -> str:
    """Numeric rows as CSV text with a one-line ``header`` (no comment marker)."""
    buf = io.StringIO()
    import numpy as np

    np.savetxt(buf, np.asarray(data), fmt=fmt, delimiter=",", header=header, comments="")
    return buf.getvalue()
