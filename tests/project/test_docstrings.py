"""Every public function and method of pmsmlab documents each of its parameters.

In the style of python-control's ``control/tests/docstrings_test.py``: the docstring of
every public function and public method (module level, or defined in a public class of the
module) has a NumPy ``Parameters`` section naming every parameter of its signature
(``self``/``cls`` excepted; ``*args``/``**kwargs`` as ``*args``/``**kwargs``). Several
parameters may share one entry (``a, b : float``). A method without a docstring of its own
that overrides a documented method of a base class inherits that documentation. Compiled
(numba) functions are checked through their Python function.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from collections.abc import Callable, Iterator
from typing import Any

import pytest

import pmsmlab

_HEADER = re.compile(r"^\s*Parameters\s*\n\s*-{3,}\s*\n", re.M)
_SECTION = re.compile(r"\n\s*[A-Z][A-Za-z ]+\s*\n\s*-{3,}\s*\n")


def _modules() -> list[str]:
    names = [pmsmlab.__name__]
    for info in pkgutil.walk_packages(pmsmlab.__path__, prefix="pmsmlab."):
        names.append(info.name)
    return sorted(names)


def documented(doc: str | None) -> set[str]:
    """Names documented in the ``Parameters`` section of a NumPy docstring."""
    if not doc:
        return set()
    doc = inspect.cleandoc(doc)
    m = _HEADER.search(doc)
    if m is None:
        return set()
    body = doc[m.end() :]
    end = _SECTION.search("\n" + body)
    body = body[: end.start()] if end else body
    names: set[str] = set()
    for line in body.splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0]
            for name in head.split(","):
                names.add(name.strip())
    return names


def _required(fn: Callable[..., Any]) -> list[str]:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return []
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        prefix = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        out.append(prefix + p.name)
    return out


def _plain(obj: Any) -> Any:
    return getattr(obj, "py_func", obj)  # numba dispatchers


def _inherited_doc(cls: type, name: str) -> str | None:
    for base in cls.__mro__[1:]:
        meth = base.__dict__.get(name)
        if meth is not None and getattr(_plain(meth), "__doc__", None):
            return _plain(meth).__doc__
    return None


def callables() -> Iterator[tuple[str, Callable[..., Any], str | None]]:
    """``(qualified name, function, docstring)`` of every public function and method."""
    for mod_name in _modules():
        module = importlib.import_module(mod_name)
        for name, obj in vars(module).items():
            if name.startswith("_"):
                continue
            obj = _plain(obj)
            if getattr(obj, "__module__", None) != mod_name:
                continue
            if inspect.isfunction(obj):
                yield f"{mod_name}.{name}", obj, obj.__doc__
            elif inspect.isclass(obj):
                for mname, meth in vars(obj).items():
                    if mname.startswith("_") or isinstance(meth, property):
                        continue
                    fn = _plain(
                        meth.__func__ if isinstance(meth, classmethod | staticmethod) else meth
                    )
                    if not inspect.isfunction(fn):
                        continue
                    doc = fn.__doc__ or _inherited_doc(obj, mname)
                    yield f"{mod_name}.{name}.{mname}", fn, doc


CASES = [c for c in callables() if _required(c[1])]


def test_the_walk_finds_the_package() -> None:
    names = {c[0] for c in CASES}
    assert "pmsmlab.files.atomic_write" in names
    assert "pmsmlab.analysis.cache.PointCache.get" in names
    assert len(CASES) > 100


def test_documented_reads_numpy_sections() -> None:
    doc = """Do it.

    Parameters
    ----------
    a, b : float
        Two.
    *args : float
        More.

    Returns
    -------
    x : float
    """
    assert documented(doc) == {"a", "b", "*args"}


@pytest.mark.parametrize("name, fn, doc", CASES, ids=[c[0] for c in CASES])
def test_every_parameter_is_documented(name: str, fn: Callable[..., Any], doc: str | None) -> None:
    missing = [
        p
        for p in _required(fn)
        if p not in documented(doc) and p.lstrip("*") not in documented(doc)
    ]
    assert not missing, f"{name}: parameters not in its Parameters section: {missing}"
