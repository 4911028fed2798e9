"""A user controller with a compiled step (docs/extending.md, "A compiled step"): the
documented file runs in the compiled loop, with the same bits as the interpreted loop, and
on the command line; a plain Python controller keeps the interpreted loop."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pmsmlab.cli.main import main
from pmsmlab.control.base import LIMIT_VOLTAGE
from pmsmlab.control.registry import make_controller
from pmsmlab.engine import loop as engine_loop
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import MotorParams

DOCS = Path(__file__).parents[2] / "docs"


@pytest.fixture
def fast_ctrl(tmp_path: Path) -> Path:
    text = (DOCS / "extending.md").read_text(encoding="utf-8")
    (source,) = re.findall(r"```python my_fast_ctrl.py\n(.*?)```", text, flags=re.S)
    path = tmp_path / "my_fast_ctrl.py"
    path.write_text(source)
    return path


def test_the_documented_compiled_step_runs_in_the_compiled_loop(fast_ctrl, monkeypatch):
    built = []
    real = engine_loop.compiled_loop
    monkeypatch.setattr(
        "pmsmlab.engine.simulate.compiled_loop",
        lambda step, *a, **kw: built.append(step) or real(step, *a, **kw),
    )
    ref = f"{fast_ctrl}:make"
    runs = {}
    for engine in ("python", "compiled"):
        ctrl = make_controller(ref, v_max=150.0)
        runs[engine] = simulate(ctrl, tracking(t_end=0.5), engine=engine)
    assert [s.py_func.__name__ for s in built] == ["p_v_step"]
    rp, rc = runs["python"], runs["compiled"]
    for sig in ("w_m", "i_d", "i_q", "v_d", "v_q", "flags", "i_abc"):
        assert np.array_equal(getattr(rp, sig), getattr(rc, sig)), sig
    # the law itself: v_q = K (w_ref − w_m) + k_e w_m clipped at 150 V, against the log
    k_e = MotorParams().k_e
    v_q = np.clip(40.0 * (rc.w_ref - rc.w_m) + k_e * rc.w_m, -150.0, 150.0)
    np.testing.assert_allclose(rc.v_q, v_q, rtol=0, atol=1e-12)
    assert np.array_equal((rc.flags & LIMIT_VOLTAGE) != 0, np.abs(v_q) >= 150.0)
    assert 9.0 < rc.w_m[-1] < 10.5
    assert ctrl.get_state()[0] == rc.v_q[-1]  # the state record: the last command


def test_the_documented_command_line_runs(fast_ctrl, monkeypatch):
    text = (DOCS / "extending.md").read_text(encoding="utf-8")
    (line,) = re.findall(r"```sh\n(pmsmlab simulate --controller my_fast_ctrl.*?)\n```", text)
    monkeypatch.chdir(fast_ctrl.parent)
    assert main(line.split()[1:] + ["--no-plot"]) == 0
    assert (fast_ctrl.parent / "out/mine-fast/simulation.csv").exists()
