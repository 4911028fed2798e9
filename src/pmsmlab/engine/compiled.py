"""Choosing and driving the compiled control loop.

A controller that can run compiled offers a ``compiled()`` method returning an object
with ``run(k_from, k_to, k0, x, p, steps, fine, log, flags, w_ref) -> (k, status)``, a
``done`` int64 array (periods completed, written by the loop after each period) and
``sync(flags)`` (state back into the controller); ``run`` is one
numba function over a chunk of periods that computes the controller's step and calls
:func:`pmsmlab.plant.kernel.period_step`, with no Python call per period, and that
writes its state back into the controller object at the end of the chunk (so
snapshots, ``get_state`` and sweeps see the same state as on the Python path). It returns
None where only the Python path exists. The engine keeps the chunks of
:func:`pmsmlab.engine.simulate._run_in_chunks`: each chunk boundary returns to Python, so
Ctrl-C and the progress bar work as on the Python path.

The compiled loop does not cover sensors (the controller sees measured values through
:mod:`pmsmlab.plant.sensors`) nor a Python-callable load (the interpreted kernel): those
runs, user controllers and the controllers without a compiled step take the Python loop.
"""

from __future__ import annotations

import os

from pmsmlab.errors import ParameterError

#: Values of ``simulate(..., engine=)``.
ENGINES = ("auto", "compiled", "python")
#: Environment variable read by ``engine="auto"``: ``python`` forces the Python loop (set
#: by the CLI's ``--python-loop``, so that process workers inherit it).
ENGINE_ENV = "PMSMLAB_ENGINE"


def check_engine(engine: str, sensors: bool) -> None:
    """Refuse an unknown ``engine``, or ``"compiled"`` with sensors.

    Parameters
    ----------
    engine : str
        One of :data:`ENGINES`.
    sensors : bool
        Whether the run has sensors.
    """
    if engine not in ENGINES:
        raise ParameterError("engine", f"must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "compiled" and sensors:
        raise ParameterError(
            "engine", "the compiled loop does not cover sensors: use engine='auto' or 'python'"
        )


def compiled_loop(controller, engine: str, plain_load: bool):
    """The controller's compiled loop object, or None for the Python loop.

    Parameters
    ----------
    controller : Controller
        The controller; its ``compiled()`` method (if any) gives the loop.
    engine : str
        ``"auto"`` (the Python loop if :data:`ENGINE_ENV` is ``python``), ``"compiled"``
        (None is then refused) or ``"python"`` (always None).
    plain_load : bool
        False for a Python-callable load (the interpreted kernel): no compiled loop.
    """
    if engine == "python" or (engine == "auto" and os.environ.get(ENGINE_ENV) == "python"):
        return None
    make = getattr(controller, "compiled", None)
    fused = make() if callable(make) and plain_load else None
    if fused is None and engine == "compiled":
        why = (
            "a callable load runs interpreted"
            if not plain_load
            else f"controller {controller.name} has no compiled step"
        )
        raise ParameterError(
            "engine", f"no compiled loop for this run: {why}; use engine='auto' or 'python'"
        )
    return fused


def chunk_runner(fused, x, p, steps, fine, log, flags, w_ref, k0, interrupted):
    """The ``run(k_from, k_to) -> (k, status)`` function the engine's chunk loop calls.

    Parameters
    ----------
    fused : object
        From :func:`compiled_loop`.
    x, p, steps, fine, log, flags, w_ref : numpy.ndarray
        The run's arrays (as for :func:`pmsmlab.plant.kernel.period_step`).
    k0 : int
        Sample index of period 0.
    interrupted : type
        Exception raised with the number of periods done on Ctrl-C.
    """

    def run(k_from: int, k_to: int) -> tuple[int, int]:
        fused.done[0] = k_from
        try:
            return fused.run(k_from, k_to, k0, x, p, steps, fine, log, flags, w_ref)
        except KeyboardInterrupt:
            # a compiled call is not interrupted half-way: Ctrl-C surfaces when it returns,
            # and ``done`` counts the periods it completed (the plant state's periods)
            fused.sync(flags)
            raise interrupted(int(fused.done[0])) from None

    return run
