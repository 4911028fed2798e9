"""What a controller costs on a Cortex-M4F: flash, RAM and cycles per step.

:func:`record_inputs` runs the tracking scenario with the Python controller and records
what its step received (measured currents, speed, angle, references). :func:`measure_cost`
cross-compiles the export (:mod:`pmsmlab.export.cross`), replays the recorded inputs through
the compiled step in the emulator (:mod:`pmsmlab.export.emulator`), in order, so the
controller's state evolves as in the loop, and counts the cycles of each step
(:mod:`pmsmlab.export.cycles`): median and worst, and the fraction of the control period
at the given clock.
"""

from __future__ import annotations

import json
import math
import statistics
import struct
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.control.base import Controller
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.export.cross import build_target
from pmsmlab.export.emulator import RAM, M4Emulator
from pmsmlab.export.generate import Export, render
from pmsmlab.export.pil import reference_samples


class _Recorder(Controller):
    """Runs ``inner`` and records the inputs of every step."""

    def __init__(self, inner: Controller, offset: int, n_ref: int) -> None:
        self.inner = inner
        self.name = inner.name
        self.preview = inner.preview
        self.reads_angle = True
        self.settings = inner.settings
        self._offset, self._n_ref = offset, n_ref
        self.rows: list[tuple] = []

    def reset(self) -> None:
        self.inner.reset()
        self.rows = []

    def step(self, k, i_d, i_q, w_m, w_ref):
        theta = math.remainder(self.theta_e, 2.0 * math.pi)  # as an encoder gives it
        self.inner.theta_e = theta
        refs = reference_samples(w_ref, k, self._offset, self._n_ref)
        v_d, v_q = self.inner.step(k, i_d, i_q, w_m, w_ref)
        self.flags = self.inner.flags
        self.rows.append((i_d, i_q, w_m, theta, refs, v_d, v_q))
        return v_d, v_q


def record_inputs(ctrl: Controller, export: Export, scenario, **simulate_options) -> list[tuple]:
    """The inputs of every step of ``ctrl`` in a closed-loop run of ``scenario``.

    The angle is recorded, and given to ``ctrl``, wrapped to ``[−π, π]`` as a drive's
    encoder gives it (the engine's angle grows without bound; the float ``sinf`` and
    ``cosf`` of newlib reduce a large argument by a slower path, which would inflate the
    cycles of a long run).

    Parameters
    ----------
    ctrl : Controller
        The Python controller (the one exported).
    export : Export
        Its export (which references the step reads).
    scenario : Scenario
        The run (the tracking scenario for the cost table).
    **simulate_options
        For :func:`pmsmlab.engine.simulate.simulate` (motor, inverter, ...).

    Returns
    -------
    list of tuple
        ``(i_d, i_q, w_m, theta_e, refs, v_d, v_q)`` per step (SI units).
    """
    rec = _Recorder(ctrl, export.spec.ref_offset, export.spec.n_ref)
    simulate(rec, scenario, engine="python", **simulate_options)
    return rec.rows


def run_inputs(result: Any, ctrl: Controller, export: Export, scenario, T_s: float) -> list[tuple]:
    """The inputs of every step of ``ctrl`` read from a run already made with it (the
    comparison's), as :func:`record_inputs` records them: the sample the step received (the
    measured one with sensors), the angle wrapped to ``[−π, π]``, the references it read
    (past the run's end for a preview, from the scenario) and the command it gave.

    Parameters
    ----------
    result : SimulationResult
        The run (its periods, to a stop if it diverged), without an observer (the step
        then saw estimates the result does not keep: use :func:`record_inputs`).
    ctrl : Controller
        The controller of the run (its ``preview``).
    export : Export
        Its export (which references the step reads).
    scenario : Scenario
        The run's scenario (its speed reference).
    T_s : float
        Control period (s).

    Returns
    -------
    list of tuple
        ``(i_d, i_q, w_m, theta_e, refs, v_d, v_q)`` per step (SI units).
    """
    if result.estimated is not None:
        raise ValueError("a run with an observer: its controller's inputs are not kept")
    seen = (
        result.measured
        if result.measured is not None
        else np.column_stack((result.i_d, result.i_q, result.w_m, result.theta_e))
    )
    n = seen.shape[0]
    k0 = result.snapshot.k - n
    w_ref = scenario.speed_ref((k0 + np.arange(n + ctrl.preview + 1)) * T_s)  # as the run's
    offset, n_ref = export.spec.ref_offset, export.spec.n_ref
    return [
        (
            float(seen[k, 0]),
            float(seen[k, 1]),
            float(seen[k, 2]),
            math.remainder(float(seen[k, 3]), 2.0 * math.pi),
            reference_samples(w_ref, k, offset, n_ref),
            float(result.v_d[k]),
            float(result.v_q[k]),
        )
        for k in range(n)
    ]


@dataclass(frozen=True)
class Cost:
    """The cost of one controller's step on the target.

    Parameters
    ----------
    controller, precision, target : str
        What was measured.
    clock_mhz : float
        Core clock (MHz).
    T_s : float
        Control period (s).
    flash, ram, stack : int
        Bytes: flash, static RAM, and the stack's high-water mark over the run.
    steps, counted : int
        Steps replayed, and steps whose cycles were counted.
    cycles_median, cycles_worst : int
        Cycles per counted step.
    worst_step : int
        The sample index of the worst step.
    period_fraction_median, period_fraction_worst : float
        ``cycles / (clock T_s)``.
    max_qp_iterations : int
        The QP solver's largest iteration count over the steps (0 without a QP).
    max_voltage_deviation : float
        Largest ``|v_dq|`` difference (V) between the target's outputs and the recorded run.
    heap_calls : int
        Calls into malloc, calloc, realloc or free during the run (0: no heap used).
    """

    controller: str
    precision: str
    target: str
    clock_mhz: float
    T_s: float
    flash: int
    ram: int
    stack: int
    steps: int
    counted: int
    cycles_median: float
    cycles_worst: int
    worst_step: int
    period_fraction_median: float
    period_fraction_worst: float
    max_qp_iterations: int
    max_voltage_deviation: float
    heap_calls: int


def check_clock(clock_mhz: Any, field: str = "clock_mhz") -> float:
    """``clock_mhz`` as a positive finite float, else one line naming ``--clock-mhz``.

    Parameters
    ----------
    clock_mhz : float
        The core clock (MHz).
    field : str
        The name in the message.
    """
    try:
        value = float(clock_mhz)
    except (TypeError, ValueError):
        value = float("nan")
    if not (np.isfinite(value) and value > 0.0):
        raise ParameterError(field, f"must be a clock frequency > 0 MHz, got {clock_mhz!r}")
    return value


_STACK_PROBE = 16 << 10  # bytes below the stack top painted to find its high-water mark


def measure_cost(
    export: Export,
    rows: list[tuple],
    T_s: float,
    clock_mhz: float = 168.0,
    stride: int = 1,
    folder: Path | None = None,
) -> Cost:
    """Cross-compile ``export`` and count the cycles of its step over ``rows``.

    Parameters
    ----------
    export : Export
        The rendered export.
    rows : list of tuple
        Recorded inputs (:func:`record_inputs`), replayed in order.
    T_s : float
        Control period (s).
    clock_mhz : float
        Core clock (MHz), > 0.
    stride : int
        Count every ``stride``-th step (the others run uncounted, which is faster).
    folder : Path, optional
        Build folder (a temporary one if omitted).
    """
    clock_mhz = check_clock(clock_mhz)
    with tempfile.TemporaryDirectory(prefix="pmsm-m4-") as tmp:
        image = build_target(export, Path(folder or tmp))
        emu = M4Emulator(image.elf, image.symbols)
        real = "d" if export.precision == "double" else "f"
        size = struct.calcsize("<" + real)
        n_ref = export.spec.n_ref
        top = RAM[0] + RAM[1]
        emu.uc.mem_write(top - _STACK_PROBE, b"\xa5" * _STACK_PROBE)
        emu.call("pmsm_bench_reset")
        cycles: list[tuple[int, int]] = []
        worst_dev, max_it = 0.0, 0
        for k, (i_d, i_q, w_m, theta, refs, v_d, v_q) in enumerate(rows):
            emu.write(
                "pmsm_bench_in", struct.pack(f"<{4 + n_ref}{real}", i_d, i_q, w_m, theta, *refs)
            )
            c = emu.call("pmsm_bench_step", count=k % stride == 0)
            if k % stride == 0:
                cycles.append((c, k))
            out = struct.unpack(f"<5{real}ii", emu.read("pmsm_bench_out", 5 * size + 8))
            worst_dev = max(worst_dev, abs(out[0] - v_d), abs(out[1] - v_q))
            max_it = max(max_it, out[6])
        painted = emu.uc.mem_read(top - _STACK_PROBE, _STACK_PROBE)
        untouched = next((i for i, b in enumerate(painted) if b != 0xA5), _STACK_PROBE)
        stack = _STACK_PROBE - untouched
        heap_calls = emu.heap_calls
    period = clock_mhz * 1e6 * T_s
    values = [c for c, _ in cycles]
    worst, worst_k = max(cycles)
    median = float(statistics.median(values))
    return Cost(
        controller=export.spec.name,
        precision=export.precision,
        target="cortex-m4f",
        clock_mhz=clock_mhz,
        T_s=T_s,
        flash=image.flash,
        ram=image.ram,
        stack=stack,
        steps=len(rows),
        counted=len(values),
        cycles_median=median,
        cycles_worst=worst,
        worst_step=worst_k,
        period_fraction_median=median / period,
        period_fraction_worst=worst / period,
        max_qp_iterations=max_it,
        max_voltage_deviation=worst_dev,
        heap_calls=heap_calls,
    )


def controller_cost(
    ctrl: Controller,
    inverter: Any,
    precision: str,
    scenario: Any,
    clock_mhz: float = 168.0,
    stride: int = 10,
    result: Any = None,
    **simulate_options: Any,
) -> Cost:
    """Export ``ctrl``, record its inputs over ``scenario`` (or read them from the run
    ``result`` already made) and measure its cost.

    Parameters
    ----------
    ctrl : Controller
        A built-in controller made by the registry for ``inverter``.
    inverter : InverterParams
        The inverter (its ``T_s`` is the control period).
    precision : str
        ``"single"`` or ``"double"``.
    scenario : Scenario
        The run whose inputs are replayed.
    clock_mhz : float
        Core clock (MHz), > 0.
    stride : int
        Count every ``stride``-th step.
    result : SimulationResult, optional
        A run of ``ctrl`` over ``scenario`` without an observer (:func:`run_inputs`); None:
        run it again, recording (:func:`record_inputs`).
    **simulate_options
        For :func:`record_inputs` (motor, sim, ...).
    """
    export = render(ctrl, inverter, precision)
    if result is not None:
        rows = run_inputs(result, ctrl, export, scenario, inverter.T_s)
    else:
        rows = record_inputs(ctrl, export, scenario, inverter=inverter, **simulate_options)
    return measure_cost(export, rows, inverter.T_s, clock_mhz, stride)


def write_cost(cost: Cost | list[Cost], out_dir: Path) -> list[Path]:
    """``cost.json`` and ``cost.csv`` (one row per measurement) in ``out_dir``; returns
    their paths.

    Parameters
    ----------
    cost : Cost or list of Cost
        A measurement (``cost.json`` holds its fields), or several (``cost.json`` holds
        ``{"controllers": [...]}``).
    out_dir : Path
        The export's (or the comparison's) folder.
    """
    costs = cost if isinstance(cost, list) else [cost]
    dicts = [asdict(c) for c in costs]
    js = out_dir / "cost.json"
    csv = out_dir / "cost.csv"
    doc: Any = {"controllers": dicts} if isinstance(cost, list) else dicts[0]
    js.write_text(json.dumps(doc, indent=2) + "\n")
    lines = [",".join(dicts[0])] + [",".join(str(v) for v in d.values()) for d in dicts]
    csv.write_text("\n".join(lines) + "\n")
    return [js, csv]


def format_costs(costs: list[Cost]) -> str:
    """A plain-text table of measurements, one line per controller: cycles per step
    (median, worst), the worst step's fraction of the control period, flash, static RAM
    and stack (bytes), the QP's largest iteration count.

    Parameters
    ----------
    costs : list of Cost
        Measurements (one target and clock).
    """
    head = ["controller", "precision", "cycles median", "cycles worst", "% of T_s worst"]
    head += ["flash B", "RAM B", "stack B", "QP iterations max"]
    body = [
        [
            c.controller,
            c.precision,
            f"{c.cycles_median:.0f}",
            str(c.cycles_worst),
            f"{100 * c.period_fraction_worst:.2f}",
            str(c.flash),
            str(c.ram),
            str(c.stack),
            str(c.max_qp_iterations),
        ]
        for c in costs
    ]
    widths = [max(len(r[j]) for r in [head, *body]) for j in range(len(head))]
    lines = [
        "  ".join(
            x.ljust(w) if j < 2 else x.rjust(w)
            for j, (x, w) in enumerate(zip(r, widths, strict=True))
        ).rstrip()
        for r in [head, *body]
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    if costs:
        c = costs[0]
        lines.append(f"{c.target} at {c.clock_mhz:g} MHz, T_s = {1e6 * c.T_s:g} us")
    return "\n".join(lines)
