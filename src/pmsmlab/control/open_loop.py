"""Open-loop voltage source: a constant dq voltage or a replayed per-period sequence.

Its coefficients are the voltage table itself (shape (n, 2), ``[v_d, v_q]`` per period; one
row for a constant voltage) and it has no state: :func:`table_step` is its compiled step.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import NamedTuple

import numba as nb
import numpy as np

from pmsmlab.control.base import RecordController
from pmsmlab.control.settings import OpenLoopSettings
from pmsmlab.errors import ParameterError, PmsmlabError
from pmsmlab.params.validation import finite


class NoState(NamedTuple):
    """The state record of a controller without state (no fields)."""


@nb.njit(cache=True)
def table_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """The open loop's step (the convention of :mod:`pmsmlab.control.base`): row ``k`` of
    the voltage table ``c`` (shape (n, 2), V), the last row after the end; the measurements
    and the state ``s`` (no fields) are not read.

    Parameters
    ----------
    c : numpy.ndarray
        Shape (n, 2): ``[v_d, v_q]`` per period (V).
    s : numpy.ndarray
        Packed :class:`NoState`.
    k : int
        Sample index.
    i_d, i_q, w_m, theta_e : float
        The sample (not used).
    w_ref : numpy.ndarray
        Speed reference (not used).

    Returns
    -------
    v_d, v_q : float
        The command (V).
    flags : int
        0.
    """
    row = min(k, c.shape[0] - 1)
    return c[row, 0], c[row, 1], 0


class OpenLoop(RecordController):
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
    step_function = table_step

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
        table = np.array([[self.v_d, self.v_q]]) if sequence is None else sequence
        self._set_records(np.ascontiguousarray(table, dtype=np.float64), NoState())
        self.reset()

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

    def describe(self) -> dict:
        d: dict = {"name": self.name}
        if self.sequence is None:
            d.update(v_d=self.v_d, v_q=self.v_q)
        else:
            d["sequence_rows"] = int(self.sequence.shape[0])
        return d | self.settings_record()
