"""Memory budget: a run's arrays are estimated before they are allocated.

The limit is ``PMSMLAB_MEMORY_LIMIT`` if set (bytes, or a number with a ``K``/``M``/``G``
suffix, powers of 1024, e.g. ``4G``), else half of the machine's physical memory. A run
whose estimate exceeds it is refused with the estimate in the message, before any work:
``numpy`` would otherwise fail (or the machine swap) after minutes of simulation.
"""

from __future__ import annotations

import os
from functools import cache
from typing import TYPE_CHECKING

from pmsmlab.errors import ParameterError
from pmsmlab.params.simulation import check_duration
from pmsmlab.plant.kernel import phase_current_rows
from pmsmlab.plant.records import inverter_record
from pmsmlab.plant.state import STATE_DTYPE

if TYPE_CHECKING:
    from pmsmlab.control.base import Controller
    from pmsmlab.engine.scenario import Scenario
    from pmsmlab.params import InverterParams, SensorParams, SimulationParams

ENV = "PMSMLAB_MEMORY_LIMIT"
_SUFFIX = {"K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}


def gib(n_bytes: float) -> str:
    """``n_bytes`` as ``"1.23 GiB"`` (or MiB below one GiB).

    Parameters
    ----------
    n_bytes : float
        A size in bytes.
    """
    if n_bytes >= 1024**3:
        return f"{n_bytes / 1024**3:.3g} GiB"
    return f"{n_bytes / 1024**2:.3g} MiB"


def memory_limit() -> int:
    """The memory a single run may use (bytes), see the module docstring.

    Raises
    ------
    ParameterError
        ``PMSMLAB_MEMORY_LIMIT`` is not a size.
    """
    text = os.environ.get(ENV, "").strip()
    if text:
        scale = _SUFFIX.get(text[-1].upper(), 1)
        number = text[:-1] if scale > 1 else text
        try:
            value = float(number) * scale
        except ValueError:
            value = -1.0
        if not value > 0:
            raise ParameterError(ENV, f"must be a size such as 4G or 500M, got {text!r}")
        return int(value)
    return _half_the_ram()


@cache
def _half_the_ram() -> int:
    """Half of the machine's physical memory (bytes), asked once per process."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2)
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 * 1024**3


def check_memory(n_bytes: float, what: str, remedy: str, field: str = "memory") -> None:
    """Refuse a run whose estimated memory ``n_bytes`` exceeds :func:`memory_limit`.

    Parameters
    ----------
    n_bytes : float
        Estimated peak memory of the run (bytes).
    what : str
        What needs it, e.g. ``"a 1e+06 s run (1e9 periods)"``.
    remedy : str
        What the user can change.
    field : str
        The field named in the error.

    Raises
    ------
    ParameterError
        With the estimate, the limit and the remedy.
    """
    limit = memory_limit()
    if n_bytes > limit:
        raise ParameterError(
            field,
            f"{what} needs about {gib(n_bytes)} of memory, above the "
            f"limit of {gib(limit)} (half the RAM, or {ENV}); {remedy}",
        )


def check_run_memory(
    controller: Controller,
    scenario: Scenario,
    inverter: InverterParams,
    sim: SimulationParams,
    sensors: SensorParams | None = None,
) -> int:
    """Refuse a run whose arrays would exceed the memory limit; returns its periods.

    Parameters
    ----------
    controller : Controller
        Its ``preview`` adds reference samples.
    scenario : Scenario
        Its ``t_end`` sets the periods.
    inverter, sim : InverterParams, SimulationParams
        The control period, the modulation and the inverter's non-idealities (7 logged
        intervals per period switched, 13 with dead time or drops, 1 average).
    sensors : SensorParams, optional
        With sensors the measured signals are kept too.
    """
    n = check_duration(scenario.t_end, inverter.T_s, "scenario.t_end")
    n_int = logged_intervals(inverter, sim.modulation)
    measured = 6 if sensors is not None and sensors.enabled else 0
    need = run_bytes(n, n_int, controller.preview, measured)
    if need <= memory_limit():  # the usual case: no message to format
        return n
    check_memory(
        need,
        f"a {scenario.t_end:g} s run ({n} periods, {sim.modulation} modulation)",
        "shorten scenario.t_end (--t-end), or use --modulation average (7x fewer "
        "phase-current rows)",
        field="scenario.t_end",
    )
    return n


def logged_intervals(inverter: InverterParams, modulation: str) -> int:
    """Phase-current rows per period of a run (:func:`pmsmlab.plant.kernel.phase_current_rows`
    on the inverter's record): 7 switched, 13 with dead time or threshold drops (not with
    the on-resistance alone: it adds no interval), 1 average.

    Parameters
    ----------
    inverter : InverterParams
        Dead time and drops.
    modulation : str
        ``"switched"`` or ``"average"`` (``SimulationParams.modulation``).
    """
    rec = inverter_record(inverter, modulation == "switched")
    return phase_current_rows(rec.switched, rec.nonideal)


def run_bytes(n: int, n_int: int, preview: int = 0, measured: int = 0) -> int:
    """Memory (bytes) a run of ``n`` periods holds at its peak.

    Parameters
    ----------
    n : int
        Control periods.
    n_int : int
        Plant intervals logged per period (7 switched, 13 with dead time, 1 average).
    preview : int
        Extra reference samples the controller looks ahead.
    measured : int
        Columns of measured signals kept per period (6 with sensors, else 0).

    Notes
    -----
    The loop fills ``fine`` (n n_int x 4 float64), ``log`` (n state records of
    :data:`~pmsmlab.plant.state.STATE_DTYPE`), ``flags`` (n int64), the measured signals,
    and the time axis and reference (2 (n + preview + 1)); the result then copies the
    phase currents, the measured signals and 14 per-period signals (time, reference,
    speeds, currents, voltages, load, angle, flags and four energies).
    """
    log_cols = STATE_DTYPE.itemsize // 8
    loop = 8 * (4 * n * n_int + log_cols * n + n + measured * n + 2 * (n + preview + 1))
    result = 8 * (4 * n * n_int + 14 * n + measured * n)
    return loop + result
