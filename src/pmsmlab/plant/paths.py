"""The plant kernel compiled for one path: only the branches a run's plant record takes.

:func:`pmsmlab.plant.kernel.period_step` branches at run time on the plant record: the
modulation (average, the ideal switched bridge, the bridge with dead time or device drops)
and the integrator of an interval (RK4 on a rigid shaft, the exact integrator, RK4 on the
two-mass shaft, the dynamometer's imposed speed). Compiled as it is, every branch and all
its callees are compiled (and re-optimized by LLVM in every caller) whatever the run uses.

A *path* names the branches one record takes, ``"<modulation>-<integrator>"`` (e.g.
``"switched-rk4"``, :func:`path_of`). :func:`kernel_for` rebuilds the kernel's branching
functions (:data:`pmsmlab.plant.kernel.PATH_FUNCTIONS`) with the flags
(:data:`pmsmlab.plant.kernel.PATH_FLAGS`) of the other branches false
(:func:`pmsmlab.variants.rebuild`): only the path's callees are compiled, the branches kept
are the same operations in the same order (the same bits), and each variant is cached
under its own name (``period_step__switched_rk4``). The engine's loop is compiled with its
run's path (:func:`pmsmlab.engine.loop.compiled_loop`).
"""

from __future__ import annotations

import types
from typing import Any

import numba as nb

from pmsmlab.plant import kernel
from pmsmlab.variants import rebuild

#: The modulations and the integrators a path combines.
MODULATIONS = ("average", "average-nonideal", "switched", "switched-nonideal")
INTEGRATORS = ("rk4", "exact", "exact-salient", "two-mass", "exact-two-mass", "dyno")


def path_of(record: Any) -> str:
    """The path of a plant record: ``"<modulation>-<integrator>"``.

    Parameters
    ----------
    record : PlantRecord
        :func:`pmsmlab.plant.records.plant_record` (unpacked).
    """
    inv = record.inverter
    modulation = "switched" if inv.switched else "average"
    if inv.nonideal:
        modulation += "-nonideal"
    if record.dyno.on:  # the kernel's order: integrate_interval's branches
        integrator = "dyno"
    elif record.mech.two_mass:
        integrator = "exact-two-mass" if record.solver.exact_dq else "two-mass"
    elif record.solver.exact:
        integrator = "exact"
    elif record.solver.exact_dq:
        integrator = "exact-salient"
    else:
        integrator = "rk4"
    return f"{modulation}-{integrator}"


def flags_of(path: str) -> dict[str, bool]:
    """The kernel's branch flags for ``path`` (:data:`pmsmlab.plant.kernel.PATH_FLAGS`).

    Parameters
    ----------
    path : str
        :func:`path_of`.
    """
    modulation, integrator = _split(path)
    return {
        "MAY_NONIDEAL": modulation == "switched-nonideal",
        "MAY_IDEAL": modulation == "switched",
        "MAY_AVERAGE": modulation.startswith("average"),
        "MAY_AVERAGE_ERROR": modulation == "average-nonideal",
        "MAY_INTERVALS": integrator != "exact",
        "MAY_DYNO": integrator == "dyno",
        "MAY_TWO_MASS": integrator in ("two-mass", "exact-two-mass"),
        "MAY_EXACT": integrator == "exact",
        "MAY_RK4": integrator == "rk4",
        "MAY_RK4_TWO_MASS": integrator == "two-mass",
        "MAY_EXACT_TWO_MASS": integrator == "exact-two-mass",
        "MAY_EXACT_SALIENT": integrator == "exact-salient",
    }


def _split(path: str) -> tuple[str, str]:
    for integrator in INTEGRATORS:
        modulation = path.removesuffix(f"-{integrator}")
        if modulation != path and modulation in MODULATIONS:
            return modulation, integrator
    raise ValueError(f"not a plant path: {path!r}")


def kernel_for(path: str) -> types.SimpleNamespace:
    """The kernel's entry points compiled for ``path`` (once per process; numba's cache
    keeps them across processes).

    Parameters
    ----------
    path : str
        :func:`path_of` of the run's plant record.

    Returns
    -------
    types.SimpleNamespace
        ``period_step``: :func:`pmsmlab.plant.kernel.period_step` for a record of this
        path.
    """
    ns = _KERNELS.get(path)
    if ns is None:
        fns = rebuild(kernel, kernel.PATH_FUNCTIONS, flags_of(path), path.replace("-", "_"))
        ns = _KERNELS[path] = types.SimpleNamespace(period_step=fns["period_step"])
    return ns


def period_step_for(record: Any):
    """:func:`pmsmlab.plant.kernel.period_step` compiled for ``record``'s path.

    Parameters
    ----------
    record : PlantRecord
        The plant record (unpacked).
    """
    return kernel_for(path_of(record)).period_step


def specialized(x, p, steps, fine, log, fn):
    """``fn`` (a path's :func:`pmsmlab.plant.kernel.period_step`) compiled for the types
    of these arguments, as a callable that skips numba's per-call dispatch.

    The dispatcher types every argument on every call, so an interpreted loop resolves the
    overload once per run and calls its entry point. Call it with
    arguments of exactly these types (``k, row`` ints, ``v_d, v_q`` floats, ``p`` packed).

    Parameters
    ----------
    x, p, steps, fine, log
        As for :func:`pmsmlab.plant.kernel.period_step`.
    fn : numba dispatcher
        The function (:func:`kernel_for`).
    """
    arrays = (x, p, steps, fine, log)
    key = (fn.__name__, *((a.dtype, a.ndim, a.flags.c_contiguous) for a in arrays))
    entry = _ENTRIES.get(key)
    if entry is None:  # nb.typeof of a record array takes ~0.2 ms: once per layout
        sig = tuple(nb.typeof(a) for a in (0, 0.0, 0.0, *arrays, 0))
        if sig not in fn.overloads:
            fn.compile(sig)
        entry = _ENTRIES[key] = fn.overloads[sig].entry_point
    return entry


#: Entry points by function name and the arrays' (dtype, ndim, C-contiguous).
_ENTRIES: dict = {}


#: The variants built in this process, by path.
_KERNELS: dict[str, types.SimpleNamespace] = {}
