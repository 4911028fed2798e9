"""Compiled variants of a module's functions: the same code with some branches removed.

A compiled function that branches at run time on a record's flag compiles every branch
and its callees, whether a run takes it or not. A branch written ``if MAY_X and
record.x:`` (``MAY_X`` a module constant, true) can be dropped instead: :func:`rebuild`
makes new functions from the same code with ``MAY_X`` false in their globals, and numba
prunes a branch on a false constant before typing, so neither the branch nor its callees
are compiled. The branches kept are the same operations in the same order (the same
bits). Each variant is compiled with ``cache=True`` under its own name
(``<function>__<suffix>``), which numba's cache finds again in another process.
"""

from __future__ import annotations

import types
from typing import Any


def rebuild(
    module: types.ModuleType,
    names: tuple[str, ...],
    flags: dict[str, bool],
    suffix: str,
    callees: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The compiled functions ``names`` of ``module`` rebuilt with ``flags`` in their
    globals, calling each other's variants and ``callees`` (a variant from another module
    in place of the name it has in ``module``).

    Parameters
    ----------
    module : module
        Where the functions (numba dispatchers) and the flags are defined.
    names : tuple of str
        The functions to rebuild.
    flags : dict of str to bool
        The module constants to replace (each must exist in ``module``).
    suffix : str
        Appended to each name: ``<name>__<suffix>``, the name numba caches it under (it
        must tell apart every variant of the function: flags and callees).
    callees : dict of str to numba dispatcher, optional
        Names of ``module``'s globals bound to other functions in the variants.

    Returns
    -------
    dict of str to numba dispatcher
        The variants by their function's name in ``module``.
    """
    import numba as nb  # the command line imports nothing that needs numba at start

    g = dict(vars(module))
    unknown = set(flags) - set(g)
    if unknown:
        raise ValueError(f"{module.__name__} has no flags {sorted(unknown)}")
    g |= flags | (callees or {})
    out = {}
    for name in names:
        dispatcher = vars(module)[name]
        py = dispatcher.py_func
        fn = types.FunctionType(py.__code__, g, f"{name}__{suffix}")
        fn.__qualname__ = fn.__name__
        fn.__doc__ = py.__doc__
        options = {k: v for k, v in dispatcher.targetoptions.items() if k != "nopython"}
        g[name] = out[name] = nb.njit(cache=True, **options)(fn)
    return out
