"""``pmsmlab export`` and ``--pil``: what they write, and one line with exit 2 on bad input."""

from __future__ import annotations

import json
import shutil

import pytest
from compilers import needs_arm, needs_host_cc

from pmsmlab.cli.main import main


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PMSMLAB_PIL_CACHE", str(tmp_path_factory.getbasetemp() / "pil"))


def test_export_writes_the_sources_and_their_description(tmp_path, capsys):
    out = tmp_path / "pi2"
    assert main(["export", "--controller", "pi-2", "--precision", "single", "--out", str(out)]) == 0
    meta = json.loads((out / "export.json").read_text())
    assert meta["controller"] == "PI-2" and meta["precision"] == "single"
    assert meta["constants"]["kpe_w"] > 0
    assert (out / "pmsm_controller.h").read_text().count("typedef float pmsm_real;") == 1
    assert "PI-2 (single)" in capsys.readouterr().out


def test_export_of_the_constrained_mpc_carries_daqp_and_its_licence(tmp_path):
    out = tmp_path / "c"
    assert main(["export", "--controller", "mpc-1c", "--out", str(out)]) == 0
    assert (out / "daqp" / "LICENSE").is_file()
    assert (out / "daqp" / "src" / "daqp.c").is_file()
    assert (out / "pmsm_daqp_workspace.c").is_file()


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--controller", "pi-9"], "--controller"),
        (["--controller", "my_ctrl.py:make"], "--controller"),
        (["--controller", "open-loop"], "--controller"),
        (["--controller", "pi-1", "--precision", "half"], "--precision"),
        (["--controller", "pi-1", "--clock-mhz", "0"], "--clock-mhz"),
        (["--controller", "pi-1", "--clock-mhz", "-168"], "--clock-mhz"),
        (["--controller", "mpc-1", "--horizon-n", "0"], "mpc.N"),
    ],
)
def test_export_bad_input_is_one_line_and_exit_2(argv, field, tmp_path, capsys):
    assert main(["export", *argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "x" / "export.json").exists()


def test_user_controller_says_it_is_not_exportable(tmp_path, capsys):
    assert main(["export", "--controller", "my_ctrl.py:make", "--out", str(tmp_path)]) == 2
    assert "user controller" in capsys.readouterr().err


def test_missing_cross_compiler_names_the_debian_package(tmp_path, capsys, monkeypatch):
    import pmsmlab.export.cross as cross

    real = shutil.which
    monkeypatch.setattr(
        cross.shutil, "which", lambda n: None if n.startswith("arm-none-eabi") else real(n)
    )
    code = main(
        ["export", "--controller", "pi-1", "--target", "cortex-m4f", "--out", str(tmp_path)]
    )
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gcc-arm-none-eabi" in err[0] and "apt-get install" in err[0]


@needs_host_cc
def test_simulate_with_pil_runs_the_compiled_step(tmp_path):
    out = tmp_path / "sim"
    argv = ["simulate", "--controller", "mpc-1", "--pil", "--t-end", "0.2", "--no-plot"]
    assert main([*argv, "--out", str(out)]) == 0
    meta = json.loads((out / "simulation.json").read_text())
    assert "MPC-1-PIL" in json.dumps(meta)


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--controller", "pi-1", "--pil", "half"],
        ["simulate", "--controller", "open-loop", "--pil"],
        ["compare", "--controllers", "pi-1,open-loop", "--pil"],
    ],
)
def test_pil_bad_input_is_one_line_and_exit_2(argv, tmp_path, capsys):
    assert main([*argv, "--t-end", "0.1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--pil" in err[0]


@needs_arm
def test_export_target_writes_the_cost(tmp_path, capsys):
    pytest.importorskip("unicorn", reason="the cycle count needs unicorn")
    out = tmp_path / "m4"
    argv = ["export", "--controller", "pi-1", "--precision", "single", "--target", "cortex-m4f"]
    assert main([*argv, "--t-end", "0.05", "--cycle-stride", "5", "--out", str(out)]) == 0
    cost = json.loads((out / "cost.json").read_text())
    assert cost["counted"] == 10 and cost["cycles_worst"] >= cost["cycles_median"] > 0
    assert (out / "cost.csv").read_text().startswith("controller,precision,target")
    assert "cycles median" in capsys.readouterr().out


def _sweep(tmp_path, kind, controller, extra):
    import csv

    out = tmp_path / (kind + controller + "".join(extra))
    argv = [kind, "--controllers", controller, "--points", "3", "--fmin", "2", "--fmax", "20"]
    assert main([*argv, "--serial", "--quiet", "--no-cache", *extra, "--out", str(out)]) == 0
    return list(csv.DictReader((out / f"{kind}.csv").open()))


@pytest.mark.parametrize(
    ("kind", "controller", "db"),
    [
        ("stiffness", "mpc-1", "stiffness_db"),
        ("bode", "mpc-1", "gain_db"),
        ("bode", "pi-1", "gain_db"),
    ],
)
@needs_host_cc
def test_sweep_with_pil_measures_the_python_controllers_response(kind, controller, db, tmp_path):
    """The measured response of the compiled step at 2, 6.3 and 20 Hz: within 0.05 dB and
    0.5 deg of the Python controller's, in either precision."""
    py = _sweep(tmp_path, kind, controller, [])
    for precision in ("double", "single"):
        pil = _sweep(tmp_path, kind, controller, ["--pil", precision])
        assert [r["controller"] for r in pil] == [f"{controller.upper()}-PIL"] * 3
        for a, b in zip(py, pil, strict=True):
            assert a["frequency_hz"] == b["frequency_hz"]
            assert abs(float(a[db]) - float(b[db])) <= 0.05
            assert abs(float(a["phase_deg"]) - float(b["phase_deg"])) <= 0.5


@pytest.mark.parametrize("name", ["pi-1", "mpc-1c"])
@pytest.mark.parametrize("sensed", [False, True])
def test_the_inputs_read_from_a_run_are_those_a_recording_run_records(name, sensed):
    """compare --cost reads each step's inputs from the comparison's run: the same samples,
    references and commands as a second run recording them (the constrained MPC's command
    within 1e-9 V: the recording run gives it the wrapped angle)."""
    import numpy as np

    from pmsmlab.control.registry import make_controller
    from pmsmlab.engine.scenario import tracking
    from pmsmlab.engine.simulate import simulate
    from pmsmlab.export.cost import record_inputs, run_inputs
    from pmsmlab.export.generate import render
    from pmsmlab.params import InverterParams, SensorParams

    inverter, scenario = InverterParams(), tracking(t_end=0.2)
    kw = (
        {"sensors": SensorParams(N_lines=1024, adc_bits=12, sigma_i=0.01, seed=3)} if sensed else {}
    )
    ctrl = make_controller(name, None, inverter)
    export = render(ctrl, inverter, "single")
    recorded = record_inputs(ctrl, export, scenario, inverter=inverter, **kw)
    run = simulate(ctrl, scenario, inverter=inverter, **kw)
    read = run_inputs(run, ctrl, export, scenario, inverter.T_s)

    def flat(rows):
        return np.array([(*r[:4], *r[4], *r[5:]) for r in rows])

    assert len(read) == len(recorded) == 200
    a, b = flat(read), flat(recorded)
    assert np.array_equal(a[:, :-2], b[:, :-2])
    assert np.abs(a[:, -2:] - b[:, -2:]).max() <= (0.0 if name == "pi-1" else 1e-9)


@needs_arm
def test_compare_with_cost_does_not_simulate_again(tmp_path, monkeypatch):
    pytest.importorskip("unicorn", reason="the cycle count needs unicorn")
    from pmsmlab.export import cost

    def no_second_run(*args, **kwargs):
        raise AssertionError("compare --cost simulated again")

    monkeypatch.setattr(cost, "record_inputs", no_second_run)
    argv = ["compare", "--controllers", "pi-1", "--t-end", "0.01", "--cost", "cortex-m4f"]
    assert main([*argv, "--out", str(tmp_path / "cmp")]) == 0
    assert json.loads((tmp_path / "cmp" / "cost.json").read_text())["controllers"][0]["steps"] == 10


@needs_host_cc
def test_field_weakened_stiffness_with_pil_is_the_python_controllers(tmp_path):
    """PI-1 and MPC-1 with the drive defaults on the motulator IPMSM at 250 rad/s (1.6 p.u.,
    the voltage law active): the compiled steps' stiffness within 0.05 dB and 0.5 deg of
    the Python controllers' at 2, 6.3 and 20 Hz, in either precision (measured: equal to
    every digit in double, 1.2e-4 dB and 3e-4 deg in single)."""
    op = ["--motor", "motulator-ipmsm-2kw", "--speed", "250", "--load", "3"]
    py = _sweep(tmp_path, "stiffness", "pi-1,mpc-1", op)
    assert all(r["limiters"] == "voltage" for r in py)  # at the voltage limit: field-weakened
    for precision in ("double", "single"):
        pil = _sweep(tmp_path, "stiffness", "pi-1,mpc-1", [*op, "--pil", precision])
        for a, b in zip(py, pil, strict=True):
            assert b["controller"] == a["controller"] + "-PIL"
            assert abs(float(a["stiffness_db"]) - float(b["stiffness_db"])) <= 0.05
            assert abs(float(a["phase_deg"]) - float(b["phase_deg"])) <= 0.5


@needs_arm
def test_compare_with_cost_adds_cycles_flash_and_ram(tmp_path, capsys):
    pytest.importorskip("unicorn", reason="the cycle count needs unicorn")
    out = tmp_path / "cmp"
    argv = ["compare", "--controllers", "pi-1,mpc-1", "--t-end", "0.03", "--cost", "cortex-m4f"]
    assert main([*argv, "--cycle-stride", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "cycles median" in text and "flash B" in text and "cortex-m4f at 168 MHz" in text
    rows = (out / "cost.csv").read_text().splitlines()
    assert rows[0].startswith("controller,precision,target") and len(rows) == 3
    costs = json.loads((out / "cost.json").read_text())["controllers"]
    assert [c["controller"] for c in costs] == ["PI-1", "MPC-1"]
    for c in costs:
        assert c["precision"] == "single" and c["steps"] == 30 and c["counted"] == 10
        assert 0 < c["cycles_median"] <= c["cycles_worst"] and c["flash"] > 1000
    # the MPC rebuilds its model and solves eq. (19) every sample: dearer than the PI
    assert costs[1]["cycles_median"] > costs[0]["cycles_median"]
