"""Limiter use (pmsmlab.analysis.limiters): the counts of a run's flags, and the summary
`pmsmlab simulate` prints on stderr."""

from __future__ import annotations

import numpy as np

from pmsmlab.cli.main import main


def test_limiter_summary_counts_exactly():
    from pmsmlab.analysis.limiters import limiter_summary, limiter_usage
    from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE

    flags = np.zeros(200, dtype=np.int64)
    flags[:150] |= LIMIT_CURRENT
    flags[:3] |= LIMIT_VOLTAGE
    assert limiter_usage(flags) == {"voltage": 0.015, "current": 0.75}
    line, mostly = limiter_summary("PI-1", flags)
    assert mostly and line.startswith("PI-1: limiters active: voltage 1.5 %, current 75 %")
    assert limiter_summary("X", np.zeros(5, dtype=np.int64)) == (
        "X: no limiter active in 5 periods",
        False,
    )


def test_simulate_prints_the_limiter_summary_on_stderr(tmp_path, capsys):
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pi-1",
                "--t-end",
                "0.5",
                "--no-plot",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    cap = capsys.readouterr()
    assert "pmsmlab: PI-1: limiters active: voltage 0.4 % of 500 periods" in cap.err
    assert "limiters" not in cap.out
