"""The engine's one loop: sample, sensors, controller step, command, plant period.

:func:`run_periods` is the loop's only definition. Per period ``k`` of a chunk it

1. samples the plant state record at ``t_k`` (``i_d, i_q, ω_m, θ_e``), through the sensors
   when the run has any (:mod:`pmsmlab.plant.sensors`: encoder, speed filter, ADC, noise;
   ``measured`` keeps what the controller saw);
2. passes the sample through ``observe``, the observer between the sensors and the
   controller (:mod:`pmsmlab.engine.observer_stage`; the identity :func:`no_observer`
   without one);
3. runs the controller's step, ``step(c, s, k, i_d, i_q, w_m, theta_e, w_ref) -> (v_d, v_q,
   flags)`` (the convention of :mod:`pmsmlab.control.base`);
4. passes the command through ``observed`` (the observer's frame into the sensed one,
   :func:`no_command` without an observer), turns a sensed run's command from the
   measured into the plant's frame, and integrates
   the plant over the period (:func:`pmsmlab.plant.kernel.period_step`);
5. stores the period's flags and stops on a stop status (a trip, a non-finite state or
   command).

``step``, ``observe`` and ``observed`` are names the loop's source reads from its globals.
For a controller with a compiled step, :func:`compiled_loop` builds the loop from this one
source with the step (and the observer's hooks) bound, and compiles it with numba
(``cache=True``, one cache entry per step: a jitted function passed as an argument would be
cached but never found again by another process). For a controller written in Python, or a
run whose load is a Python callable, :func:`interpreted_loop` runs the same source through
the interpreter with the Python counterparts bound (the controller's
:meth:`~pmsmlab.control.base.Controller.step` through :func:`python_step`, the compiled
kernel's entry points or the interpreted kernel).
"""

from __future__ import annotations

import hashlib
import types
from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np

from pmsmlab.control.base import LIMIT_OVERMODULATION
from pmsmlab.plant.kernel import OVERMODULATION, period_step
from pmsmlab.plant.paths import kernel_for
from pmsmlab.plant.sensors import command, make_record, sample

#: Values of ``simulate(..., engine=)``.
ENGINES = ("auto", "compiled", "python")
#: Environment variable read by ``engine="auto"``: ``python`` forces the interpreted loop
#: (set by the CLI's ``--python-loop``, so that process workers inherit it).
ENGINE_ENV = "PMSMLAB_ENGINE"
#: Whether the loop may read the sensors (its ``sensed`` branches): true here; a compiled
#: loop for runs without sensors is built with it false, which numba prunes
#: (:mod:`pmsmlab.variants`), and compiles none of the sensor models.
MAY_SENSE = True


@nb.njit(cache=True, inline="always")
def angle(x):
    """The electrical angle (rad) of the plant state.

    Parameters
    ----------
    x : numpy.ndarray
        The plant state record array (:mod:`pmsmlab.plant.state`).
    """
    return x[0]["theta_e"]


@nb.njit(cache=True, inline="always")
def no_observer(ob, k, i_d, i_q, w_m, theta_e):
    """The loop's observer when there is none: the sample as it is (A, A, rad/s, rad).

    Parameters
    ----------
    ob : tuple
        Not read.
    k : int
        Sample index.
    i_d, i_q, w_m, theta_e : float
        The (sensed) sample.
    """
    return i_d, i_q, w_m, theta_e


@nb.njit(cache=True, inline="always")
def no_command(ob, k, v_d, v_q):
    """The loop's command hook when there is no observer: the command as it is (V).

    Parameters
    ----------
    ob : tuple
        Not read.
    k : int
        Sample index.
    v_d, v_q : float
        The controller's command.
    """
    return v_d, v_q


def run_periods(
    k_from,
    k_to,
    k0,
    x,
    p,
    steps,
    fine,
    log,
    flags,
    w_ref,
    c,
    s,
    sensed,
    sens,
    sens_state,
    noise,
    measured,
    ob,
    done,
):
    """Run the periods ``[k_from, k_to)`` of a run (module docstring).

    Parameters
    ----------
    k_from, k_to : int
        The chunk's periods (indices into ``log``, ``flags``, ``w_ref``).
    k0 : int
        Sample index of period 0 (a run continued from a snapshot).
    x, p, steps, fine, log : numpy.ndarray
        The plant state record, the packed plant record, load steps, phase-current rows and
        sample log (:func:`pmsmlab.plant.kernel.period_step`).
    flags : numpy.ndarray
        Per-period flags (int64), written: the step's bits and ``LIMIT_OVERMODULATION``.
    w_ref : numpy.ndarray
        Speed reference (rad/s), padded by the controller's preview.
    c, s : object
        The controller's coefficients and state, passed to ``step`` as they are.
    sensed : bool
        Whether the sensors are in the loop.
    sens : SensorRecord
        :func:`pmsmlab.plant.sensors.make_record` (not read when ``sensed`` is false).
    sens_state, noise, measured : numpy.ndarray
        Sensor memory, current noise (n, 2) and the measured rows (n, 6)
        (:func:`pmsmlab.plant.sensors.sample`).
    ob : tuple
        What the observer's hooks take (:mod:`pmsmlab.engine.observer_stage`).
    done : numpy.ndarray
        Shape (2,), int64: the number of periods completed, after each period (what a
        Ctrl-C arriving during the call reports), and the step's own flags of the last
        one, at the end.

    Returns
    -------
    k : int
        The last period run.
    status : int
        Its kernel status (a stop status ends the chunk early).
    """
    xs = x[0]
    i_d, i_q, w_m = xs["i_d"], xs["i_q"], xs["w_m"]  # then the plant's next sample
    status = 0
    f = 0
    k = k_from
    for k in range(k_from, k_to):
        if MAY_SENSE and sensed:
            i_d, i_q, w_m, theta_e = sample(x, k, noise, sens, sens_state, measured)
        else:
            theta_e = angle(x)
        i_d, i_q, w_m, theta_e = observe(ob, k, i_d, i_q, w_m, theta_e)  # noqa: F821
        v_d, v_q, f = step(c, s, k, i_d, i_q, w_m, theta_e, w_ref)  # noqa: F821
        v_d, v_q = observed(ob, k, v_d, v_q)  # noqa: F821
        if MAY_SENSE and sensed:
            v_d, v_q = command(v_d, v_q, x, k, sens, measured)
        i_d, i_q, w_m, status = period_step(k0 + k, v_d, v_q, x, p, steps, fine, log, k)
        flags[k] = f | (LIMIT_OVERMODULATION if status & OVERMODULATION else 0)
        done[0] = k + 1
        if status > OVERMODULATION:
            break
    done[1] = f
    return k, status


def _bound(name: str, **names: Any) -> types.FunctionType:
    """:func:`run_periods` from its own code with ``names`` bound in its globals."""
    g = dict(globals()) | {"observe": no_observer, "observed": no_command} | names
    fn = types.FunctionType(run_periods.__code__, g, name)
    fn.__qualname__ = name
    fn.__doc__ = run_periods.__doc__
    return fn


def compiled_loop(
    step, observer=None, path: str | None = None, sensed: bool = True
) -> Callable[..., tuple[int, int]]:
    """:func:`run_periods` with the compiled ``step`` bound, compiled (once per step,
    observer kind, plant path and process; numba's cache keeps it across processes).

    Parameters
    ----------
    step : numba dispatcher
        A compiled step (:class:`pmsmlab.control.base.CompiledStep`).
    observer : ObserverStage, optional
        The observer's hooks (:mod:`pmsmlab.engine.observer_stage`); none by default.
    path : str, optional
        The plant's path (:func:`pmsmlab.plant.paths.path_of` of the run's record): the
        kernel compiled for it alone (:func:`pmsmlab.plant.paths.kernel_for`); by default
        the whole kernel, every record's branches.
    sensed : bool
        Whether the runs have sensors (false: the sensor models are not compiled in, and
        the loop must be called with ``sensed`` false).
    """
    kind = "none" if observer is None or observer.config is None else observer.kind
    loop = _COMPILED.get((step, kind, path, sensed))
    if loop is None:
        py = step.py_func
        digest = hashlib.sha256(py.__code__.co_code + repr(py.__code__.co_consts).encode())
        name = f"run_periods__{py.__module__.replace('.', '_')}__{py.__name__}"
        if kind != "none":
            name += f"__{kind.replace('-', '_')}"
        hooks = (
            {} if kind == "none" else {"observe": observer.observe, "observed": observer.observed}
        )
        if path is not None:
            name += f"__{path.replace('-', '_')}"
            plant = kernel_for(path)
            hooks["period_step"] = plant.period_step
        if not sensed:
            name += "__unsensed"
            hooks["MAY_SENSE"] = False
        fn = _bound(f"{name}__{digest.hexdigest()[:8]}", step=step, **hooks)
        loop = _COMPILED[step, kind, path, sensed] = nb.njit(cache=True)(fn)
    return loop


def interpreted_loop(
    step, x: np.ndarray, kernel_functions: dict[str, Any], observer=None
) -> Callable[..., tuple[int, int]]:
    """:func:`run_periods` run by the interpreter, with Python callables bound (pass it a
    list as ``done``: cheaper to write from Python than an array).

    Parameters
    ----------
    step : callable
        ``step(c, s, k, i_d, i_q, w_m, theta_e, w_ref) -> (v_d, v_q, flags)``, e.g.
        :func:`python_step`.
    x : numpy.ndarray
        The run's plant state record array (its angle is read through a float view: a
        NumPy record's field by name costs more than a period's integration).
    kernel_functions : dict
        ``period_step``, ``sample`` and ``command`` as the interpreter calls them (the
        compiled kernel's entry points, or the interpreted kernel for a Python-callable
        load).
    observer : ObserverStage, optional
        The observer's hooks (called compiled from the interpreter); none by default.
    """
    floats = x.view(np.float64)
    i_theta = (x.dtype.names or ()).index("theta_e")

    def angle_of(x_: np.ndarray) -> float:
        return float(floats[i_theta])

    hooks = (
        {"observe": python_observer, "observed": python_command}
        if observer is None or observer.config is None
        else {"observe": observer.observe, "observed": observer.observed}
    )
    return _bound("run_periods_interpreted", step=step, angle=angle_of, **hooks, **kernel_functions)


def python_observer(ob, k, i_d, i_q, w_m, theta_e):
    """:func:`no_observer` for the interpreted loop (a compiled call from Python would cost
    more than the period's work).

    Parameters
    ----------
    ob : tuple
        Not read.
    k : int
        Sample index.
    i_d, i_q, w_m, theta_e : float
        The (sensed) sample (A, A, rad/s, rad).
    """
    return i_d, i_q, w_m, theta_e


def python_command(ob, k, v_d, v_q):
    """:func:`no_command` for the interpreted loop.

    Parameters
    ----------
    ob : tuple
        Not read.
    k : int
        Sample index.
    v_d, v_q : float
        The controller's command (V).
    """
    return v_d, v_q


def python_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """A :class:`~pmsmlab.control.base.Controller`'s Python step in the loop's convention:
    ``c`` is the controller (``s`` is not used); a controller that reads the angle gets
    ``theta_e`` (rad) first.

    Parameters
    ----------
    c : Controller
        The controller.
    s : None
        Not used.
    k : int
        Sample index.
    i_d, i_q, w_m, theta_e : float
        The sample (A, A, rad/s, rad).
    w_ref : numpy.ndarray
        Speed reference (rad/s).
    """
    if c.reads_angle:
        c.theta_e = float(theta_e)
    v_d, v_q = c.step(k, i_d, i_q, w_m, w_ref)
    return float(v_d), float(v_q), c.flags


def record_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """A :class:`~pmsmlab.control.base.RecordController`'s compiled step called from
    Python in the loop's convention (``c`` is the controller, ``s`` not used), a failed step
    reported by its flags as in the compiled loop.

    Parameters
    ----------
    c : RecordController
        The controller.
    s : None
        Not used.
    k : int
        Sample index.
    i_d, i_q, w_m, theta_e : float
        The sample (A, A, rad/s, rad).
    w_ref : numpy.ndarray
        Speed reference (rad/s).
    """
    return c.step_with_flags(k, i_d, i_q, w_m, theta_e, w_ref)


#: The loops compiled in this process, by step.
_COMPILED: dict[Any, Any] = {}


def no_sensors() -> tuple:
    """The sensor arguments of :func:`run_periods` for a run without sensors: ``sensed``
    false, a record with every sensor off, and empty memory, noise and measured rows."""
    return False, make_record(1, 1.0), np.zeros(2), np.zeros((0, 2)), np.zeros((0, 6))
