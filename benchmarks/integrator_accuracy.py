"""Accuracy of each interval integrator (``rk4``, ``exact``), the numbers of docs/methods.md.

Run: ``.venv/bin/python benchmarks/integrator_accuracy.py`` (about 3 minutes: the
solve_ivp references dominate).

1. The exactness test's run (3 s tracking load, open-loop (0, 100) V, switched) against
   ``tests/reference.py`` at rtol 1e-10 (the test's) and 1e-12.
2. 0.4 s with load steps, a sinusoid and both speed terms, switched and average, against the
   rtol-1e-12 reference.
3. The power balance residual of run 1 (fraction of the input energy).
4. Closed loop (3 s tracking, PI-1 and MPC-1, switched and average) against RK4 at
   ``h_max`` = 5 µs.

Each line: the largest error of ``i_d, i_q, w_m`` as a fraction of the reference's range.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from reference import reference_run  # noqa: E402

from pmsmlab.control.open_loop import OpenLoop  # noqa: E402
from pmsmlab.control.registry import make_controller  # noqa: E402
from pmsmlab.engine.scenario import Scenario, tracking  # noqa: E402
from pmsmlab.engine.simulate import simulate  # noqa: E402
from pmsmlab.params import InverterParams, MotorParams, SimulationParams  # noqa: E402
from pmsmlab.plant.load import LoadTorque  # noqa: E402

MOTOR, INV = MotorParams(), InverterParams()
V_DQ = (0.0, 100.0)
NAMES = ("i_d", "i_q", "w_m")


def _errors(res, ref: np.ndarray) -> str:
    return " ".join(
        f"{np.max(np.abs(getattr(res, n) - ref[:, j])) / np.ptp(ref[:, j]):.2e}"
        for j, n in enumerate(NAMES)
    )


def main() -> None:
    sc = tracking()
    n = round(sc.t_end / INV.T_s)
    refs = {
        rtol: reference_run(MOTOR, INV, V_DQ, lambda t, w: float(sc.load(t, w)), n, rtol=rtol)
        for rtol in (1e-10, 1e-12)
    }
    print("1. open-loop tracking run, switched (i_d i_q w_m, fraction of range)")
    for integrator in ("rk4", "exact"):
        res = simulate(
            OpenLoop(*V_DQ), sc, sim=SimulationParams(modulation="switched", integrator=integrator)
        )
        for rtol, ref in refs.items():
            print(f"   {integrator:<6} vs solve_ivp rtol {rtol:g}: {_errors(res, ref)}")
        x = res.snapshot.x[0]
        E_mag = 0.75 * MOTOR.L_e * (x["i_d"] ** 2 + x["i_q"] ** 2)
        E_kin = 0.5 * MOTOR.J * x["w_m"] ** 2
        residual = x["E_in"] - (x["E_R"] + E_mag + x["E_B"] + x["E_L"] + E_kin)
        print(f"   {integrator:<6} power balance residual / E_in: {residual / x['E_in']:.2e}")
    load = LoadTorque(
        T_0=2.0, steps=((0.15, 20.0), (0.3, 8.0)), A=3.0, f=37.0, phi=0.4, b_1=0.3, b_2=0.02
    )
    sc2 = Scenario(name="loads", t_end=0.4, load=load)
    print("2. load steps, sinusoid, b_1, b_2 (0.4 s) vs solve_ivp rtol 1e-12")
    for modulation in ("switched", "average"):
        ref = reference_run(
            MOTOR,
            INV,
            V_DQ,
            lambda t, w: float(load(t, w)),
            400,
            switched=modulation == "switched",
            rtol=1e-12,
        )
        for integrator in ("rk4", "exact"):
            sim = SimulationParams(modulation=modulation, integrator=integrator)
            res = simulate(OpenLoop(*V_DQ), sc2, sim=sim)
            print(f"   {modulation:<8} {integrator:<6}: {_errors(res, ref)}")
    print("4. closed loop, 3 s tracking, vs rk4 at h_max 5 us")
    for controller in ("pi-1", "mpc-1"):
        for modulation in ("switched", "average"):
            fine = simulate(
                make_controller(controller),
                sc,
                sim=SimulationParams(modulation=modulation, h_max=5e-6),
            )
            ref = np.column_stack([getattr(fine, n) for n in NAMES])
            for integrator in ("rk4", "exact"):
                sim = SimulationParams(modulation=modulation, integrator=integrator)
                res = simulate(make_controller(controller), sc, sim=sim)
                print(f"   {controller:<6} {modulation:<8} {integrator:<6}: {_errors(res, ref)}")


if __name__ == "__main__":
    main()
