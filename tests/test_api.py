"""The Python API names a wrong argument: its type, and what to build instead."""

from __future__ import annotations

import numpy as np
import pytest

from pmsmlab.errors import ParameterError


def test_api_type_errors_name_the_argument():
    from pmsmlab.api import MotorParams, make_controller, simulate, tracking

    with pytest.raises(TypeError, match="controller name must be a str"):
        make_controller(None)
    with pytest.raises(
        TypeError,
        match=r"controller must be a Controller \(build one: "
        r"make_controller\('mpc-1'\)\), got str",
    ):
        simulate("mpc-1", tracking())
    with pytest.raises(TypeError, match=r"scenario must be a Scenario \(get one: "):
        simulate(make_controller("pi-1"), "tracking")
    with pytest.raises(TypeError, match="motor must be a MotorParams"):
        simulate(make_controller("pi-1"), tracking(), motor={"R": 1.0})
    with pytest.raises(TypeError, match="motor must be a MotorParams"):
        make_controller("pi-1", {"R": 1.0})
    with pytest.raises(
        ValueError,
        match=r"x0: must be a plant state from initial_state\(\)"
        r".*got dtype float64 shape \(4,\)",
    ):
        simulate(make_controller("pi-1"), tracking(t_end=0.01), x0=np.zeros(4))
    with pytest.raises(ValueError, match=r"x0: must be a plant state .*got dtype <U4"):
        simulate(make_controller("pi-1"), tracking(t_end=0.01), x0="rest")
    assert MotorParams().R == 15.5


def test_api_sweep_and_compare_name_a_wrong_type(tmp_path):
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep
    from pmsmlab.report.compare import compare

    with pytest.raises(TypeError, match=r"controllers must be a list of names"):
        run_sweep(SweepSettings(kind="bode"), "pi-1", executor="serial")
    with pytest.raises(TypeError, match=r"settings must be a SweepSettings"):
        run_sweep({"kind": "bode"}, ["pi-1"], executor="serial")
    with pytest.raises(ParameterError, match=r"sweep.frequencies: must be a sequence"):
        SweepSettings(kind="bode", frequencies=10.0)
    with pytest.raises(TypeError, match=r"controllers must be a list of names"):
        compare("pi-1", "tracking", tmp_path)


def test_api_sweep_of_open_loop_is_a_user_error():
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep

    with pytest.raises(ParameterError, match="open-loop cannot be swept"):
        run_sweep(SweepSettings(kind="stiffness"), ["open-loop"], executor="serial")
