"""The first run says that numba compiles (pmsmlab.compiling); a warm run says nothing."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import time
from pathlib import Path

import numba
import pytest

from pmsmlab import compiling

SRC = Path(__file__).resolve().parents[1] / "src"
RUN = ["simulate", "--controller", "open-loop", "--t-end", "0.01", "--no-plot"]


def test_the_line_appears_when_numba_really_compiles_and_not_when_it_loads():
    stream = io.StringIO()
    compiling.watch("simulate", stream=stream)
    try:

        @numba.njit(cache=False)
        def twice(x):
            return 2.0 * x

        assert twice(1.5) == 3.0  # compiles now
        assert twice(2.5) == 5.0  # the same signature: no compile
    finally:
        compiling.finish()
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("pmsmlab: compiling the simulator (first run only, about ")
    assert lines[-1].startswith("pmsmlab: compiled 1 functions in ")
    assert compiling.ENV not in os.environ  # the workers are no longer asked
    stream = io.StringIO()
    compiling.watch("simulate", stream=stream)
    try:
        assert twice(4.0) == 8.0  # already compiled: nothing to say
    finally:
        compiling.finish()
    assert stream.getvalue() == ""


def _env(**extra: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(SRC), **extra)
    env.pop("PMSMLAB_DEBUG", None)
    return env


@pytest.mark.slow
def test_a_first_run_with_an_empty_numba_cache_says_it_compiles(tmp_path):
    """The command is stopped once the line is there: the compiling itself takes a minute."""
    cmd = [sys.executable, "-m", "pmsmlab.cli.main", *RUN, "--out", str(tmp_path / "o")]
    env = _env(NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    proc = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        first = ""
        while time.monotonic() < deadline and proc.stderr is not None:
            first = proc.stderr.readline()
            if first or proc.poll() is not None:
                break
    finally:
        proc.kill()
        proc.wait(30)
    assert first.startswith("pmsmlab: compiling the simulator (first run only, about "), first


@pytest.mark.slow
def test_a_warm_run_says_nothing_about_compiling(tmp_path):
    cmd = [sys.executable, "-m", "pmsmlab.cli.main", *RUN]
    for i in range(2):  # the first may compile (a fresh tree); the second loads
        p = subprocess.run(
            cmd + ["--out", str(tmp_path / f"o{i}")],
            env=_env(),
            capture_output=True,
            text=True,
            timeout=600,
            cwd=tmp_path,
        )
        assert p.returncode == 0, p.stderr
    assert "compil" not in p.stderr, p.stderr
