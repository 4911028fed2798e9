"""What the engine drives when a built-in controller runs compiled: the controller's step
and the plant period fused in one numba loop over a chunk of periods
(:mod:`pmsmlab.engine.compiled`).

Each compiled controller (:mod:`pmsmlab.control.pi_compiled`,
:mod:`pmsmlab.control.mpc_compiled`) gives its loop and the arrays it reads; this base runs
a chunk and writes the state back into the controller object, so snapshots, sweeps and a
later Python step see the same controller.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


class FusedLoop:
    """A controller's compiled loop over a chunk of periods.

    Subclasses set :attr:`controller`, :attr:`done` (a one-element int64 array the loop
    fills with the periods completed, for Ctrl-C), :attr:`flag_mask` (the controller's own
    ``LIMIT_*`` bits), and implement :meth:`kernel` and :meth:`write_back`.
    """

    controller: Any
    done: np.ndarray
    flag_mask: int = 0

    def kernel(self) -> tuple[Callable[..., tuple[int, int]], tuple]:
        """The compiled loop and the arrays it takes after the engine's ones."""
        raise NotImplementedError

    def write_back(self) -> None:
        """Write the loop's state arrays into the controller object."""
        raise NotImplementedError

    def run(
        self, k_from: int, k_to: int, k0: int, x, p, steps, fine, log, flags, w_ref
    ) -> tuple[int, int]:
        """Periods ``[k_from, k_to)``; the controller object is updated.

        Parameters
        ----------
        k_from, k_to : int
            The chunk's periods (sample indices of the run).
        k0 : int
            The run's first absolute period (a continued run starts later).
        x, p, steps, fine, log, flags, w_ref : numpy.ndarray
            The engine's plant state, packed parameters, load steps, phase-current and
            sample logs, flags and speed reference (:func:`pmsmlab.engine.simulate.simulate`).

        Returns
        -------
        k, status : int
            The last period run and its kernel status.
        """
        loop, extra = self.kernel()
        k, status = loop(k_from, k_to, k0, x, p, steps, fine, log, flags, w_ref, *extra)
        self.sync(flags)
        return int(k), int(status)

    def sync(self, flags) -> None:
        """Write the state back into the controller object, and its ``flags`` from the
        last period completed (:attr:`done`).

        Parameters
        ----------
        flags : numpy.ndarray
            The run's per-period flags.
        """
        self.write_back()
        k = int(self.done[0]) - 1
        self.controller.flags = int(flags[k]) & self.flag_mask if k >= 0 else 0
