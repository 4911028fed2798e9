"""Where :func:`pmsmlab.report.reproduce.reproduce` puts its files: paths relative to ``DIR``.

The pipeline writes to these paths, the claims cite them as their evidence
(:attr:`pmsmlab.report.claims.Claim.artifacts`) and the report links them; one name per
file, so a claim can only cite a file that is written. A figure's SVG and data file lie
beside its PNG (:func:`svg_of`, :func:`csv_of`).
"""

from __future__ import annotations

from pathlib import Path

#: Controllers of each experiment (registry names), as in the paper.
TRACKING = ("pi-1", "pi-2", "mpc-1")
STIFFNESS = ("pi-1", "pi-2", "mpc-1")
BODE = ("pi-1", "pi-2", "mpc-1", "mpc-2")
#: Time traces the paper shows: frequency (Hz) and controllers (display names).
STIFFNESS_TRACE = (10.0, ("PI-1", "MPC-1"))
BODE_TRACE = (15.0, ("MPC-1", "PI-1"))

#: Formats every figure is drawn in.
FORMATS = ("png", "svg")

TRACKING_DIR = Path("tracking")
STIFFNESS_DIR = Path("stiffness")
BODE_DIR = Path("bode")
EVIDENCE_DIR = Path("evidence")
AMPLITUDE_DIR = EVIDENCE_DIR / "pi1_5rad_s"
HIGH_SPEED_DIR = EVIDENCE_DIR / "pi1_10rad_s"


def trace_stem(kind: str, name: str, f_hz: float) -> str:
    """File stem of a sweep point's time trace, e.g. ``stiffness_pi-1_10Hz``.

    Parameters
    ----------
    kind : str
        ``"stiffness"`` or ``"bode"``.
    name : str
        The controller's display name (``"PI-1"``).
    f_hz : float
        The frequency (Hz).

    Returns
    -------
    str
        ``f"{kind}_{name.lower()}_{f_hz:g}Hz"``.
    """
    return f"{kind}_{name.lower()}_{f_hz:g}Hz"


def trace_png(kind: str, name: str, f_hz: float) -> Path:
    """The PNG of a time trace (:func:`trace_stem`), relative to ``DIR``.

    Parameters
    ----------
    kind, name, f_hz : str, str, float
        As for :func:`trace_stem`.

    Returns
    -------
    Path
        ``<kind>/traces/<stem>.png``.
    """
    return Path(kind) / "traces" / f"{trace_stem(kind, name, f_hz)}.png"


def svg_of(png: Path) -> Path:
    """The SVG drawn beside a PNG.

    Parameters
    ----------
    png : Path
        A figure's PNG.

    Returns
    -------
    Path
        The same stem with ``.svg``.
    """
    return png.with_suffix(".svg")


def csv_of(png: Path) -> Path:
    """The data file written beside a trace figure.

    Parameters
    ----------
    png : Path
        A figure's PNG.

    Returns
    -------
    Path
        The same stem with ``.csv``.
    """
    return png.with_suffix(".csv")


RUN_JSON = Path("run.json")
CLAIMS_CSV = Path("claims.csv")
CLAIMS_JSON = Path("claims.json")
TABLE2_CSV = Path("table2.csv")
TABLE2_JSON = Path("table2.json")
REPORT_HTML = Path("report.html")
REPORT_MD = Path("report.md")

FIG2 = TRACKING_DIR / "pi-1.png"
FIG3 = TRACKING_DIR / "pi-2.png"
FIG5 = TRACKING_DIR / "mpc-1.png"
TRACKING_OVERLAY = TRACKING_DIR / "compare.png"
TRACKING_METRICS = TRACKING_DIR / "metrics.csv"
TRACKING_METRICS_JSON = TRACKING_DIR / "metrics.json"
TRACKING_LOAD_STEPS = TRACKING_DIR / "load_steps.csv"

FIG6 = trace_png("stiffness", "PI-1", STIFFNESS_TRACE[0])
FIG7 = trace_png("stiffness", "MPC-1", STIFFNESS_TRACE[0])
FIG8 = STIFFNESS_DIR / "stiffness.png"
STIFFNESS_CSV = STIFFNESS_DIR / "stiffness.csv"
STIFFNESS_TRACES_CSV = STIFFNESS_DIR / "traces.csv"

FIG9 = trace_png("bode", "MPC-1", BODE_TRACE[0])
FIG10 = trace_png("bode", "PI-1", BODE_TRACE[0])
FIG11 = BODE_DIR / "bode.png"  # gain (Fig. 11) and phase (Fig. 12) in one figure
FIG12 = FIG11
BODE_CSV = BODE_DIR / "bode.csv"
BODE_TRACES_CSV = BODE_DIR / "traces.csv"

PEAK_FIGURE = EVIDENCE_DIR / "pi1_peak.png"
PEAK_JSON = EVIDENCE_DIR / "pi1_peak.json"
PEAK_CSV = EVIDENCE_DIR / "pi1_peak.csv"
AMPLITUDE_CSV = AMPLITUDE_DIR / "bode.csv"
HIGH_SPEED_CSV = HIGH_SPEED_DIR / "bode.csv"
HIGH_SPEED_FIGURE = HIGH_SPEED_DIR / "bode.png"
