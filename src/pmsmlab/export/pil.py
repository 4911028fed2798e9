"""Processor-in-the-loop on the host: the exported C step in place of the Python one.

:class:`PILController` is a :class:`~pmsmlab.control.base.Controller` whose :meth:`step`
calls the compiled ``pmsm_step`` (:mod:`pmsmlab.export.build`) with the engine's samples;
the engine's Python loop drives it, so plant, inverter, sensors and scenarios are the same
as for the Python controller. The controller's linear model (for predictions) is the one
of the Python controller it was generated from.

The commands reach it through controller references (:mod:`pmsmlab.control.user_controller`):
``pmsmlab.export.pil:pil_mpc_1`` (double precision) or ``...:pil_mpc_1_single``, which
worker processes import like any module (:func:`pil_reference`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pmsmlab.control.base import LIMIT_OVERMODULATION, QP_FAILED, Controller, LinearController
from pmsmlab.control.registry import make_controller, options_for
from pmsmlab.control.user_controller import is_reference
from pmsmlab.errors import ParameterError
from pmsmlab.export.build import CStep, build_host
from pmsmlab.export.constants import EXPORTABLE
from pmsmlab.export.generate import check_precision, render


class PILController(Controller):
    """The compiled export of ``python`` as a controller.

    Parameters
    ----------
    python : Controller
        A built-in controller made by the registry (its export is compiled).
    inverter : InverterParams
        The inverter it was built for.
    precision : str
        ``"double"`` or ``"single"``.

    Attributes
    ----------
    qp_iterations : list of int
        Active-set iterations of every step since the last :meth:`reset` (0 without a QP).
    """

    def __init__(self, python: Controller, inverter: Any, precision: str = "double") -> None:
        self.python = python
        self.export = render(python, inverter, precision)
        self.c = CStep(self.export, build_host(self.export))
        self.name = f"{python.name}-PIL"
        self.preview = python.preview
        self.reads_angle = True  # the duty cycles are computed at the measured angle
        self.settings = python.settings
        spec = self.export.spec
        self._offset, self._n_ref = spec.ref_offset, spec.n_ref
        self.qp_iterations: list[int] = []
        self.reset()

    def reset(self) -> None:
        self.c.reset()
        self.flags = 0
        self.theta_e = 0.0
        self.qp_iterations = []
        self._failed = 0

    def step(
        self, k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray
    ) -> tuple[float, float]:
        inp = self.c.inputs
        inp.i_d, inp.i_q, inp.w_m, inp.theta_e = i_d, i_q, w_m, self.theta_e
        if self._n_ref == 1 and self._offset == 0:
            inp.w_ref[0] = float(w_ref[k])
        else:
            for j, w in enumerate(reference_samples(w_ref, k, self._offset, self._n_ref)):
                inp.w_ref[j] = w
        self.c.step()
        out = self.c.outputs
        # The engine sets the overmodulation bit from its own modulator.
        self.flags = out.flags & ~LIMIT_OVERMODULATION
        self.qp_iterations.append(out.qp_iterations)
        if out.flags & QP_FAILED:
            self._failed += 1
        return out.v_d, out.v_q

    def duty(self) -> tuple[float, float, float]:
        """The leg duty cycles of the last step (0..1)."""
        d = self.c.outputs.duty
        return d[0], d[1], d[2]

    def get_state(self) -> np.ndarray:
        return np.array(self.c.get_state())

    def set_state(self, state: np.ndarray) -> None:
        s = np.asarray(state, dtype=float)
        if s.shape != (self.export.spec.n_state,):
            raise ParameterError(
                "pil.state", f"must have {self.export.spec.n_state} entries, got {s.shape}"
            )
        self.c.set_state(s)

    def linearize(self, i_d: float, i_q: float, w_m: float) -> LinearController:
        """The Python controller's linear model (the export computes the same law).

        Parameters
        ----------
        i_d, i_q : float
            Operating currents (A).
        w_m : float
            Operating speed (rad/s).
        """
        return self.python.linearize(i_d, i_q, w_m)

    @property
    def fw_law(self) -> str:
        """The Python controller's field-weakening law (the linear prediction's operating
        point is the d current it settles to)."""
        return str(getattr(self.python, "fw_law", "off"))

    @property
    def reference_model(self) -> Any:
        """The Python controller's reference-generator model (``DriveModel``)."""
        return self.python.reference_model  # type: ignore[attr-defined]

    @property
    def stats(self) -> dict:
        """QP counters since the last reset: ``samples``, ``iterations``, ``max_iterations``
        and ``not_converged`` (steps flagged qp-failed)."""
        it = self.qp_iterations
        return {
            "samples": len(it),
            "iterations": int(sum(it)),
            "max_iterations": int(max(it, default=0)),
            "not_converged": self._failed,
        }

    def describe(self) -> dict:
        d = dict(self.python.describe())
        d["name"] = self.name
        d["pil"] = {
            "precision": self.export.precision,
            "family": self.export.spec.family,
            "sha256": self.export.digest,
        }
        if self.export.spec.family == "mpc-qp":
            d["qp_stats"] = self.stats
        return d


def reference_samples(w_ref: np.ndarray, k: int, offset: int, n: int) -> list[float]:
    """The ``n`` speed references the exported step reads at sample ``k``:
    ``w_ref[k + offset ...]``, an unpadded end holding the last value (as in Python).

    Parameters
    ----------
    w_ref : numpy.ndarray
        The run's references (rad/s).
    k : int
        Sample index.
    offset, n : int
        First sample relative to ``k``, and how many.
    """
    last = w_ref.shape[0] - 1
    return [float(w_ref[min(k + offset + j, last)]) for j in range(n)]


def pil_controller(name: str, motor: Any, inverter: Any, precision: str = "double", **options):
    """The registry's controller ``name`` built with ``options``, compiled for the loop.

    Parameters
    ----------
    name : str
        One of :data:`~pmsmlab.export.constants.EXPORTABLE`.
    motor, inverter
        Motor and inverter parameters.
    precision : str
        ``"double"`` or ``"single"``.
    **options
        Controller options (those the controller does not read are dropped, as for a run
        of several controllers).
    """
    check_exportable(name)
    python = make_controller(name, motor, inverter, **options_for(name, options))
    return PILController(python, inverter, precision)


def check_exportable(name: str, field: str = "controller") -> str:
    """``name`` (lower case) if it is an exportable built-in controller, else one clear error.

    Parameters
    ----------
    name : str
        A controller name or user reference.
    field : str
        The name in the message.
    """
    if is_reference(name):
        raise ParameterError(
            field,
            f"{name} is a user controller: only the built-in ones have a C template "
            f"(exportable: {', '.join(EXPORTABLE)})",
        )
    key = str(name).strip().lower()
    if key not in EXPORTABLE:
        raise ParameterError(
            field, f"{name!r} cannot be exported (exportable: {', '.join(EXPORTABLE)})"
        )
    return key


def pil_reference(name: str, precision: str = "double") -> str:
    """The controller reference that builds ``name`` for processor-in-the-loop.

    Parameters
    ----------
    name : str
        An exportable registry name (``"mpc-1c"``).
    precision : str
        ``"double"`` or ``"single"``.
    """
    key = check_exportable(name)
    suffix = "" if check_precision(precision) == "double" else "_single"
    return f"{__name__}:pil_{key.replace('-', '_')}{suffix}"


def __getattr__(attr: str):
    """The factories the references of :func:`pil_reference` name (``pil_mpc_1_single``)."""
    if attr.startswith("pil_"):
        body = attr[4:]
        precision = "single" if body.endswith("_single") else "double"
        key = body.removesuffix("_single").replace("_", "-")
        if key in EXPORTABLE:

            def factory(motor: Any, inverter: Any, **options: Any) -> Controller:
                return pil_controller(key, motor, inverter, precision, **options)

            factory.__name__ = attr
            return factory
    raise AttributeError(attr)
