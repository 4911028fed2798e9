"""Bad limits, ratings and dynamometer profiles on the command line: exit status 2 and one
line naming the field and the reason, no traceback (the cases of tests/error_cases.py's
kind, run the same way)."""

from __future__ import annotations

from pathlib import Path

import pytest
from error_cases import Case, run_case, the_line

S = "simulate --t-end 0.01 --no-plot"

CASES = [
    Case(f"{S} --motor imax0.toml", 2, "motor.I_max: must be > 0, got 0"),
    Case(f"{S} --motor imaxnan.toml", 2, "motor.I_max: must be finite, got nan"),
    Case(f"{S} --motor imaxinf.toml", 2, "motor.I_max: must be finite, got inf"),
    Case(f"{S} --inverter ku_high.toml", 2, "inverter.k_u: must be <= 2/sqrt(3)"),
    Case(f"{S} --inverter ku_zero.toml", 2, "inverter.k_u: must be > 0, got 0"),
    Case(f"{S} --motor rated.toml", 2, "motor.T_rated: 30 N m is above the envelope"),
    Case(f"{S} --motor fast.toml", 2, "motor.T_rated: 20 N m is above the envelope at w_rated"),
    Case("tune --motor rated.toml", 2, "motor.T_rated: 30 N m is above the envelope"),
    Case(f"{S} --motor nope", 2, "motor: unknown 'nope' (shipped: motulator-ipmsm-2kw"),
    Case(f"{S} --dyno-speed nan", 2, "dynamometer.speed: must be finite, got nan"),
    Case(f"{S} --dyno-speed inf", 2, "dynamometer.speed: must be finite, got inf"),
    Case(f"{S} --scenario dyno_nan.toml", 2, "dynamometer.steps[0]: must be finite"),
    Case(f"{S} --scenario dyno_table.toml", 2, "dynamometer.table value: must be finite"),
    Case(f"{S} --scenario dyno_load.toml", 2, "scenario.load: a dynamometer holds"),
]

DYNO = '[scenario]\nname = "bench"\nt_end = 0.01\n'


IPMSM = """R = 3.6
L_d = 0.036
L_q = 0.051
J = 0.015
B_m = 0.0
P = 6
k_e = 1.635
T_L_nom = 14.0
"""


def make_files(d: Path) -> None:
    """The files the cases name."""
    files = {
        "imax0.toml": IPMSM + "I_max = 0\n",
        "imaxnan.toml": IPMSM + "I_max = nan\n",
        "imaxinf.toml": IPMSM + "I_max = inf\n",
        "rated.toml": IPMSM + "I_max = 9.12\nT_rated = 30.0\n",
        "fast.toml": IPMSM + "I_max = 9.12\nT_rated = 20.0\nw_rated = 250.0\n",
        "ku_high.toml": 'base = "paper"\nk_u = 1.2\n',
        "ku_zero.toml": 'base = "paper"\nk_u = 0\n',
        "dyno_nan.toml": DYNO + "[dynamometer]\nsteps = [[0.0, nan]]\n",
        "dyno_table.toml": DYNO
        + "[dynamometer]\ntable = {time_s = [0.0, 1.0], value = [1.0, inf]}\n",
        "dyno_load.toml": DYNO
        + "[dynamometer]\nsteps = [[0.0, 10.0]]\n[load]\nsteps = [[0.005, 5.0]]\n",
    }
    for name, text in files.items():
        (d / name).write_text(text, encoding="utf-8")


@pytest.mark.parametrize("case", CASES, ids=[c.args for c in CASES])
def test_case(case, tmp_path):
    make_files(tmp_path)
    code, err = run_case(case, tmp_path, {})
    assert "Traceback" not in err
    assert code == case.status, err
    line = the_line(case, err)
    assert line.startswith("pmsmlab"), err
    assert len(err.strip().splitlines()) == 1, err
