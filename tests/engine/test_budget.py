"""The memory a run and a sweep are estimated to need: the phase-current rows a period logs
follow the one rule the kernel writes by (7 switched, 13 with dead time or threshold drops,
1 average), whatever asks."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.control.registry import make_controller
from pmsmlab.engine import simulate as engine_simulate
from pmsmlab.engine.budget import run_bytes
from pmsmlab.engine.scenario import tracking
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams


@pytest.mark.parametrize(
    ("inverter", "rows"),
    [
        (InverterParams(), 7),
        (InverterParams(r_on=0.1), 7),  # the on-resistance is in R: no extra interval
        (InverterParams(dead_time=2e-6), 13),
        (InverterParams(V_0=1.0), 13),
        (InverterParams(dead_time=2e-6, V_0=1.0, r_on=0.1), 13),
    ],
)
def test_a_run_allocates_the_rows_its_periods_write(inverter, rows, monkeypatch):
    """The phase-current log has the rows the kernel writes, and the run writes all of
    them except the unused intervals of a bridge with dead time or drops."""
    sizes = []
    real = engine_simulate.run_logs

    def spy(n, n_int):
        sizes.append(n_int)
        return real(n, n_int)

    monkeypatch.setattr(engine_simulate, "run_logs", spy)
    res = engine_simulate.simulate(
        make_controller("pi-1", inverter=inverter), tracking(t_end=0.05), inverter=inverter
    )
    assert sizes == [rows]
    n = res.t.size
    assert res.i_abc.shape[0] == (7 * n if rows == 7 else res.t_fine.size)
    assert np.all(np.isfinite(res.i_abc)) and np.all(np.diff(res.t_fine) >= 0.0)


def test_the_sweep_budget_counts_the_rows_of_dead_time(monkeypatch):
    """A sweep whose points fit with the ideal bridge's 7 rows a period but not with the
    13 of a bridge with dead time is refused before any work."""
    settings = SweepSettings(kind="stiffness", frequencies=(2.0,), window_periods=2, settle_max=0.5)
    n = int(np.ceil((settings.settle_max + 1.0) / 1e-3))  # settling + the 2 Hz window
    ideal, dead = run_bytes(n, 7), run_bytes(n, 13)
    assert dead > 1.4 * ideal  # the two budgets are well apart
    monkeypatch.setenv("PMSMLAB_MEMORY_LIMIT", str(int((ideal + dead) / 2)))
    with pytest.raises(ParameterError, match="sweep.frequency"):
        run_sweep(settings, ["pi-1"], inverter=InverterParams(dead_time=2e-6), workers=1)


def test_memory_refused_before_any_work(monkeypatch):
    from pmsmlab.api import make_controller, simulate, tracking

    monkeypatch.setenv("PMSMLAB_MEMORY_LIMIT", "1M")
    t0 = time.perf_counter()
    with pytest.raises(
        ParameterError,
        match=r"needs about 7.78 MiB of memory, above the "
        r"limit of 1 MiB",
    ):
        simulate(make_controller("pi-1"), tracking(t_end=10.0))
    assert time.perf_counter() - t0 < 1.0


def test_run_bytes_bounds_the_real_allocation():
    import tracemalloc

    from pmsmlab.api import make_controller, simulate, tracking
    from pmsmlab.engine.budget import run_bytes

    simulate(make_controller("pi-1"), tracking(t_end=0.01))  # warm up (compilation)
    tracemalloc.start()
    res = simulate(make_controller("pi-1"), tracking(t_end=2.0))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    est = run_bytes(2000, 7, 0)
    assert res.t.size == 2000
    assert 0.6 * est < peak < 1.5 * est, (peak, est)
