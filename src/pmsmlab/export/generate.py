"""The C sources of an exported controller, rendered from Jinja2 templates.

:func:`render` turns a controller built by the registry into the files of its export
(name → text): ``pmsm_controller.h`` (the interface: inputs, outputs, step, reset, state),
``pmsm_controller.c`` (the step with the design constants of
:mod:`pmsmlab.export.constants` as literals), and for the constrained MPC
``pmsm_daqp_workspace.h/.c`` (DAQP's workspace in static storage) plus DAQP's own C sources
under ``daqp/`` (vendored from the DAQP release the Python controller calls, with its
licence). :func:`write_export` writes them to a folder.

The C mirrors the Python step operation for operation (the same products and sums in the
same order), so that a double-precision build reproduces the Python controller to
rounding; the single-precision build rounds every constant to ``float`` and calls the
``float`` forms of ``sqrt``, ``sin``, ``cos``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from pmsmlab.control.base import Controller
from pmsmlab.control.trig2 import TRIG2_CELLS, TRIG2_SCAN, TRIG2_TOL
from pmsmlab.errors import ParameterError
from pmsmlab.export.constants import ExportSpec, export_spec
from pmsmlab.plant.transforms import SQRT3

PRECISIONS = ("double", "single")
#: The folder of the vendored DAQP C sources.
DAQP_DIR = Path(__file__).with_name("daqp")
#: The DAQP release the sources are from.
DAQP_VERSION = "0.11.0"

_STATE_DOC = {
    "pi": "[x_w, x_d, x_q, i_q*, x_fw, i_d*]: the three integrator states, the last i_q* (A), "
    "the voltage law's Delta i_d (A) and the last i_d* of the round-limit cascade (A).",
    "mpc": "[v_d(k-1), v_q(k-1), i_d(k-1), i_q(k-1), w_m(k-1), started, x_fw].",
    "mpc-delay": "[v_d(k-1), v_q(k-1), v_d(k-2), v_q(k-2), i_d(k-1), i_q(k-1), w_m(k-1), "
    "started, x_fw].",
    "mpc-qp": "[u(k-1), ..., u(k-d-1) (2 each), i_d(k-1), i_q(k-1), w_m(k-1), started, x_fw].",
}


@dataclass(frozen=True)
class Export:
    """The rendered export of one controller.

    Parameters
    ----------
    spec : ExportSpec
        The controller's family, constants and interface sizes.
    precision : str
        ``"double"`` or ``"single"``.
    files : dict
        Relative path → file text (C sources and headers, DAQP's included).
    """

    spec: ExportSpec
    precision: str
    files: dict[str, str]

    @property
    def sources(self) -> list[str]:
        """The ``.c`` files to compile (relative paths)."""
        return sorted(p for p in self.files if p.endswith(".c"))

    @property
    def include_dirs(self) -> list[str]:
        """Folders with headers (relative; ``.`` first)."""
        return ["."] + (["daqp/include"] if self.spec.family == "mpc-qp" else [])

    @property
    def defines(self) -> list[str]:
        """Preprocessor definitions the build needs (DAQP's precision)."""
        single = self.precision == "single" and self.spec.family == "mpc-qp"
        return ["DAQP_SINGLE_PRECISION"] if single else []

    @property
    def cflags(self) -> list[str]:
        """Compiler flags the build needs beyond the common ones: in single precision with
        DAQP, ``-fsingle-precision-constant -include pmsm_daqp_float.h``. DAQP's sources
        write their constants without the ``f`` suffix and call the double ``sqrt``, so its
        ``float`` build would otherwise compute partly in ``double``, which a Cortex-M4F
        runs in software (measured: two thirds of the constrained MPC's cycles); the
        generated sources suffix every constant and call ``sqrtf``."""
        if not self.defines:
            return []
        return ["-fsingle-precision-constant", "-include", "pmsm_daqp_float.h"]

    @property
    def digest(self) -> str:
        """SHA-256 of every file (name and text) and of the build's flags and definitions:
        the key of a build cache."""
        h = hashlib.sha256()
        for name in sorted(self.files):
            h.update(name.encode() + b"\0" + self.files[name].encode() + b"\0")
        h.update("\0".join(self.cflags + self.defines).encode())
        return h.hexdigest()


def check_precision(precision: object, field: str = "precision") -> str:
    """``precision`` if it is ``"single"`` or ``"double"``, else a ``ParameterError``.

    Parameters
    ----------
    precision : object
        The value given.
    field : str
        The name in the message.
    """
    if precision not in PRECISIONS:
        raise ParameterError(field, f"must be single or double, got {precision!r}")
    return str(precision)


def literal(value: Any, precision: str) -> str:
    """A C literal of the real ``value``: shortest round-trip decimal of the double, or of
    the value rounded to ``float`` with the ``f`` suffix.

    Parameters
    ----------
    value : float
        A finite number.
    precision : str
        ``"double"`` or ``"single"``.
    """
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError("export", f"a design constant is not finite ({x!r})")
    if precision == "double":
        text = repr(x)
        return text if any(ch in text for ch in ".e") else text + ".0"
    text = str(np.float32(x))
    return (text if any(ch in text for ch in ".e") else text + ".0") + "f"


def _environment(precision: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("pmsmlab.export", "templates"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["c"] = lambda v: literal(v, precision)
    env.globals["c"] = env.filters["c"]
    return env


#: The functions of the reference generator's C (templates/envelope.c.j2) and what each
#: needs besides itself ("drive": the model's constants, "min", "max": Python's min and max,
#: "boundary": the voltage boundary, the roots of trig2 and the MTPV point).
_NEEDS: dict[str, tuple[str, ...]] = {
    "mtpa_i_d": (),
    "mtpa_solve": ("mtpa_i_d",),
    "steady_torque": ("drive",),
    "mtpa_at_current": ("drive", "max"),
    "mtpa_limited": ("mtpa_solve", "mtpa_at_current"),
    "boundary": ("drive",),
    "feedforward_reference": ("boundary", "steady_torque", "mtpa_solve", "mtpa_at_current"),
    "fw_delta_min": ("mtpa_limited", "boundary", "min", "max"),
    "fw_step": ("drive", "min", "max"),
    "mpc_id_reference": ("cascade_reference", "steady_torque"),
    "limit_round": ("min", "max"),
    "drive": (),
    "min": (),
    "max": (),
}
#: What the reference generator calls per field-weakening law.
_LAW_NEEDS = {
    "feedforward": ("feedforward_reference",),
    "voltage": ("fw_delta_min", "steady_torque"),
    "off": ("mtpa_limited", "steady_torque"),
}


def needed_functions(spec: ExportSpec) -> frozenset[str]:
    """The functions of the reference generator's C that the export of ``spec`` calls,
    closed over their dependencies (a static function left unused is an error under
    ``-Werror``).

    Parameters
    ----------
    spec : ExportSpec
        The controller's constants (``round``, ``fw``, ``mtpa``).
    """
    k = spec.constants
    law = spec.fw_law
    roots: list[str] = []
    if spec.family == "pi":
        if k["round"]:
            roots += ["cascade_reference", "limit_round", "drive"]
        elif k["mtpa"]:
            roots.append("mtpa_solve")
    else:
        if law in ("voltage", "feedforward"):
            roots += ["mpc_id_reference", "drive"]
        if law == "free":
            roots.append("drive")
        if spec.family == "mpc" and k["round"]:
            roots.append("limit_round")
    if law == "voltage":
        roots.append("fw_step")
    need: set[str] = set()
    while roots:
        name = roots.pop()
        if name in need:
            continue
        need.add(name)
        roots += _LAW_NEEDS.get(law, ()) if name == "cascade_reference" else _NEEDS[name]
    return frozenset(need)


def _context(ctrl: Controller, spec: ExportSpec, precision: str, inverter: Any) -> dict:
    k = spec.constants
    family = spec.family
    doc = "mpc-delay" if family == "mpc" and k.get("delay") else family
    tol = float(k["mtpa_tol"])
    need = needed_functions(spec)
    return {
        "name": spec.name,
        "family": family,
        "precision": precision,
        "k": _AttrDict(k),
        "delay": int(k.get("delay", 0)),
        "ref_offset": spec.ref_offset,
        "n_ref": spec.n_ref,
        "n_state": spec.n_state,
        "fw_law": spec.fw_law,
        "need": need,
        "need_id_ref": "mpc_id_reference" in need,
        "trig2_cells": TRIG2_CELLS,
        "trig2_scan": TRIG2_SCAN.tolist(),
        # the roots' Newton stops at Python's step in double, a few float ulps of pi in single
        "trig2_tol": TRIG2_TOL if precision == "double" else 4.0 * 2.0**-23 * math.pi,
        "pi": math.pi,
        # a torque cut by a limit: Python's fraction in double; in single, float's rounding
        # of the reference's torque (a few ulps) must not count as a cut
        "torque_cut_tol": float(k["torque_cut_tol"]) if precision == "double" else 2.0**-16,
        "mtpa_max_iter": int(k["mtpa_max_iter"]),
        "state_doc": _STATE_DOC[doc],
        "T_s": float(ctrl.T_s),  # type: ignore[attr-defined]
        "T_s_text": f"{float(ctrl.T_s):g}",  # type: ignore[attr-defined]
        "V_dc": float(inverter.V_dc),
        "n_delay_inv": int(getattr(inverter, "n_delay", int(inverter.delay))),
        "n_p": float(ctrl.motor.n_p),  # type: ignore[attr-defined]
        "sqrt3": SQRT3,
        "discretization": getattr(ctrl, "discretization", ""),
        # The Newton tolerance of the MTPA solve: the Python controller's in double; in
        # single precision a step below a few float ulps of i_q.
        "mtpa_tol": tol if precision == "double" else max(tol, 4.0 * 2.0**-23),
        "tiny": 1e-300 if precision == "double" else 1e-30,
    }


class _AttrDict(dict):
    """A mapping whose keys read as attributes in the templates (``k.kpe_w``)."""

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None


def render(ctrl: Controller, inverter: Any, precision: str = "double") -> Export:
    """The export of ``ctrl`` (built by the registry for ``inverter``).

    Parameters
    ----------
    ctrl : Controller
        A built-in controller (:data:`pmsmlab.export.constants.EXPORTABLE`).
    inverter : InverterParams
        The inverter it was built for (DC link and computation delay of the SVM outputs).
    precision : str
        ``"double"`` or ``"single"``.

    Raises
    ------
    ParameterError
        An unknown precision, or a controller without a C template.
    """
    precision = check_precision(precision)
    spec = export_spec(ctrl)
    env = _environment(precision)
    ctx = _context(ctrl, spec, precision, inverter)
    source = "pi.c.j2" if spec.family == "pi" else "mpc.c.j2"
    files = {
        "pmsm_controller.h": env.get_template("pmsm_controller.h.j2").render(ctx),
        "pmsm_controller.c": env.get_template(source).render(ctx),
    }
    if spec.family == "mpc-qp":
        files |= _daqp_files(env, spec)
        if precision == "single":
            name = "pmsm_daqp_float.h"
            files[name] = env.get_template(name + ".j2").render(ctx)
    return Export(spec=spec, precision=precision, files=files)


def _daqp_files(env: jinja2.Environment, spec: ExportSpec) -> dict[str, str]:
    M = int(spec.constants["M"])
    nz = 2 * M + 1
    rows = 6 * M + int(spec.constants["n_sides"]) * int(spec.constants["N"])
    ctx = {"name": spec.name, "n": nz, "m": nz + rows, "ms": nz}
    files = {
        name: env.get_template(name + ".j2").render(ctx)
        for name in ("pmsm_daqp_workspace.h", "pmsm_daqp_workspace.c")
    }
    for path in sorted(DAQP_DIR.rglob("*")):
        if path.is_file() and (
            path.suffix in (".c", ".h") or path.name in ("LICENSE", "README.md")
        ):
            files[f"daqp/{path.relative_to(DAQP_DIR).as_posix()}"] = path.read_text()
    return files


def write_export(export: Export, out_dir: str | Path, extra: Mapping[str, Any] | None = None):
    """Write the files of ``export`` and ``export.json`` (what was exported, the constants)
    into ``out_dir``; returns the paths written.

    Parameters
    ----------
    export : Export
        From :func:`render`.
    out_dir : str or Path
        The folder (created if missing).
    extra : mapping, optional
        More entries for ``export.json`` (e.g. the controller's settings).
    """
    out = Path(out_dir)
    paths = []
    for name, text in export.files.items():
        path = out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_new(path, text)
        paths.append(path)
    meta = {
        "controller": export.spec.name,
        "family": export.spec.family,
        "precision": export.precision,
        "reference_offset": export.spec.ref_offset,
        "n_ref": export.spec.n_ref,
        "n_state": export.spec.n_state,
        "sources": export.sources,
        "include_dirs": export.include_dirs,
        "defines": export.defines,
        "cflags": export.cflags,
        "sha256": export.digest,
        "constants": {k: _jsonable(v) for k, v in export.spec.constants.items()},
    }
    if export.spec.family == "mpc-qp":
        meta["daqp"] = f"DAQP {DAQP_VERSION} C sources (MIT licence, daqp/LICENSE)"
    meta |= dict(extra or {})
    path = out / "export.json"
    _write_new(path, json.dumps(meta, indent=2) + "\n")
    paths.append(path)
    return paths


def _write_new(path: Path, text: str) -> None:
    """Write via a temporary file and rename: no half-written file under the real name."""
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    tmp.replace(path)


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v
