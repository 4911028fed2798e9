"""The result of one simulation: named arrays with units, and their files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pmsmlab.files import atomic_write_text, csv_text, json_text, stream_csv

#: Bytes per CSV row, an upper estimate: sampled signals and phase currents.
ROW_BYTES, FINE_ROW_BYTES = 10 * 17, 4 * 17

#: CSV columns, with the attribute each comes from.
CSV_COLUMNS = (
    ("time_s", "t"),
    ("speed_ref_rad_s", "w_ref"),
    ("speed_rad_s", "w_m"),
    ("i_d_A", "i_d"),
    ("i_q_A", "i_q"),
    ("v_d_V", "v_d"),
    ("v_q_V", "v_q"),
    ("load_torque_Nm", "T_L"),
    ("theta_e_rad", "theta_e"),
    ("limit_flags", "flags"),
)
#: Extra CSV columns when sensors are set: what the controller saw, columns of ``measured``.
MEASURED_COLUMNS = ("i_d_meas_A", "i_q_meas_A", "speed_meas_rad_s", "theta_e_meas_rad")
#: Extra CSV columns with an observer: its estimate and the angle error (wrapped to
#: ``[−π, π)``, estimate minus true angle), columns of ``estimated``.
ESTIMATED_COLUMNS = ("theta_e_est_rad", "speed_est_rad_s", "angle_error_rad")

#: Columns written only when the run has them (the attribute is not None), after
#: ``speed_rad_s``: the load-side speed of a two-mass shaft, the torque a dynamometer holds.
OPTIONAL_CSV_COLUMNS = (("load_speed_rad_s", "w_L"), ("shaft_torque_Nm", "T_sh"))


@dataclass
class Snapshot:
    """Everything needed to continue a run: the sample index ``k`` it stands at, the plant
    state ``x`` (a record of :mod:`pmsmlab.plant.state`, including the pending delayed
    voltages), the controller's state, with sensors their memory (``[n(k−1), ω̂(k−1)]``,
    see :func:`pmsmlab.plant.sensors.measure`) and with an observer its state record and
    memory (:meth:`pmsmlab.engine.observer_stage.ObserverStage.state`)."""

    k: int
    x: np.ndarray
    controller_state: np.ndarray
    sensor_state: np.ndarray | None = None
    observer_state: tuple | None = None


@dataclass
class SimulationResult:
    """Sampled signals of one run, one row per control period (at ``t_k``, before the
    period's voltage is applied).

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (s).
    w_ref, w_m : numpy.ndarray
        Speed reference and mechanical speed (rad/s).
    i_d, i_q : numpy.ndarray
        Sampled dq currents (A).
    v_d, v_q : numpy.ndarray
        dq voltage command computed at the sample (V), in the controller's (measured)
        frame.
    T_L : numpy.ndarray
        Load torque at the sample (N m).
    theta_e : numpy.ndarray
        Electrical rotor angle (rad).
    flags : numpy.ndarray
        OR of the ``LIMIT_*`` bits of :mod:`pmsmlab.control.base` active in each period.
    energy : numpy.ndarray
        Shape (n, 4): ``E_in, E_R, E_B, E_L`` integrals (J) at each sample.
    t_fine, i_abc : numpy.ndarray
        Phase currents (A) at the start of every switching interval (switched mode), or at
        the samples (average mode); shape (m,) and (m, 3).
    snapshot : Snapshot
        The state at the end (or at the trip).
    settings : dict
        Every parameter of the run (JSON-able).
    status : str
        ``"ok"`` or the divergence message.
    w_L : numpy.ndarray or None
        Load-side speed (rad/s) of a two-mass shaft; None for a rigid one (then it is
        ``w_m``). ``w_m`` is always the motor side, the speed the encoder sees.
    measured : numpy.ndarray or None
        With sensors: shape (n, 4), what the controller saw at each sample, ``i_d, i_q``
        (A), ``w_m`` (rad/s), ``theta_e`` (rad) (:data:`MEASURED_COLUMNS`); None with ideal
        sensors (then it saw ``i_d, i_q, w_m, theta_e``).
    T_sh : numpy.ndarray or None
        On a dynamometer, the torque it holds at the samples, ``T_e − B_M ω_m − J_M dω/dt``
        (N m; :func:`pmsmlab.plant.dynamometer.shaft_torque`); None otherwise.
    estimated : numpy.ndarray or None
        With an observer: shape (n, 3), the estimated angle ``θ̂_e`` (rad), speed ``ω̂_m``
        (rad/s) and the angle error ``θ̂_e − θ_e`` wrapped to ``[−π, π)`` (rad)
        (:data:`ESTIMATED_COLUMNS`); ``v_d, v_q`` are then in the estimated frame.
    """

    t: np.ndarray
    w_ref: np.ndarray
    w_m: np.ndarray
    i_d: np.ndarray
    i_q: np.ndarray
    v_d: np.ndarray
    v_q: np.ndarray
    T_L: np.ndarray
    theta_e: np.ndarray
    flags: np.ndarray
    energy: np.ndarray
    t_fine: np.ndarray
    i_abc: np.ndarray
    snapshot: Snapshot
    settings: dict = field(default_factory=dict)
    status: str = "ok"
    w_L: np.ndarray | None = None
    measured: np.ndarray | None = None
    T_sh: np.ndarray | None = None
    estimated: np.ndarray | None = None

    def columns(self) -> list[tuple[str, str]]:
        """The CSV columns of this run: ``(header, attribute)`` pairs, the optional ones
        (:data:`OPTIONAL_CSV_COLUMNS`) after the speed when present."""
        cols = list(CSV_COLUMNS)
        at = [name for name, _ in cols].index("speed_rad_s") + 1
        extra = [c for c in OPTIONAL_CSV_COLUMNS if getattr(self, c[1]) is not None]
        return cols[:at] + extra + cols[at:]

    def _csv_parts(self) -> tuple[list[str], list[np.ndarray], list[str]]:
        """Header names, column arrays and formats of the sampled-signal CSV."""
        cols = self.columns()
        data = [getattr(self, attr) for _, attr in cols]
        names = [name for name, _ in cols]
        fmt = ["%d" if attr == "flags" else "%.9g" for _, attr in cols]
        if self.measured is not None:
            data.append(self.measured)
            names += MEASURED_COLUMNS
            fmt += ["%.9g"] * len(MEASURED_COLUMNS)
        if self.estimated is not None:
            data.append(self.estimated)
            names += ESTIMATED_COLUMNS
            fmt += ["%.9g"] * len(ESTIMATED_COLUMNS)
        return names, data, fmt

    def csv_text(self) -> str:
        """The sampled signals as CSV text (header ``time_s,speed_ref_rad_s,...``), with the
        measured columns (:data:`MEASURED_COLUMNS`) after the true ones when sensors were
        set."""
        names, data, fmt = self._csv_parts()
        return csv_text(",".join(names), np.column_stack(data), fmt)

    def write(self, out_dir: str | Path, stem: str = "simulation") -> list[Path]:
        """Write ``stem.csv``, ``stem.json`` and (if any) ``stem_phase_currents.csv``.

        Each file is written atomically: an interrupted run never leaves a half-written file.

        Parameters
        ----------
        out_dir : str or Path
            The folder (created).
        stem : str
            File name without suffix.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / f"{stem}.csv", out / f"{stem}.json"]
        names, data, fmt = self._csv_parts()
        stream_csv(paths[0], ",".join(names), data, fmt)
        meta = dict(self.settings, status=self.status, samples=int(self.t.size))
        atomic_write_text(paths[1], json_text(meta, default=str))
        if self.t_fine.size > self.t.size:
            p = out / f"{stem}_phase_currents.csv"
            stream_csv(p, "time_s,i_a_A,i_b_A,i_c_A", [self.t_fine, self.i_abc], "%.9g")
            paths.append(p)
        return paths


def file_bytes(n: int, n_int: int) -> int:
    """Upper estimate of the bytes :meth:`SimulationResult.write` puts on disk.

    Parameters
    ----------
    n : int
        Control periods of the run.
    n_int : int
        Phase-current rows per period (7 switched; 1 average, where none are written).
    """
    return n * ROW_BYTES + (n * n_int * FINE_ROW_BYTES if n_int > 1 else 0) + 65536
