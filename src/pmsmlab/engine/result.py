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
    ("time_s", "t"), ("speed_ref_rad_s", "w_ref"), ("speed_rad_s", "w_m"), ("i_d_A", "i_d"),
    ("i_q_A", "i_q"), ("v_d_V", "v_d"), ("v_q_V", "v_q"), ("load_torque_Nm", "T_L"),
    ("theta_e_rad", "theta_e"), ("limit_flags", "flags"),
)


@dataclass
class Snapshot:
    """Everything needed to continue a run: the sample index ``k`` it stands at, the plant
    state ``x`` (see :mod:`pmsmlab.plant.kernel`, including the pending delayed voltage) and
    the controller's state."""

    k: int
    x: np.ndarray
    controller_state: np.ndarray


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
        dq voltage command computed at the sample (V).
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

    def csv_text(self) -> str:
        """The sampled signals as CSV text (header ``time_s,speed_ref_rad_s,...``)."""
        data = np.column_stack([getattr(self, attr) for _, attr in CSV_COLUMNS])
        header = ",".join(name for name, _ in CSV_COLUMNS)
        return csv_text(header, data, ["%.9g"] * (len(CSV_COLUMNS) - 1) + ["%d"])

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
        stream_csv(paths[0], ",".join(name for name, _ in CSV_COLUMNS),
                    [getattr(self, attr) for _, attr in CSV_COLUMNS],
                    ["%.9g"] * (len(CSV_COLUMNS) - 1) + ["%d"])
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
