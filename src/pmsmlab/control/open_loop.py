"""Open-loop voltage source: a constant dq voltage or a replayed per-period sequence."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from pmsmlab.control.base import Controller
from pmsmlab.control.settings import OpenLoopSettings
from pmsmlab.errors import ParameterError, PmsmlabError
from pmsmlab.params.validation import finite


class OpenLoop(Controller):
    """Applies prescribed dq voltages, ignoring the measurements.

    Parameters
    ----------
    v_d, v_q : float
        Constant dq voltage (V), used when ``sequence`` is None.
    sequence : numpy.ndarray, optional
        Array of shape (n, 2): ``[v_d, v_q]`` for period k = 0 .. n-1 (V). After the last
        row the last voltage is held. Use it to replay measured voltages.
    """

    name = "open-loop"

    def __init__(
        self,
        v_d: float = OpenLoopSettings.v_d,
        v_q: float = OpenLoopSettings.v_q,
        sequence: np.ndarray | None = None,
    ) -> None:
        self.v_d = finite("open_loop.v_d", v_d)
        self.v_q = finite("open_loop.v_q", v_q)
        if sequence is not None:
            seq = np.asarray(sequence, dtype=float)
            if seq.ndim != 2 or seq.shape[1] != 2 or seq.shape[0] < 1:
                raise ParameterError(
                    "open_loop.sequence", f"must have shape (n, 2) of [v_d, v_q], got {seq.shape}"
                )
            if not np.all(np.isfinite(seq)):
                row = int(np.argwhere(~np.isfinite(seq))[0, 0])
                raise ParameterError("open_loop.sequence", f"row {row} is not finite")
            sequence = seq
        self.sequence = sequence

    @classmethod
    def from_csv(cls, path: str | Path) -> OpenLoop:
        """Read a replay sequence from a CSV with columns ``v_d_V,v_q_V`` (header required;
        other columns are ignored), one row per period.

        Parameters
        ----------
        path : str or Path
            The CSV file.
        """
        path = Path(path)
        try:
            with path.open(encoding="utf-8") as fh:
                header = fh.readline().strip().split(",")
        except OSError as exc:
            raise PmsmlabError(f"{path}: cannot read ({exc.strerror or exc})") from None
        except UnicodeDecodeError as exc:
            raise PmsmlabError(
                f"{path}: not a text CSV (byte {exc.object[exc.start]:#04x} at "
                f"offset {exc.start} is not UTF-8)"
            ) from None
        try:
            cols = [header.index("v_d_V"), header.index("v_q_V")]
        except ValueError:
            raise PmsmlabError(
                f"{path}: needs columns v_d_V and v_q_V in its header, found {','.join(header)}"
            ) from None
        try:
            with warnings.catch_warnings():  # "input contained no data": said below
                warnings.simplefilter("ignore", UserWarning)
                data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=cols, ndmin=2)
        except ValueError as exc:
            raise PmsmlabError(f"{path}: bad number ({' '.join(str(exc).split())})") from None
        except UnicodeDecodeError as exc:  # a text header over binary rows
            raise PmsmlabError(
                f"{path}: not a text CSV (offset {exc.start} is not UTF-8)"
            ) from None
        if data.shape[0] == 0:
            raise PmsmlabError(f"{path}: no rows of v_d_V, v_q_V after the header")
        return cls(sequence=data)

    def reset(self) -> None:
        self.flags = 0

    def step(
        self, k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray
    ) -> tuple[float, float]:
        if self.sequence is None:
            return self.v_d, self.v_q
        row = self.sequence[min(k, self.sequence.shape[0] - 1)]
        return float(row[0]), float(row[1])

    def describe(self) -> dict:
        d: dict = {"name": self.name}
        if self.sequence is None:
            d.update(v_d=self.v_d, v_q=self.v_q)
        else:
            d["sequence_rows"] = int(self.sequence.shape[0])
        return d | self.settings_record()
