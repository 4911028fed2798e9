"""Controller settings dataclasses: the defaults are defined once, every
option is checked against them (API, command line, --controller-file), and the results'
JSON records the full settings object."""

from __future__ import annotations

import dataclasses
import inspect
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import pytest

from pmsmlab.cli import controller_options as co
from pmsmlab.cli.main import build_parser, main
from pmsmlab.control import registry, settings
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_qp import ConstrainedMPC
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.pi import DISCRETIZATIONS, CascadedPI
from pmsmlab.control.pi_design import design_imc
from pmsmlab.control.registry import register, unregister
from pmsmlab.control.settings import (
    ConstrainedMPCSettings,
    MPCSettings,
    OpenLoopSettings,
    PISettings,
    Settings,
    option,
)
from pmsmlab.errors import ParameterError, PmsmlabError
from pmsmlab.params import MotorParams

SRC = Path(__file__).resolve().parents[2] / "src" / "pmsmlab"


def _defaults(cls) -> dict:
    return {f.name: f.default for f in dataclasses.fields(cls)}


# --- unknown / inapplicable options ------------------------------------------------------


def test_unknown_option_in_the_api_names_option_and_controller():
    with pytest.raises(ParameterError) as exc:
        registry.make_controller("pi-1", w_cii=3)
    assert exc.value.field == "w_cii"
    assert "pi-1" in str(exc.value) and "w_ci" in str(exc.value)
    assert len(str(exc.value).splitlines()) == 1


def test_inapplicable_option_in_the_api_names_the_controller():
    with pytest.raises(ParameterError, match=r"^w_ci: does not apply to mpc-1 "):
        registry.make_controller("mpc-1", w_ci=300.0)
    with pytest.raises(ParameterError, match=r"^v_max: does not apply to mpc-1c "):
        registry.make_controller("mpc-1c", v_max=100.0)


def test_w_ci_with_mpc1_on_the_cli_is_one_line_exit_2(tmp_path, capsys):
    code = main(
        ["simulate", "--controller", "mpc-1", "--w-ci", "3", "--out", str(tmp_path), "--no-plot"]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("pmsmlab: error: --w-ci: does not apply to mpc-1 (it takes: ")
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


# --- the defaults are defined once ---------------------------------------------------------


def test_registry_options_are_the_dataclass_fields():
    for name, s in registry.SETTINGS.items():
        assert registry.options_of(name) == tuple(f.name for f in dataclasses.fields(s))
    assert set(registry.options_of("mpc-1c")) == (
        set(registry.options_of("mpc-1")) - {"v_max"} | {"i_max", "margin"}
    )
    assert registry.SETTINGS["pi-2"].w_z_factor == settings.PI_PRESETS["pi-2"]
    assert registry.SETTINGS["pi-1"] == PISettings()


def test_cli_flags_help_and_defaults_come_from_the_dataclasses():
    sub = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    actions = {a.option_strings[0]: a for a in sub["simulate"]._actions if a.option_strings}
    for cls in settings.FAMILIES:
        for f in dataclasses.fields(cls):
            a = actions[co.flag(f.name)]
            assert a.default is None  # "not given": the controller's dataclass decides
            assert f.metadata["help"] in a.help
            if f.metadata["unit"]:
                assert f", {f.metadata['unit']} [" in a.help
            shown = f"{f.default:g}" if isinstance(f.default, float) else str(f.default)
            if isinstance(f.default, bool):
                shown = "on" if f.default else "off"
            if f.name != "w_z_factor" and f.default is not None:
                assert f"[{shown}]" in a.help, (f.name, a.help)
    assert "[6000 (pi-1), 300 (pi-2)]" in actions["--w-z-factor"].help
    assert actions["--horizon-n"].dest == "N" and actions["--gam-v"].dest == "gam_v"
    tune = {a.option_strings[0]: a for a in sub["tune"]._actions if a.option_strings}
    assert tune["--w-ci"].default == PISettings.w_ci == 628.0
    assert tune["--w-cw"].default == PISettings.w_cw == 62.8


def test_a_new_field_is_a_new_flag(monkeypatch):
    @dataclass(frozen=True)
    class Extra(Settings):
        prefix: ClassVar[str] = "extra"
        label: ClassVar[str] = "EXTRA"
        k_gain: float = option(2.5, "a new gain", "V/A")

    monkeypatch.setattr(settings, "FAMILIES", settings.FAMILIES + (Extra,))
    specs = {s.flag: s for s in co.option_specs()}
    assert specs["--k-gain"].kwargs["help"] == "EXTRA: a new gain, V/A [2.5]"
    assert specs["--k-gain"].kwargs["type"] is float
    with pytest.raises(ParameterError, match=r"^extra.k_gain: must be > 0"):
        Extra(k_gain=-1.0)


def test_constructors_and_design_take_the_dataclasses_defaults():
    """The settings' defaults are written once, in the dataclasses: a controller built
    directly has them, and so has the design."""

    def kw(func) -> dict:
        return {
            k: p.default
            for k, p in inspect.signature(func).parameters.items()
            if p.default is not inspect.Parameter.empty
        }

    pi = _defaults(PISettings)
    assert {k: kw(design_imc)[k] for k in ("w_ci", "w_cw", "w_z_factor")} == {
        k: pi[k] for k in ("w_ci", "w_cw", "w_z_factor")
    }
    motor = MotorParams()
    design = design_imc(motor)
    assert CascadedPI(motor, 1e-3, design).options == PISettings()
    assert MPC(motor, 1e-3).options == DelayCompensatedMPC(motor, 1e-3).options == MPCSettings()
    assert ConstrainedMPC(motor, 1e-3).options == ConstrainedMPCSettings()
    for cls in (CascadedPI, MPC, DelayCompensatedMPC, ConstrainedMPC):
        assert not set(kw(cls.__init__)) & set(_defaults(cls.settings_class)), cls
    ol = _defaults(OpenLoopSettings)
    assert (kw(OpenLoop.__init__)["v_d"], kw(OpenLoop.__init__)["v_q"]) == (ol["v_d"], ol["v_q"])
    assert settings.PI_DISCRETIZATIONS == tuple(DISCRETIZATIONS)
    assert CascadedPI(motor, 1e-3, design, discretization="tustin").alpha == 0.5


@pytest.mark.parametrize(
    "path",
    [
        "control/registry.py",
        "cli/main.py",
        "cli/parser.py",
        "cli/common.py",
        "cli/commands_run.py",
        "cli/commands_sweep.py",
        "cli/controller_options.py",
        "cli/experiment.py",
    ],
)
def test_no_default_is_written_twice(path):
    text = (SRC / path).read_text(encoding="utf-8")
    for literal in (r"628\b", r"62\.8\b", r"0\.5 / 200", r"6000", r"\b300\.0"):
        assert not re.search(literal, text), (path, literal)


# --- validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cls, kw, needle",
    [
        (PISettings, {"w_ci": -1.0}, "pi.w_ci: must be > 0"),
        (PISettings, {"w_cw": float("nan")}, "pi.w_cw: must be finite"),
        (PISettings, {"discretization": "euler"}, "pi.discretization: must be one of"),
        (PISettings, {"feedforward": 1}, "pi.feedforward: must be true or false"),
        (MPCSettings, {"N": 2.0}, "mpc.N: must be a whole number >= 1"),
        (MPCSettings, {"M": 9}, "mpc.M: the control horizon must not exceed"),
        (MPCSettings, {"gam_vd": -1.0}, "mpc.gam_vd: must be >= 0"),
        (MPCSettings, {"prediction": "rk4"}, "mpc.prediction: must be one of euler, exact"),
        (ConstrainedMPCSettings, {"margin": 1.0}, "mpc.margin: must be in [0, 1)"),
        (ConstrainedMPCSettings, {"i_max": 0.0}, "mpc.i_max: must be > 0"),
        (OpenLoopSettings, {"v_q": "x"}, "open_loop.v_q: must be a number"),
    ],
)
def test_values_are_validated_in_the_dataclass(cls, kw, needle):
    with pytest.raises(ParameterError) as exc:
        cls(**kw)
    assert str(exc.value).startswith(needle)


def test_settings_are_frozen_and_numbers_normalized():
    s = PISettings(w_ci=300)
    assert s.w_ci == 300.0 and isinstance(s.w_ci, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.w_ci = 1.0  # type: ignore[misc]


# --- describe() records the full settings object ------------------------------------------


def test_describe_records_the_full_settings():
    c = registry.make_controller("mpc-1c", i_max=15.0, N=10)
    rec = c.describe()["settings"]
    assert rec == {
        "class": "ConstrainedMPCSettings",
        **dataclasses.asdict(ConstrainedMPCSettings(i_max=15.0, N=10)),
    }
    assert c.i_max == 15.0 and c.N == 10
    pi2 = registry.make_controller("pi-2").describe()["settings"]
    assert pi2["w_z_factor"] == 300.0 and pi2["w_ci"] == 628.0
    assert "settings" in registry.make_controller("open-loop").describe()
    with pytest.warns(Warning, match="compensates one period"):
        assert "settings" in registry.make_controller("mpc-2d").describe()


def test_the_settings_reach_the_controller():
    c = registry.make_controller(
        "pi-1",
        w_ci=300.0,
        w_cw=30.0,
        discretization="tustin",
        feedforward=True,
        i_q_max=12.0,
        v_max=150.0,
    )
    assert (c.design.w_ci, c.design.w_cw) == (300.0, 30.0)
    assert (c.discretization, c.feedforward, c.i_q_max, c.v_max) == ("tustin", True, 12.0, 150.0)
    m = registry.make_controller(
        "mpc-2",
        N=6,
        M=3,
        lam_id=2.0,
        lam_w=0.2,
        gam_vd=1e-4,
        gam_vq=2e-4,
        v_max=150.0,
        prediction="exact",
    )
    assert (m.N, m.M, m.lam_id, m.lam_w, m.gam_vd, m.gam_vq, m.v_max, m.prediction) == (
        6,
        3,
        2.0,
        0.2,
        1e-4,
        2e-4,
        150.0,
        "exact",
    )


# --- register() with a settings class -----------------------------------------------------


@dataclass(frozen=True)
class _GainSettings(Settings):
    prefix: ClassVar[str] = "gain"
    gain: float = option(2.0, "gain", "V s/rad")


def _gain_factory(motor, inverter, gain):
    return OpenLoop(v_d=0.0, v_q=gain)


def test_register_with_settings_checks_options():
    register("test-gain", _gain_factory, settings=_GainSettings(), replace=True)
    try:
        c = registry.make_controller("test-gain", gain=7.0)
        assert c.v_q == 7.0 and c.describe()["settings"]["gain"] == 7.0
        assert registry.make_controller("test-gain").v_q == 2.0
        with pytest.raises(ParameterError, match=r"^w_ci: does not apply to test-gain"):
            registry.make_controller("test-gain", w_ci=1.0)
        with pytest.raises(ParameterError, match=r"^gain.gain: must be > 0"):
            registry.make_controller("test-gain", gain=-1.0)
        with pytest.raises(PmsmlabError, match="settings must be a dataclass instance"):
            register("test-gain", _gain_factory, settings=_GainSettings, replace=True)
    finally:
        unregister("test-gain")
    assert "test-gain" not in registry.SETTINGS


# --- --controller-file -------------------------------------------------------------------


def _run(tmp_path, name, *argv) -> dict:
    out = tmp_path / name
    assert main(["simulate", "--t-end", "0.05", "--no-plot", "--out", str(out), *argv]) == 0
    return json.loads((out / "simulation.json").read_text())


def test_controller_file_round_trip(tmp_path):
    f = tmp_path / "pi.toml"
    f.write_text(
        '[controller]\nw_ci = 300.0\nw_cw = 30\ndiscretization = "tustin"\nfeedforward = true\n'
    )
    by_file = _run(tmp_path, "file", "--controller", "pi-1", "--controller-file", str(f))
    by_flags = _run(
        tmp_path,
        "flags",
        "--controller",
        "pi-1",
        "--w-ci",
        "300",
        "--w-cw",
        "30",
        "--discretization",
        "tustin",
        "--feedforward",
    )
    rec = by_file["controller"]["settings"]
    assert rec == {
        "class": "PISettings",
        **dataclasses.asdict(
            PISettings(w_ci=300.0, w_cw=30.0, discretization="tustin", feedforward=True)
        ),
    }
    assert by_flags["controller"]["settings"] == rec
    assert (tmp_path / "file" / "simulation.csv").read_bytes() == (
        tmp_path / "flags" / "simulation.csv"
    ).read_bytes()
    # the flags override the file
    over = _run(
        tmp_path, "over", "--controller", "pi-1", "--controller-file", str(f), "--w-ci", "400"
    )
    assert over["controller"]["settings"]["w_ci"] == 400.0
    assert over["controller"]["settings"]["w_cw"] == 30.0
    # and the run is repeated from its own result
    again = tmp_path / "again"
    assert (
        main(
            [
                "simulate",
                "--from-result",
                str(tmp_path / "file" / "simulation.json"),
                "--out",
                str(again),
                "--no-plot",
            ]
        )
        == 0
    )
    assert (again / "simulation.csv").read_bytes() == (
        tmp_path / "file" / "simulation.csv"
    ).read_bytes()


def test_controller_file_with_mpc_and_shared_flag(tmp_path):
    f = tmp_path / "mpc.toml"
    f.write_text("[controller]\nN = 6\ngam_vd = 1e-4\n")
    rec = _run(
        tmp_path, "m", "--controller", "mpc-1", "--controller-file", str(f), "--gam-v", "2e-4"
    )["controller"]["settings"]
    assert (rec["N"], rec["gam_vd"], rec["gam_vq"]) == (6, 2e-4, 2e-4)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[controller]\nw_cii = 3.0\n", "controller.w_cii: unknown option (valid: "),
        ("w_ci = 3.0\n", "unknown key 'w_ci'"),
        ("[control]\nw_ci = 3.0\n", "unknown key 'control'"),
        ("", "no [controller] table"),
        ("[controller\n", "not valid TOML"),
    ],
)
def test_controller_file_bad_inputs(tmp_path, text, needle):
    f = tmp_path / "c.toml"
    f.write_text(text)
    with pytest.raises(PmsmlabError) as exc:
        co.load_controller_file(f)
    assert needle in str(exc.value) and str(f) in str(exc.value)


@pytest.mark.parametrize(
    "controller, text, needle",
    [
        ("pi-1", '[controller]\nw_ci = "fast"\n', "pi.w_ci: must be a number, got 'fast'"),
        ("pi-1", "[controller]\nfeedforward = 1\n", "pi.feedforward: must be true or false"),
        ("mpc-1", "[controller]\nN = 2.5\n", "mpc.N: must be a whole number >= 1"),
        ("pi-2", '[controller]\ndiscretization = "euler"\n', "pi.discretization: must be one"),
    ],
)
def test_controller_file_values_are_checked_by_the_dataclass(
    tmp_path, capsys, controller, text, needle
):
    f = tmp_path / "c.toml"
    f.write_text(text)
    argv = ["simulate", "--controller", controller, "--controller-file", str(f)]
    assert main(argv + ["--no-plot", "--out", str(tmp_path / "o")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert needle in line and line.endswith(f"(in {f})"), line
    assert not (tmp_path / "o").exists()  # refused before the output folder


def test_controller_file_missing_and_inapplicable_on_the_cli(tmp_path, capsys):
    code = main(
        [
            "simulate",
            "--controller-file",
            str(tmp_path / "nope.toml"),
            "--out",
            str(tmp_path / "o"),
            "--no-plot",
        ]
    )
    assert code == 2
    assert "nope.toml: cannot read" in capsys.readouterr().err
    f = tmp_path / "pi.toml"
    f.write_text("[controller]\nw_ci = 300.0\n")
    code = main(
        [
            "compare",
            "--controllers",
            "mpc-1,mpc-2",
            "--controller-file",
            str(f),
            "--out",
            str(tmp_path / "c"),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "controller.w_ci: does not apply to mpc-1, mpc-2" in err and str(f) in err
    assert len(err.strip().splitlines()) == 1


def test_the_model_doc_quotes_the_dataclass_defaults():
    """docs/model.md states the paper's defaults in prose; they must be the dataclasses'."""
    text = (SRC.parents[1] / "docs" / "model.md").read_text(encoding="utf-8")
    pi, mpc = PISettings(), MPCSettings()
    for quoted in (
        f"ω_ci = {pi.w_ci:g} rad/s",
        f"ω_cω = {pi.w_cw:g} rad/s",
        f"ω_z = {settings.PI_PRESETS['pi-1']:g} B_m/J (PI-1) or "
        f"{settings.PI_PRESETS['pi-2']:g} B_m/J (PI-2)",
        f"clipped at ±{pi.v_max:g} V each",
        f"i_q* clipped at\n  ±{pi.i_q_max:g} A",
        f"N = {mpc.N}, M = {mpc.M}, λ_id = {mpc.lam_id:g}, λ_ω = {mpc.lam_w:g}",
        f"saturated at ±{mpc.v_max:g} V",
    ):
        assert quoted in text, quoted
    assert "γ_vd = γ_vq = 0.5/200²" in text and mpc.gam_vd == mpc.gam_vq == 0.5 / 200**2


def test_make_controller_takes_a_settings_object():
    s = PISettings(w_ci=300.0)
    c = registry.make_controller("pi-2", settings=s, i_q_max=10.0)
    assert c.settings == dataclasses.replace(s, i_q_max=10.0) and c.design.w_ci == 300.0
    with pytest.raises(
        ParameterError,
        match=r"^settings: mpc-1 takes MPCSettings, got "
        r"PISettings",
    ):
        registry.make_controller("mpc-1", settings=s)


@pytest.mark.slow
def test_controller_file_in_a_sweep_and_its_json_records_the_settings(tmp_path):
    f = tmp_path / "pi.toml"
    f.write_text("[controller]\nw_ci = 300.0\n")
    out = tmp_path / "st"
    assert (
        main(
            [
                "stiffness",
                "--controllers",
                "pi-1,mpc-1",
                "--points",
                "1",
                "--fmin",
                "5",
                "--serial",
                "--quiet",
                "--controller-file",
                str(f),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    meta = json.loads((out / "stiffness.json").read_text())
    ops = meta["operating_points"]
    assert ops["pi-1"]["settings"] == {
        "class": "PISettings",
        **dataclasses.asdict(PISettings(w_ci=300.0)),
    }
    assert ops["mpc-1"]["settings"]["class"] == "MPCSettings"
    assert meta["controller_options"] == {"w_ci": 300.0}
