"""One look for every figure: a colour per controller, as the paper names them; PNGs at
least :data:`MIN_WIDTH_PX` wide; plain numbers on log axes; legends that cover no data
point (:func:`save_figure` moves one that does); titles that name a plant that is not the
paper's (:func:`plant_note`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.files import atomic_savefig
from pmsmlab.params import MotorParams

#: Width of every PNG, at least (pixels): the figure's width in inches sets its dpi.
MIN_WIDTH_PX = 1400
#: Where a legend may go inside its axes, in the order tried.
LEGEND_LOCATIONS = (
    "upper right",
    "upper left",
    "lower right",
    "lower left",
    "center right",
    "center left",
    "upper center",
    "lower center",
)

COLORS = {
    "PI-1": "#1f77b4",
    "PI-2": "#ff7f0e",
    "MPC-1": "#2ca02c",
    "MPC-2": "#d62728",
    "open-loop": "#7f7f7f",
    "reference": "#000000",
}
_EXTRA = ["#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf"]


def color(name: str) -> str:
    """The colour of controller ``name`` (stable across figures).

    Parameters
    ----------
    name : str
        Controller display name.
    """
    if name in COLORS:
        return COLORS[name]
    return _EXTRA[sum(map(ord, name)) % len(_EXTRA)]


def new_figure(
    n_rows: int,
    n_cols: int = 1,
    figsize: tuple[float, float] = (8, 6),
    layout: str | None = None,
    **kwargs,
):
    """A figure and its axes on the Agg canvas, without pyplot (faster to import, no
    display, nothing global to close).

    Returns ``fig, axes`` like ``pyplot.subplots``. ``layout=None`` uses fixed margins
    (fast, for the many-panel time plots); ``"constrained"`` fits labels exactly.

    Parameters
    ----------
    n_rows : int
        Rows of axes.
    n_cols : int
        Columns of axes.
    figsize : (float, float)
        Size (inches).
    layout : str, optional
        ``None`` or ``"constrained"``.
    **kwargs
        Passed to ``Figure.subplots``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = max(100, math.ceil(MIN_WIDTH_PX / figsize[0]))
    fig = Figure(figsize=figsize, dpi=dpi, layout=layout)  # type: ignore[arg-type]
    if layout is None:
        fig.subplots_adjust(left=0.09, right=0.98, bottom=0.06, top=0.94, hspace=0.45)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, squeeze=False, **kwargs)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    return fig, axes


def _plain_log_formatter(minor: bool) -> Any:
    """matplotlib's choice of which log ticks to label, written as plain numbers."""
    from matplotlib.ticker import LogFormatter

    class PlainLogFormatter(LogFormatter):
        def __call__(self, x: float, pos: int | None = None) -> str:
            return f"{x:g}" if super().__call__(x, pos) else ""

    return PlainLogFormatter(labelOnlyBase=not minor, minor_thresholds=(2, 0.5))


def plain_log_ticks(fig: Any) -> None:
    """Plain numbers (``0.6``, ``2``, ``30``, ``1000``) on every log axis of ``fig``, major
    and minor ticks, instead of ``3×10^0`` or ``6e-01``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    """
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_formatter(_plain_log_formatter(minor=False))
                axis.set_minor_formatter(_plain_log_formatter(minor=True))


def data_points(ax: Any) -> np.ndarray:
    """Every plotted point of ``ax`` in display coordinates (pixels), inside the axes: the
    vertices of its lines, markers, filled bands and bars.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (drawn).

    Returns
    -------
    numpy.ndarray
        Shape ``(n, 2)``.
    """
    chunks = []
    for line in ax.get_lines():
        if line.get_visible():
            chunks.append(line.get_transform().transform(np.asarray(line.get_xydata(), float)))
    for coll in ax.collections:
        for path in coll.get_paths():
            chunks.append(coll.get_transform().transform(path.vertices))
        offsets = np.asarray(coll.get_offsets(), float)
        if offsets.size:
            chunks.append(coll.get_offset_transform().transform(offsets))
    for patch in ax.patches:
        b = patch.get_window_extent()
        chunks.append(np.array([[b.x0, b.y1], [0.5 * (b.x0 + b.x1), b.y1], [b.x1, b.y1]]))
    if not chunks:
        return np.empty((0, 2))
    pts = np.vstack([c.reshape(-1, 2) for c in chunks])
    box = ax.get_window_extent()
    keep = np.isfinite(pts).all(axis=1)
    keep &= (pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1)
    keep &= (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1)
    return pts[keep]


def _inside(pts: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> int:
    inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
    return int(np.count_nonzero(inside))


def legend_overlaps(fig: Any) -> list[tuple[Any, int]]:
    """The legends of ``fig`` (drawn) that cover data points, with how many they cover.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A drawn figure (after ``savefig`` or ``draw_without_rendering``).

    Returns
    -------
    list of (Axes, int)
        Empty when every legend is clear of the data.
    """
    out = []
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        b = leg.get_window_extent()
        n = _inside(data_points(ax), b.x0, b.y0, b.x1, b.y1)
        if n:
            out.append((ax, n))
    return out


def _clear_location(ax: Any) -> str | None:
    """The first of :data:`LEGEND_LOCATIONS` where ``ax``'s legend covers no point."""
    leg = ax.get_legend()
    b, box = leg.get_window_extent(), ax.get_window_extent()
    w, h = b.width, b.height
    pad = leg.borderaxespad * leg.prop.get_size_in_points() * ax.figure.dpi / 72.0
    pts = data_points(ax)
    xs = {"left": box.x0 + pad, "right": box.x1 - pad - w, "center": 0.5 * (box.x0 + box.x1 - w)}
    ys = {"upper": box.y1 - pad - h, "lower": box.y0 + pad, "center": 0.5 * (box.y0 + box.y1 - h)}
    for loc in LEGEND_LOCATIONS:
        v, hz = loc.split() if " " in loc else (loc, loc)
        x0, y0 = xs[hz], ys[v]
        if x0 >= box.x0 and y0 >= box.y0 and not _inside(pts, x0, y0, x0 + w, y0 + h):
            return loc
    return None


def save_figure(
    fig: Any,
    stem: Path,
    formats: Sequence[str] = ("png", "svg"),
    legends_outside: bool = False,
) -> list[Path]:
    """Save ``fig`` to ``stem`` + each format, atomically: plain log ticks, and every legend
    that covers a data point moved to a clear corner of its axes or, if none is clear,
    outside them: below a legend wider than half the axes, else on the right.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : Path
        Output path without suffix.
    formats : sequence of str
        Figure formats, e.g. ``("png", "svg")``.
    legends_outside : bool
        The caller placed every legend outside its axes: none can cover a data point, so
        the figure is not drawn first to find out (one draw per format instead of two).

    Returns
    -------
    list of Path
    """
    plain_log_ticks(fig)
    if not legends_outside:
        _move_covering_legends(fig)
    return [atomic_savefig(fig, Path(stem).with_suffix(f".{fmt}")) for fmt in formats]


def _move_covering_legends(fig: Any) -> None:
    """Draw ``fig`` and move each legend that covers a data point (:func:`save_figure`)."""
    fig.draw_without_rendering()
    for ax, _ in legend_overlaps(fig):
        loc = _clear_location(ax)
        leg = ax.get_legend()
        if loc is not None:
            leg.set_loc(loc)
        elif leg.get_window_extent().width > 0.5 * ax.get_window_extent().width:
            box, tight = ax.get_window_extent(), ax.get_tightbbox()  # wide: below the labels
            below = (tight.y0 - box.y0) / box.height - 0.02
            leg.set_bbox_to_anchor((0.5, below), transform=ax.transAxes)
            leg.set_loc("upper center")
        else:
            leg.set_bbox_to_anchor((1.01, 1.0), transform=ax.transAxes)
            leg.set_loc("upper left")


def plant_note(
    plant: Mapping[str, Any] | None,
    design: Mapping[str, Any] | None = None,
    mechanics: Mapping[str, Any] | None = None,
) -> str:
    """What a figure's title says about its plant: ``""`` for the paper's Table I motor
    on a rigid shaft; else the two-mass shaft, the parameters in which the simulated plant
    departs from the design motor (a drifted plant), or those in which the motor departs
    from the paper's.

    Parameters
    ----------
    plant : mapping, optional
        The simulated motor's fields (:class:`~pmsmlab.params.MotorParams`).
    design : mapping, optional
        The motor the controllers were designed from.
    mechanics : mapping, optional
        The shaft's fields (:class:`~pmsmlab.params.MechanicsParams`; None: the paper's
        rigid shaft).

    Returns
    -------
    str
        E.g. ``"two-mass shaft; drifted plant: R x1.3, J x2 of the design motor"``.
    """
    parts = []
    if mechanics and math.isfinite(mechanics.get("K_sh", math.inf)):
        parts.append(
            f"two-mass shaft (J_L = {mechanics['J_L']:g} kg m², "
            f"K_sh = {mechanics['K_sh']:g} N m/rad)"
        )
    elif mechanics and mechanics.get("J_L", 0.0) > 0.0:
        parts.append(f"rigid shaft with a load inertia J_L = {mechanics['J_L']:g} kg m²")

    def differ(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
        keys = [k for k, v in a.items() if isinstance(v, float) and k in b and b[k] != v]
        return [k for k in keys if not (math.isnan(a[k]) and math.isnan(b[k]))]

    if plant and design and (keys := differ(plant, design)):
        drift = ", ".join(f"{k} x{plant[k] / design[k]:.3g}" for k in keys[:4] if design[k])
        parts.append(f"drifted plant: {drift or ', '.join(keys[:4])} of the design motor")
    elif plant and (keys := differ(plant, asdict(MotorParams()))):
        parts.append("motor: " + ", ".join(f"{k} = {plant[k]:.4g}" for k in keys[:4]))
    return "; ".join(parts)
