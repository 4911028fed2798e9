"""Faults a user meets, on the real command line: an unwritable or full output folder, a
killed worker process, Ctrl-C in every long command, a Dask scheduler that dies mid-sweep.

In every one the command ends with one line (no traceback) and its exit status, and nothing
already computed is lost: finished sweep points stay in the cache and a rerun resumes.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pmsmlab.cli.main import main

BIN = Path(sys.executable).parent
PMSMLAB = [sys.executable, "-m", "pmsmlab.cli.main"]
# A short stiffness sweep whose points take a fraction of a second each.
SWEEP = [
    "stiffness",
    "--controllers",
    "pi-1",
    "--points",
    "8",
    "--fmin",
    "2",
    "--fmax",
    "20",
    "--settle-max",
    "4",
    "--window-periods",
    "8",
    "--quiet",
]


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        PMSMLAB + args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _wait_for(predicate, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError("timed out waiting")
        time.sleep(0.05)


def _cached(folder: Path) -> int:
    return len(list((folder / ".cache").glob("*.json"))) if (folder / ".cache").is_dir() else 0


def _finish(proc: subprocess.Popen, timeout: float = 60.0) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def _assert_one_line_errors(err: str) -> None:
    assert "Traceback" not in err, err
    for line in err.splitlines():
        assert line.startswith("pmsmlab"), err


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                out.append(int(stat.parent.name))
    return out


def _mount_tmpfs(path: Path, options: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    try:
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
            capture_output=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


# --- unwritable output -------------------------------------------------------------------


def test_output_under_a_regular_file(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    code = main(["simulate", "--t-end", "0.01", "--no-plot", "--out", str(tmp_path / "file/x")])
    err = capsys.readouterr().err
    assert code == 2 and "lies under" in err and len(err.splitlines()) == 1


def test_read_only_output_folder(tmp_path, capsys):
    ro = tmp_path / "ro"
    if not _mount_tmpfs(ro, "ro,size=1m"):
        pytest.skip("cannot mount a read-only tmpfs here")
    try:
        code = main(["simulate", "--t-end", "0.01", "--no-plot", "--out", str(ro / "run")])
        err = capsys.readouterr().err
        assert code == 2, err
        assert "cannot create the folder (Read-only file system)" in err
        assert len(err.splitlines()) == 1
    finally:
        subprocess.run(["umount", str(ro)], check=False)


def test_unwritable_file_in_the_folder_patched_writer(tmp_path, capsys, monkeypatch):
    import pmsmlab.files as files

    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / "run"))

    monkeypatch.setattr(files.tempfile, "mkstemp", refuse)
    code = main(["simulate", "--t-end", "0.01", "--no-plot", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("pmsmlab: error: cannot write or read ") and "Permission denied" in err
    assert len(err.splitlines()) == 1


# --- full disk -------------------------------------------------------------------------


def test_small_disk_refused_before_the_run(tmp_path, capsys):
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "size=64k"):
        pytest.skip("cannot mount a tmpfs here")
    try:
        code = main(["simulate", "--t-end", "2", "--no-plot", "--out", str(disk / "run")])
        err = capsys.readouterr().err
        assert code == 2, err
        assert "the files of a 2 s run need about" in err and "free" in err
        assert len(err.splitlines()) == 1
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def test_disk_full_while_writing_keeps_the_earlier_files(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    args = ["simulate", "--t-end", "0.05", "--no-plot", "--out", str(out)]
    assert main(args) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    code = main(args)  # same settings: a rerun, allowed; the disk is now full
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert code == 2, err
    assert "No space left on device" in err and len(err.splitlines()) == 1
    assert not list(out.glob(".*.tmp"))
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert after == before  # nothing half-written, nothing lost


# --- a killed worker process -------------------------------------------------------------


@pytest.mark.slow
def test_killed_worker_fails_cleanly_and_the_rerun_resumes(tmp_path):
    out = tmp_path / "sweep"
    proc = _start(SWEEP + ["--workers", "2", "--out", str(out)], tmp_path)
    _wait_for(lambda: _cached(out) >= 1 or proc.poll() is not None)
    servers = [
        c
        for c in _children(proc.pid)
        if "forkserver" in Path(f"/proc/{c}/cmdline").read_text(errors="replace")
    ]
    workers = [w for s in servers for w in _children(s)]
    if proc.poll() is not None or not workers:
        proc.communicate()
        pytest.skip("the sweep finished before a worker could be killed")
    os.kill(workers[0], signal.SIGKILL)
    code, _, err = _finish_or_fail(proc, "the sweep whose worker was killed")
    done = _cached(out)
    if code == 0 and done == 8:  # on a loaded machine the last points may beat the kill
        pytest.skip("the sweep finished before the killed worker was missed")
    assert code == 3, err
    assert "BrokenProcessPool" in err and "pmsmlab: failed: PI-1" in err
    assert "rerun the same command" in err.splitlines()[-1]
    _assert_one_line_errors(err)
    assert 1 <= done < 8
    rerun = _start(SWEEP + ["--workers", "2", "--out", str(out)], tmp_path)
    code, stdout, err = _finish_or_fail(rerun, "the rerun")
    assert code == 0, err
    assert f"{done} from cache" in stdout and "0 failed" in stdout


def _finish_or_fail(proc: subprocess.Popen, stage: str) -> tuple[int, str, str]:
    """:func:`_finish`, but a run still going after 60 s is killed (with its workers) and
    the test fails: the sweep's waits are bounded (``executor._shutdown``), so a hang is a
    defect, not a slow machine."""
    try:
        return _finish(proc)
    except subprocess.TimeoutExpired:
        kids = _children(proc.pid)
        for pid in kids + [g for k in kids for g in _children(k)]:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        proc.kill()
        _, err = proc.communicate(timeout=30)
        pytest.fail(f"{stage} hung after a killed worker; stderr: {err[-300:]!r}")


# --- Ctrl-C ------------------------------------------------------------------------------


def test_ctrl_c_in_simulate_writes_the_run_so_far(tmp_path):
    # the interpreted loop (about 3 µs a period): 600 s of simulation take longer than the
    # 1.5 s before the signal (the compiled loop would finish them in half a second)
    out = tmp_path / "run"
    args = ["simulate", "--t-end", "600", "--python-loop", "--no-plot", "--out", str(out)]
    proc = _start(args, tmp_path)
    _wait_for(lambda: (out / ".pmsmlab.lock").exists())
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    code, _, err = _finish(proc)
    assert code == 130, err
    assert "interrupted at t = " in err and len(err.splitlines()) == 1
    _assert_one_line_errors(err)
    meta = json.loads((out / "simulation.json").read_text())
    assert meta["status"].startswith("interrupted") and 0 < meta["samples"] < 600_000
    rows = (out / "simulation.csv").read_text().count("\n") - 1
    assert rows == meta["samples"]
    manifest = json.loads((out / ".pmsmlab-run.json").read_text())
    assert manifest["status"] == "interrupted" and not (out / ".pmsmlab.lock").exists()


@pytest.mark.slow
def test_ctrl_c_in_a_sweep_then_resume(tmp_path):
    out = tmp_path / "sweep"
    proc = _start(SWEEP + ["--workers", "1", "--out", str(out)], tmp_path)
    _wait_for(lambda: _cached(out) >= 1 or proc.poll() is not None)
    proc.send_signal(signal.SIGINT)
    code, _, err = _finish(proc)
    if code == 0:
        pytest.skip("the sweep finished before the interrupt")
    assert code == 130, err
    assert "interrupted" in err and len(err.splitlines()) == 1
    done = _cached(out)
    assert done >= 1
    code, stdout, err = _finish(_start(SWEEP + ["--workers", "1", "--out", str(out)], tmp_path))
    assert code == 0, err
    assert f"{done} from cache" in stdout


@pytest.mark.slow
def test_ctrl_c_in_compare(tmp_path):
    out = tmp_path / "cmp"
    proc = _start(
        ["compare", "--controllers", "pi-1,pi-2", "--t-end", "300", "--out", str(out)], tmp_path
    )
    _wait_for(lambda: (out / ".pmsmlab.lock").exists())
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    code, _, err = _finish(proc)
    assert code == 130, err
    assert len(err.splitlines()) == 1 and "interrupted" in err
    assert not (out / ".pmsmlab.lock").exists()


@pytest.mark.slow
def test_ctrl_c_in_reproduce_keeps_the_points(tmp_path):
    out = tmp_path / "repro"
    proc = _start(
        ["reproduce", "--quick", "--quiet", "--workers", "1", "--out", str(out)], tmp_path
    )
    _wait_for(lambda: _cached(out) >= 1 or proc.poll() is not None, timeout=120)
    proc.send_signal(signal.SIGINT)
    code, _, err = _finish(proc, timeout=120)
    if code == 0:
        pytest.skip("reproduce finished before the interrupt")
    assert code == 130, err
    assert "interrupted" in err.splitlines()[-1]
    _assert_one_line_errors(err)
    assert _cached(out) >= 1
    manifest = json.loads((out / ".pmsmlab-run.json").read_text())
    assert manifest["status"] == "interrupted"
    # The rerun is the same run (resume), so the folder is not refused.
    from pmsmlab.outdir import claim

    with claim(out, "reproduce", manifest["settings"]):
        pass


# --- a Dask scheduler that dies mid-sweep ------------------------------------------------


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.slow
def test_dask_scheduler_dies_mid_sweep(tmp_path):
    from pmsmlab.analysis.dask_backend import check_dask_scheduler
    from pmsmlab.errors import PmsmlabError

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    sched = subprocess.Popen(
        [
            str(BIN / "dask"),
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--no-dashboard",
        ],
        **quiet,
    )
    worker = subprocess.Popen(
        [
            str(BIN / "dask"),
            "worker",
            address,
            "--nworkers",
            "1",
            "--nthreads",
            "1",
            "--no-dashboard",
        ],
        **quiet,
    )
    try:

        def up() -> bool:
            try:
                check_dask_scheduler(address, 1.0)
                return True
            except PmsmlabError:
                return False

        _wait_for(up, timeout=60)
        out = tmp_path / "sweep"
        proc = _start(
            SWEEP + ["--dask", address, "--dask-timeout", "3", "--out", str(out)], tmp_path
        )
        _wait_for(lambda: _cached(out) >= 1 or proc.poll() is not None, timeout=90)
        os.killpg(sched.pid, signal.SIGKILL)
        t0 = time.monotonic()
        code, _, err = _finish(proc, timeout=60)
        assert time.monotonic() - t0 < 30  # bounded, not a hang
        done = _cached(out)
        if code == 0 and done == 8:  # on a loaded machine the last points may beat the kill
            pytest.skip("the sweep finished before the scheduler was killed")
        assert code == 3, err
        assert "SchedulerLost" in err and address in err
        _assert_one_line_errors(err)
        assert 1 <= done < 8
    finally:
        for p in (worker, sched):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)
    code, stdout, err = _finish(_start(SWEEP + ["--serial", "--out", str(out)], tmp_path))
    assert code == 0, err
    assert f"{done} from cache" in stdout
