"""The observer protocol: its points and rows, its claims computed from them, the injection
reported unusable on the surface motor, and the command's files."""

from __future__ import annotations

import math

import pytest

from pmsmlab.analysis.observer_protocol import (
    COLUMNS,
    ERRORS,
    RAMP_ERRORS,
    ProtocolSettings,
    points,
    ratings,
    run_protocol,
)
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MotorParams
from pmsmlab.params.library import load_motor
from pmsmlab.report.observers import observers_report

IPMSM = load_motor("motulator-ipmsm-2kw")
SMALL = dict(
    speeds=(0.0, 0.5), loads=(0.0, 0.5), error_speeds=(0.5,), ramp_time=0.6, response=False
)


def test_the_points_cover_the_grid_the_errors_convergence_and_the_ramps():
    s = ProtocolSettings(observers=("ortega",), controllers=("pi-1",), **SMALL)
    pts = points(s, IPMSM, InverterParams())
    assert len(pts) == s.points_per_pair() == 4 + len(ERRORS) + 1 + len(RAMP_ERRORS)
    w_r, T_r = ratings(IPMSM, InverterParams())
    assert (w_r, T_r) == (IPMSM.w_rated, IPMSM.T_rated)
    anchor = [p for p in pts if p["mode"] == "steady" and (p["s"], p["l"]) == (0.5, 0.5)]
    assert anchor[0]["w"] == pytest.approx(0.5 * w_r) and anchor[0]["T"] == pytest.approx(7.0)
    conv = [p for p in pts if p["mode"] == "converge"][0]
    assert conv["theta_error_0"] == pytest.approx(math.pi / 2)


def test_the_protocol_on_the_ipmsm_meets_the_anchor_and_converges():
    s = ProtocolSettings(observers=("ortega", "reduced-order"), controllers=("pi-1",), **SMALL)
    r = run_protocol(s, IPMSM, executor="serial", progress=False)
    assert len(r.rows) == 2 * s.points_per_pair() and set(r.rows[0]) == set(COLUMNS)
    _, claims = observers_report(r, "pmsmlab observers")
    verdicts = {c.claim.id: c.verdict.verdict for c in claims}
    assert verdicts["O1"] == "holds" and verdicts["O3"] == "holds"
    anchor = [
        x for x in r.rows if x["mode"] == "steady" and (x["speed_pu"], x["load_pu"]) == (0.5, 0.5)
    ]
    assert all(x["stable"] and x["angle_error_rms_deg"] < 0.25 for x in anchor)


def test_injection_on_the_surface_motor_gives_unusable_rows_without_figures():
    s = ProtocolSettings(observers=("injection",), controllers=("pi-1",), **SMALL)
    r = run_protocol(s, MotorParams(), executor="serial", progress=False)
    assert all(x["status"].startswith("unusable: needs a salient motor") for x in r.rows)
    assert all(math.isnan(x["angle_error_rms_deg"]) and not x["stable"] for x in r.rows)
    _, claims = observers_report(r, "pmsmlab observers")
    assert {c.claim.id: c.verdict.verdict for c in claims}["O4"] == "holds"


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(observers=("kalman",)), "--observers"),
        (dict(observers=("encoder",)), "--observers"),
        (dict(controllers=()), "protocol.controllers"),
        (dict(t_load=0.5), "protocol.t_load"),
        (dict(window=0.0), "protocol.window"),
    ],
)
def test_refused_settings_name_the_field(kw, field):
    with pytest.raises(ParameterError) as info:
        ProtocolSettings(**kw)
    assert info.value.field == field
