"""User controllers by reference (FILE.py:FACTORY, package.module:FACTORY) in every command,
their sweeps on every executor, their cache keys, register(), and bad references."""

import csv
import json

import pytest

from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.cli.main import main
from pmsmlab.control import registry
from pmsmlab.control.registry import make_controller, names
from pmsmlab.errors import PmsmlabError

SOURCE = '''
from pmsmlab.control.pi import CascadedPI
from pmsmlab.control.pi_design import design_imc


def make(motor, inverter, w_z_factor=1000.0, **options):
    """A PI cascade with its speed zero at w_z_factor B_m/J."""
    design = design_imc(motor, w_ci=628.0, w_cw=62.8, w_z_factor=w_z_factor,
                        T_s=inverter.T_s)
    return CascadedPI(motor, inverter.T_s, design, name="MY-PI", **options)


def not_a_controller(motor, inverter, **options):
    return 42


def broken(motor, inverter, **options):
    raise ValueError("gain table missing")
'''

SWEEP = [
    "stiffness",
    "--fmin",
    "4",
    "--fmax",
    "30",
    "--points",
    "2",
    "--window-periods",
    "2",
    "--settle-max",
    "0.3",
    "--modulation",
    "average",
    "--quiet",
]


@pytest.fixture
def ctrl_file(tmp_path):
    f = tmp_path / "my_ctrl.py"
    f.write_text(SOURCE)
    return f


def _rows(out):
    with open(out / "stiffness.csv", newline="") as f:
        return [(float(r["frequency_hz"]), float(r["stiffness_db"])) for r in csv.DictReader(f)]


def test_file_controller_equals_the_same_design_built_in(ctrl_file, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert (
        main(
            [
                "simulate",
                "--controller",
                f"{ctrl_file}:make",
                "--w-z-factor",
                "6000",
                "--out",
                str(a),
                "--no-plot",
                "--t-end",
                "1.5",
            ]
        )
        == 0
    )
    assert (
        main(["simulate", "--controller", "pi-1", "--out", str(b), "--no-plot", "--t-end", "1.5"])
        == 0
    )
    assert (a / "simulation.csv").read_bytes() == (b / "simulation.csv").read_bytes()
    meta = json.loads((a / "simulation.json").read_text())
    assert meta["controller"]["name"] == "MY-PI"
    assert meta["run"]["controller"] == f"{ctrl_file.resolve()}:make"
    assert len(meta["run"]["controller_source_sha256"]) == 64
    c = tmp_path / "c"
    assert (
        main(
            ["simulate", "--from-result", str(a / "simulation.json"), "--out", str(c), "--no-plot"]
        )
        == 0
    )
    assert (a / "simulation.csv").read_bytes() == (c / "simulation.csv").read_bytes()


def test_compare_with_a_file_controller(ctrl_file, tmp_path, capsys):
    """A smoke test of ``compare`` with a file controller; that controller's numbers equal the
    same design built in (:func:`test_file_controller_equals_the_same_design_built_in`)."""
    out = tmp_path / "cmp"
    assert (
        main(
            [
                "compare",
                "--controllers",
                f"pi-2,{ctrl_file}:make",
                "--out",
                str(out),
                "--t-end",
                "1.5",
            ]
        )
        == 0
    )
    assert (out / "my_ctrl-make.csv").exists() and (out / "pi-2.csv").exists()
    assert "MY-PI" in (out / "metrics.csv").read_text()


@pytest.mark.slow
def test_sweep_workers_and_dask_give_the_serial_numbers(ctrl_file, tmp_path):
    """On the command line (`stiffness --workers 2`, `--dask local`): the same CSV; through
    the API the same doubles."""
    ref = f"{ctrl_file}:make"
    csvs = {}
    for name, extra in (
        ("serial", ["--serial"]),
        ("process", ["--workers", "2"]),
        ("dask", ["--dask", "local", "--workers", "2"]),
    ):
        out = tmp_path / name
        assert main(SWEEP + ["--controllers", ref, "--no-cache", "--out", str(out)] + extra) == 0
        csvs[name] = (out / "stiffness.csv").read_bytes()
    assert csvs["serial"].count(b"\nMY-PI,") == 2
    assert csvs["serial"] == csvs["process"] == csvs["dask"]
    settings = SweepSettings(
        kind="stiffness",
        frequencies=(4.0, 30.0),
        window_periods=2,
        settle_max=0.3,
        modulation="average",
    )
    results = [
        run_sweep(settings, [ref], executor=ex, workers=2, progress=False)
        for ex in ("serial", "process")
    ]
    a, b = ([(p.measured, p.thd) for p in r.points] for r in results)
    assert a == b
    op = results[0].operating[ref]
    assert op["reference"] == f"{ctrl_file.resolve()}:make" and len(op["source_sha256"]) == 64


@pytest.mark.slow
def test_editing_the_file_invalidates_its_cached_points(ctrl_file, tmp_path, capsys):
    out = tmp_path / "st"
    argv = SWEEP + ["--controllers", f"{ctrl_file}:make", "--serial", "--out", str(out)]
    assert main(argv) == 0
    first = _rows(out)
    assert main(argv) == 0
    assert "0 computed, 2 from cache" in capsys.readouterr().out
    ctrl_file.write_text(SOURCE.replace("w_z_factor=1000.0", "w_z_factor=6000.0"))
    assert main(argv) == 0
    assert "2 computed, 0 from cache" in capsys.readouterr().out
    second = _rows(out)
    assert abs(first[0][1] - second[0][1]) > 1.0  # 4 Hz: the speed zero moved, not stale


def test_module_reference_and_register(ctrl_file, monkeypatch):
    monkeypatch.syspath_prepend(str(ctrl_file.parent))
    ctrl = make_controller("my_ctrl:make", w_z_factor=300.0)
    assert ctrl.name == "MY-PI"
    mod = pytest.importorskip("my_ctrl")
    try:
        _check_register(mod)
    finally:
        registry.unregister("my-pi")
        registry.unregister("my-local")
    assert "my-pi" not in names()


def _check_register(mod):
    registry.register("my-pi", mod.make)
    assert make_controller("my-pi").name == "MY-PI"
    assert registry.point_reference("my-pi", "process")[0] == "my_ctrl:make"
    with pytest.raises(PmsmlabError, match="a built-in controller has that name"):
        registry.register("pi-1", mod.make)

    def local(motor, inverter, **options):
        return mod.make(motor, inverter, **options)

    registry.register("my-local", local)
    with pytest.raises(PmsmlabError, match="worker processes cannot import"):
        registry.point_reference("my-local", "process")
    assert registry.point_reference("my-local", "serial")[0] == "my-local"


@pytest.mark.parametrize(
    "target, needle",
    [
        ("nope.py:make", "file nope.py does not exist"),
        ("{f}:not_a_controller", "the factory returned int, not a pmsmlab Controller"),
        ("{f}:broken", "the factory raised ValueError: gain table missing"),
        ("{f}:missing", "'missing' is not a callable"),
        ("no_such_module_xyz:make", "cannot import no_such_module_xyz: ModuleNotFoundError"),
    ],
)
def test_bad_references_are_one_line_errors(ctrl_file, tmp_path, capsys, target, needle):
    target = target.format(f=ctrl_file)
    code = main(["simulate", "--controller", target, "--out", str(tmp_path / "o"), "--no-plot"])
    err = capsys.readouterr().err
    assert code == 2
    first, *frames = err.strip().splitlines()
    assert needle in first and "Traceback" not in err
    assert target.split(":")[0] in first
    if "raised" in needle:  # the user's frames follow, indented, naming the file and line
        assert frames[0] == "  in your code (innermost last):"
        assert "my_ctrl.py, line " in frames[1] and ", in broken" in frames[1]
    else:
        assert not frames


def test_import_error_in_the_file(tmp_path, capsys):
    f = tmp_path / "bad_ctrl.py"
    f.write_text("def make(motor, inverter:\n")
    assert main(["simulate", "--controller", f"{f}:make", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "cannot import bad_ctrl.py: SyntaxError" in err and str(f) in err
