"""The compiled plant: the dq motor and its mechanics integrated across one control period.

Equations (docs/model.md, "Plant", "Interior PMSM" and "Two-mass mechanics"), parameters in the
records of :mod:`pmsmlab.plant.records`, state in :mod:`pmsmlab.plant.state`::

    L_d di_d/dt = v_d − R i_d + ω_r L_q i_q
    L_q di_q/dt = v_q − R i_q − ω_r L_d i_d − k_e ω_M            (k_e ω_M = ω_r λ_m)
    T_e = 1.5 (k_e i_q + n_p (L_d − L_q) i_d i_q)
        dθ_e/dt = ω_r = n_p ω_M

rigid (the paper): ``J_M dω_M/dt = T_e − B_M ω_M − T_L(t, ω_M)``; two-mass::

    J_M dω_M/dt = T_e − T_sh − B_M ω_M,   J_L dω_L/dt = T_sh − T_L(t, ω_L) − B_L ω_L,
    T_sh = K_sh θ_sh + D_sh (ω_M − ω_L),  dθ_sh/dt = ω_M − ω_L

With ``L_d = L_q = L_e`` and a rigid shaft these are the paper's equations, evaluated with
the same floating-point operations as before the records (bit for bit). The bilinear
coupling is kept exactly. Inside each switching interval the inverter holds a constant
stationary-frame voltage; the rotor-frame voltage ``v_dq = park(v_αβ, θ_e(t))`` is
re-evaluated at every stage, so the rotation during the interval is exact. Each interval is
integrated by classical RK4 (:mod:`pmsmlab.plant.rk4`) on a uniform grid of
``ceil(Δt/h_max)`` sub-steps, split at the load's step times (the load as
:mod:`pmsmlab.plant.load_eval` evaluates it); with ``integrator = "exact"``
(``p.solver.exact``), a surface motor on a rigid shaft is integrated by
:func:`pmsmlab.plant.exact.exact_rigid` instead (closed-form currents, Gauss collocation
of the shaft), and the ideal switched period by
:func:`pmsmlab.plant.exact_period.exact_period` in one call; a salient motor or a
two-mass shaft (``p.solver.exact_dq``) by the rotor-frame closed form,
:func:`pmsmlab.plant.exact_salient.salient_interval` or
:func:`pmsmlab.plant.exact_two_mass.two_mass_interval`, interval by interval (so the
dead-time intervals too). The energy integrals of
:mod:`pmsmlab.plant.state` ride along (with either integrator), so the power balance of
docs/model.md can be checked on any run.

The inverter (docs/model.md, "Inverter non-idealities"): with dead time or device drops
(:mod:`pmsmlab.plant.deadtime`) a switched period is integrated across up to 13 intervals,
each phase current's sign read at its leg's commanded edges from the state integrated up to
there; the average model subtracts the period-mean error with the signs at the sample. The
devices' on-resistance is in the motor record's ``R``. A computation delay of ``N``
periods holds the ``N`` voltages computed but not yet applied: the next in
``pend_alpha, pend_beta``, the later ones in ``queue_*_j`` (:mod:`pmsmlab.plant.state`).

Arguments of :func:`period_step`:

- ``x``: the state record array (shape (1,), :data:`pmsmlab.plant.state.STATE_DTYPE`),
  advanced in place; fields are read and written by name (``x[0]["i_d"]``), which compiles
  and also runs interpreted;
- ``p``: the :class:`pmsmlab.plant.records.PlantRecord` packed by
  :func:`pmsmlab.packed.pack` (compiled), or ``(record,)`` (interpreted): the kernel
  reads ``p[0].motor.R`` etc. either way;
- ``steps``: shape (2, m): load step times (s) and values (N m), ending with a +inf sentinel;
  on a dynamometer (``p.dyno.on``) shape (5, m), its segments in rows 2-4
  (:meth:`pmsmlab.plant.dynamometer.Dynamometer.table`), and the shaft follows them
  (:func:`pmsmlab.plant.dynamometer.integrate_dyno`).
"""

from __future__ import annotations

import math
import sys
import types

import numba as nb
import numpy as np

from pmsmlab.plant import (
    collocation,
    deadtime,
    delay,
    dynamometer,
    exact,
    exact_dq,
    exact_dyno,
    exact_nodes,
    exact_salient,
    exact_two_mass,
    load_eval,
    rk4,
    series,
    svm,
    transforms,
)
from pmsmlab.plant.delay import delay_line
from pmsmlab.plant.dynamometer import integrate_dyno
from pmsmlab.plant.exact import exact_rigid
from pmsmlab.plant.exact_period import exact_period
from pmsmlab.plant.exact_salient import salient_interval
from pmsmlab.plant.exact_two_mass import two_mass_interval
from pmsmlab.plant.load_eval import step_part
from pmsmlab.plant.rk4 import rk4_rigid, rk4_two_mass
from pmsmlab.plant.svm import leg_duties, limit_to_hexagon, svm_period
from pmsmlab.plant.transforms import inverse_clarke, inverse_park

#: Rows ``[t, i_a, i_b, i_c]`` a switched period writes into ``fine``: one per SVM interval
#: of the ideal bridge, and room for the up to 13 intervals of a bridge with dead time or
#: device drops (those not used stay NaN); an average-model period writes one.
ROWS_SWITCHED = 7
ROWS_NONIDEAL = 13


def phase_current_rows(switched: bool, nonideal: bool) -> int:
    """The phase-current rows one period takes in ``fine`` (:data:`ROWS_SWITCHED`,
    :data:`ROWS_NONIDEAL`, or 1 for the average model): the one rule the engine allocates
    by and the kernel writes by.

    Parameters
    ----------
    switched : bool
        Switched (SVM intervals) or average modulation.
    nonideal : bool
        Dead time or device threshold drops (``InverterRecord.nonideal``; the devices'
        on-resistance adds no interval).
    """
    if not switched:
        return 1
    return ROWS_NONIDEAL if nonideal else ROWS_SWITCHED


#: Status bits returned by :func:`period_step`.
OVERMODULATION = 4
NOT_FINITE = 8
TRIPPED = 16
BAD_COMMAND = 32  # the controller returned a non-finite voltage; nothing integrated

#: The branches the functions named in :data:`PATH_FUNCTIONS` may take (each tested
#: before the record's own flag): all of them here; :mod:`pmsmlab.plant.paths` rebuilds
#: those functions with the flags of the branches one plant record never takes false,
#: which numba prunes before typing, so a run compiles only its own path.
MAY_NONIDEAL = MAY_IDEAL = MAY_AVERAGE = True  # modulation: switched non-ideal, ideal, average
MAY_AVERAGE_ERROR = True  # the average model's dead-time and drop error
MAY_INTERVALS = True  # the ideal switched period interval by interval (not exact_period)
MAY_DYNO = MAY_TWO_MASS = MAY_EXACT = MAY_RK4 = True  # an interval's integrator
MAY_RK4_TWO_MASS = MAY_EXACT_TWO_MASS = MAY_EXACT_SALIENT = True  # and on the other plants
PATH_FLAGS = (
    "MAY_NONIDEAL",
    "MAY_IDEAL",
    "MAY_AVERAGE",
    "MAY_AVERAGE_ERROR",
    "MAY_INTERVALS",
    "MAY_DYNO",
    "MAY_TWO_MASS",
    "MAY_EXACT",
    "MAY_RK4",
    "MAY_RK4_TWO_MASS",
    "MAY_EXACT_TWO_MASS",
    "MAY_EXACT_SALIENT",
)
#: The functions that read the flags, callees first.
PATH_FUNCTIONS = ("integrate_interval", "_switched_nonideal", "_switched_ideal", "period_step")


@nb.njit(cache=True)
def integrate_interval(x, t0, dt, v_alpha, v_beta, p, steps):
    """Integrate the plant over ``[t0, t0+dt]`` (s) at constant αβ voltage (V), in place,
    splitting at load step times inside the interval.

    Parameters
    ----------
    x : numpy.ndarray
        State record array, advanced in place.
    t0, dt : float
        Interval start and length (s).
    v_alpha, v_beta : float
        Stationary-frame voltage held over the interval (V).
    p : PlantRecord
        Parameters (unpacked: ``pack(record)[0]`` compiled, the record interpreted).
    steps : numpy.ndarray
        Load steps.
    """
    if MAY_DYNO and p.dyno.on:  # plant/dynamometer.py: the speed imposed
        integrate_dyno(x, t0, dt, v_alpha, v_beta, p, steps)
        return
    s = x[0]
    h_max = p.solver.h_max
    t = t0
    t_end = t0 + dt
    while t_end - t > 1e-15:
        t_next = t_end
        for i in range(steps.shape[1]):
            if t < steps[0, i] < t_end:
                t_next = steps[0, i]
                break
        span = t_next - t
        n = max(1, int(math.ceil(span / h_max - 1e-9)))
        T_step = step_part(0.5 * (t + t_next), p, steps)
        if MAY_TWO_MASS and p.mech.two_mass:
            if MAY_EXACT_TWO_MASS and p.solver.exact_dq:  # plant/exact_two_mass.py (any motor)
                two_mass_interval(s, t, span, v_alpha, v_beta, T_step, p)
            elif MAY_RK4_TWO_MASS:
                rk4_two_mass(s, t, span / n, n, v_alpha, v_beta, T_step, p)
        elif MAY_EXACT and p.solver.exact:  # plant/exact.py (surface motor, rigid shaft)
            exact_rigid(s, t, span, v_alpha, v_beta, T_step, p)
        elif MAY_EXACT_SALIENT and p.solver.exact_dq:  # plant/exact_salient.py (rigid shaft)
            salient_interval(s, t, span, v_alpha, v_beta, T_step, p)
        elif MAY_RK4:
            rk4_rigid(s, t, span / n, n, v_alpha, v_beta, T_step, p)
        t = t_next


@nb.njit(cache=True)
def modulator_angle(theta_e: float, w_r: float, T_s: float, n_delay: int) -> float:
    """Angle (rad) at which the dq command is turned into αβ: the middle of the period in
    which it is applied, ``θ_e + (N_delay + 1/2) ω_r T_s`` (docs/model.md, "Inverter
    non-idealities", "Computation delay").

    Parameters
    ----------
    theta_e : float
        Electrical angle at the sample (rad).
    w_r : float
        Electrical speed (rad/s).
    T_s : float
        Period (s).
    n_delay : int
        Computation delay in whole periods.
    """
    return theta_e + (n_delay + 0.5) * w_r * T_s


@nb.njit(cache=True)
def _log_phase_currents(fine, row, t, s):
    i_al, i_be = inverse_park(s["i_d"], s["i_q"], s["theta_e"])
    i_a, i_b, i_c = inverse_clarke(i_al, i_be)
    fine[row, 0] = t
    fine[row, 1] = i_a
    fine[row, 2] = i_b
    fine[row, 3] = i_c


@nb.njit(cache=True)
def _phase_currents(s):
    """Phase currents ``i_a, i_b, i_c`` (A) of the state record ``s``."""
    i_al, i_be = inverse_park(s["i_d"], s["i_q"], s["theta_e"])
    return inverse_clarke(i_al, i_be)


@nb.njit(cache=True)
def _with_average_error(s, v_alpha, v_beta, inv):
    """The average model's αβ voltage (V) less the period-mean dead-time and threshold error,
    with the phase currents' signs at the sample (:func:`deadtime.average_error`)."""
    e_al, e_be = deadtime.average_error(_phase_currents(s), inv.t_d, inv.T_s, inv.V_dc, inv.V_0)
    return v_alpha + e_al, v_beta + e_be


@nb.njit(cache=True)
def _switched_nonideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
    """One switched period with dead time and device drops (:mod:`pmsmlab.plant.deadtime`):
    up to 13 intervals, each phase current's sign read at its leg's commanded edges from the
    state integrated up to there; ``fine`` gets one row per interval from
    ``ROWS_NONIDEAL row``.
    Returns True if the command was limited to the hexagon."""
    inv = p.inverter
    T_s, V_dc = inv.T_s, inv.V_dc
    s_x = x[0]
    duty = np.empty(3)
    limited = leg_duties(v_alpha, v_beta, V_dc, duty)
    ev_t = np.empty(6)
    ev_leg = np.empty(6, dtype=np.int64)
    ev_kind = np.empty(6, dtype=np.int64)
    n_ev = deadtime.commanded_edges(duty, T_s, ev_t, ev_leg, ev_kind)
    legs = np.empty(3)
    pend_t = np.empty(3)
    pend_s = np.empty(3)
    deadtime.initial_legs(duty, legs, pend_t)
    t = 0.0
    ie = 0
    r = ROWS_NONIDEAL * row
    while t < T_s:
        i_abc = _phase_currents(s_x)
        ie = deadtime.process_events(
            t, ie, n_ev, ev_t, ev_leg, ev_kind, legs, pend_t, pend_s, i_abc, inv.t_d, T_s
        )
        t_next = deadtime.next_time(ie, n_ev, ev_t, pend_t, T_s)
        if t_next > t:
            va, vb = deadtime.leg_voltage(legs, i_abc, V_dc, inv.V_0)
            _log_phase_currents(fine, r, t0 + t, s_x)
            r += 1
            integrate_interval(x, t0 + t, t_next - t, va, vb, p, steps)
        t = t_next
    return limited


@nb.njit(cache=True, inline="always")
def _switched_ideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
    """One switched period of the ideal bridge: the seven SVM intervals, each integrated by
    :func:`integrate_interval` after its phase-current row; with ``integrator = "exact"`` on
    a surface motor and a rigid shaft the whole period by
    :func:`pmsmlab.plant.exact_period.exact_period`. Returns True if the command was limited to
    the hexagon. Inlined into :func:`period_step` (a call costs ~5 % of the run)."""
    limited, edges, v_a, v_b = svm_period(v_alpha, v_beta, p.inverter.V_dc, p.inverter.T_s)
    if MAY_EXACT and p.solver.exact:
        exact_period(x, t0, edges, v_a, v_b, p, steps, fine, row)
    elif MAY_INTERVALS:
        s = x[0]
        t = t0
        for i in range(7):
            dt = edges[i + 1] - edges[i]
            _log_phase_currents(fine, ROWS_SWITCHED * row + i, t, s)
            if dt > 0.0:
                integrate_interval(x, t, dt, v_a[i], v_b[i], p, steps)
            t += dt
    return limited


@nb.njit(cache=True)
def period_step(k, v_d, v_q, x, p, steps, fine, log, row):
    """Advance the plant by one control period from sample ``k``.

    Parameters
    ----------
    k : int
        Sample index; ``t_k = k T_s``.
    v_d, v_q : float
        Controller output at sample k (V).
    x : numpy.ndarray
        State record array (module docstring), advanced in place to ``t_{k+1}``.
    p : numpy.ndarray or tuple
        Parameters: ``pmsmlab.packed.pack(record)``, or ``(record,)`` when interpreted.
    steps : numpy.ndarray
        Load steps (module docstring).
    fine : numpy.ndarray
        Output rows ``[t, i_a, i_b, i_c]`` at the start of each switching interval or of the
        period (average), :func:`phase_current_rows` per period from row ``rows · row``.
    log : numpy.ndarray
        State records, one per sample: ``log[row]`` gets the state at the sample with the
        command ``v_d, v_q``.
    row : int
        Row of this period in ``log``.

    Returns
    -------
    i_d, i_q, w_m : float
        The next sample (A, A, rad/s).
    status : int
        OR of ``OVERMODULATION``, ``NOT_FINITE``, ``TRIPPED``, or ``BAD_COMMAND``.
    """
    s = x[0]
    p = p[0]
    inv = p.inverter
    T_s = inv.T_s
    _log_command(v_d, v_q, s, log, row)
    if not (math.isfinite(v_d) and math.isfinite(v_q)):
        return s["i_d"], s["i_q"], s["w_m"], BAD_COMMAND
    t0, v_alpha, v_beta = _alpha_beta(k, v_d, v_q, s, p)
    status = 0
    if MAY_NONIDEAL and inv.switched and inv.nonideal:
        if _switched_nonideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
            status |= OVERMODULATION
    elif MAY_IDEAL and inv.switched:  # the paper's bridge, inline (a call costs ~5 % of a run)
        if _switched_ideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
            status |= OVERMODULATION
    elif MAY_AVERAGE:
        v_alpha, v_beta, limited = limit_to_hexagon(v_alpha, v_beta, inv.V_dc)
        if limited:
            status |= OVERMODULATION
        if MAY_AVERAGE_ERROR and inv.nonideal:
            v_alpha, v_beta = _with_average_error(s, v_alpha, v_beta, inv)
        _log_phase_currents(fine, row, t0, s)
        integrate_interval(x, t0, T_s, v_alpha, v_beta, p, steps)
    return _finish(s, p, status)


@nb.njit(cache=True, inline="always")
def _log_command(v_d, v_q, s, log, row):
    """The start of :func:`period_step`: the command ``v_d, v_q`` (V) into the state record
    ``s``, and ``s`` into the sample log ``log[row]``."""
    s["v_d"] = v_d
    s["v_q"] = v_q
    log[row] = s


@nb.njit(cache=True, inline="always")
def _alpha_beta(k, v_d, v_q, s, p):
    """The period's start ``t_k`` (s) and the αβ voltage (V) to apply for the finite command
    ``v_d, v_q``: turned at :func:`modulator_angle`, through the delay line."""
    inv = p.inverter
    T_s = inv.T_s
    t0 = k * T_s
    theta_mod = modulator_angle(s["theta_e"], p.motor.n_p * s["w_m"], T_s, inv.n_delay)
    v_alpha, v_beta = inverse_park(v_d, v_q, theta_mod)
    if inv.n_delay > 0:
        v_alpha, v_beta = delay_line(s, v_alpha, v_beta, inv.n_delay)
    return t0, v_alpha, v_beta


@nb.njit(cache=True, inline="always")
def _finish(s, p, status):
    """The end of :func:`period_step`: the next sample of the state record ``s`` and
    ``status`` with ``NOT_FINITE`` and ``TRIPPED`` added as they apply."""
    if not (
        math.isfinite(s["i_d"])
        and math.isfinite(s["i_q"])
        and math.isfinite(s["w_m"])
        and math.isfinite(s["theta_e"])
        and math.isfinite(s["w_L"])
        and math.isfinite(s["theta_sh"])
    ):
        status |= NOT_FINITE
    if math.sqrt(s["i_d"] * s["i_d"] + s["i_q"] * s["i_q"]) > p.solver.i_trip:
        status |= TRIPPED
    return s["i_d"], s["i_q"], s["w_m"], status


def interpreted(user_load) -> types.SimpleNamespace:
    """The same kernel, run by the Python interpreter, with ``user_load(t, w_m)`` (N m)
    added to the load torque — for loads that are arbitrary Python callables.

    Every compiled function of this module (and of the transforms, the modulator, the
    dead-time model and the delay line) is rebuilt from its Python source with
    ``_user_load`` bound to the callable.

    Parameters
    ----------
    user_load : callable
        ``user_load(t, w_m) -> T_L`` (N m) added to the load.
    """
    g: dict = {}
    modules = (
        transforms,
        svm,
        deadtime,
        delay,
        load_eval,
        rk4,
        series,
        collocation,
        dynamometer,
        exact,
        exact_dq,
        exact_dyno,
        exact_nodes,
        exact_salient,
        exact_two_mass,
        sys.modules[exact_period.__module__],
        sys.modules[__name__],
    )
    for mod in modules:
        g.update({k: v for k, v in vars(mod).items() if not k.startswith("__")})
    for mod in modules:
        for name, obj in vars(mod).items():
            if isinstance(obj, nb.core.registry.CPUDispatcher):
                g[name] = types.FunctionType(obj.py_func.__code__, g, name)
    g["_user_load"] = lambda t, w_m: float(user_load(t, w_m))
    g["_USER_LOAD"] = True  # exact.py: its second pass in full (the slope is unknown)
    return types.SimpleNamespace(
        period_step=g["period_step"],
        load_torque=g["load_torque"],
        step_part=g["step_part"],
    )
