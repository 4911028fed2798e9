"""How close the exported C in the loop is to the Python controller (docs/export.md).

Run: ``.venv/bin/python benchmarks/export_equivalence.py``

For each exported controller and precision: the tracking scenario run with the Python
controller and with its export compiled by the host's gcc (processor-in-the-loop); prints
the largest difference over the run divided by the signal's range, over i_d, i_q, w_m,
theta_e, v_d, v_q (the measure of tests/export/test_export.py), and the samples whose limiter
flags differ. The constrained MPC runs the first 1.2 s (its Python step solves a QP per
sample through DAQP's Python interface).

Then (``--fw``, or alone with ``--fw-only``) the drive defaults above base speed, every
controller x field-weakening law x prediction, on the motulator IPMSM (ramp to 2 p.u.
under 7 N m, at 4 kHz with the Euler model) and the Paderborn IPMSM (300 V link, 4 kHz,
ramp to 1.8 p.u., 40 N m): the same measure, and how active the law is (the mean of
``i_d,MTPA(i_q) - i_d`` over the last 0.5 s as a fraction of ``I_max``; without a law, the
share of samples on the round voltage limit). The scenarios are tests/export/test_export_fw.py's.
"""

from __future__ import annotations

import itertools
import sys
import warnings

import numpy as np

from pmsmlab.api import InverterParams, MotorParams, make_controller, simulate, tracking
from pmsmlab.control.mtpa import mtpa_i_d
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.export.pil import pil_controller
from pmsmlab.params import SalientMotorParams
from pmsmlab.params.library import load_motor
from pmsmlab.plant.load import LoadTorque

SIGNALS = ("i_d", "i_q", "w_m", "theta_e", "v_d", "v_q")
CASES = [
    ("pi-1", False),
    ("pi-2", True),
    ("mpc-1", False),
    ("mpc-2", False),
    ("mpc-1", True),
    ("mpc-1d", False),
    ("mpc-1c", False),
]


def worst(a, b) -> float:
    return max(
        float(np.max(np.abs(np.asarray(getattr(a, s)) - np.asarray(getattr(b, s)))))
        / max(float(np.ptp(getattr(a, s))), 1e-300)
        for s in SIGNALS
    )


def main() -> None:
    print("command: benchmarks/export_equivalence.py")
    print("| controller | motor | double | single | flags differ (double, single) |")
    print("|---|---|---:|---:|---:|")
    for name, salient in CASES:
        motor = SalientMotorParams(L_d=0.03, L_q=0.05) if salient else MotorParams()
        inverter = InverterParams(delay=name.endswith("d"))
        scenario = tracking(t_end=1.2) if name == "mpc-1c" else tracking()
        # off the paper's motor the defaults (round limit, field weakening, exact model)
        # have no C template yet: the paper's settings
        opts = {}
        if salient:
            opts = {"v_max": 200.0, "fw": "off"}
            opts |= {"i_q_max": 20.0, "feedforward": False} if name.startswith("pi") else {}
            opts |= {} if name.startswith("pi") else {"prediction": "euler"}
        ctrl = make_controller(name, motor, inverter, **opts)
        py = simulate(ctrl, scenario, motor, inverter)
        cells, flags = [], []
        for precision in ("double", "single"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pil = pil_controller(name, motor, inverter, precision, **opts)
            r = simulate(pil, scenario, motor, inverter)
            cells.append(f"{worst(py, r):.2g}" + ("" if r.status == "ok" else f" ({r.status})"))
            flags.append(str(int(np.sum(np.asarray(py.flags) != np.asarray(r.flags)))))
        label = "L_d 0.03 H, L_q 0.05 H" if salient else "paper"
        print(f"| {name} | {label} | {cells[0]} | {cells[1]} | {', '.join(flags)} |", flush=True)


#: (motor, prediction) -> (inverter options, top speed p.u., load N m, ramp s, end s): the
#: runs of tests/export/test_export_fw.py
RUNS = {
    ("motulator-ipmsm-2kw", "exact"): ({}, 2.0, 7.0, 1.0, 2.0),
    ("motulator-ipmsm-2kw", "euler"): ({"f_sw": 4000.0}, 2.0, 7.0, 1.0, 2.0),
    ("paderborn-ipmsm", "exact"): ({"V_dc": 300.0, "f_sw": 4000.0}, 1.8, 40.0, 1.5, 2.5),
    ("paderborn-ipmsm", "euler"): ({"V_dc": 300.0, "f_sw": 4000.0}, 1.8, 40.0, 1.5, 2.5),
}


def ramp(inverter, w_end, T_L, t_ramp, t_end) -> Scenario:
    n = int(round(t_ramp / inverter.T_s))
    steps = tuple((k * inverter.T_s, w_end * k / n) for k in range(1, n + 1))
    load = LoadTorque.step_profile([(0.0, 0.0), (t_ramp / 3.0, T_L)])
    return Scenario(name="ramp", t_end=t_end, speed_ref=SpeedReference(steps=steps), load=load)


def activity(r, motor, fw, t0) -> str:
    ss = slice(int(round(t0 / (r.t[1] - r.t[0]))), None)
    if fw == "off":
        return f"voltage limit {np.mean((np.asarray(r.flags) & 1) > 0):.2f}"
    dL = motor.L_q - motor.L_d
    mtpa = np.array([mtpa_i_d(q, motor.lambda_m, dL) for q in r.i_q[ss]])
    return f"FW depth {np.mean(mtpa - r.i_d[ss]) / motor.I_max:.3f}"


def main_fw() -> None:
    print("command: benchmarks/export_equivalence.py --fw-only")
    print("| motor | controller | fw | prediction | active | double | single | flags differ |")
    print("|---|---|---|---|---|---:|---:|---:|")
    motors = [a.split("=", 1)[1] for a in sys.argv if a.startswith("--motors=")]
    for motor_name in motors[0].split(",") if motors else list(dict.fromkeys(m for m, _ in RUNS)):
        motor = load_motor(motor_name)
        for name in ("pi-1", "mpc-1", "mpc-1d", "mpc-1c"):
            laws = ["voltage", "feedforward", "off"] + (["free"] if name.endswith("c") else [])
            preds = ["-"] if name.startswith("pi") else ["exact", "euler"]
            for fw, pred in itertools.product(laws, preds):
                opts = {"fw": fw} | ({} if pred == "-" else {"prediction": pred})
                inv_opts, pu, T_L, t_ramp, t_end = RUNS[
                    (motor_name, opts.get("prediction", "exact"))
                ]
                inverter = InverterParams(delay=name.endswith("d"), **inv_opts)
                scenario = ramp(inverter, pu * motor.w_rated, T_L, t_ramp, t_end)
                py = simulate(
                    make_controller(name, motor, inverter, **opts), scenario, motor, inverter
                )
                cells, flags = [], []
                for precision in ("double", "single"):
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        pil = pil_controller(name, motor, inverter, precision, **opts)
                    r = simulate(pil, scenario, motor, inverter)
                    cells.append(
                        f"{worst(py, r):.2g}" + ("" if r.status == "ok" else f" ({r.status})")
                    )
                    flags.append(str(int(np.sum(np.asarray(py.flags) != np.asarray(r.flags)))))
                act = activity(py, motor, fw, t_end - 0.5)
                act += f", speed error {abs(py.w_m[-1] - py.w_ref[-1]) / py.w_ref[-1]:.2g}"
                print(
                    f"| {motor_name} | {name} | {fw} | {pred} | {act} | {cells[0]} | {cells[1]} "
                    f"| {', '.join(flags)} |",
                    flush=True,
                )


if __name__ == "__main__":
    if "--fw-only" not in sys.argv:
        main()
    if "--fw" in sys.argv or "--fw-only" in sys.argv:
        main_fw()
