"""The package's plant kernel driven period by period from Python with αβ voltages, for the
observer tests: real sampled currents of the integrated motor, average or switched
inverter, locked (constant-speed) or free shaft."""

from __future__ import annotations

import math

import numpy as np

from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, SimulationParams
from pmsmlab.plant import kernel
from pmsmlab.plant.records import load_record, plant_record
from pmsmlab.plant.state import STATE_DTYPE, initial_state
from pmsmlab.plant.transforms import inverse_park, park

#: The 2.2 kW interior PMSM of the observer checks (n_p = 3, 540 V DC link).
IPMSM = dict(R=3.6, L_d=0.036, L_q=0.051, J=0.015, B_m=0.0, P=6, k_e=3 * 0.545, T_L_nom=14.0)
#: Its rated speed (rad/s, mechanical): 1500 r/min, the corner of the checks' p.u. speeds.
IPMSM_W_NOM = 2 * math.pi * 1500 / 60


class KernelPlant:
    """The plant kernel (:func:`pmsmlab.plant.kernel.period_step`) one period at a time.

    Parameters
    ----------
    motor : Motor
        The motor simulated.
    T_s : float
        Period (s).
    w_m, theta_e, i_d, i_q : float
        Initial mechanical speed (rad/s), electrical angle (rad), dq currents (A).
    lock : bool
        Hold the speed at ``w_m`` (a constant-speed shaft).
    T_L : float
        Constant load torque (N m).
    switched : bool
        Switched SVM (else the average inverter).
    V_dc : float
        DC link (V).
    """

    def __init__(
        self,
        motor,
        T_s=1e-3,
        w_m=0.0,
        theta_e=0.0,
        i_d=0.0,
        i_q=0.0,
        lock=True,
        T_L=0.0,
        switched=False,
        V_dc=540.0,
        h_max=20e-6,
    ):
        inverter = InverterParams(V_dc=V_dc, f_sw=1.0 / T_s)
        sim = SimulationParams(
            modulation="switched" if switched else "average",
            lock_rotor=lock,
            h_max=h_max,
            integrator="rk4",
        )
        self.p = pack(plant_record(motor, inverter, sim, load_record(T_0=T_L)))
        self.x = initial_state(i_d, i_q, w_m, theta_e)
        self.steps = np.array([[math.inf], [math.nan]])
        self.fine = np.zeros((7, 4))
        self.log = np.zeros(1, dtype=STATE_DTYPE)
        self.n_p = motor.n_p
        self.T_s = T_s
        self.k = 0

    @property
    def theta_e(self) -> float:
        """True electrical angle (rad)."""
        return float(self.x[0]["theta_e"])

    @property
    def w_m(self) -> float:
        """True mechanical speed (rad/s)."""
        return float(self.x[0]["w_m"])

    def current(self) -> tuple[float, float]:
        """The αβ current at this sample (A)."""
        s = self.x[0]
        return inverse_park(float(s["i_d"]), float(s["i_q"]), float(s["theta_e"]))

    def apply(self, u_alpha: float, u_beta: float) -> None:
        """Apply the αβ voltage over the coming period (the kernel turns its dq command at
        the mid-period angle, so the command is the αβ voltage seen at that angle)."""
        s = self.x[0]
        theta_mod = float(s["theta_e"]) + 0.5 * self.n_p * float(s["w_m"]) * self.T_s
        v_d, v_q = park(u_alpha, u_beta, theta_mod)
        kernel.period_step(self.k, v_d, v_q, self.x, self.p, self.steps, self.fine, self.log, 0)
        self.k += 1

    def apply_dq(self, v_d: float, v_q: float) -> tuple[float, float]:
        """Apply a true-frame dq voltage at mid-period; returns its αβ value (V)."""
        s = self.x[0]
        theta_mod = float(s["theta_e"]) + 0.5 * self.n_p * float(s["w_m"]) * self.T_s
        u = inverse_park(v_d, v_q, theta_mod)
        kernel.period_step(self.k, v_d, v_q, self.x, self.p, self.steps, self.fine, self.log, 0)
        self.k += 1
        return u


def wrap(x):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def run_steady(mod, c, motor, w_m, i_d, i_q, n, delta0=0.0, T_s=1e-3, theta0=0.3):
    """Run an observer module's ``step`` on the sampled steady state of ``motor`` at the
    constant speed ``w_m`` (rad/s) and sampled current ``i_d, i_q`` (A) for ``n`` samples,
    its initial estimate off by ``delta0`` (rad).

    Returns
    -------
    err : numpy.ndarray
        Shape (n − 1, 2): angle error (rad) and speed error (rad/s) at samples 1 … n − 1.
    x1 : numpy.ndarray
        The observer's error state after sample 1 (``mod.error_state``).
    s : numpy.ndarray
        The final state.
    """
    from pmsmlab.observers.linear import sampled_steady_state

    ss = sampled_steady_state(motor, motor.n_p * w_m, i_d, i_q, T_s)
    pl = KernelPlant(motor, T_s=T_s, w_m=w_m, theta_e=theta0, i_d=i_d, i_q=i_q, lock=True)
    ia, ib = pl.current()
    s = mod.initial_state(c, theta0 + delta0, w_m, ia, ib)
    u = pl.apply_dq(ss.v_d, ss.v_q)
    err = np.empty((n - 1, 2))
    x1 = None
    for k in range(1, n):
        ia, ib = pl.current()
        th, w = mod.step(c, s, ia, ib, *u)
        if k == 1:
            x1 = mod.error_state(c, s, pl.theta_e, w_m)
        err[k - 1] = wrap(th - pl.theta_e), w - w_m
        u = pl.apply_dq(ss.v_d, ss.v_q)
    return err, x1, s
