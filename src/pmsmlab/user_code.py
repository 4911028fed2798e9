"""Exceptions raised in the user's own code, told apart from pmsmlab's bugs.

A user controller (its factory, ``step``, ``reset``, ``linearize``), a load or a scenario
written in Python runs inside pmsmlab's loop; when it raises, the report must name the
user's file and line, not blame pmsmlab. A traceback frame is the **user's** when its file
lies outside the pmsmlab package, the standard library and the installed packages (for
example ``my_ctrl.py`` in the working folder); an exception is the user's when its
traceback, or that of the exception it was raised from, holds such a frame. A
``SyntaxError`` in a user file is the user's by its own file and line.

This module imports only the standard library: worker processes use it to describe a
failed point (:func:`location`) before the exception is turned into a string.
"""

from __future__ import annotations

import os
import sys
import sysconfig
import traceback
from dataclasses import dataclass
from pathlib import Path

#: The marker a point's one-line error carries when it came from the user's code.
MARK = "in your code:"

_PACKAGE = str(Path(__file__).resolve().parent) + os.sep


def _library_roots() -> tuple[str, ...]:
    names = ("stdlib", "platstdlib", "purelib", "platlib")
    roots = {sysconfig.get_path(n) for n in names} | {sys.prefix, sys.base_prefix}
    return tuple(str(Path(r).resolve()) + os.sep for r in roots if r)


_LIBRARY = _library_roots()


@dataclass(frozen=True)
class Frame:
    """One frame of the user's code.

    Parameters
    ----------
    file : str
        The file, relative to the working folder when it lies inside it.
    line : int
        The line number.
    function : str
        The function's name (``<module>`` for the module's top level).
    text : str
        The source line, stripped ("" when unavailable).
    """

    file: str
    line: int
    function: str
    text: str

    def __str__(self) -> str:
        return f"{self.file}, line {self.line}, in {self.function}"


def is_user_file(filename: str) -> bool:
    """Whether ``filename`` is the user's code (module docstring).

    Parameters
    ----------
    filename : str
        A frame's ``co_filename``.
    """
    if not filename or filename.startswith("<"):
        return False
    path = str(Path(filename).resolve())
    return not path.startswith(_PACKAGE) and not path.startswith(_LIBRARY)


def _shown(filename: str) -> str:
    try:
        return os.path.relpath(filename)
    except ValueError:  # another drive (Windows)
        return filename


def _frames_of(exc: BaseException) -> list[Frame]:
    if isinstance(exc, SyntaxError) and exc.filename and is_user_file(exc.filename):
        text = (exc.text or "").strip()
        return [Frame(_shown(exc.filename), exc.lineno or 0, "<module>", text)]
    out = []
    for fs in traceback.extract_tb(exc.__traceback__):
        if is_user_file(fs.filename):
            out.append(Frame(_shown(fs.filename), fs.lineno or 0, fs.name, (fs.line or "").strip()))
    return out


def user_error(exc: BaseException) -> tuple[BaseException, list[Frame]] | None:
    """The exception raised in the user's code and its user frames (outermost first), or
    None when ``exc`` did not come from user code.

    ``exc`` itself is looked at first, then the exceptions it was raised from
    (``__cause__``): a message pmsmlab adds (``controller my_ctrl.py:make: the factory
    raised ...``) keeps the user's frames.

    Parameters
    ----------
    exc : BaseException
        The exception caught.
    """
    seen: set[int] = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        seen.add(id(cur))
        frames = _frames_of(cur)
        if frames:
            return cur, frames
        cur = cur.__cause__
    return None


def one_line(exc: BaseException) -> str:
    """``"ExceptionType: message"`` on one line (just the type for an empty message).

    Parameters
    ----------
    exc : BaseException
        The exception.
    """
    message = " ".join(str(exc).split())
    name = type(exc).__name__
    return f"{name}: {message}" if message else name


def location(exc: BaseException) -> str:
    """``" (in your code: my_ctrl.py, line 12, in step)"`` for an exception from the user's
    code (its innermost user frame), else ``""``: appended to a failed point's one line.

    Parameters
    ----------
    exc : BaseException
        The exception.
    """
    found = user_error(exc)
    return f" ({MARK} {found[1][-1]})" if found else ""


def report(exc: BaseException) -> list[str] | None:
    """The lines that report an exception from the user's code, or None: the exception on
    the first line, then each user frame (outermost first) with its source line.

    Parameters
    ----------
    exc : BaseException
        The exception caught by the command line.
    """
    found = user_error(exc)
    if found is None:
        return None
    raised, frames = found
    head = str(exc) if raised is not exc else f"your code raised {one_line(raised)}"
    head = " ".join(head.split())
    lines = [head, "  in your code (innermost last):"]
    for f in frames:
        lines.append(f"    {f}")
        if f.text:
            lines.append(f"      {f.text}")
    return lines
