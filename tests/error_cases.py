"""Every bad input and fault of the command line that the tests cover, with its one line.

``tests/cli/test_errors.py`` runs each case and checks the exit status and the line; run this
file to regenerate the table in ``docs/errors.md`` from what the command really prints::

    .venv/bin/python tests/error_cases.py > docs/errors.md

Each case runs in a fresh folder holding the files of :func:`make_files` (so paths in the
messages are relative); ``{refused}`` and ``{silent}`` are loopback ports with no listener
and with a listener that never answers (not a Dask scheduler).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shlex
import socket
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Case:
    """One command line, the exit status it must give and a phrase its line must hold
    (``frames``: the user's code raised, its frames follow the line, indented)."""

    args: str
    status: int
    needle: str
    env: dict = field(default_factory=dict)
    frames: bool = False


S = "simulate --t-end 0.01 --no-plot"
SW = "stiffness --quiet --serial --controllers pi-1"
EN = "envelope --quiet --serial --motor motulator-ipmsm-2kw --controllers pi-1"
CASES: list[Case] = [
    # simulate: names and numbers
    Case("simulate --controller nope", 2, "controller: unknown 'nope' (valid: open-loop"),
    Case("simulate --scenario nope", 2, "scenario: unknown 'nope'"),
    Case("simulate --t-end 0.0005", 2, "scenario.t_end: must be a whole number"),
    Case("simulate --t-end -1", 2, "t_end: must be > 0"),
    Case("simulate --t-end nan", 2, "t_end: must be finite"),
    Case("simulate --t-end abc", 2, "invalid float value: 'abc'"),
    Case("simulate --modulation pwm", 2, "invalid choice: 'pwm'"),
    Case("simulate --discretization euler", 2, "invalid choice: 'euler'"),
    Case("simulate --v-dc 0", 2, "inverter.V_dc: must be > 0"),
    Case("simulate --controller open-loop --v-q nan", 2, "open_loop.v_q: must be finite"),
    Case("simulate --i-trip 0", 2, "i_trip: must be > 0"),
    Case("simulate --bogus 1", 2, "unrecognized arguments: --bogus"),
    # simulate: files
    Case("simulate --motor nonexistent.toml", 2, "nonexistent.toml: cannot read"),
    Case("simulate --motor latin1.toml", 2, "latin1.toml: not UTF-8 text (byte 0xe9 on line 1)"),
    Case("simulate --motor broken.toml", 2, "broken.toml: not valid TOML"),
    Case("simulate --motor typo.toml", 2, "motor.Lm: unknown key"),
    Case("simulate --motor negative.toml", 2, "motor.R: must be > 0, got -1"),
    Case("simulate --motor text.toml", 2, "motor.R: must be a number, got 'x'"),
    Case("simulate --motor wrongbase.toml", 2, 'motor.base: must be "paper"'),
    Case("simulate --inverter typo_inv.toml", 2, "inverter.Vdc: unknown key"),
    Case("simulate --motor folder", 2, "folder: cannot read"),
    Case("simulate --controller open-loop --replay binary.csv", 2, "binary.csv: not a text CSV"),
    Case(
        "simulate --controller open-loop --replay noheader.csv", 2, "needs columns v_d_V and v_q_V"
    ),
    Case("simulate --controller open-loop --replay badnumber.csv", 2, "badnumber.csv: bad number"),
    Case(
        "simulate --controller open-loop --replay headeronly.csv",
        2,
        "headeronly.csv: no rows of v_d_V, v_q_V",
    ),
    Case(
        "simulate --controller open-loop --replay nonexistent.csv",
        2,
        "nonexistent.csv: cannot read",
    ),
    Case(
        "simulate --controller open-loop --replay short.csv --v-d 1",
        2,
        "--v-d: has no effect with --replay",
    ),
    # simulate: options that do not apply
    Case("simulate --controller pi-1 --v-d 1", 2, "--v-d: does not apply to pi-1"),
    Case("simulate --controller pi-1 --replay short.csv", 2, "--replay: does not apply to pi-1"),
    Case("simulate --controller mpc-1 --w-ci 100", 2, "--w-ci: does not apply to mpc-1"),
    Case("simulate --controller mpc-1 --feedforward", 2, "--feedforward: does not apply to mpc-1"),
    Case("simulate --controller pi-2 --horizon-n 4", 2, "--horizon-n: does not apply to pi-2"),
    Case("simulate --controller open-loop --lam-w 1", 2, "--lam-w: does not apply to open-loop"),
    # simulate: designs that cannot work
    Case("simulate --controller pi-1 --w-ci 1e5", 2, "design.w_ci: must be below the Nyquist rate"),
    Case("simulate --controller pi-1 --w-cw 1e5", 2, "design.w_cw: must be below the Nyquist rate"),
    Case("simulate --controller pi-1 --w-ci -5", 2, "pi.w_ci: must be > 0"),
    Case("simulate --controller pi-1 --w-z-factor -1", 2, "pi.w_z_factor: must be >= 0"),
    Case(
        "simulate --controller pi-1 --controller-file ctrl_typo.toml",
        2,
        "controller.w_cii: unknown option",
    ),
    Case(
        "simulate --controller pi-1 --controller-file ctrl_text.toml",
        2,
        "pi.w_ci: must be a number, got 'fast' (in ctrl_text.toml)",
    ),
    Case(
        "simulate --controller pi-1 --controller-file ctrl_horizon.toml",
        2,
        "controller.N: does not apply to pi-1",
    ),
    Case("simulate --controller pi-1 --controller-file nope.toml", 2, "nope.toml: cannot read"),
    Case(
        "simulate --controller pi-1 --controller-file ctrl_flat.toml",
        2,
        "ctrl_flat.toml: unknown key 'w_ci'",
    ),
    Case(
        "simulate --controller mpc-1 --controller-file ctrl_pi.toml",
        2,
        "controller.w_ci: does not apply to mpc-1",
    ),
    Case("simulate --controller pi-1 --i-q-max 0", 2, "i_q_max: must be > 0"),
    Case("simulate --controller mpc-1 --lam-w 1e12", 2, "is ill-conditioned (condition number"),
    Case("simulate --controller mpc-1 --horizon-n 0", 2, "mpc.N"),
    Case("simulate --controller mpc-1 --horizon-m 9", 2, "mpc.M"),
    Case("simulate --controller mpc-1 --gam-v -1", 2, "mpc.gam_vd: must be >= 0"),
    # simulate: size and faults
    Case(
        "simulate --t-end 1e5 --no-plot",
        2,
        "scenario.t_end: a 100000 s run (100000000 periods, switched modulation) needs about",
    ),
    Case("simulate --t-end 1e6 --no-plot", 2, "needs about"),
    Case(
        "simulate --t-end 10 --no-plot",
        2,
        "PMSMLAB_MEMORY_LIMIT: must be a size",
        env={"PMSMLAB_MEMORY_LIMIT": "lots"},
    ),
    Case(
        "simulate --t-end 10 --no-plot",
        2,
        "of memory, above the limit of 1 MiB",
        env={"PMSMLAB_MEMORY_LIMIT": "1M"},
    ),
    Case("simulate --i-trip 1 --no-plot", 3, "current trip at t ="),
    # output folders
    Case(f"{S} --out afile", 2, "--out afile: is a file; give a folder"),
    Case(f"{S} --out afile/sub", 2, "--out afile/sub: lies under afile, which is a file"),
    Case(f"{S} --out locked", 2, "--out locked: in use by process"),
    Case(f"{S} --out foreign", 2, "--out foreign: holds files not written by a pmsmlab run"),
    Case(f"{S} --out earlier", 2, "--out earlier: holds the results of `pmsmlab bode`"),
    Case(f"{S} --out nested/stiffness", 2, "holds part of the results of `pmsmlab reproduce`"),
    Case(
        "reproduce --quick --out nested2",
        2,
        "nested2/tracking holds the results of `pmsmlab simulate`",
    ),
    # warnings (the run goes ahead, exit 0)
    Case(f"{S} --out stale", 0, "removed the stale lock of process"),
    Case(f"{S} --controller mpc-1d", 0, "mpc-1d compensates one period of computation delay"),
    Case(f"{S} --controller open-loop --replay short.csv", 0, "2 rows for a run of 10 periods"),
    Case(
        f"{S} --controller open-loop --replay long.csv",
        0,
        "12 rows for a run of 10 periods; the last 2 rows",
    ),
    Case(f"{S} --motor partial.toml", 0, "take the paper's values (Table I): L = 0.076, L_m"),
    Case(f"{S} --motor empty.toml", 0, "take the paper's values (Table I): R = 15.5, L = 0.076"),
    Case(f"{S} --controller pi-1 --w-cw 1000", 0, "design.w_cw = 1000 rad/s is not below"),
    Case(f"{S} --controller mpc-1 --delay", 0, "MPC-1: its linear closed loop is unstable"),
    Case(
        "compare --t-end 0.01 --controllers pi-1,mpc-1 --delay",
        0,
        "MPC-1: its linear closed loop is unstable at w_m = 10 rad/s",
    ),
    Case(
        "simulate --t-end 0.05 --no-plot --controller pi-1 --i-q-max 0.01",
        0,
        "the limiter, not the design, controls most of the run",
    ),
    Case(
        f"{SW} --points 1 --fmin 150 --fmax 180 --window-periods 1 --settle-max 0.05",
        0,
        "--fmax 180 is not used with --points 1",
    ),
    # tune
    Case("tune --f-sw nan", 2, "--f-sw: must be finite"),
    Case("tune --f-sw 0", 2, "--f-sw: must be > 0"),
    Case("tune --w-ci 0", 2, "design.w_ci: must be > 0"),
    Case("tune --w-cw 5000", 2, "design.w_cw: must be below the Nyquist rate"),
    Case("tune --motor latin1.toml", 2, "not UTF-8 text"),
    Case("tune --w-z-factor nan", 2, "design.w_z_factor: must be finite"),
    # observers in the loop
    Case(
        "compare --t-end 0.01 --controllers open-loop --observer ortega",
        2,
        "observer: open-loop reads no feedback",
    ),
    Case("compare --t-end 0.01 --controllers pi-1 --observer kalman", 2, "--observer: unknown"),
    Case(
        "compare --t-end 0.01 --controllers mpc-1 --motor motulator-ipmsm-2kw "
        "--observer obs_uh.toml",
        2,
        "injection.u_h: must be below the voltage limit",
    ),
    Case(
        "compare --t-end 0.01 --controllers pi-1 --observer obs_pll.toml",
        2,
        "ortega.w_pll: must be below the Nyquist rate",
    ),
    Case(
        "compare --t-end 0.01 --controllers pi-1 --observer obs_typo.toml",
        2,
        "ortega.w_pl: unknown key",
    ),
    Case(
        "compare --t-end 0.01 --controllers pi-1 --observer obs_kind.toml",
        2,
        "observer.kind: unknown observer 'kalman'",
    ),
    Case(
        "compare --t-end 0.01 --controllers pi-1 --observer injection",
        2,
        "injection.motor: needs a salient motor",
    ),
    Case("observers --observers kalman", 2, "--observers: unknown observer 'kalman'"),
    Case("observers --controllers open-loop", 2, "--controllers: open-loop reads no feedback"),
    # compare
    Case("compare --controllers ''", 2, "valid: open-loop, pi-1"),
    Case("compare --controllers pi-1,pi-1", 2, "pi-1 given more than once"),
    Case("compare --controllers pi-1,nope", 2, "controller: unknown 'nope'"),
    Case(
        "compare --controllers mpc-1,mpc-2 --w-ci 100", 2, "--w-ci: does not apply to mpc-1, mpc-2"
    ),
    Case("compare --controllers pi-1 --t-end 0.01 --i-trip 1", 3, "PI-1: current trip"),
    # sweeps
    Case("stiffness --controllers open-loop", 2, "open-loop cannot be swept"),
    Case("stiffness --controllers ''", 2, "give at least one name (valid: pi-1, pi-2"),
    Case("stiffness --fmin 0", 2, "fmin: must be > 0"),
    Case("stiffness --fmin 5 --fmax 2", 2, "fmax: must be >= fmin = 5 Hz"),
    Case("stiffness --points 0", 2, "points: must be a whole number >= 1"),
    Case("stiffness --points 2.5", 2, "invalid int value: '2.5'"),
    Case("stiffness --fmin 600 --fmax 700", 2, "at or above half the control rate"),
    Case("stiffness --save-traces=-5", 2, "--save-traces: must be > 0, got -5"),
    Case("stiffness --save-traces abc", 2, "--save-traces: expected comma-separated numbers"),
    Case("stiffness --save-traces 600", 2, "600 Hz is at or above half the control rate"),
    Case(
        "stiffness --fmin 1e-6 --fmax 1e-6 --points 1", 2, "sweep.frequency: one point at 1e-06 Hz"
    ),
    Case("stiffness --points 1000000", 2, "sweep.frequencies: a sweep of 3000000 points"),
    Case("stiffness --amplitude 0", 2, "sweep.amplitude: must be > 0"),
    Case("stiffness --speed nan", 2, "sweep.w_m: must be a finite number"),
    Case("stiffness --window-periods 0", 2, "sweep.window_periods: must be a whole number"),
    Case("stiffness --settle-max -1", 2, "sweep.settle_max: must be > 0"),
    Case("stiffness --workers 0", 2, "workers: must be an integer >= 1"),
    Case(
        "stiffness --controllers pi-1 --load 1e6",
        2,
        "operating point: the sampled plant has no equilibrium at w_m = 10 rad/s",
    ),
    Case("bode --controllers mpc-1 --w-cw 5", 2, "--w-cw: does not apply to mpc-1"),
    Case("bode --controllers mpc-1 --delay", 2, "its linear closed loop is unstable"),
    # Dask
    Case("stiffness --dask nonsense", 2, "executor: must be 'process', 'serial', 'local'"),
    Case(
        "stiffness --dask tcp://127.0.0.1:{refused}",
        2,
        "cannot connect to the Dask scheduler at tcp://127.0.0.1:PORT: Connection refused",
    ),
    Case(
        "stiffness --dask tcp://127.0.0.1:{silent} --dask-timeout 1",
        2,
        "the handshake got no answer within 1 s",
    ),
    Case("stiffness --dask-timeout 0", 2, "--dask-timeout: must be > 0, got 0"),
    Case("reproduce --quick --dask tcp://127.0.0.1:{refused} --out r", 2, "Connection refused"),
    # reproduce
    Case("reproduce --quick --workers 0 --out r", 2, "workers: must be an integer >= 1"),
    Case("reproduce --quick --out afile", 2, "--out afile: is a file"),
    # the user's own code raising, in each hook (its line, then its frames)
    Case(f"{S} --controller bad.py:step", 2, "your code raised ZeroDivisionError", frames=True),
    Case(f"{S} --controller bad.py:reset", 2, "your code raised RuntimeError: reset", frames=True),
    Case(f"{S} --controller bad.py:init", 2, "the factory raised KeyError: 'no gain'", frames=True),
    Case(f"{S} --controller bad.py:lin", 2, "raised RuntimeError: no linear model", frames=True),
    Case(
        "compare --t-end 0.01 --controllers pi-1,bad.py:lin",
        2,
        "your code raised RuntimeError: no linear model",
        frames=True,
    ),
    Case(
        "compare --t-end 0.01 --controllers bad.py:reset,pi-1",
        2,
        "your code raised RuntimeError: reset failed",
        frames=True,
    ),
    Case(
        "stiffness --quiet --serial --controllers bad.py:lin",
        2,
        "raised RuntimeError: no linear model",
        frames=True,
    ),
    Case(
        "bode --quiet --serial --controllers late.py:early --points 1",
        2,
        "your code raised KeyError: 'missing'",
        frames=True,
    ),
    Case(
        "stiffness --quiet --controllers late.py:make --points 2 --workers 2 --fmin 2 --fmax 3",
        2,
        "your code raised KeyError: 'missing' (in your code: late.py, line 17, in step)",
    ),
    Case(f"{S} --controller syn.py:make", 2, "cannot import syn.py: SyntaxError", frames=True),
    Case(f"{S} --controller imp.py:make", 2, "cannot import imp.py: ImportError", frames=True),
    Case(f"{S} --controller bad.py:nope", 2, "'nope' is not a callable of"),
    Case(f"{S} --controller nothere.py:make", 2, "nothere.py does not exist"),
    Case(f"{S} --controller notctrl.py:make", 2, "returned int, not a pmsmlab Controller"),
    Case(f"{S} --controller nosuchpkg.mod:make", 2, "cannot import nosuchpkg.mod"),
    Case(f"{S} --controller bad.py:step --w-ci 5", 2, "unexpected keyword argument 'w_ci'"),
    # output folders inside the reproduction (a folder with a `pmsmlab reproduce` manifest)
    Case(f"{S} --out repro/mine", 2, "--out repro/mine: lies inside the reproduction in repro"),
    Case(
        "compare --t-end 0.01 --controllers pi-1 --out repro/a/b",
        2,
        "--out repro/a/b: lies inside the reproduction in repro",
    ),
    Case(f"{SW} --out repro/sweep", 2, "lies inside the reproduction in repro"),
    Case("robustness --draws 2 --out repro/rb", 2, "lies inside the reproduction in repro"),
    Case("study switching-frequency --out repro/st", 2, "lies inside the reproduction in repro"),
    Case(f"{S} --out legacy/mine", 2, "--out legacy/mine: lies inside the reproduction in legacy"),
    Case(f"{S} --out repro", 2, "--out repro: holds the results of `pmsmlab reproduce`"),
    Case(f"{S} --out repro/mine --force", 0, "inside the reproduction in repro, as --force asks"),
    # studies asked for absurd sizes
    Case("study switching-frequency --fsw 1e9", 2, "needs about 760 GiB of memory"),
    Case("study switching-frequency --t-end 1e7", 2, "the switching-frequency study (6 rates"),
    Case("study switching-frequency --fsw 0", 2, "every switching frequency must be > 0"),
    Case("study switching-frequency --tunings nope", 2, "--tunings: must be among held"),
    Case("robustness --draws 0", 2, "--draws: must be a whole number >= 1, got 0"),
    Case("robustness --R 1.3:0.7", 2, "--R: range 1.3:0.7 is inverted"),
    Case("robustness --check-points 0", 2, "points: must be a whole number >= 1, got 0"),
    Case("robustness --delay 0,x", 2, "--delay: expected comma-separated whole numbers"),
    Case("compare --t-end 1e9", 2, "a 1e+09 s run (1000000000000 periods"),
    # good files that warn: each names only what is defaulted, with its value and source
    Case(f"{S} --motor ipm.toml", 0, "take the paper's values (Table I): R = 15.5, J = 0.1566"),
    Case(
        f"{S} --motor side.toml --mechanics shaft.toml",
        0,
        "mechanics fields not in the file take the defaults (0: no load-side inertia",
    ),
    Case(f"{S} --sensors sensors.toml", 0, "take the defaults (0: an ideal sensor): tau_w = 0"),
    Case(f"{S} --inverter inverter.toml", 0, "take the paper's inverter (540 V, 1 kHz"),
    Case(f"{S}", 0, "ran pi-1, the default controller (--controller names another)"),
    # files and options the command line refuses
    Case(
        f"{S} --motor ipm_typo.toml",
        2,
        "valid keys: B_m, I_max, J, L, L_d, L_m, L_q, P, R, T_L_nom, T_rated, k_e, w_rated",
    ),
    Case(f"{S} --mechanics shaft_paper.toml", 2, 'mechanics.base: must be "defaults" (the paper'),
    Case(f"{S} --mechanics shaft_typo.toml", 2, "valid keys: B_L, D_sh, J_L, K_sh, and base"),
    Case(f"{S} --controller pi-1,mpc-1", 2, "--controller: one controller, got 2"),
    Case("nope", 2, "invalid choice: 'nope'"),
    Case(
        f"{S} --controller mpc-1 --controller-file ctrl_horizon.toml",
        2,
        "mpc.N: must be a whole number >= 1, got 2.5 (in ctrl_horizon.toml)",
    ),
    Case(
        "compare --controllers pi-1,pi-2 --controller-file ctrl_horizon.toml",
        2,
        "controller.N: does not apply to pi-1, pi-2",
    ),
    # export, processor-in-the-loop and the cost on a microcontroller
    Case("export --controller nope --out x", 2, "--controller: 'nope' cannot be exported"),
    Case("export --controller bad.py:step --out x", 2, "bad.py:step is a user controller"),
    Case("export --controller open-loop --out x", 2, "'open-loop' cannot be exported"),
    Case("export --controller pi-1 --precision half --out x", 2, "--precision: must be single"),
    Case("export --controller pi-1 --clock-mhz 0 --out x", 2, "--clock-mhz: must be a clock"),
    Case(
        "export --controller pi-1 --target cortex-m4f --out x",
        2,
        "apt-get install gcc-arm-none-eabi",
        env={"PATH": "/nonexistent"},
    ),
    Case(f"{S} --controller pi-1 --pil half", 2, "--pil: must be single or double"),
    Case(f"{S} --controller bad.py:step --pil", 2, "--pil: bad.py:step is a user controller"),
    Case(
        "compare --t-end 0.01 --controllers pi-1,open-loop --cost cortex-m4f",
        2,
        "--cost: 'open-loop' cannot be exported",
    ),
    Case(
        "compare --t-end 0.01 --controllers pi-1 --cost cortex-m4f --clock-mhz -168",
        2,
        "--clock-mhz: must be a clock frequency > 0 MHz",
    ),
    Case("stiffness --k-u 1.2", 2, "inverter.k_u: must be <= 2/sqrt(3) = 1.154701"),
    Case("stiffness --k-u 0", 2, "inverter.k_u: must be > 0, got 0"),
    Case("stiffness --k-u nan", 2, "inverter.k_u: must be finite, got nan"),
    Case("stiffness --fw nope", 2, "argument --fw: invalid choice: 'nope'"),
    Case("stiffness --controllers pi-1 --fw free", 2, "pi.fw: must be one of voltage"),
    Case(
        "stiffness --controllers mpc-1 --fw free",
        2,
        "mpc.fw: 'free' needs the constrained MPC's voltage constraint",
    ),
    Case(
        "stiffness --controllers pi-1 --fw voltage --v-max 200",
        2,
        "pi.fw: 'voltage' needs the inverter's round voltage limit",
    ),
    # envelope: the speeds, the study's settings, the inverter's k_u
    Case(f"{EN} --speeds=", 2, "--speeds: give at least one speed (rad/s)"),
    Case(f"{EN} --speeds=0,-5", 2, "--speeds: must be >= 0 rad/s, got -5"),
    Case(f"{EN} --speeds=0,nan", 2, "--speeds: must be finite, got nan"),
    Case(f"{EN} --speeds=0,abc", 2, "--speeds: expected comma-separated numbers, got '0,abc'"),
    Case(f"{EN} --speeds=0,1e5", 2, "--speeds: 100000 rad/s is beyond 10 times the maximum speed"),
    Case(
        "envelope --quiet --serial --motor paderborn-ipmsm --speeds=0,1e6",
        2,
        "--speeds: 1e+06 rad/s is beyond 10 times the default top speed (MTPV)",
    ),
    Case(f"{EN} --k-u=1.3", 2, "inverter.k_u: must be <= 2/sqrt(3)"),
    Case(f"{EN} --k-u=0", 2, "inverter.k_u: must be > 0, got 0"),
    Case(f"{EN} --per-unit=0", 2, "--per-unit: give positive finite per-unit speeds"),
    Case(f"{EN} --t-end=0", 2, "--t-end: must be a positive number of seconds, got 0"),
    Case(f"{EN} --check-points=-1", 2, "--check-points: must be >= 0, got -1"),
    Case(f"{EN} --t-end=0.5", 2, "--t-end: must leave the averaging window after the"),
    Case("envelope --quiet --serial --controllers pi-1,nope", 2, "controller: unknown 'nope'"),
]

#: The user's controllers of the cases above: each hook of the interface raising.
BAD_PY = """\
from pmsmlab.control.base import Controller


class Bad(Controller):
    name = "bad"

    def __init__(self, where):
        self.where = where
        if where == "init":
            raise KeyError("no gain")

    def reset(self):
        self.flags = 0
        if self.where == "reset":
            raise RuntimeError("reset failed")

    def step(self, k, i_d, i_q, w_m, w_ref):
        if self.where == "step" and k > 3:
            return self._law(w_m)
        return 0.0, 10.0

    def _law(self, w_m):
        return 0.0, 1.0 / 0.0


class BadLinear(Bad):
    def linearize(self, i_d, i_q, w_m):
        raise RuntimeError("no linear model")


def step(motor, inverter):
    return Bad("step")


def reset(motor, inverter):
    return Bad("reset")


def init(motor, inverter):
    return Bad("init")


def lin(motor, inverter):
    return BadLinear("lin")
"""

#: A swept controller whose step raises late (in a sweep point) or early (while settling).
LATE_PY = """\
import numpy as np

from pmsmlab.control.base import Controller, LinearController


class P(Controller):
    name = "P-v"

    def __init__(self, T_s, k_e, late):
        self.T_s, self.k_e, self.late = T_s, k_e, late

    def reset(self):
        self.flags = 0

    def step(self, k, i_d, i_q, w_m, w_ref):
        if k > self.late:
            return 0.0, {}["missing"]
        return 0.0, 40.0 * (w_ref[k] - w_m) + self.k_e * w_m

    def linearize(self, i_d, i_q, w_m):
        D = np.array([[0.0, 0.0, 0.0, 0.0], [40.0, 0.0, 0.0, self.k_e - 40.0]])
        z = np.zeros
        return LinearController(A=z((0, 0)), B=z((0, 4)), C=z((2, 0)), D=D, T_s=self.T_s)


def make(motor, inverter):
    return P(inverter.T_s, motor.k_e, 1300)


def early(motor, inverter):
    return P(inverter.T_s, motor.k_e, 5)
"""


def make_files(d: Path) -> None:
    """The input files and folders the cases refer to, in folder ``d``."""
    (d / "latin1.toml").write_bytes(b"# r\xe9sistance\n[motor]\nR = 15.5\n")
    (d / "broken.toml").write_text("[motor\nR = 1\n")
    (d / "typo.toml").write_text("[motor]\nR = 1.0\nLm = 0.01\n")
    (d / "negative.toml").write_text('base = "paper"\n[motor]\nR = -1\n')
    (d / "text.toml").write_text('base = "paper"\n[motor]\nR = "x"\n')
    (d / "wrongbase.toml").write_text('base = "other"\n[motor]\nR = 15.5\n')
    (d / "typo_inv.toml").write_text("[inverter]\nVdc = 540\n")
    (d / "partial.toml").write_text("[motor]\nR = 15.5\n")
    (d / "empty.toml").write_text("")
    (d / "ctrl_typo.toml").write_text("[controller]\nw_cii = 3.0\n")
    (d / "ctrl_text.toml").write_text('[controller]\nw_ci = "fast"\n')
    (d / "ctrl_horizon.toml").write_text("[controller]\nN = 2.5\n")
    (d / "ctrl_flat.toml").write_text("w_ci = 300.0\n")
    (d / "ctrl_pi.toml").write_text("[controller]\nw_ci = 300.0\n")
    (d / "obs_uh.toml").write_text('[observer]\nkind = "injection"\nu_h = 400.0\n')
    (d / "obs_pll.toml").write_text('[observer]\nkind = "ortega"\nw_pll = 3141.6\n')
    (d / "obs_typo.toml").write_text('[observer]\nkind = "ortega"\nw_pl = 300.0\n')
    (d / "obs_kind.toml").write_text('[observer]\nkind = "kalman"\n')
    (d / "folder").mkdir()
    (d / "binary.csv").write_bytes(bytes(range(256)) * 4)
    (d / "noheader.csv").write_text("1,2\n3,4\n")
    (d / "badnumber.csv").write_text("v_d_V,v_q_V\n1,x\n")
    (d / "headeronly.csv").write_text("v_d_V,v_q_V\n")
    (d / "short.csv").write_text("v_d_V,v_q_V\n0,50\n0,60\n")
    (d / "long.csv").write_text("v_d_V,v_q_V\n" + "0,50\n" * 12)
    (d / "afile").write_text("not a folder\n")
    (d / "foreign").mkdir()
    (d / "foreign" / "thesis.tex").write_text("mine\n")
    _manifest(d / "earlier", "bode", [])
    _manifest(d / "nested", "reproduce", ["stiffness/stiffness.csv"])
    (d / "nested" / "stiffness").mkdir()
    (d / "nested" / "stiffness" / "stiffness.csv").write_text("frequency_hz\n")
    (d / "nested2" / "tracking").mkdir(parents=True)
    _manifest(d / "nested2" / "tracking", "simulate", [])
    _lock(d / "locked", os.getpid())
    (d / "bad.py").write_text(BAD_PY)
    (d / "late.py").write_text(LATE_PY)
    (d / "syn.py").write_text("x = 1 +\n")
    (d / "imp.py").write_text('raise ImportError("no such thing")\n')
    (d / "notctrl.py").write_text("def make(motor, inverter):\n    return 42\n")
    _manifest(d / "repro", "reproduce", ["claims.csv"])
    (d / "repro" / "claims.csv").write_text("id\n")
    (d / "legacy").mkdir()
    (d / "legacy" / "run.json").write_text(
        json.dumps({"command": ["pmsmlab", "reproduce"], "files": ["claims.csv"]})
    )
    (d / "ipm.toml").write_text("[motor]\nL_d = 0.030\nL_q = 0.050\n")
    (d / "ipm_typo.toml").write_text('base = "paper"\n[motor]\nL_d = 0.030\nLq = 0.050\n')
    (d / "side.toml").write_text('base = "paper"\n[motor]\nJ = 0.1066\n')
    (d / "shaft.toml").write_text("[mechanics]\nJ_L = 0.05\nK_sh = 500.0\nD_sh = 0.5\n")
    (d / "shaft_paper.toml").write_text('base = "paper"\n[mechanics]\nJ_L = 0.05\n')
    (d / "shaft_typo.toml").write_text("[mechanics]\nJ_L = 0.05\nKsh = 500.0\n")
    (d / "sensors.toml").write_text("[sensors]\nN_lines = 2048\nadc_bits = 12\nsigma_i = 0.01\n")
    (d / "inverter.toml").write_text("[inverter]\nV_dc = 600.0\n")
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    _lock(d / "stale", dead.pid)


def _manifest(folder: Path, command: str, files: list[str]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / ".pmsmlab-run.json").write_text(
        json.dumps(
            {
                "command": command,
                "settings": {},
                "status": "ok",
                "finished": "2026-01-01T00:00:00+00:00",
                "files": files,
            }
        )
    )


def _lock(folder: Path, pid: int) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / ".pmsmlab.lock").write_text(
        json.dumps(
            {
                "pid": pid,
                "host": socket.gethostname(),
                "command": "bode",
                "since": "2026-01-01T00:00:00+00:00",
            }
        )
    )


@contextlib.contextmanager
def ports():
    """``{"refused": p1, "silent": p2}``: a closed port and a listener that never answers."""
    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))
    refused = closed.getsockname()[1]
    closed.close()
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            with contextlib.suppress(OSError):
                held.append(srv.accept()[0])

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield {"refused": refused, "silent": srv.getsockname()[1]}
    finally:
        stop.set()
        thread.join(2)
        for c in held:
            c.close()
        srv.close()


def argv_of(case: Case, port_map: dict) -> list[str]:
    """The case's arguments with the ports filled in."""
    return shlex.split(case.args.format(**port_map))


def normalize(text: str) -> str:
    """Stable form of a message: ports, process ids and machine sizes replaced."""
    text = re.sub(r"127\.0\.0\.1:\d+", "127.0.0.1:PORT", text)
    text = re.sub(r"process \d+", "process PID", text)
    text = re.sub(r"limit of [\d.]+ GiB", "limit of N GiB", text)
    text = re.sub(r"has [\d.]+ GiB free", "has N GiB free", text)
    return text


def the_line(case: Case, err: str) -> str:
    """The line of ``err`` that holds the case's phrase (normalized), or ``""``."""
    for line in err.splitlines():
        if case.needle in normalize(line):
            return normalize(line)
    return ""


def run_case(case: Case, folder: Path, port_map: dict) -> tuple[int, str]:
    """Run ``pmsmlab`` in-process in ``folder``; returns (exit status, stderr)."""
    from pmsmlab.cli.main import main

    old_env = {k: os.environ.get(k) for k in case.env}
    os.environ.update(case.env)
    cwd = os.getcwd()
    err = io.StringIO()
    try:
        os.chdir(folder)
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv_of(case, port_map))
            except SystemExit as exc:
                code = int(exc.code or 0)
    finally:
        os.chdir(cwd)
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return code, err.getvalue().replace(f"{folder}{os.sep}", "")


def main() -> None:
    import tempfile

    out = [
        "# Errors and warnings: what a user sees",
        "",
        "Every row is a case `tests/cli/test_errors.py` runs (regenerated with "
        "`.venv/bin/python tests/error_cases.py > docs/errors.md`): the command (in a "
        "folder holding the files of `make_files` in `tests/error_cases.py`), the exit "
        "status and the one line on stderr (for an exception raised in the user's code, "
        "the frames of that code follow it, indented). Exit status: 0 success (warnings, if any, "
        "one line each), 2 a user error or an unusable output folder, 3 a simulation "
        "that diverged or tripped or sweep points that failed (what was computed is "
        "written), 130 interrupted (Ctrl-C), 1 an internal error (a bug). PORT, PID and "
        "sizes of this machine are replaced.",
        "",
        "| # | command | exit | line on stderr |",
        "|---|---|---|---|",
    ]
    with ports() as port_map:
        for i, case in enumerate(CASES, 1):
            with tempfile.TemporaryDirectory() as tmp:
                make_files(Path(tmp))
                code, err = run_case(case, Path(tmp), port_map)
            line = the_line(case, err).replace("|", "\\|")
            env = " ".join(f"{k}={v}" for k, v in case.env.items())
            cmd = (
                (env + " " if env else "")
                + "pmsmlab "
                + case.args.replace("{refused}", "PORT").replace("{silent}", "PORT")
            )
            out.append(f"| {i} | `{cmd}` | {code} | {line} |")
    print("\n".join(out))


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    main()
