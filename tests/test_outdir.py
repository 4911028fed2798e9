"""Output folders (pmsmlab.outdir) on the real command line and the API: each command's
default folder, a folder of another run refused without --force and replaced whole with it,
one run at a time in a folder, stale locks, earlier pmsmlab folders recognised, the old
results given back when a forced run fails before writing."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from pmsmlab.cli.main import build_parser, main
from pmsmlab.errors import PmsmlabError

SIM = ["simulate", "--t-end", "0.05"]


def _err_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


def test_each_command_has_its_own_default_folder():
    parser = build_parser()
    defaults = {
        c: parser.parse_args([c]).out
        for c in ("simulate", "compare", "stiffness", "bode", "reproduce")
    }
    assert defaults["reproduce"] == "out"  # as the README and `make run` say
    assert len(set(defaults.values())) == 5
    written_by_reproduce = {"out/tracking", "out/stiffness", "out/bode", "out/evidence"}
    assert not written_by_reproduce & set(defaults.values())


def test_no_plot_into_an_earlier_run_refuses_then_replaces_without_a_mix(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(SIM + ["--out", str(out)]) == 0
    assert (out / "simulation.png").exists()
    capsys.readouterr()
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 2
    err = _err_lines(capsys)
    assert len(err) == 1 and "a run with other settings" in err[0] and "--force" in err[0]
    assert (out / "simulation.png").exists()  # refused: nothing touched
    assert main(SIM + ["--no-plot", "--force", "--out", str(out)]) == 0
    assert not (out / "simulation.png").exists()  # the old figure is gone with its run
    manifest = json.loads((out / ".pmsmlab-run.json").read_text())
    files = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert manifest["files"] == files and manifest["settings"]["no_plot"] is True


def test_same_settings_rerun_is_allowed(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0


def test_another_command_is_refused_and_force_keeps_the_cache(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0
    (out / ".cache").mkdir()
    (out / ".cache" / "point.json").write_text("{}")
    capsys.readouterr()
    assert main(["compare", "--controllers", "pi-1", "--t-end", "0.05", "--out", str(out)]) == 2
    assert "holds the results of `pmsmlab simulate`" in _err_lines(capsys)[0]
    assert (
        main(["compare", "--controllers", "pi-1", "--t-end", "0.05", "--out", str(out), "--force"])
        == 0
    )
    assert not (out / "simulation.csv").exists() and (out / "metrics.csv").exists()
    assert (out / ".cache" / "point.json").exists()


def test_api_claims_the_folder_too(tmp_path):
    from pmsmlab.api import run_simulation

    run_simulation("tracking", "pi-1", tmp_path / "a", t_end=0.05, plot=False)
    with pytest.raises(PmsmlabError, match="--force"):
        run_simulation("tracking", "pi-2", tmp_path / "a", t_end=0.05, plot=False)
    run_simulation("tracking", "pi-2", tmp_path / "a", t_end=0.05, plot=False, force=True)


@pytest.mark.slow
def test_concurrent_bode_runs_one_is_refused(tmp_path):
    out = tmp_path / "bode"
    args = [
        sys.executable,
        "-m",
        "pmsmlab.cli.main",
        "bode",
        "--controllers",
        "pi-1",
        "--points",
        "3",
        "--fmin",
        "2",
        "--fmax",
        "5",
        "--serial",
        "--quiet",
        "--window-periods",
        "8",
        "--settle-max",
        "3",
        "--out",
        str(out),
    ]  # a few s
    first = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 60
    while not (out / ".pmsmlab.lock").exists() and first.poll() is None:
        assert time.monotonic() < end
        time.sleep(0.02)
    second = subprocess.run(args, capture_output=True, text=True, timeout=60)
    out1, err1 = first.communicate(timeout=120)
    assert first.returncode == 0, err1
    assert second.returncode == 2
    assert f"in use by process {first.pid} (pmsmlab bode" in second.stderr
    assert len(second.stderr.strip().splitlines()) == 1
    rows = (out / "bode.csv").read_text().strip().splitlines()
    assert len(rows) == 4  # header + the first run's three points, whole


def test_stale_lock_of_a_dead_process_is_removed(tmp_path, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "run"
    out.mkdir()
    import socket

    (out / ".pmsmlab.lock").write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname()}))
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0
    err = _err_lines(capsys)
    assert any(f"removed the stale lock of process {dead.pid}" in e for e in err)
    assert not (out / ".pmsmlab.lock").exists()


def test_a_folder_of_an_earlier_pmsmlab_reproduce_is_recognised(tmp_path):
    from pmsmlab.outdir import claim

    out = tmp_path / "out"
    (out / "bode").mkdir(parents=True)
    (out / "bode" / "bode.csv").write_text("x\n")
    (out / "report.html").write_text("<html>")
    (out / "notes.txt").write_text("mine\n")  # not listed by run.json: not ours to delete
    (out / "run.json").write_text(
        json.dumps(
            {
                "command": ["pmsmlab", "reproduce", "--out", "out"],
                "quick": False,
                "started": "2026-01-01T00:00:00+0000",
                "files": ["bode/bode.csv", "report.html", "run.json"],
            }
        )
    )
    with claim(out, "reproduce", {"command": "reproduce", "quick": False}):
        pass  # the same run (`make run` again): allowed, nothing removed
    assert (out / "bode" / "bode.csv").exists()
    (out / ".pmsmlab-run.json").unlink()
    with pytest.raises(PmsmlabError, match="holds the results of `pmsmlab reproduce`.*--force"):
        with claim(out, "reproduce", {"command": "reproduce", "quick": True}):
            pass
    with claim(out, "reproduce", {"command": "reproduce", "quick": True}, force=True):
        assert not (out / "bode").exists() and not (out / "report.html").exists()
        assert (out / "notes.txt").exists()


def test_a_forced_run_that_fails_before_writing_gives_the_old_results_back(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(SIM + ["--out", str(out)]) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    code = main(SIM + ["--controller", "pi-1", "--w-ci", "1e5", "--force", "--out", str(out)])
    assert code == 2 and "design.w_ci" in capsys.readouterr().err
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before  # the earlier run, its figure and its manifest, untouched
