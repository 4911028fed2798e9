"""DAQP's C solver called from compiled code: the workspace API of the installed ``daqp``.

The Python package ``daqp`` is one extension module that contains DAQP's C library and
exports its functions (``setup_daqp_main``, ``daqp_update_ldp``, ``daqp_solve``, ...). This
module registers those symbols with numba's linker (by name, so a compiled function that
calls them is cached and found again by another process) and gives the three calls
:class:`daqp.Model` makes, in compiled form, on the same data:

- :func:`setup` = ``Model.setup(H, f, A, bupper, blower)`` (all constraints inequalities,
  no hierarchy, a QP): the previous workspace freed, default settings, ``setup_daqp_main``;
- :func:`update` = ``Model.update(H=, f=, A=, bupper=)``: ``daqp_update_ldp`` with the
  Hessian, cost, constraint and bound bits, and no ``sense``: DAQP keeps the complete state
  (the working set) of the previous solve, the warm start;
- :func:`solve` = ``Model.solve()``: ``daqp_solve`` into the given ``x``, ``lam``, with the
  exit flag and the iterations.

So the constrained MPC's compiled step runs the C code :class:`daqp.Model` runs, on the same
numbers.

Memory: the problem and result structures (:data:`PROBLEM`, :data:`RESULT`, DAQP's
``DAQPProblem`` and ``DAQPResult`` of ``types.h``/``api.h``, double precision) and the
workspace (:data:`WORKSPACE_BYTES` zeroed bytes, larger than ``DAQPWorkspace``) are NumPy
arrays owned by the caller; DAQP allocates the rest in :func:`setup` and keeps pointers to
the problem's arrays, which must therefore stay where they are while the workspace is set
up. :func:`release` frees DAQP's allocations (call it before the workspace is dropped);
a zeroed workspace holds nothing.

Arguments of the C functions are pointers, passed as integers of the pointer's width (the
platform's calling convention passes both in the same registers).
"""

from __future__ import annotations

import ctypes

import daqp
import llvmlite.binding as llvm
import numba as nb
import numpy as np
from numba import types

#: DAQP's infinity (``DAQP_INF``).
INF = 1e30
#: ``daqp_update_ldp`` bits (``constants.h``): Hessian, constraint matrix, cost, bounds.
UPDATE_RINV = 1
UPDATE_M = 2
UPDATE_V = 4
UPDATE_D = 8
#: Bytes given to DAQP's workspace structure (``sizeof(DAQPWorkspace)`` is below 400 on a
#: 64-bit platform; a test checks it against the header with the C compiler).
WORKSPACE_BYTES = 1024

#: ``DAQPProblem`` (``types.h``), double precision.
PROBLEM = np.dtype(
    [
        ("n", np.intc),
        ("m", np.intc),
        ("ms", np.intc),
        ("H", np.intp),
        ("f", np.intp),
        ("A", np.intp),
        ("bupper", np.intp),
        ("blower", np.intp),
        ("sense", np.intp),
        ("break_points", np.intp),
        ("nh", np.intc),
        ("problem_type", np.intc),
    ],
    align=True,
)
#: ``DAQPResult`` (``api.h``), double precision.
RESULT = np.dtype(
    [
        ("x", np.intp),
        ("lam", np.intp),
        ("fval", np.float64),
        ("soft_slack", np.float64),
        ("exitflag", np.intc),
        ("iter", np.intc),
        ("nodes", np.intc),
        ("solve_time", np.float64),
        ("setup_time", np.float64),
    ],
    align=True,
)

#: ``DAQPSettings`` (``types.h``), double precision.
SETTINGS = np.dtype(
    [
        ("primal_tol", np.float64),
        ("dual_tol", np.float64),
        ("zero_tol", np.float64),
        ("pivot_tol", np.float64),
        ("progress_tol", np.float64),
        ("cycle_tol", np.intc),
        ("iter_limit", np.intc),
        ("fval_bound", np.float64),
        ("eps_prox", np.float64),
        ("eta_prox", np.float64),
        ("rho_soft", np.float64),
        ("rel_subopt", np.float64),
        ("abs_subopt", np.float64),
        ("sing_tol", np.float64),
        ("refactor_tol", np.float64),
        ("time_limit", np.float64),
        ("w_soft", np.float64),
        ("eq_reduction", np.intc),
        ("presolve", np.intc),
    ],
    align=True,
)

_SYMBOLS = (
    "allocate_daqp_settings",
    "setup_daqp_main",
    "daqp_update_ldp",
    "daqp_solve",
    "free_daqp_workspace",
    "free_daqp_ldp",
    "daqp_default_settings",
)


def _register() -> ctypes.CDLL:
    """Load the extension module's C library and give numba's linker its symbols (and the
    C library's ``memmove`` under a name of its own)."""
    lib = ctypes.CDLL(daqp.__file__)
    for name in _SYMBOLS:
        llvm.add_symbol(name, ctypes.cast(getattr(lib, name), ctypes.c_void_p).value)
    llvm.add_symbol("pmsmlab_memmove", ctypes.cast(ctypes.memmove, ctypes.c_void_p).value)
    return lib


def _settings_offset(lib: ctypes.CDLL) -> int:
    """Byte offset of the ``settings`` pointer in ``DAQPWorkspace``: the one word that
    ``allocate_daqp_settings`` writes into a zeroed workspace."""
    work = np.zeros(WORKSPACE_BYTES, np.uint8)
    address = ctypes.c_void_p(work.ctypes.data)
    lib.allocate_daqp_settings(address)
    words = np.flatnonzero(work.view(np.int64))
    pointer = int(work.view(np.int64)[words[0]])
    if words.shape[0] != 1 or pointer == 0:  # pragma: no cover - a different layout
        raise RuntimeError("DAQP's workspace layout is not the expected one")
    ctypes.CDLL(None).free(ctypes.c_void_p(pointer))
    return int(words[0]) * 8


def default_settings() -> np.ndarray:
    """DAQP's default settings (``daqp_default_settings``) as a one-element
    :data:`SETTINGS` array."""
    settings = np.zeros(1, SETTINGS)
    _LIB.daqp_default_settings(ctypes.c_void_p(settings.ctypes.data))
    return settings


def settings_of(values: dict) -> np.ndarray:
    """The default settings with ``values`` (a :attr:`daqp.Model.settings` dict, keys as
    DAQP names them) written over them, as a one-element :data:`SETTINGS` array.

    Parameters
    ----------
    values : dict
        Setting name → value.
    """
    settings = default_settings()
    for name, value in values.items():
        settings[0][name] = value
    return settings


_LIB = _register()
#: Where the workspace keeps its settings pointer.
SETTINGS_OFFSET = _settings_offset(_LIB)
_P = types.intp
_allocate_settings = types.ExternalFunction("allocate_daqp_settings", types.void(_P))
_setup_main = types.ExternalFunction("setup_daqp_main", types.intc(_P, _P, _P, types.intc))
_update_ldp = types.ExternalFunction("daqp_update_ldp", types.intc(types.intc, _P, _P))
_solve = types.ExternalFunction("daqp_solve", types.void(_P, _P))
_free_workspace = types.ExternalFunction("free_daqp_workspace", types.void(_P))
_free_ldp = types.ExternalFunction("free_daqp_ldp", types.void(_P))
_memmove = types.ExternalFunction("pmsmlab_memmove", _P(_P, _P, types.uintp))


def buffers(n_rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Zeroed ``(problem, result, workspace, sense, meta)`` for one workspace.

    Parameters
    ----------
    n_rows : int
        Number of bounds and constraints ``m`` (the length of ``sense``, zeros: every row
        an inequality).

    Returns
    -------
    tuple of numpy.ndarray
        :data:`PROBLEM` (1), :data:`RESULT` (1), ``WORKSPACE_BYTES`` bytes, ``intc``
        (``n_rows``), and ``meta`` (int64, 2): ``[set up, setup time scratch]``.
    """
    return (
        np.zeros(1, PROBLEM),
        np.zeros(1, RESULT),
        np.zeros(WORKSPACE_BYTES, np.uint8),
        np.zeros(n_rows, np.intc),
        np.zeros(2, np.int64),
    )


@nb.njit(cache=True)
def setup(H, f, A, bupper, blower, sense, settings, problem, work, meta):
    """``Model.setup(H, f, A, bupper, blower)`` on the workspace ``work`` with the solver
    settings ``settings`` (module docstring); returns DAQP's setup flag (< 0: failed, the
    workspace is then not set up).

    Parameters
    ----------
    H : numpy.ndarray, shape (n, n)
        Hessian (C order).
    f : numpy.ndarray, shape (n,)
        Linear cost.
    A : numpy.ndarray, shape (m − ms, n)
        Constraint rows (C order).
    bupper, blower : numpy.ndarray, shape (m,)
        Upper and lower bounds, the ``ms = m − (m − ms)`` simple bounds first.
    sense : numpy.ndarray, shape (m,), intc
        Zeros.
    settings : numpy.ndarray
        One :data:`SETTINGS` record (:func:`settings_of`).
    problem, work, meta : numpy.ndarray
        From :func:`buffers`; ``meta[0]`` is set to 1 when the workspace is set up.
    """
    wp = work.ctypes.data
    if meta[0] != 0:
        _free_workspace(wp)
        _free_ldp(wp)
        meta[0] = 0
    _allocate_settings(wp)
    target = work[SETTINGS_OFFSET : SETTINGS_OFFSET + 8].view(np.int64)[0]
    _memmove(target, settings.ctypes.data, settings.itemsize)
    p = problem[0]
    p.n = H.shape[0]
    p.m = bupper.shape[0]
    p.ms = bupper.shape[0] - A.shape[0]
    p.H = H.ctypes.data
    p.f = f.ctypes.data
    p.A = A.ctypes.data
    p.bupper = bupper.ctypes.data
    p.blower = blower.ctypes.data
    p.sense = sense.ctypes.data
    p.break_points = 0
    p.nh = 0
    p.problem_type = 0
    flag = _setup_main(problem.ctypes.data, wp, meta[1:].ctypes.data, 0)
    if flag >= 0:
        meta[0] = 1
    return flag


@nb.njit(cache=True)
def update(H, f, A, bupper, problem, work):
    """``Model.update(H=H, f=f, A=A, bupper=bupper)``: new data of the shapes set up, the
    working set of the previous solve kept; returns DAQP's flag (< 0: failed).

    Parameters
    ----------
    H, f, A, bupper : numpy.ndarray
        As for :func:`setup`.
    problem, work : numpy.ndarray
        A workspace set up by :func:`setup`.
    """
    p = problem[0]
    p.H = H.ctypes.data
    p.f = f.ctypes.data
    p.A = A.ctypes.data
    p.bupper = bupper.ctypes.data
    mask = UPDATE_RINV | UPDATE_M | UPDATE_V | UPDATE_D
    return _update_ldp(mask, work.ctypes.data, problem.ctypes.data)


@nb.njit(cache=True)
def solve(x, lam, result, work):
    """``Model.solve()``: the solution into ``x`` (n) and the multipliers into ``lam``
    (m); returns ``(exitflag, iterations)`` (exit flag >= 1: an optimum).

    Parameters
    ----------
    x, lam : numpy.ndarray
        Outputs.
    result, work : numpy.ndarray
        From :func:`buffers`, the workspace set up.
    """
    r = result[0]
    r.x = x.ctypes.data
    r.lam = lam.ctypes.data
    r.fval = 0.0
    r.soft_slack = 0.0
    r.exitflag = 0
    r.iter = 0
    r.nodes = 0
    r.solve_time = 0.0
    r.setup_time = 0.0
    _solve(result.ctypes.data, work.ctypes.data)
    return r.exitflag, r.iter


@nb.njit(cache=True)
def release(work, meta):
    """Free what DAQP allocated in ``work`` (nothing for a zeroed or released one).

    Parameters
    ----------
    work, meta : numpy.ndarray
        From :func:`buffers`.
    """
    wp = work.ctypes.data
    _free_workspace(wp)
    _free_ldp(wp)
    meta[0] = 0
