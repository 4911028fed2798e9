"""The figure drawn in a child process: the same PNG as drawn here, and every way the child
can fail (exits, hangs, cannot write, raises, cannot start) as one line, with no file or
temporary file left behind."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from pmsmlab.engine.result import SimulationResult, Snapshot
from pmsmlab.report.figure_process import FigureProcess, FigureProcessError
from pmsmlab.report.figures import plot_tracking


def _result(n: int = 400, n_bad: int | None = None) -> SimulationResult:
    """A switched-mode-shaped run made by hand (no simulation): a speed ramp, currents and
    voltages as sines, seven phase-current samples per period."""
    t = np.arange(n) * 1e-4
    fine = np.arange(7 * n) * (1e-4 / 7)
    i_abc = np.column_stack([np.sin(2e3 * fine - k * 2.0944) for k in range(3)])
    w = np.minimum(t, 0.02) * 5e3
    return SimulationResult(
        t=t,
        w_ref=w,
        w_m=0.98 * w[: n_bad or n],
        i_d=0.1 * np.sin(300 * t),
        i_q=np.cos(300 * t),
        v_d=-np.sin(300 * t),
        v_q=50 + 10 * np.cos(300 * t),
        T_L=np.zeros(n),
        theta_e=np.zeros(n),
        flags=np.zeros(n, np.int64),
        energy=np.zeros((n, 4)),
        t_fine=fine,
        i_abc=i_abc,
        snapshot=Snapshot(k=n, x=np.zeros(6), controller_state=np.zeros(2)),
        settings={"controller": {"name": "open-loop"}},
    )


def _exits(jobs, replies) -> int:
    return 3


def _hangs(jobs, replies) -> int:
    time.sleep(60)
    return 0


def test_the_child_draws_the_same_png_as_this_process(tmp_path):
    r = _result()
    here = plot_tracking([r], tmp_path / "here", events=[0.02], title="open-loop, test")
    with FigureProcess.start() as fp:
        fp.send([r], tmp_path / "there", events=[0.02], title="open-loop, test")
        there = fp.wait()
    assert there == [tmp_path / "there.png"]
    assert there[0].read_bytes() == here[0].read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["here.png", "there.png"]


def test_a_child_sent_nothing_is_ended_by_close(tmp_path):
    fp = FigureProcess.start()
    assert fp is not None
    fp.close()
    assert fp.returncode is not None  # ended, not left running
    fp.close()  # twice: nothing to do
    assert list(tmp_path.iterdir()) == []


def test_a_child_whose_job_pipe_closes_unused_exits_by_itself():
    fp = FigureProcess.start()  # as when the parent dies before it sends a job
    assert fp is not None
    fp._jobs.close()
    assert fp._reap(60.0) and fp.returncode == 0
    fp.close()


def test_a_child_that_exits_says_its_status(tmp_path):
    fp = FigureProcess.start(_exits)
    assert fp is not None
    with fp:
        fp.send([_result()], tmp_path / "simulation")
        with pytest.raises(FigureProcessError) as exc:
            fp.wait()
    assert str(exc.value) == (
        f"{tmp_path / 'simulation'}.png was not drawn: the figure process exited with status 3"
    )


def test_a_child_that_does_not_answer_is_stopped_and_its_temporary_file_removed(tmp_path):
    stale = tmp_path / ".simulation.png.abc123.tmp"  # what a killed child would leave
    stale.write_bytes(b"\x89PNG")
    fp = FigureProcess.start(_hangs)
    assert fp is not None
    with fp:
        fp.send([_result()], tmp_path / "simulation")
        with pytest.raises(FigureProcessError, match=r"did not answer in 0\.5 s$"):
            fp.wait(timeout=0.5)
        assert fp.returncode == -15  # SIGTERM
    assert list(tmp_path.iterdir()) == []


def test_a_child_that_cannot_write_raises_the_os_error(tmp_path):
    (tmp_path / "file").write_text("not a folder")
    with FigureProcess.start() as fp:
        fp.send([_result()], tmp_path / "file" / "simulation")
        with pytest.raises(OSError) as exc:
            fp.wait()
    assert exc.value.strerror and "file" in str(exc.value.filename)
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_an_error_while_drawing_is_one_line(tmp_path):
    with FigureProcess.start() as fp:
        fp.send([_result(n_bad=300)], tmp_path / "simulation")
        with pytest.raises(FigureProcessError) as exc:
            fp.wait()
    text = str(exc.value)
    assert text.startswith(f"{tmp_path / 'simulation'}.png was not drawn: ValueError: ")
    assert "same first dimension" in text and "\n" not in text
    assert list(tmp_path.iterdir()) == []


def test_a_child_that_cannot_be_forked_is_none(monkeypatch):
    def refuse():
        raise BlockingIOError(11, "Resource temporarily unavailable")

    open_fds = len(os.listdir("/proc/self/fd"))
    monkeypatch.setattr(os, "fork", refuse)
    assert FigureProcess.start() is None
    assert len(os.listdir("/proc/self/fd")) == open_fds  # its pipes closed
    monkeypatch.delattr(os, "fork")
    assert FigureProcess.start() is None


def test_simulate_says_which_files_it_wrote_when_the_figure_fails(tmp_path, monkeypatch, capsys):
    from pmsmlab.cli.main import main

    real = FigureProcess.start
    monkeypatch.setattr(FigureProcess, "start", classmethod(lambda cls: real(_exits)))
    out = tmp_path / "run"
    argv = ["simulate", "--controller", "open-loop", "--t-end", "0.01", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"pmsmlab: error: {out / 'simulation'}.png was not drawn: the figure process exited "
        f"with status 3 (simulation.csv, simulation.json, "
        f"simulation_phase_currents.csv written to {out})"
    )
    names = sorted(p.name for p in out.glob("simulation*"))
    assert names == ["simulation.csv", "simulation.json", "simulation_phase_currents.csv"]


def test_simulate_draws_its_png_in_the_child(tmp_path, monkeypatch, capsys):
    from pmsmlab.cli.main import main

    started = []
    real = FigureProcess.start
    monkeypatch.setattr(
        FigureProcess, "start", classmethod(lambda cls: started.append(real()) or started[0])
    )
    out = tmp_path / "run"
    argv = ["simulate", "--controller", "open-loop", "--t-end", "0.01", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out.split()
    assert printed[-1] == str(out / "simulation.png") and len(started) == 1
    assert started[0].returncode == 0
    assert (out / "simulation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
