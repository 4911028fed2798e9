"""How close the exported C in the loop is to the Python controller (docs/export.md).

Run: ``.venv/bin/python benchmarks/export_equivalence.py``

For each exported controller and precision: the tracking scenario run with the Python
controller and with its export compiled by the host's gcc (processor-in-the-loop); prints
the largest difference over the run divided by the signal's range, over i_d, i_q, w_m,
theta_e, v_d, v_q (the measure of tests/export/test_export.py), and the samples whose limiter
flags differ. The constrained MPC runs the first 1.2 s (its Python step solves a QP per
sample through DAQP's Python interface).
"""

from __future__ import annotations

import warnings

import numpy as np

from pmsmlab.api import InverterParams, MotorParams, make_controller, simulate, tracking
from pmsmlab.export.pil import pil_controller
from pmsmlab.params import SalientMotorParams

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


if __name__ == "__main__":
    main()
