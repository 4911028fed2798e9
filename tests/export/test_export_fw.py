"""The exported C with the drive defaults: the round voltage limit with d-axis priority, every
field-weakening law and both prediction models, on every shipped motor; the processor-in-the-
loop run above base speed against the Python controller, with the law shown active."""

from __future__ import annotations

import itertools
import subprocess
import warnings

import numpy as np
import pytest
from compilers import needs_arm, needs_host_cc

from pmsmlab.api import make_controller, simulate
from pmsmlab.control.mtpa import mtpa_i_d
from pmsmlab.control.registry import names
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.export.constants import EXPORTABLE
from pmsmlab.export.generate import render, write_export
from pmsmlab.export.pil import pil_controller
from pmsmlab.params import InverterParams
from pmsmlab.params.library import load_motor, motor_library
from pmsmlab.plant.load import LoadTorque

pytestmark = needs_host_cc

SIGNALS = ("i_d", "i_q", "w_m", "theta_e", "v_d", "v_q")
BAR = {"double": 1e-9, "single": 1e-4}
LAWS = ("voltage", "feedforward", "off", "free")


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PMSMLAB_PIL_CACHE", str(tmp_path_factory.getbasetemp() / "pil"))


def variants(name: str):
    """The options of every law (``free``: the constrained MPC only) and prediction."""
    laws = [law for law in LAWS if law != "free" or name.endswith("c")]
    preds = [None] if name.startswith("pi") else ["exact", "euler"]
    for law, pred in itertools.product(laws, preds):
        yield {"fw": law} | ({"prediction": pred} if pred else {})


def inverter_for(name: str, **kw) -> InverterParams:
    return InverterParams(delay=name.endswith("d"), **kw)


def _syntax_check(ctrl, inverter, precision, tmp_path):
    export = render(ctrl, inverter, precision)
    write_export(export, tmp_path)
    cmd = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only"]
    cmd += [f"-I{tmp_path / d}" for d in export.include_dirs]
    cmd += [f"-D{d}" for d in export.defines] + export.cflags
    subprocess.run([*cmd, "pmsm_controller.c"], cwd=tmp_path, check=True, timeout=60)


def _check_motor(motor_name: str, tmp_path) -> None:
    motor = load_motor(motor_name)
    for name in EXPORTABLE:
        inverter = inverter_for(name)
        for opts in variants(name):
            ctrl = make_controller(name, motor, inverter, **opts)
            for precision in ("double", "single"):
                folder = tmp_path / f"{name}-{'-'.join(opts.values())}-{precision}"
                _syntax_check(ctrl, inverter, precision, folder)


def test_every_controller_law_and_prediction_exports_on_the_motulator_ipmsm(tmp_path):
    """Each built-in controller, each law, each prediction: rendered, and its step compiled
    warning-free (ISO C99, -Wall -Wextra -Werror -pedantic)."""
    assert set(EXPORTABLE) == set(names(closed_loop_only=True))
    _check_motor("motulator-ipmsm-2kw", tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("motor_name", sorted(set(motor_library()) - {"motulator-ipmsm-2kw"}))
def test_every_controller_law_and_prediction_exports_on_every_motor(motor_name, tmp_path):
    _check_motor(motor_name, tmp_path)


@needs_arm
@pytest.mark.parametrize("name", ["pi-2", "mpc-1d", "mpc-1c"])
def test_drive_default_exports_cross_compile_for_the_cortex_m4f(name, tmp_path):
    motor = load_motor("paderborn-ipmsm")
    inverter = inverter_for(name)
    for opts in variants(name):
        export = render(make_controller(name, motor, inverter, **opts), inverter, "single")
        folder = tmp_path / "-".join(opts.values())
        write_export(export, folder)
        cmd = ["arm-none-eabi-gcc", "-std=c99", "-O2", "-mcpu=cortex-m4", "-mthumb"]
        cmd += ["-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Wall", "-Wextra", "-Werror"]
        cmd += [f"-I{folder / d}" for d in export.include_dirs]
        cmd += [f"-D{d}" for d in export.defines] + export.cflags
        subprocess.run([*cmd, "-c", "pmsm_controller.c"], cwd=folder, check=True, timeout=60)


#: The runs above base speed: (motor, prediction) -> (inverter options, top speed (p.u.),
#: load (N m), ramp time (s), end (s)). The motulator IPMSM ramped to 2 p.u. under 7 N m
#: (at 4 kHz with the Euler model, whose loop at 1 kHz is unstable there); the Paderborn
#: IPMSM on a 300 V link at 4 kHz (on 540 V its base speed at 40 N m is above 2.2 p.u.)
#: to 1.8 p.u., 40 N m from 0.5 s.
RUNS = {
    ("motulator-ipmsm-2kw", "exact"): ({}, 2.0, 7.0, 1.0, 2.0),
    ("motulator-ipmsm-2kw", "euler"): ({"f_sw": 4000.0}, 2.0, 7.0, 1.0, 2.0),
    ("paderborn-ipmsm", "exact"): ({"V_dc": 300.0, "f_sw": 4000.0}, 1.8, 40.0, 1.5, 2.5),
    ("paderborn-ipmsm", "euler"): ({"V_dc": 300.0, "f_sw": 4000.0}, 1.8, 40.0, 1.5, 2.5),
}
#: The cases that miss the bar, measured (benchmarks/export_equivalence.py --fw-only, the
#: table in docs/export.md), kept as strict expected failures: (motor, controller, law,
#: prediction, precision) -> why.
_FLOAT = "float: the horizon's sums lose to 24 bits what double keeps"
_LOOP = "the Python loop does not hold the field-weakened speed: two trajectories diverge"
MISSES = {
    ("motulator-ipmsm-2kw", "mpc-1", "feedforward", "euler", "single"): _FLOAT + " (1.8e-3)",
    ("motulator-ipmsm-2kw", "mpc-1d", "feedforward", "euler", "single"): _FLOAT + " (1.2e-3)",
    ("motulator-ipmsm-2kw", "mpc-1c", "free", "exact", "single"): _FLOAT + " (1.1e-4)",
    ("motulator-ipmsm-2kw", "mpc-1c", "free", "euler", "single"): _FLOAT + " (0.10)",
    ("paderborn-ipmsm", "mpc-1d", "feedforward", "euler", "double"): _LOOP,
    ("paderborn-ipmsm", "mpc-1c", "feedforward", "euler", "double"): _LOOP,
    ("paderborn-ipmsm", "mpc-1c", "free", "euler", "double"): _LOOP + " (0.85)",
} | {  # the MPCs on the Paderborn IPMSM (150 A, 0.37 mH): 0.02 to 0.06 in single
    ("paderborn-ipmsm", name, fw, pred, "single"): _FLOAT
    for name in ("mpc-1", "mpc-1d", "mpc-1c")
    for fw in LAWS
    for pred in ("exact", "euler")
}


def ramp(motor, inverter, w_end, T_L, t_ramp, t_end) -> Scenario:
    """The speed reference ramped from 0 to ``w_end`` (rad/s) over ``t_ramp`` (s), one step
    per period, then held; the load ``T_L`` (N m) from ``t_ramp / 3``."""
    n = int(round(t_ramp / inverter.T_s))
    steps = tuple((k * inverter.T_s, w_end * k / n) for k in range(1, n + 1))
    load = LoadTorque.step_profile([(0.0, 0.0), (t_ramp / 3.0, T_L)])
    return Scenario(name="ramp", t_end=t_end, speed_ref=SpeedReference(steps=steps), load=load)


def worst(a, b) -> float:
    return max(
        float(np.max(np.abs(np.asarray(getattr(a, s)) - np.asarray(getattr(b, s)))))
        / max(float(np.ptp(getattr(a, s))), 1e-300)
        for s in SIGNALS
    )


def fw_depth(r, motor, t0: float) -> float:
    """How far ``i_d`` is below the MTPA value of the measured ``i_q`` after ``t0`` (s), as
    a fraction of ``I_max``: the field weakening's share of the d current."""
    ss = slice(int(round(t0 / (r.t[1] - r.t[0]))), None)
    dL = motor.L_q - motor.L_d
    mtpa = np.array([mtpa_i_d(q, motor.lambda_m, dL) for q in r.i_q[ss]])
    return float(np.mean(mtpa - r.i_d[ss])) / motor.I_max


_PY: dict = {}


def pil_cases():
    """Every controller family x law (but ``off``: above base speed it cannot hold the
    speed, and a loop riding its limit amplifies the last bit into a different trajectory)
    x prediction, in both precisions."""
    for motor_name in ("motulator-ipmsm-2kw", "paderborn-ipmsm"):
        for name in ("pi-1", "mpc-1", "mpc-1d", "mpc-1c"):
            for opts in variants(name):
                if opts["fw"] == "off":
                    continue
                for precision in ("double", "single"):
                    key = (motor_name, name, opts["fw"], opts.get("prediction"), precision)
                    marks = ()
                    if key in MISSES:
                        marks = (pytest.mark.xfail(strict=True, reason=MISSES[key]),)
                    args = (motor_name, name, tuple(opts.items()), precision)
                    yield pytest.param(*args, marks=marks)


@pytest.mark.slow
@pytest.mark.parametrize(("motor_name", "name", "opts", "precision"), list(pil_cases()))
def test_pil_run_above_base_speed_equals_the_python_run(motor_name, name, opts, precision):
    options = dict(opts)
    motor = load_motor(motor_name)
    inv_opts, pu, T_L, t_ramp, t_end = RUNS[(motor_name, options.get("prediction", "exact"))]
    inverter = inverter_for(name, **inv_opts)
    scenario = ramp(motor, inverter, pu * motor.w_rated, T_L, t_ramp, t_end)
    key = (motor_name, name, opts)
    if key not in _PY:
        _PY[key] = simulate(
            make_controller(name, motor, inverter, **options), scenario, motor, inverter
        )
    py = _PY[key]
    # not vacuous: the law is active (i_d well below MTPA) and the loop holds the speed
    assert fw_depth(py, motor, t_end - 0.5) > 0.05
    assert abs(py.w_m[-1] - py.w_ref[-1]) < 0.1 * py.w_ref[-1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pil = pil_controller(name, motor, inverter, precision, **options)
    r = simulate(pil, scenario, motor, inverter)
    assert r.status == py.status == "ok"
    assert worst(py, r) <= BAR[precision]


@pytest.mark.parametrize("name", ["pi-1", "mpc-1d", "mpc-1c"])
def test_pil_state_with_field_weakening_is_the_python_controllers(name):
    """After 0.8 s of the ramp (the voltage law active from about 0.5 s): the state vector,
    the law's Δi_d included, equals the Python controller's to rounding, and both step on
    alike from a state set into them."""
    motor = load_motor("motulator-ipmsm-2kw")
    inverter = inverter_for(name)
    scenario = ramp(motor, inverter, 2.0 * motor.w_rated, 7.0, 1.0, 0.8)
    py = make_controller(name, motor, inverter)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pil = pil_controller(name, motor, inverter, "double")
    simulate(py, scenario, motor, inverter)
    simulate(pil, scenario, motor, inverter)
    s_py = py.get_state()
    assert s_py[-1 if name != "pi-1" else 4] < -0.1  # x_fw: the voltage law has acted
    scale = float(np.max(np.abs(s_py)))
    np.testing.assert_allclose(pil.get_state(), s_py, rtol=0, atol=1e-9 * scale)
    pil.set_state(s_py)
    py.set_state(s_py)
    np.testing.assert_array_equal(pil.get_state(), py.get_state())
    py.theta_e = pil.theta_e = 0.3  # the angle of the next sample (the hexagon's)
    w_ref = np.full(64, 250.0)
    v_py = py.step(7, 1.0, 2.0, 240.0, w_ref)
    v_pil = pil.step(7, 1.0, 2.0, 240.0, w_ref)
    np.testing.assert_allclose(v_pil, v_py, rtol=1e-9, atol=1e-9)
