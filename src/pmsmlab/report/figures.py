"""Time-domain figures in the form of the paper's Figs. 2, 3, 5."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pmsmlab.engine.result import SimulationResult
from pmsmlab.report.style import color, new_figure, plant_note, save_figure


def plot_tracking(
    results: Sequence[SimulationResult],
    path_stem: str | Path,
    formats: Sequence[str] = ("png",),
    title: str | None = None,
    events: Sequence[float] = (),
    phase_currents: bool = True,
) -> list[Path]:
    """Speed with reference, i_d and i_q, v_d and v_q against time, one colour per
    controller; load events marked by dotted lines.

    Parameters
    ----------
    results : sequence of SimulationResult
        One or more runs (overlaid).
    path_stem : str or Path
        Output path without suffix; one file per format.
    formats : sequence of str
        ``"png"``, ``"svg"``.
    events : sequence of float
        Times (s) to mark.
    phase_currents : bool
        Add a panel with the phase currents of the first run around the first event
        (switched mode shows the ripple).
    title : str, optional
        Title of the figure; the plant is named after it when it is not the paper's
        (:func:`~pmsmlab.report.style.plant_note`).
    """
    n_rows = 4 if phase_currents and results and results[0].t_fine.size > results[0].t.size else 3
    fig, axes = new_figure(n_rows, 1, figsize=(9.5, 2.1 * n_rows + 0.6))
    fig.subplots_adjust(right=0.80)  # legends outside, right: they never hide a trace
    axes = axes[:, 0]
    ax_w, ax_i, ax_v = axes[:3]
    for r in results:
        name = r.settings.get("controller", {}).get("name", "run")
        c = color(name)
        ax_w.plot(r.t, r.w_m, color=c, lw=1.2, label=f"{name} ω_m")
        ax_i.plot(r.t, r.i_q, color=c, lw=1.0, label=f"{name} i_q")
        ax_i.plot(r.t, r.i_d, color=c, lw=1.0, ls="--", label=f"{name} i_d")
        ax_v.plot(r.t, r.v_q, color=c, lw=1.0, label=f"{name} v_q")
        ax_v.plot(r.t, r.v_d, color=c, lw=1.0, ls="--", label=f"{name} v_d")
    if results:
        ax_w.plot(results[0].t, results[0].w_ref, color="k", lw=0.8, ls=":", label="ω_ref")
    ax_w.set_ylabel("speed (rad/s)")
    ax_i.set_ylabel("current (A)")
    ax_v.set_ylabel("voltage (V)")
    for ax in (ax_w, ax_i, ax_v):
        for t_e in events:
            ax.axvline(t_e, color="0.5", lw=0.8, ls=":")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        ax.set_xlabel("time (s)")
    if n_rows == 4:
        r = results[0]
        t0 = events[0] if events else r.t[len(r.t) // 2]
        sel = (r.t_fine >= t0 - 0.01) & (r.t_fine <= t0 + 0.03)
        ax = axes[3]
        for j, ph in enumerate("abc"):
            ax.plot(r.t_fine[sel], r.i_abc[sel, j], lw=0.8, label=f"i_{ph}")
        ax.set_ylabel("phase current (A)")
        ax.set_xlabel("time (s)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        ax.set_title("phase currents at the switching instants (ripple)", fontsize=8)
    if results:
        st = results[0].settings
        note = plant_note(
            st.get("motor"), st.get("run", {}).get("design_motor"), st.get("mechanics")
        )
        title = "; ".join(t for t in (title, note) if t)
    if title:
        fig.suptitle(title)
    return save_figure(fig, Path(path_stem), formats, legends_outside=True)
