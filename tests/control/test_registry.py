"""Controllers made by name (pmsmlab.control.registry): an option a controller does not read
is refused, a delay-compensated controller without the delay warns."""

from __future__ import annotations

import pytest

from pmsmlab.errors import ParameterError, PmsmlabWarning


def test_make_controller_refuses_an_option_it_does_not_read():
    from pmsmlab.api import make_controller

    with pytest.raises(ParameterError, match=r"w_ci: does not apply to mpc-1"):
        make_controller("mpc-1", w_ci=100.0)
    with pytest.raises(ParameterError, match=r"v_d: does not apply to pi-1"):
        make_controller("pi-1", v_d=1.0)
    make_controller("mpc-1", w_ci=None)  # None means "not given"


def test_mpc_1d_without_delay_warns():
    from pmsmlab.api import InverterParams, make_controller

    with pytest.warns(PmsmlabWarning, match="mpc-1d compensates one period"):
        make_controller("mpc-1d")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_controller("mpc-1d", inverter=InverterParams(delay=True))
