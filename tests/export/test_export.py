"""The exported C in the loop: the processor-in-the-loop run of the tracking scenario against
the Python controller, the duty cycles and state of the interface."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from compilers import needs_host_cc

from pmsmlab.api import InverterParams, MotorParams, make_controller, simulate, tracking
from pmsmlab.control.defaults import paper_options
from pmsmlab.export.pil import PILController, pil_controller, pil_reference
from pmsmlab.params import SalientMotorParams
from pmsmlab.plant.kernel import modulator_angle
from pmsmlab.plant.svm import leg_duties
from pmsmlab.plant.transforms import inverse_park

pytestmark = needs_host_cc  # every test here compiles the export on the host

SIGNALS = ("i_d", "i_q", "w_m", "theta_e", "v_d", "v_q")
#: Largest difference per signal over its range: the acceptance bar per precision.
BAR = {"double": 1e-9, "single": 1e-4}
SALIENT = SalientMotorParams(L_d=0.03, L_q=0.05)


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PMSMLAB_PIL_CACHE", str(tmp_path_factory.getbasetemp() / "pil"))


def _case(name: str, salient: bool = False):
    motor = SALIENT if salient else MotorParams()
    inverter = InverterParams(delay=name.endswith("d"))
    return motor, inverter


def _options(name: str, salient: bool) -> dict:
    """The paper's settings on the salient variant too (the drive defaults off the paper's
    motor, the round limit, field weakening and the exact model, are
    tests/export/test_export_fw.py's)."""
    return paper_options(name) if salient else {}


_PYTHON: dict = {}


def _python_run(name: str, salient: bool, scenario):
    key = (name, salient)
    if key not in _PYTHON:
        motor, inverter = _case(name, salient)
        ctrl = make_controller(name, motor, inverter, **_options(name, salient))
        _PYTHON[key] = simulate(ctrl, scenario, motor=motor, inverter=inverter)
    return _PYTHON[key]


def _worst(a, b) -> float:
    return max(
        float(np.max(np.abs(np.asarray(getattr(a, s)) - np.asarray(getattr(b, s)))))
        / max(float(np.ptp(getattr(a, s))), 1e-300)
        for s in SIGNALS
    )


#: The exports whose double-precision run is the Python run to the bit (the delay MPC's
#: one-step prediction and the QP's build are BLAS products in Python: another order).
BIT_EXACT = ("pi-1", "pi-2", "mpc-1", "mpc-2")

CASES = [
    ("pi-1", False),
    ("pi-2", True),  # MTPA on a salient motor
    ("mpc-1", False),
    ("mpc-2", False),
    ("mpc-1", True),
    ("mpc-1d", False),
    ("mpc-1c", False),
]


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize(("name", "salient"), CASES)
def test_pil_tracking_run_equals_the_python_run(name, salient, precision):
    # the constrained MPC's Python run is slow (a QP per sample): its first 1.2 s
    scenario = tracking(t_end=1.2) if name == "mpc-1c" else tracking()
    py = _python_run(name, salient, scenario)
    motor, inverter = _case(name, salient)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pil = pil_controller(name, motor, inverter, precision, **_options(name, salient))
    r = simulate(pil, scenario, motor=motor, inverter=inverter)
    assert r.status == py.status == "ok"
    assert _worst(py, r) <= BAR[precision]
    if precision == "double" and name != "mpc-1c":  # the active-set solver: to rounding
        assert np.array_equal(py.flags, r.flags)
    if precision == "double" and name in BIT_EXACT:  # the same operations in the same order
        assert _worst(py, r) == 0.0


@pytest.mark.parametrize("name", ["mpc-1", "mpc-1d", "pi-1"])
def test_pil_state_is_the_python_controllers_state(name):
    motor, inverter = _case(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        py = make_controller(name, motor, inverter)
        pil = PILController(make_controller(name, motor, inverter), inverter)
    scenario = tracking(t_end=0.2)
    simulate(py, scenario, motor=motor, inverter=inverter)
    simulate(pil, scenario, motor=motor, inverter=inverter)
    # the delay MPC's one-step prediction is a BLAS product in Python: equal to rounding
    scale = float(np.max(np.abs(py.get_state())))
    np.testing.assert_allclose(pil.get_state(), py.get_state(), rtol=0, atol=1e-12 * scale)
    if name != "mpc-1d":
        np.testing.assert_array_equal(pil.get_state(), py.get_state())
    state = py.get_state() * 0.5
    pil.set_state(state)
    py.set_state(state)
    np.testing.assert_array_equal(pil.get_state(), py.get_state())
    # and both step on from it alike (the MPC's "started" entry is any nonzero number)
    w_ref = np.full(64, 10.0)
    v_py = py.step(7, 0.1, 2.0, 4.0, w_ref)
    v_pil = pil.step(7, 0.1, 2.0, 4.0, w_ref)
    np.testing.assert_allclose(v_pil, v_py, rtol=1e-12, atol=0)
    np.testing.assert_allclose(pil.get_state(), py.get_state(), rtol=0, atol=1e-12 * scale)


def test_duty_cycles_are_the_modulators():
    motor, inverter = _case("pi-1")
    pil = pil_controller("pi-1", motor, inverter)
    rng = np.random.default_rng(1)
    w_ref = np.zeros(4)
    duty = np.empty(3)
    for _ in range(200):
        i_d, i_q, w_m = rng.uniform(-5, 5, 3)
        pil.theta_e = float(rng.uniform(-10, 10))
        pil.reset()
        pil.theta_e = float(rng.uniform(-10, 10))
        v_d, v_q = pil.step(0, i_d, i_q, w_m, w_ref)
        theta = modulator_angle(pil.theta_e, motor.n_p * w_m, inverter.T_s, 0)
        leg_duties(*inverse_park(v_d, v_q, theta), inverter.V_dc, duty)
        np.testing.assert_allclose(pil.duty(), duty, rtol=0, atol=1e-12)


def test_overmodulated_command_is_flagged_in_the_c_outputs():
    inverter = InverterParams(V_dc=300.0)  # hexagon's inner radius 173 V < the 200 V clip
    pil = pil_controller("mpc-1", MotorParams(), inverter)
    pil.theta_e = 0.5  # off the hexagon's vertex directions
    pil.step(0, 0.0, 0.0, 0.0, np.full(4, 1e4))  # a huge speed error: v_q clipped at 200 V
    assert pil.c.outputs.flags & 4
    assert not pil.flags & 4  # the engine sets that bit from its own modulator
    assert all(0.0 <= d <= 1.0 for d in pil.duty())


def test_pil_reference_names_a_module_factory():
    assert pil_reference("MPC-1c") == "pmsmlab.export.pil:pil_mpc_1c"
    assert pil_reference("pi-1", "single") == "pmsmlab.export.pil:pil_pi_1_single"
    motor, inverter = _case("pi-1")
    ctrl = make_controller("pmsmlab.export.pil:pil_pi_1_single", motor, inverter, N=8)
    assert isinstance(ctrl, PILController) and ctrl.export.precision == "single"
    assert ctrl.describe()["pil"]["precision"] == "single"
