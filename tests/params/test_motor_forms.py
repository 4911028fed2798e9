"""The two motor forms, the mechanics parameters and the plant records."""

import math

import numpy as np
import pytest

from pmsmlab.errors import ParameterError, PmsmlabWarning
from pmsmlab.params import MechanicsParams, MotorParams, SalientMotorParams, load_toml
from pmsmlab.plant.records import PlantRecord, plant_record
from pmsmlab.plant.state import (
    STATE_FIELDS,
    initial_state,
    state_from_floats,
    state_to_floats,
)


def test_paper_form_is_a_surface_motor():
    m = MotorParams()
    assert m.L_d == m.L_q == m.L_e
    assert not m.salient
    assert m.lambda_m == pytest.approx(5.6 / 24)


def test_either_form_from_toml_and_not_both(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text("[motor]\nL_d = 0.03\nL_q = 0.05\nR = 2.0\n")
    with pytest.warns(PmsmlabWarning) as warned:  # names what the salient form defaults
        m = load_toml(f, MotorParams, "motor")
    (w,) = warned
    assert "J = 0.1566, B_m = 0.00098, P = 48, k_e = 5.6, T_L_nom = 20" in str(w.message)
    assert "L_m" not in str(w.message) and "L =" not in str(w.message)
    assert isinstance(m, SalientMotorParams)
    assert (m.L_d, m.L_q, m.R, m.J) == (0.03, 0.05, 2.0, MotorParams().J)
    assert m.salient
    f.write_text('base = "paper"\nL = 0.08\nL_m = 0.03\n')
    m = load_toml(f, MotorParams, "motor")
    assert isinstance(m, MotorParams) and m.L_e == pytest.approx(0.05)
    f.write_text("L = 0.08\nL_d = 0.03\nL_q = 0.05\n")
    with pytest.raises(ParameterError, match=r"^motor.L_d: gives the saliency form") as exc:
        load_toml(f, MotorParams, "motor")
    assert "(in " in str(exc.value)
    f.write_text("L_d = 0.03\nL_q = 0.05\nLq = 1\n")
    with pytest.raises(ParameterError, match=r"^motor.Lq: unknown key"):
        load_toml(f, MotorParams, "motor")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"L_d": 0.0}, "motor.L_d"),
        ({"L_d": -0.03}, "motor.L_d"),
        ({"L_q": 0.0}, "motor.L_q"),
        ({"L_q": math.nan}, "motor.L_q"),
        ({"R": 0.0}, "motor.R"),
        ({"P": 7}, "motor.P"),
    ],
)
def test_saliency_form_validation(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        SalientMotorParams(**kwargs)
    assert exc.value.field == field


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"K_sh": 0.0, "J_L": 0.1}, "mechanics.K_sh"),
        ({"K_sh": -5.0, "J_L": 0.1}, "mechanics.K_sh"),
        ({"K_sh": math.nan, "J_L": 0.1}, "mechanics.K_sh"),
        ({"K_sh": 100.0}, "mechanics.J_L"),
        ({"J_L": -1.0}, "mechanics.J_L"),
        ({"D_sh": -1.0}, "mechanics.D_sh"),
        ({"B_L": math.inf}, "mechanics.B_L"),
    ],
)
def test_mechanics_validation(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        MechanicsParams(**kwargs)
    assert exc.value.field == field


def test_mechanics_toml_refuses_unknown_keys(tmp_path):
    f = tmp_path / "shaft.toml"
    f.write_text("[mechanics]\nJ_L = 0.05\nK_sh = 2000.0\nD_sh = 0.1\n")
    with pytest.warns(PmsmlabWarning, match=r"take the defaults \(0: no load-side .*: B_L = 0 "):
        mech = load_toml(f, MechanicsParams, "mechanics")
    assert mech.two_mass and mech.K_sh == 2000.0
    f.write_text("[mechanics]\nJ_L = 0.05\nKsh = 2000.0\n")
    with pytest.raises(ParameterError, match=r"^mechanics.Ksh: unknown key"):
        load_toml(f, MechanicsParams, "mechanics")


def test_rigid_record_lumps_the_load_side():
    from pmsmlab.params import InverterParams, SimulationParams
    from pmsmlab.plant.records import load_record

    m = MotorParams()
    p = plant_record(
        m, InverterParams(), SimulationParams(), load_record(), MechanicsParams(J_L=0.05, B_L=1e-3)
    )
    assert isinstance(p, PlantRecord)
    assert not p.mech.two_mass
    assert p.mech.J_M == m.J + 0.05 and p.mech.B_M == m.B_m + 1e-3
    p = plant_record(m, InverterParams(), SimulationParams(), load_record())
    assert p.mech.J_M == m.J and p.motor.L_d == p.motor.L_q == m.L_e


def test_state_record_roundtrip():
    x = initial_state(1.0, 2.0, 3.0, 0.5)
    assert x[0]["w_L"] == 3.0
    vals = state_to_floats(x)
    assert len(vals) == len(STATE_FIELDS)
    y = state_from_floats(vals)
    assert y.dtype == x.dtype and np.array_equal(y.view(np.float64), x.view(np.float64))
    with pytest.raises(ParameterError, match="snapshot.x"):
        state_from_floats(vals[:-1])


def test_packed_record_carries_every_field_by_name():
    """The compiled kernel gets the record as a structured array with the same names."""
    from pmsmlab.packed import pack
    from pmsmlab.params import InverterParams, SimulationParams
    from pmsmlab.plant.records import load_record

    p = plant_record(
        SalientMotorParams(L_d=0.03, L_q=0.05),
        InverterParams(delay=True),
        SimulationParams(modulation="average"),
        load_record(T_0=4.0),
        MechanicsParams(J_L=0.05, K_sh=500.0),
    )
    a = pack(p)[0]
    for part in p._fields:
        for name in getattr(p, part)._fields:
            assert a[part][name] == getattr(getattr(p, part), name), (part, name)
    assert a["inverter"]["n_delay"] == 1 and not a["inverter"]["switched"]
    assert a["mech"]["two_mass"]
