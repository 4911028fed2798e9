"""Claims of the envelope study (:mod:`pmsmlab.analysis.envelope_study`), each decided from
its tables by an explicit criterion (the named constants below): each controller delivers
at least :data:`FRACTION_MIN` of the envelope at every measured speed up to :data:`PU_MAX`
base speeds where the envelope holds a torque; each keeps its peak current within
:data:`CURRENT_MARGIN` ``I_max``; each holds every dynamics point without a limiter in
steady state; the checked points' linear gains agree with the simulated sweeps within
:data:`CHECK_DB`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pmsmlab.analysis.envelope_study import EnvelopeResult
from pmsmlab.report.study import (
    Claim,
    ClaimResult,
    NotComparableError,
    check,
    decide,
    evaluate,
    fails,
    not_measured,
)

#: A controller "delivers the envelope" at a speed with at least this fraction of it.
FRACTION_MIN = 0.97
#: ... at every measured speed up to this many per unit of the base speed.
PU_MAX = 2.5
#: The envelope torque below which a fraction is not judged (of ``T_MTPA(I_max)``): near
#: the maximum speed the envelope tends to zero and any fraction is noise.
TORQUE_FLOOR = 0.02
#: The peak current a controller may reach, in ``I_max``.
CURRENT_MARGIN = 1.02
#: The largest departure of a checked point's simulated gain from the linear one (dB).
CHECK_DB = 0.3


class Tables:
    """What the claims read: the result's rows and scalars."""

    def __init__(self, result: EnvelopeResult) -> None:
        self.measured = result.measured
        self.dynamics = result.dynamics
        self.meta = result.meta


def controllers_of(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The controllers of ``rows`` in order of first appearance.

    Parameters
    ----------
    rows : sequence of mapping
        Rows with a ``controller`` key.
    """
    return list(dict.fromkeys(r["controller"] for r in rows))


@check
def check_fraction(t: Tables, name: str):
    """Holds if ``name``'s fraction is >= :data:`FRACTION_MIN` at every measured speed up
    to :data:`PU_MAX` p.u. whose envelope torque is above :data:`TORQUE_FLOOR`.

    Parameters
    ----------
    t : Tables
        The study's tables (``measured``; ``meta`` for the base speed and
        ``T_MTPA(I_max)``).
    name : str
        The controller's display name (a ``controller`` of the rows).
    """
    base, floor = t.meta["base_speed_rad_s"], TORQUE_FLOOR * t.meta["torque_mtpa_nm"]
    rows = [
        r
        for r in t.measured
        if r["controller"] == name
        and r["speed_rad_s"] <= PU_MAX * base * (1 + 1e-9)
        and math.isfinite(r["torque_max_nm"])
        and r["torque_max_nm"] > floor
    ]
    if not rows:
        raise not_measured(f"{name} at a speed up to {PU_MAX:g} p.u. inside the envelope")
    bad = [r for r in rows if not (r["fraction"] >= FRACTION_MIN)]
    measured, worst, top = _extremes(rows, "fraction", "fraction {:.3f}")
    if bad:
        return fails(
            measured,
            f"below {FRACTION_MIN:g} at {len(bad)} of {len(rows)} speeds",
            [_measured_evidence(r) for r in bad],
            "envelope_measured",
            lowest=worst,
            highest=top,
        )
    return decide(
        True,
        measured,
        f"at least {FRACTION_MIN:g} at all {len(rows)} speeds",
        "",
        lowest=worst,
    )


def _extremes(rows: Sequence[Mapping[str, Any]], key: str, fmt: str) -> tuple[str, float, float]:
    """The lowest and highest finite ``key`` of ``rows`` in words (with the speeds, and how
    many runs tripped or diverged), and both values (NaN if none is finite)."""
    ok = [r for r in rows if math.isfinite(r[key])]
    failed = len(rows) - len(ok)
    note = f"; {failed} of {len(rows)} runs tripped or diverged" if failed else ""
    if not ok:
        return f"no finite value{note}", math.nan, math.nan
    lo, hi = min(ok, key=lambda r: r[key]), max(ok, key=lambda r: r[key])
    text = (
        f"{fmt.format(lo[key])} at {lo['speed_rad_s']:.4g} rad/s (lowest), "
        f"{fmt.format(hi[key])} at {hi['speed_rad_s']:.4g} rad/s (highest){note}"
    )
    return text, float(lo[key]), float(hi[key])


def _measured_evidence(r: Mapping[str, Any]) -> dict:
    keys = ("controller", "speed_rad_s", "torque_nm", "torque_max_nm", "fraction")
    return {k: r[k] for k in (*keys, "peak_current_A", "status")}


@check
def check_current(t: Tables, name: str):
    """Holds if ``name``'s peak ``|i_dq|`` on the dynamometer is within
    :data:`CURRENT_MARGIN` ``I_max`` at every speed.

    Parameters
    ----------
    t : Tables
        The study's tables (``measured``; ``meta`` for ``I_max``).
    name : str
        The controller's display name (a ``controller`` of the rows).
    """
    rows = [r for r in t.measured if r["controller"] == name]
    if not rows:
        raise not_measured(name)
    limit = CURRENT_MARGIN * t.meta["I_max_A"]
    measured, _, peak = _extremes(rows, "peak_current_A", "peak {:.4g} A")
    bad = [r for r in rows if not (r["peak_current_A"] <= limit)]
    if bad:
        return fails(
            measured,
            f"above {CURRENT_MARGIN:g} I_max = {limit:.4g} A at {len(bad)} of {len(rows)} speeds",
            [_measured_evidence(r) for r in bad],
            "envelope_measured",
            peak_A=peak,
        )
    return decide(True, measured, f"within {limit:.4g} A at every speed", "", peak_A=peak)


@check
def check_holds(t: Tables, name: str):
    """Holds if ``name`` holds every dynamics point (status ``ok``).

    Parameters
    ----------
    t : Tables
        The study's tables (``dynamics``).
    name : str
        The controller's display name (a ``controller`` of the rows).
    """
    rows = [r for r in t.dynamics if r["controller"] == name]
    if not rows:
        raise not_measured(name)
    bad = [r for r in rows if r["status"] != "ok"]
    held = [f"{r['per_unit']:g}" for r in rows if r["status"] == "ok"]
    measured = f"holds {len(held)} of {len(rows)} points ({', '.join(held) or 'none'} p.u.)"
    if bad:
        ev = [
            {k: r[k] for k in ("controller", "per_unit", "speed_rad_s", "load_nm", "status")}
            for r in bad
        ]
        return fails(measured, bad[0]["status"], ev, "envelope_dynamics", held=len(held))
    return decide(True, measured, "no limiter in steady state at any point", "", held=len(held))


@check
def check_linear(t: Tables):
    """Holds if, at every checked dynamics point, the simulated gains at the frequencies
    where no limiter acts (the small-signal domain of the linearization) are within
    :data:`CHECK_DB` of the linear ones; the frequencies where a limiter acts are counted in
    the measured text, not judged.

    Parameters
    ----------
    t : Tables
        The study's tables (``dynamics``; ``meta`` for the ``check_points`` setting).
    """
    rows = [r for r in t.dynamics if r["checked"]]
    if not rows:
        if t.meta.get("settings", {}).get("check_points", 1) == 0:
            raise not_measured("a dynamics point checked by sweeps (--check-points 0)")
        raise not_measured("a dynamics point held by a controller (none to check)")
    judged = [r for r in rows if math.isfinite(r["check_linear_max_dev_db"])]
    limited = [r for r in rows if r["check_limiters"]]
    note = (
        f"; a limiter acts in the sweeps of {len(limited)} of them (largest departure there "
        f"{max(r['check_max_dev_db'] for r in limited):.3g} dB)"
        if limited
        else ""
    )
    if not judged:
        raise NotComparableError(
            f"{len(rows)} points checked, a limiter acts at every frequency{note}"
        )
    worst = max(judged, key=lambda r: r["check_linear_max_dev_db"])
    dev = worst["check_linear_max_dev_db"]
    measured = (
        f"{len(rows)} points checked; largest departure where no limiter acts {dev:.3g} dB "
        f"({worst['controller']} at {worst['per_unit']:g} p.u.){note}"
    )
    ok = all(r["check_linear_max_dev_db"] <= CHECK_DB for r in judged)
    return decide(
        ok,
        measured,
        f"within {CHECK_DB:g} dB wherever no limiter acts",
        f"above {CHECK_DB:g} dB where no limiter acts",
        max_dev_db=dev,
    )


def envelope_claims(t: Tables) -> list[ClaimResult]:
    """The study's claims (module docstring), evaluated on its tables.

    Parameters
    ----------
    t : Tables
        The tables.
    """
    claims = []
    for k, name in enumerate(controllers_of(t.measured), start=1):
        claims += [
            Claim(
                f"F{k}",
                f"{name} delivers the envelope on the dynamometer up to {PU_MAX:g} p.u.",
                f"steady shaft torque / T_max >= {FRACTION_MIN:g} at every measured speed up "
                f"to {PU_MAX:g} base speeds where T_max > {TORQUE_FLOOR:g} T_MTPA(I_max)",
                functools.partial(check_fraction, name=name),
                slug=f"fraction-{name.lower()}",
                artifacts=(Path("envelope_measured.csv"),),
            ),
            Claim(
                f"I{k}",
                f"{name} keeps its current within the motor's limit on the dynamometer",
                f"peak |i_dq| <= {CURRENT_MARGIN:g} I_max at every speed",
                functools.partial(check_current, name=name),
                slug=f"current-{name.lower()}",
                artifacts=(Path("envelope_measured.csv"),),
            ),
        ]
    for k, name in enumerate(controllers_of(t.dynamics), start=1):
        claims.append(
            Claim(
                f"D{k}",
                f"{name} holds every dynamics point at half the envelope torque",
                "steady run at each point: no limiter acting, speed steady, the linearization's "
                "i_d that of the run",
                functools.partial(check_holds, name=name),
                slug=f"holds-{name.lower()}",
                artifacts=(Path("envelope_dynamics.csv"),),
            )
        )
    claims.append(
        Claim(
            "L1",
            "The linear prediction of the dynamics agrees with simulated sweeps",
            f"|measured − linear gain| <= {CHECK_DB:g} dB at every frequency of every "
            "checked point where no limiter acts",
            check_linear,
            slug="linear-check",
            artifacts=(Path("envelope_dynamics.csv"),),
        )
    )
    return evaluate(t, claims)
