"""An observer between the sensors and the controller in the engine's loop (docs/model.md,
"Observers in the loop").

Per period ``k`` the loop (:func:`pmsmlab.engine.loop.run_periods`) calls two hooks:

- ``observe(ob, k, i_d, i_q, w_m, theta_e)`` with the (sensed) sample: the current into
  αβ at the sensed angle, ``i_αβ = park⁻¹(i_dq, θ_s)``, the observer's step on it and on
  the αβ voltage applied over the previous period, then the sample the controller sees:
  the current in the estimated frame, ``î_dq = e^{−jδ} i_dq`` (``δ = θ̂_e − θ_s``), the
  estimated speed ``ω̂_m`` and angle ``θ̂_e``. The true angle and speed never reach the
  controller.
- ``observed(ob, k, v_d, v_q)`` with the controller's command (estimated frame): the
  αβ voltage the modulator makes of it at the estimated modulator angle
  ``θ̂_e + (N_delay + ½) n_p ω̂_m T_s`` (plus the injection's square wave), kept for the
  observer's step at the sample the voltage has been applied over (``N_delay`` periods
  later, through a queue of ``N_delay + 1``), and the command turned into the sensed
  frame, ``v_s = e^{jΔ} v`` with ``Δ`` the difference of the two modulator angles, which
  the sensors (or, without sensors, the kernel) take.

Both rotations are by an angle difference: with the sensed angle and speed passed through
as the estimate (kind ``encoder``) the difference is exactly 0, ``cos 0 = 1``,
``sin 0 = 0``, and the run equals the run without an observer bit for bit.

``ob = (c, s, mem, est)``: the observer's coefficient and state records, the memory ``mem``
(:data:`MEM`: the previous period's αβ voltage, the sample and the estimate of this period,
the advance factor, the queue's length, then the queue) and the per-period estimates
``est`` (n, 4): ``θ̂_e`` (rad), ``ω̂_m`` (rad/s) and the controller's command ``v_d, v_q``
(V, in the estimated frame).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.observers import injection, ortega, reduced_order
from pmsmlab.observers.config import ObserverConfig
from pmsmlab.plant.transforms import inverse_park, park

__all__ = ["ObserverStage", "build_stage", "no_stage"]

#: Slots of ``mem``: previous period's voltage (αβ), this sample's sensed angle and speed,
#: the estimate, the advance ``(N_delay + ½) n_p T_s``, the queue's length; the queue
#: (αβ voltages, oldest first) follows.
MEM = ("u_a", "u_b", "theta_s", "w_s", "theta_hat", "w_hat", "advance", "n_ring")
_RING = len(MEM)


@nb.njit(cache=True, inline="always")
def _to_controller(mem, est, k, i_d, i_q, w_s, theta_s, th, w):
    """Store the estimate and return the sample in the estimated frame."""
    mem[2] = theta_s
    mem[3] = w_s
    mem[4] = th
    mem[5] = w
    est[k, 0] = th
    est[k, 1] = w
    d = th - theta_s
    cd = math.cos(d)
    sd = math.sin(d)
    return cd * i_d + sd * i_q, cd * i_q - sd * i_d, w, th


@nb.njit(cache=True, inline="always")
def _currents(mem, i_d, i_q, theta_s):
    """The sensed current in αβ and the voltage applied over the previous period."""
    i_a, i_b = inverse_park(i_d, i_q, theta_s)
    return i_a, i_b, mem[0], mem[1]


@nb.njit(cache=True)
def observe_ortega(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook of the nonlinear flux observer (module docstring)."""
    c, s, mem, est = ob
    i_a, i_b, u_a, u_b = _currents(mem, i_d, i_q, theta_e)
    th, w = ortega.update(c[0], s[0], i_a, i_b, u_a, u_b)
    return _to_controller(mem, est, k, i_d, i_q, w_m, theta_e, th, w)


@nb.njit(cache=True)
def observe_reduced_order(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook of the reduced-order observer (module docstring)."""
    c, s, mem, est = ob
    i_a, i_b, u_a, u_b = _currents(mem, i_d, i_q, theta_e)
    th, w = reduced_order.update(c[0], s[0], i_a, i_b, u_a, u_b)
    return _to_controller(mem, est, k, i_d, i_q, w_m, theta_e, th, w)


@nb.njit(cache=True)
def observe_injection(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook of the injection observer (module docstring)."""
    c, s, mem, est = ob
    i_a, i_b, u_a, u_b = _currents(mem, i_d, i_q, theta_e)
    th, w = injection.update(c[0], s[0], i_a, i_b, u_a, u_b)
    # the controller sees the fundamental current (the square wave's response averaged
    # out), in the sensed frame first
    f_d, f_q = park(s[0].i_f_a, s[0].i_f_b, theta_e)
    return _to_controller(mem, est, k, f_d, f_q, w_m, theta_e, th, w)


@nb.njit(cache=True)
def observe_encoder(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook passing the sensed angle and speed through as the estimate."""
    c, s, mem, est = ob
    return _to_controller(mem, est, k, i_d, i_q, w_m, theta_e, theta_e, w_m)


@nb.njit(cache=True, inline="always")
def _command(mem, est, k, v_d, v_q, inj_a, inj_b, injecting):
    """The command into the sensed frame; its αβ voltage (injection added) into the ring."""
    est[k, 2] = v_d
    est[k, 3] = v_q
    if not (math.isfinite(v_d) and math.isfinite(v_q)):
        return v_d, v_q
    a = mem[6]
    th_hat = mem[4] + a * mem[5]
    th_s = mem[2] + a * mem[3]
    u_a, u_b = inverse_park(v_d, v_q, th_hat)
    d = th_hat - th_s
    cd = math.cos(d)
    sd = math.sin(d)
    out_d = cd * v_d - sd * v_q
    out_q = sd * v_d + cd * v_q
    if injecting:
        u_a += inj_a
        u_b += inj_b
        s_t = math.sin(th_s)
        c_t = math.cos(th_s)
        j_d = inj_a * s_t - inj_b * c_t
        j_q = inj_a * c_t + inj_b * s_t
        out_d += j_d
        out_q += j_q
    n = int(mem[7])
    for j in range(_RING, _RING + 2 * (n - 1)):  # a FIFO: oldest first
        mem[j] = mem[j + 2]
    last = _RING + 2 * (n - 1)
    mem[last] = u_a
    mem[last + 1] = u_b
    mem[0] = mem[_RING]  # the voltage applied over the coming period
    mem[1] = mem[_RING + 1]
    return out_d, out_q


@nb.njit(cache=True)
def observed_plain(ob, k, v_d, v_q):
    """``observed`` hook of an observer that injects nothing (module docstring)."""
    c, s, mem, est = ob
    return _command(mem, est, k, v_d, v_q, 0.0, 0.0, False)


@nb.njit(cache=True)
def observed_injection(ob, k, v_d, v_q):
    """``observed`` hook of the injection observer: its square wave added."""
    c, s, mem, est = ob
    return _command(mem, est, k, v_d, v_q, s[0].u_inj_a, s[0].u_inj_b, True)


class ObserverStage(NamedTuple):
    """An observer made ready for one run: the kind, the hooks the loop binds, and the
    arguments ``ob`` it passes them (module docstring)."""

    kind: str
    observe: Any
    observed: Any
    ob: tuple
    config: ObserverConfig | None

    @property
    def estimates(self) -> np.ndarray:
        """The per-period estimates (n, 4) (module docstring)."""
        return self.ob[3]

    def state(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Copies of the observer's state record and memory (for a snapshot)."""
        if self.config is None:
            return None
        return self.ob[1].copy(), self.ob[2].copy()


_HOOKS = {
    "ortega": (observe_ortega, observed_plain, ortega),
    "reduced-order": (observe_reduced_order, observed_plain, reduced_order),
    "injection": (observe_injection, observed_injection, injection),
    "encoder": (observe_encoder, observed_plain, None),
}


def no_stage() -> ObserverStage:
    """The stage of a run without an observer: the loop's identity hooks, empty arrays."""
    from pmsmlab.engine.loop import no_command, no_observer

    ob = (np.zeros(1), np.zeros(1), np.zeros(_RING + 2), np.zeros((0, 4)))
    return ObserverStage("none", no_observer, no_command, ob, None)


def build_stage(
    config: ObserverConfig,
    motor: Any,
    inverter: Any,
    controller: Any,
    theta_e: float,
    w_m: float,
    i_d: float,
    i_q: float,
    n: int,
    resume: tuple[np.ndarray, np.ndarray] | None = None,
) -> ObserverStage:
    """The stage of ``config`` for a run of ``n`` periods starting at the sample
    ``theta_e`` (rad), ``w_m`` (rad/s), ``i_d, i_q`` (A, sensed frame).

    Parameters
    ----------
    config : ObserverConfig
        The observer.
    motor : Motor
        The observer's model (the controller's design motor).
    inverter : InverterParams
        ``T_s``, the delay, the voltage limit.
    controller : Controller
        The controller it feeds (an open loop is refused: it reads no feedback).
    theta_e, w_m, i_d, i_q : float
        The first sample (sensed).
    n : int
        Periods of the run.
    resume : tuple, optional
        The state and memory of a snapshot (:meth:`ObserverStage.state`).

    Raises
    ------
    ParameterError
        ``observer`` on an open loop; the observer's own errors (an injection amplitude
        above the voltage limit, a PLL bandwidth at or above Nyquist, a motor without
        saliency for the injection).
    """
    if getattr(controller, "name", "") == "open-loop":
        raise ParameterError(
            "observer",
            "open-loop reads no feedback: an observer has nothing to feed "
            "(use a closed-loop controller or drop the observer)",
        )
    observe, observed, module = _HOOKS[config.kind]
    n_ring = inverter.n_delay + 1
    mem = np.zeros(_RING + 2 * n_ring)
    mem[6] = (inverter.n_delay + 0.5) * motor.n_p * inverter.T_s
    mem[7] = n_ring
    if module is None:
        c = np.zeros(1)
        s = np.zeros(1)
    else:
        # the state one period before the first sample, the drive turning steadily: the
        # angle one period back, the current as it is, the voltage of the model's steady
        # state queued as the one applied since (zero at rest)
        T_s, w_r = inverter.T_s, motor.n_p * w_m
        th_0 = theta_e + config.theta_error_0 - w_r * T_s
        c = module.coefficients(motor, inverter, config.settings)
        i_a, i_b = inverse_park(i_d, i_q, th_0)
        s = module.initial_state(c, th_0, w_m, i_a, i_b)
        v_d = motor.R * i_d - w_r * motor.L_q * i_q
        v_q = motor.R * i_q + w_r * (motor.lambda_m + motor.L_d * i_d)
        u = inverse_park(v_d, v_q, theta_e + config.theta_error_0 - 0.5 * w_r * T_s)
        mem[0:2] = u
        mem[_RING:] = np.tile(u, n_ring)
    if resume is not None:
        s = resume[0].copy()
        mem = resume[1].copy()
    est = np.empty((n, 4))
    return ObserverStage(config.kind, observe, observed, (c, s, mem, est), config)


def for_run(config, controller, motor, inverter, x, n, start=None) -> ObserverStage:
    """The stage of a run of :func:`pmsmlab.engine.simulate.simulate`: :func:`no_stage`
    without an observer, else :func:`build_stage` at the plant's first sample (the
    observer's model ``config.motor``, else ``motor``), or resumed from ``start``'s
    observer state.

    Parameters
    ----------
    config : ObserverConfig or None
        The observer.
    controller : Controller
        The controller it feeds.
    motor : Motor
        The plant's motor (the observer's model when ``config.motor`` is None).
    inverter : InverterParams
        The inverter.
    x : numpy.ndarray
        The plant state record at the first sample.
    n : int
        Periods of the run.
    start : Snapshot, optional
        The snapshot the run continues from.

    Raises
    ------
    TypeError
        ``config`` is not an :class:`~pmsmlab.observers.config.ObserverConfig`.
    ParameterError
        A snapshot without observer state continued with an observer; those of
        :func:`build_stage`.
    """
    if config is None:
        return no_stage()
    if not isinstance(config, ObserverConfig):
        raise TypeError(
            f"observer must be an ObserverConfig (e.g. ObserverConfig('ortega')), "
            f"got {type(config).__name__}"
        )
    resume = None
    if start is not None:
        resume = start.observer_state
        if resume is None:
            raise ParameterError(
                "observer", "the snapshot was taken without an observer: its state is unknown"
            )
    s = x[0]
    return build_stage(
        config,
        config.motor or motor,
        inverter,
        controller,
        float(s["theta_e"]),
        float(s["w_m"]),
        float(s["i_d"]),
        float(s["i_q"]),
        n,
        resume,
    )


def annotate(result: Any, stage: ObserverStage, m: int) -> Any:
    """Add the observer's first ``m`` estimates to ``result`` (its ``estimated`` columns,
    the controller's command in the estimated frame as ``v_d, v_q``, the observer in the
    settings and its state in the snapshot); returns ``result``.

    Parameters
    ----------
    result : SimulationResult
        The run's result (``m`` samples).
    stage : ObserverStage
        The run's stage.
    m : int
        Samples in the result.
    """
    if stage.config is None:
        return result
    est = stage.estimates[:m]
    err = est[:, 0] - result.theta_e
    err = err - 2.0 * np.pi * np.floor((err + np.pi) / (2.0 * np.pi))
    result.estimated = np.column_stack([est[:, 0], est[:, 1], err])
    result.v_d = est[:, 2].copy()
    result.v_q = est[:, 3].copy()
    result.settings["observer"] = stage.config.describe()
    result.snapshot.observer_state = stage.state()
    return result


def state_data(state: tuple[np.ndarray, np.ndarray] | None) -> dict | None:
    """An observer's snapshot state (:meth:`ObserverStage.state`) as plain data: its
    record's floats in field order and its memory.

    Parameters
    ----------
    state : tuple or None
        ``(state record, memory)``.
    """
    if state is None:
        return None
    return {"state": state[0].view(np.float64).tolist(), "mem": state[1].tolist()}


def state_of_data(config: ObserverConfig, motor: Any, inverter: Any, data: dict) -> tuple:
    """The snapshot state of :func:`state_data` back as ``(state record, memory)``.

    Parameters
    ----------
    config : ObserverConfig
        The observer (gives the record's layout).
    motor : Motor
        Its model.
    inverter : InverterParams
        The inverter.
    data : dict
        From :func:`state_data`.
    """
    module = _HOOKS[config.kind][2]
    if module is None:
        s = np.zeros(1)
    else:
        s = module.initial_state(module.coefficients(motor, inverter, config.settings))
    s.view(np.float64)[:] = np.asarray(data["state"], dtype=float)
    return s, np.asarray(data["mem"], dtype=float)
