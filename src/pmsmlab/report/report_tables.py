"""The tables of the reproduction report: settings, Table II, tracking metrics, evidence rows
and the claims, as :class:`~pmsmlab.report.document.Table` data."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from pmsmlab.report import claims as cl
from pmsmlab.report.document import Inline, Link, Styled, Table

#: The HTML class of each verdict.
VERDICT_STYLE = {cl.HOLDS: "v-holds", cl.FAILS: "v-fails", cl.NOT_COMPARABLE: "v-nc"}


def _num(x: Any, spec: str = ".5g") -> str:
    if isinstance(x, int | float) and not isinstance(x, bool):
        return "nan" if not math.isfinite(x) else format(x, spec)
    return "" if x is None else str(x)


def _pct(x: Any) -> str:
    return "" if not isinstance(x, int | float) or not math.isfinite(x) else f"{100 * x:+.3f} %"


def _ms(x: Any) -> str:
    return f"{1e3 * x:.0f}" if isinstance(x, float) and math.isfinite(x) else "not recovered"


def _cells(*texts: str) -> tuple[Inline, ...]:
    return tuple((t,) for t in texts)


def settings_table(meta: Mapping[str, Any]) -> Table:
    """The "what was run" table.

    Parameters
    ----------
    meta : mapping
        The content of ``run.json``.

    Returns
    -------
    Table
    """
    m, inv = meta.get("motor", {}), meta.get("inverter", {})
    rows = [
        (
            "pmsmlab",
            f"{meta.get('pmsmlab_version')}" + (f" (git {meta['git']})" if meta.get("git") else ""),
        ),
        ("started", str(meta.get("started"))),
        ("command", " ".join(meta["command"]) if meta.get("command") else "(Python API)"),
        (
            "resolution",
            "QUICK (smoke test: 8 frequencies, short windows; numbers rough)"
            if meta.get("quick")
            else "full",
        ),
        (
            "executor",
            f"{meta.get('executor')} (workers: {meta.get('workers') or 'all cores'}, "
            f"{meta.get('cpu_count')} cores); cache: {meta.get('cache_dir') or 'off'}",
        ),
        (
            "motor (Table I)",
            ", ".join(f"{k} = {v:g}" for k, v in m.items() if isinstance(v, int | float)),
        ),
        (
            "inverter",
            ", ".join(f"{k} = {v}" for k, v in inv.items())
            + f"; modulation {meta.get('simulation', {}).get('modulation')}",
        ),
        ("controllers", meta.get("controllers", {}).get("controller_options", "")),
    ]
    for name, label in (
        ("stiffness", "stiffness sweep"),
        ("bode", "reference sweep"),
        ("pi1_amplitude_check", "PI-1 amplitude check"),
        ("pi1_high_speed", "PI-1 at higher speed"),
    ):
        s = meta.get("sweeps", {}).get(name)
        if s:
            fs = s["frequencies"]
            unit = "N m" if s["kind"] == "stiffness" else "rad/s"
            rows.append(
                (
                    label,
                    f"{len(fs)} frequencies {min(fs):.3g}-{max(fs):.3g} Hz, "
                    f"amplitude {s['amplitude']:g} {unit}, {s['w_m']:g} rad/s, "
                    f"{s['T_L']:g} N m; window >= {s['window_periods']} periods "
                    f"and >= {s['window_min']:g} s; settling <= "
                    f"{s['settle_max']:g} s",
                )
            )
    rows.append(("software", ", ".join(f"{k} {v}" for k, v in meta.get("versions", {}).items())))
    rows.append(("failed sweep points", str(meta.get("failed_points", 0))))
    return Table(("setting", "value"), tuple(_cells(*r) for r in rows), numeric_from=99)


def table2_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """Table II computed beside the printed values.

    Parameters
    ----------
    rows : sequence of mapping
        The wide rows of ``table2.csv``.

    Returns
    -------
    Table
    """
    head = (
        "loop",
        "ω_z paper",
        "ω_z computed (rad/s)",
        "Δ ω_z",
        "K_p paper",
        "K_p computed",
        "Δ K_p",
        "K_i paper",
        "K_i computed",
        "Δ K_i",
        "ω_c paper (rad/s)",
        "ω_c computed",
        "Δ ω_c",
    )
    body = tuple(
        _cells(
            r["loop"],
            f"{r['w_z_paper']} = {_num(r['w_z_paper_rad_s'])} rad/s",
            _num(r["w_z_rad_s"]),
            _pct(r["w_z_rel_diff"]),
            _num(r["K_p_paper"]),
            _num(r["K_p"]),
            _pct(r["K_p_rel_diff"]),
            _num(r["K_i_paper"]),
            _num(r["K_i"]),
            _pct(r["K_i_rel_diff"]),
            _num(r["w_c_paper"]),
            _num(r["w_c_rad_s"]),
            _pct(r["w_c_rel_diff"]),
        )
        for r in rows
    )
    return Table(head, body)


def tracking_table(tracking: Mapping[str, Mapping[str, Any]]) -> Table:
    """The tracking figures of merit, one row per controller.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.

    Returns
    -------
    Table
    """
    head = (
        "controller",
        "rise 10-90 % (ms)",
        "overshoot (%)",
        "settling ±1 % (ms)",
        "dip 20 N m (rad/s)",
        "rebound (rad/s)",
        "recovery (ms)",
        "dip 30 N m (rad/s)",
        "rebound (rad/s)",
        "recovery (ms)",
        "peak i_q at steps (A)",
        "peak |v| at steps (V)",
        "RMS i_d (A)",
    )
    body = tuple(
        _cells(
            n,
            f"{1e3 * r['rise_time_s']:.1f}",
            f"{r['overshoot_pct']:.1f}",
            _ms(r["settling_time_s"]),
            _num(r.get("dip_1_rad_s"), ".3f"),
            _num(r.get("rebound_1_rad_s"), ".3f"),
            _ms(r.get("recovery_1_s")),
            _num(r.get("dip_2_rad_s"), ".3f"),
            _num(r.get("rebound_2_rad_s"), ".3f"),
            _ms(r.get("recovery_2_s")),
            f"{_num(r.get('peak_i_q_1_A'), '.2f')} / {_num(r.get('peak_i_q_2_A'), '.2f')}",
            f"{_num(r.get('peak_v_1_V'), '.1f')} / {_num(r.get('peak_v_2_V'), '.1f')}",
            _num(r["rms_i_d_A"], ".4f"),
        )
        for n, r in tracking.items()
    )
    return Table(head, body)


def rows_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """Any rows (dicts) as a table, the columns in order of first appearance.

    Parameters
    ----------
    rows : sequence of mapping
        E.g. a verdict's evidence rows.

    Returns
    -------
    Table
    """
    cols = list(dict.fromkeys(k for r in rows for k in r))
    return Table(tuple(cols), tuple(_cells(*(_num(r.get(c), ".4g") for c in cols)) for r in rows))


def claims_table(results: Sequence[cl.ClaimResult]) -> Table:
    """The claims table: one row per statement with its verdict.

    Parameters
    ----------
    results : sequence of ClaimResult
        The verdicts.

    Returns
    -------
    Table
    """
    rows = []
    for r in results:
        c, v = r.claim, r.verdict
        reason: Inline = (v.reason,)
        if v.verdict != cl.HOLDS:
            reason += (" ", Link("evidence", anchor=f"evidence-{c.slug}"))
        rows.append(
            (
                (c.id,),
                (c.statement, " ", Styled(f"({c.figures}, sec. {c.section})", "small")),
                (Styled(f"“{c.quote}”", "quote"),),
                (c.criterion,),
                (v.measured,),
                (Styled(v.verdict, VERDICT_STYLE[v.verdict]),),
                reason,
            )
        )
    return Table(
        ("#", "statement", "the paper's words", "criterion", "measured", "verdict", "reason"),
        tuple(rows),
        id="claims-table",
        numeric_from=99,
    )


# ---------------------------------------------------------------- sections
