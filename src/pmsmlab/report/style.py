"""One look for every figure: a colour per controller, as the paper names them."""

from __future__ import annotations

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

    fig = Figure(figsize=figsize, dpi=100, layout=layout)  # type: ignore[arg-type]
    if layout is None:
        fig.subplots_adjust(left=0.09, right=0.98, bottom=0.06, top=0.94, hspace=0.45)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, squeeze=False, **kwargs)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    return fig, axes
