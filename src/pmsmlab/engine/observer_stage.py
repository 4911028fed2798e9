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

from typing import Any, NamedTuple

import numpy as np

from pmsmlab.engine.loop import no_command, no_observer
from pmsmlab.engine.observer_hooks import HOOKS, RING
from pmsmlab.engine.observer_start import start_stage
from pmsmlab.errors import ParameterError
from pmsmlab.observers.config import ObserverConfig
from pmsmlab.plant.transforms import inverse_park

__all__ = ["ObserverStage", "annotate", "build_stage", "for_run", "no_stage"]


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
        """Copies of the observer's state record and memory (for a snapshot; None without
        an observer or with a start-up, whose run cannot be continued)."""
        if self.config is None or self.config.start != "none":
            return None
        return self.ob[1].copy(), self.ob[2].copy()

    def with_controller_state(self, state: Any) -> ObserverStage:
        """The stage of a start-up given the compiled controller's state record, which it
        restores to its initial value at the hand-over (the stage itself otherwise).

        Parameters
        ----------
        state : numpy.ndarray or None
            The compiled step's state record (None: a Python step, refused).
        """
        if self.config is None or self.config.start == "none":
            return self
        if state is None:
            raise ParameterError(
                "observer.start",
                "a start-up restarts the controller at the hand-over: it needs a built-in "
                "(compiled) controller",
            )
        floats = state.view(np.uint8)
        ob = (*self.ob[:4], floats, floats.copy(), *self.ob[4:])
        return self._replace(ob=ob)


def no_stage() -> ObserverStage:
    """The stage of a run without an observer: the loop's identity hooks, empty arrays."""
    ob = (np.zeros(1), np.zeros(1), np.zeros(RING + 2), np.zeros((0, 4)))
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
    observe, observed, module = HOOKS[config.kind]
    n_ring = inverter.n_delay + 1
    mem = np.zeros(RING + 2 * n_ring)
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
        i_a, i_b = inverse_park(i_d, i_q, theta_e - w_r * T_s)
        s = module.initial_state(c, th_0, w_m, i_a, i_b)
        v_d = motor.R * i_d - w_r * motor.L_q * i_q
        v_q = motor.R * i_q + w_r * (motor.lambda_m + motor.L_d * i_d)
        u = inverse_park(v_d, v_q, theta_e + config.theta_error_0 - 0.5 * w_r * T_s)
        mem[0:2] = u
        mem[RING:] = np.tile(u, n_ring)
    if resume is not None:
        s = resume[0].copy()
        mem = resume[1].copy()
    est = np.empty((n, 4))
    if config.start == "none":
        return ObserverStage(config.kind, observe, observed, (c, s, mem, est), config)
    kind, observe, observed, ob = start_stage(config, motor, inverter, mem, est, c, s)
    return ObserverStage(kind, observe, observed, ob, config)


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
    if start is not None and config.start != "none":
        raise ParameterError("observer.start", "a start-up begins at rest, not from a snapshot")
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
    module = HOOKS[config.kind][2]
    if module is None:
        s = np.zeros(1)
    else:
        s = module.initial_state(module.coefficients(motor, inverter, config.settings))
    s.view(np.float64)[:] = np.asarray(data["state"], dtype=float)
    return s, np.asarray(data["mem"], dtype=float)
