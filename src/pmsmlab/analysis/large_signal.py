"""Large-signal figures of merit: how much of the inverter and of the current limit a run
uses (the ``large-step`` scenario).

Pure functions on a :class:`~pmsmlab.engine.result.SimulationResult` (one sample per
control period). The voltage-vector use of a period is the fraction of the SVM hexagon its
command takes, ``max_m n_mᵀ T(θ) u / (V_dc/√3)`` at the modulator's angle
``θ_e(t_k) + (n_delay + 0.5) ω_r T_s`` (:func:`pmsmlab.control.constraints.hexagon_use`):
1 on the hexagon's edge, above 1 where the modulator had to scale the command back.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from pmsmlab.control.base import LIMIT_OVERMODULATION
from pmsmlab.control.constraints import hexagon_use
from pmsmlab.engine.result import SimulationResult

#: Use at or above which a period counts as "on the hexagon's edge".
EDGE = 0.99


@dataclass(frozen=True)
class LimitMetrics:
    """Limits used by one run.

    Attributes
    ----------
    controller : str
        Display name.
    t_90_s : float
        First instant the speed reaches 90 % of the step from its first sample (s),
        interpolated; NaN if never.
    peak_i_A : float
        ``max |i_dq|`` over the run (A).
    hexagon_use_max : float
        Largest voltage-vector use (fraction of the hexagon).
    hexagon_edge_pct : float
        Share of periods with a use >= :data:`EDGE` (%).
    overmodulation_samples : int
        Periods in which the modulator limited the command.
    qp_not_converged : int
        Samples in which a QP controller's solver gave no optimum (0 for other controllers).
    qp_max_iterations : int
        Most solver iterations in one sample (0 for controllers without a QP).
    """

    controller: str
    t_90_s: float
    peak_i_A: float
    hexagon_use_max: float
    hexagon_edge_pct: float
    overmodulation_samples: int
    qp_not_converged: int
    qp_max_iterations: int

    def as_dict(self) -> dict[str, object]:
        """The fields as a flat dict (keys with units)."""
        return asdict(self)


def voltage_use(result: SimulationResult) -> np.ndarray:
    """Voltage-vector use per period (module docstring).

    Parameters
    ----------
    result : SimulationResult
        A run; its settings give ``V_dc``, the delay, ``n_p`` and ``T_s``.

    Returns
    -------
    numpy.ndarray
        The fraction of the hexagon per sample.
    """
    inv = result.settings["inverter"]
    n_delay = int(inv.get("n_delay", int(bool(inv.get("delay", False)))))
    n_p = result.settings["motor"]["P"] / 2
    T_s = 1.0 / inv["f_sw"]
    theta = np.asarray(result.theta_e) + (n_delay + 0.5) * n_p * np.asarray(result.w_m) * T_s
    return hexagon_use(result.v_d, result.v_q, theta, inv["V_dc"])


def _t_90(t: np.ndarray, w: np.ndarray, w_ref: np.ndarray) -> float:
    if not t.size or w_ref[0] == w[0]:
        return math.nan
    level = w[0] + 0.9 * (w_ref[0] - w[0])
    z = (w - level) * math.copysign(1.0, w_ref[0] - w[0])
    hit = np.nonzero(z >= 0)[0]
    if not hit.size:
        return math.nan
    j = int(hit[0])
    if j == 0:
        return float(t[0])
    return float(t[j - 1] + (t[j] - t[j - 1]) * (-z[j - 1]) / (z[j] - z[j - 1]))


def limit_metrics(result: SimulationResult) -> LimitMetrics:
    """The :class:`LimitMetrics` of a run.

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    LimitMetrics
        See the attributes.
    """
    use = voltage_use(result)
    qp = result.settings.get("controller", {}).get("qp_stats", {})
    t = np.asarray(result.t, dtype=float)
    return LimitMetrics(
        controller=str(result.settings.get("controller", {}).get("name", "run")),
        t_90_s=_t_90(t, np.asarray(result.w_m), np.asarray(result.w_ref)),
        peak_i_A=float(np.max(np.hypot(result.i_d, result.i_q))) if t.size else math.nan,
        hexagon_use_max=float(np.max(use)) if use.size else math.nan,
        hexagon_edge_pct=float(100.0 * np.mean(use >= EDGE)) if use.size else math.nan,
        overmodulation_samples=int(
            np.count_nonzero(np.asarray(result.flags) & LIMIT_OVERMODULATION)
        ),
        qp_not_converged=int(qp.get("not_converged", 0)),
        qp_max_iterations=int(qp.get("max_iterations", 0)),
    )


def format_limits(rows: list[LimitMetrics]) -> str:
    """A plain-text table of :class:`LimitMetrics`, one line per controller.

    Parameters
    ----------
    rows : list of LimitMetrics
        The runs.

    Returns
    -------
    str
        The table.
    """
    head = [
        "controller",
        "t_90 ms",
        "peak |i| A",
        "hexagon use max",
        "on edge %",
        "overmod periods",
        "QP failed",
        "QP iter max",
    ]
    body = [
        [
            m.controller,
            f"{1e3 * m.t_90_s:.1f}",
            f"{m.peak_i_A:.2f}",
            f"{m.hexagon_use_max:.3f}",
            f"{m.hexagon_edge_pct:.1f}",
            str(m.overmodulation_samples),
            str(m.qp_not_converged),
            str(m.qp_max_iterations),
        ]
        for m in rows
    ]
    widths = [max(len(r[j]) for r in [head, *body]) for j in range(len(head))]
    lines = [
        "  ".join(
            c.ljust(w) if j == 0 else c.rjust(w)
            for j, (c, w) in enumerate(zip(r, widths, strict=True))
        )
        for r in [head, *body]
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
