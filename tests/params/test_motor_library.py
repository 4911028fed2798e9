"""The shipped motors: each loads by name without a warning, cites its source, has ratings
inside its envelope; ``pmsmlab motors`` lists them; ``--motor NAME`` works where a file
does."""

from __future__ import annotations

import contextlib
import io
import math
import warnings

import pytest

from pmsmlab.analysis.envelope import check_ratings, has_mtpv
from pmsmlab.cli.main import main
from pmsmlab.control.operating_limits import drive_model
from pmsmlab.errors import PmsmlabError
from pmsmlab.params import MotorParams, SalientMotorParams
from pmsmlab.params.library import about, load_motor, motor_library

NAMES = ["motulator-ipmsm-2kw", "paderborn-ipmsm", "paper", "siemens-1ft7044"]


def test_the_library_holds_the_four_motors():
    assert list(motor_library()) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_each_loads_without_warning_cites_a_source_and_is_reachable(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        motor = load_motor(name)
    path = motor_library()[name]
    info = about(path)
    assert info["title"] and info["source"]
    assert path.read_text(encoding="utf-8").startswith("#")  # the comment with the details
    check_ratings(motor)


def test_the_paper_motor_is_table_one():
    assert load_motor("paper") == MotorParams()


def test_motulator_ipmsm_is_the_example():
    m = load_motor("motulator-ipmsm-2kw")
    assert isinstance(m, SalientMotorParams) and m.kind == "interior"
    assert (m.n_p, m.R, m.L_d, m.L_q, m.J) == (3, 3.6, 0.036, 0.051, 0.015)
    assert m.lambda_m == pytest.approx(0.545, rel=1e-15)
    assert m.I_max == pytest.approx(1.5 * math.sqrt(2) * 4.3, rel=1e-15)
    assert m.w_rated == pytest.approx(2 * math.pi * 75 / 3, rel=1e-15)
    assert m.T_rated == 14.0


def test_kinds_and_the_mtpv_motor():
    kinds = {n: load_motor(n).kind for n in NAMES}
    assert kinds["siemens-1ft7044"] == "surface" and kinds["paderborn-ipmsm"] == "interior"
    assert has_mtpv(drive_model(load_motor("paderborn-ipmsm")))
    assert not has_mtpv(drive_model(load_motor("motulator-ipmsm-2kw")))


def test_unknown_name_names_the_shipped_ones():
    with pytest.raises(PmsmlabError, match=r"motor: unknown 'nope' \(shipped: motulator"):
        load_motor("nope")


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_motors_command_lists_name_kind_ratings_and_source():
    code, out, err = _run(["motors"])
    assert code == 0 and not err
    lines = [line for line in out.splitlines() if not line.startswith("* ")]  # notes after
    assert len(lines) == 1 + len(NAMES)
    for name, line in zip(NAMES, lines[1:], strict=True):
        assert line.startswith(name)
    assert "motulator (Aalto)" in out and "Table I" in out
    row = lines[1].split()
    assert row[1] == "interior" and float(row[2]) == pytest.approx(9.122, abs=1e-3)


def test_motor_name_runs_a_simulation(tmp_path):
    code, out, err = _run(
        [
            "simulate",
            "--motor",
            "motulator-ipmsm-2kw",
            "--t-end",
            "0.01",
            "--no-plot",
            "--out",
            str(tmp_path / "run"),
        ]
    )
    assert code == 0, err
    assert '"L_d": 0.036' in (tmp_path / "run" / "simulation.json").read_text()
