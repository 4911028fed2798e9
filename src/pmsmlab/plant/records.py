"""Named records of the compiled plant: what the kernel reads, field by field.

The kernel (:mod:`pmsmlab.plant.kernel`) takes one :class:`PlantRecord`, a NamedTuple of
NamedTuples of plain numbers that numba compiles to a struct: every access is by name
(``p.motor.L_d``, ``p.mech.K_sh``), so a new field is one line in its record and one in its
builder below, and re-indexes nothing. Each record is built from its validated parameter
dataclass by one function here; the kernel never sees a dataclass.

Field types are fixed (float, bool, int as annotated, or another record): the builders
cast, so that the compiled kernel is specialized once per record layout, not per call.

The compiled kernel receives the record packed into a one-element NumPy structured array
(:func:`pmsmlab.packed.pack`, its dtype derived from the annotations): numba reads its
fields by the same names (``p.motor.L_d``). The interpreted kernel takes ``(record,)``.

Adding an effect (e.g. an inverter's dead time, or sensors): add the fields to the record
(or a new record as a new, last field of :class:`PlantRecord`, with its builder called from
:func:`plant_record`), then read them in the one kernel function that uses them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from pmsmlab.errors import ParameterError
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.mechanics import MechanicsParams
from pmsmlab.params.motor import Motor
from pmsmlab.params.simulation import SimulationParams

#: Largest RK4 sub-step of a two-mass shaft as a fraction of its resonance period
#: ``1/ω_res`` (rad): ``h ≤ SHAFT_STEP/ω_res`` whatever ``h_max`` asks (the local error of
#: the oscillation is then ~(0.1)^5/120 ≈ 1e-7 of its amplitude per step).
SHAFT_STEP = 0.1


class MotorRecord(NamedTuple):
    """dq motor (docs/model.md, "Interior PMSM"): ``R`` (Ω), ``L_d``, ``L_q`` (H), ``lambda_m`` (V
    s, electrical), ``k_e = n_p λ_m`` (N m/A, mechanical; the kernel writes the magnet torque and
    back-EMF with it, as the paper does, so the surface motor's numbers are those of the paper's
    form bit for bit), ``n_p`` pole pairs (float)."""

    R: float
    L_d: float
    L_q: float
    lambda_m: float
    k_e: float
    n_p: float


class MechanicsRecord(NamedTuple):
    """Shaft (docs/model.md, "Two-mass mechanics"): motor side ``J_M`` (kg m²), ``B_M`` (N m s/rad),
    load side ``J_L``, ``B_L``, shaft stiffness ``K_sh`` (N m/rad) and damping ``D_sh``
    (N m s/rad). ``two_mass`` False: rigid, one inertia ``J_M`` (the load side lumped
    into it), ``J_L, B_L, K_sh, D_sh`` unused. ``lock``: hold the motor-side speed at its
    initial value (locked-rotor test)."""

    J_M: float
    B_M: float
    J_L: float
    B_L: float
    K_sh: float
    D_sh: float
    two_mass: bool
    lock: bool


class InverterRecord(NamedTuple):
    """Modulator and bridge: period ``T_s`` (s), DC link ``V_dc`` (V), ``switched`` (the seven SVM
    intervals) or average modulation, computation delay ``n_delay`` (periods), dead time ``t_d`` (s)
    and device threshold drop ``V_0`` (V) (docs/model.md, "Inverter non-idealities"; ``nonideal``:
    either is non-zero). The devices' on-resistance is in the motor's ``R``."""

    T_s: float
    V_dc: float
    switched: bool
    n_delay: int
    t_d: float
    V_0: float
    nonideal: bool


class LoadRecord(NamedTuple):
    """Built-in load terms (:class:`pmsmlab.plant.load.LoadTorque`): ``T_0`` (N m), sinusoid
    ``A`` (N m), ``f`` (Hz), ``phi`` (rad), speed terms ``b_1`` (N m s/rad), ``b_2``
    (N m s²/rad²). The steps travel separately as an array (their number varies)."""

    T_0: float
    A: float
    f: float
    phi: float
    b_1: float
    b_2: float


class SolverRecord(NamedTuple):
    """Integration settings: largest RK4 sub-step ``h_max`` (s), current trip ``i_trip``
    (A), ``exact``: integrate by :mod:`pmsmlab.plant.exact` instead of RK4
    (``integrator = "exact"`` on a surface motor and a rigid shaft, the stationary-frame
    closed form), ``exact_dq``: by the rotor-frame closed form instead of RK4
    (``integrator = "exact"`` on a salient motor, a two-mass shaft or the dynamometer:
    :mod:`pmsmlab.plant.exact_salient`, :mod:`pmsmlab.plant.exact_two_mass`,
    :mod:`pmsmlab.plant.exact_dyno`); at most one
    is true, decided once here, so the kernel reads flags."""

    h_max: float
    i_trip: float
    exact: bool
    exact_dq: bool


class DynamometerRecord(NamedTuple):
    """A speed-imposed shaft (:mod:`pmsmlab.plant.dynamometer`): ``on`` (the shaft follows
    the profile; its segments are rows 2-4 of the kernel's ``steps`` table) and the
    profile's sine ``A sin(2π f t + φ)``: ``A`` (rad/s), ``f`` (Hz), ``phi`` (rad)."""

    on: bool
    A: float
    f: float
    phi: float


class PlantRecord(NamedTuple):
    """Everything the kernel reads, one record per part."""

    motor: MotorRecord
    mech: MechanicsRecord
    inverter: InverterRecord
    load: LoadRecord
    solver: SolverRecord
    dyno: DynamometerRecord


def motor_record(motor: Motor, r_on: float = 0.0) -> MotorRecord:
    """The kernel's motor record.

    Parameters
    ----------
    motor : Motor
        Either motor form (:mod:`pmsmlab.params.motor`).
    r_on : float
        On-resistance of the inverter's devices (Ω), in series with each phase: the
        kernel's ``R`` is ``motor.R + r_on`` (docs/model.md, "Inverter non-idealities":
        ``sign(i) r_on |i|`` is ``r_on i``).
    """
    return MotorRecord(
        R=float(motor.R) + float(r_on),
        L_d=float(motor.L_d),
        L_q=float(motor.L_q),
        lambda_m=float(motor.lambda_m),
        k_e=float(motor.k_e),
        n_p=float(motor.n_p),
    )


def mechanics_record(
    motor: Motor, mechanics: MechanicsParams | None = None, lock: bool = False
) -> MechanicsRecord:
    """The kernel's mechanics record.

    Parameters
    ----------
    motor : Motor
        Gives the motor-side inertia ``J`` and friction ``B_m``.
    mechanics : MechanicsParams, optional
        The shaft and the load side; rigid (the paper) when omitted or ``K_sh = inf``,
        in which case ``J_L`` and ``B_L`` are added to the motor side.
    lock : bool
        Hold the motor-side speed (locked-rotor test).
    """
    mech = mechanics or MechanicsParams()
    two_mass = math.isfinite(mech.K_sh)
    J_M, B_M = float(motor.J), float(motor.B_m)
    if not two_mass:
        J_M, B_M = J_M + mech.J_L, B_M + mech.B_L
    return MechanicsRecord(
        J_M=J_M,
        B_M=B_M,
        J_L=float(mech.J_L),
        B_L=float(mech.B_L),
        K_sh=float(mech.K_sh),
        D_sh=float(mech.D_sh),
        two_mass=bool(two_mass),
        lock=bool(lock),
    )


def inverter_record(inverter: InverterParams, switched: bool) -> InverterRecord:
    """The kernel's inverter record.

    Parameters
    ----------
    inverter : InverterParams
        DC link, switching frequency, delay, dead time and device drops.
    switched : bool
        Switched (seven intervals, up to 13 with dead time or drops) or average modulation.
    """
    return InverterRecord(
        T_s=float(inverter.T_s),
        V_dc=float(inverter.V_dc),
        switched=bool(switched),
        n_delay=int(inverter.delay),
        t_d=float(inverter.dead_time),
        V_0=float(inverter.V_0),
        nonideal=bool(inverter.dead_time > 0.0 or inverter.V_0 > 0.0),
    )


def load_record(
    T_0: float = 0.0,
    A: float = 0.0,
    f: float = 0.0,
    phi: float = 0.0,
    b_1: float = 0.0,
    b_2: float = 0.0,
) -> LoadRecord:
    """The kernel's load record (module :mod:`pmsmlab.plant.load` for the terms).

    Parameters
    ----------
    T_0, A, f, phi, b_1, b_2 : float
        Constant (N m), sinusoid amplitude (N m), frequency (Hz), phase (rad), linear
        (N m s/rad) and quadratic (N m s²/rad²) speed coefficients.
    """
    return LoadRecord(float(T_0), float(A), float(f), float(phi), float(b_1), float(b_2))


def dynamometer_record(
    on: bool = False, A: float = 0.0, f: float = 0.0, phi: float = 0.0
) -> DynamometerRecord:
    """The kernel's dynamometer record (off by default).

    Parameters
    ----------
    on : bool
        The shaft follows the dynamometer's profile.
    A, f, phi : float
        The profile's sine: amplitude (rad/s), frequency (Hz), phase (rad).
    """
    return DynamometerRecord(bool(on), float(A), float(f), float(phi))


def plant_record(
    motor: Motor,
    inverter: InverterParams,
    sim: SimulationParams,
    load: LoadRecord,
    mechanics: MechanicsParams | None = None,
    h_max: float | None = None,
    i_trip: float | None = None,
    dyno: DynamometerRecord | None = None,
) -> PlantRecord:
    """The kernel's whole parameter record.

    Parameters
    ----------
    motor, inverter, sim : parameter dataclasses
        Motor, inverter, simulation settings (modulation, ``h_max``, ``i_trip``,
        ``lock_rotor``, ``integrator``).
    load : LoadRecord
        From :meth:`pmsmlab.plant.load.LoadTorque.packed` or :func:`load_record`.
    mechanics : MechanicsParams, optional
        Shaft; rigid when omitted.
    h_max, i_trip : float, optional
        Override ``sim.h_max`` (s) and ``sim.i_trip`` (A). With a two-mass shaft the
        sub-step is at most ``SHAFT_STEP/ω_res`` (:data:`SHAFT_STEP`).
    dyno : DynamometerRecord, optional
        A speed-imposed shaft (:meth:`pmsmlab.plant.dynamometer.Dynamometer.record`); then
        the shaft is rigid, not locked, and ``integrator = "exact"`` takes the rotor-frame
        closed form with the profile's speed (:mod:`pmsmlab.plant.exact_dyno`).

    Raises
    ------
    ParameterError
        A dynamometer with a two-mass shaft or a locked rotor.
    """
    dyno = dyno or dynamometer_record()
    mech = mechanics_record(motor, mechanics, sim.lock_rotor)
    if dyno.on and mech.two_mass:
        raise ParameterError(
            "dynamometer",
            "holds a rigid shaft's speed; a two-mass shaft (finite K_sh) cannot take one",
        )
    if dyno.on and mech.lock:
        raise ParameterError("dynamometer", "holds the speed already; drop lock_rotor")
    h = float(sim.h_max if h_max is None else h_max)
    if mech.two_mass:  # resolve the shaft's resonance: RK4 error ~ (h ω_res)^5 / 120
        w_res = math.sqrt(mech.K_sh * (mech.J_M + mech.J_L) / (mech.J_M * mech.J_L))
        h = min(h, SHAFT_STEP / w_res)
    m = motor_record(motor, inverter.r_on)
    # the stationary-frame closed form covers a surface motor on a free rigid shaft, the
    # rotor-frame one any other motor and shaft, and any motor on the dynamometer
    exact = sim.integrator == "exact"
    surface_rigid = m.L_d == m.L_q and not mech.two_mass and not dyno.on
    solver = SolverRecord(
        h_max=h,
        i_trip=float(sim.i_trip if i_trip is None else i_trip),
        exact=exact and surface_rigid,
        exact_dq=exact and not surface_rigid,
    )
    return PlantRecord(
        motor=m,
        mech=mech,
        inverter=inverter_record(inverter, sim.modulation == "switched"),
        load=load,
        solver=solver,
        dyno=dyno,
    )
