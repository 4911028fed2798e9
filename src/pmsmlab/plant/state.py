"""The plant's state as one named, mutable record (a NumPy structured scalar).

The kernel reads and writes it by name (``x[0]["i_d"]``) in compiled and interpreted code
alike; a new state is one line in :data:`STATE_FIELDS` and re-indexes nothing. The engine
logs the whole record once per sample (``log[k] = x[0]``), so a new field is logged too.

Fields (SI units):

- ``i_d, i_q`` (A), ``w_m`` motor-side mechanical speed (rad/s), ``theta_e`` electrical
  angle (rad);
- ``w_L`` load-side speed (rad/s) and ``theta_sh = θ_M − θ_L`` shaft twist (rad,
  mechanical), two-mass only (rigid: ``w_L = w_m``, ``theta_sh = 0``);
- energy integrals (J): ``E_in = ∫1.5 (v_d i_d + v_q i_q)``, ``E_R = ∫1.5 R |i|²``,
  ``E_B = ∫(B_M ω_M² + B_L ω_L²)``, ``E_L = ∫T_L ω_L`` (load side), ``E_D = ∫D_sh
  (ω_M − ω_L)²``;
- ``v_d, v_q``: the dq command of the present period (V), as the controller gave it;
- ``pend_alpha, pend_beta``: the αβ voltage waiting to be applied with a delay (V), the next
  one; ``queue_alpha_j, queue_beta_j`` (``j = 1 … N_DELAY_MAX − 1``): those behind it
  with a delay of more than one period, ``j = 1`` next (scalar fields, not a nested array).
"""

from __future__ import annotations

import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.params.inverter import MAX_DELAY

#: Longest computation delay (periods) the state's delay line holds.
N_DELAY_MAX = MAX_DELAY

#: The delay line behind ``pend_alpha, pend_beta``, next first.
DELAY_FIELDS: tuple[str, ...] = tuple(
    f"queue_{c}_{j}" for j in range(1, N_DELAY_MAX) for c in ("alpha", "beta")
)

STATE_FIELDS: tuple[str, ...] = (
    "i_d",
    "i_q",
    "w_m",
    "theta_e",
    "w_L",
    "theta_sh",
    "E_in",
    "E_R",
    "E_B",
    "E_L",
    "E_D",
    "v_d",
    "v_q",
    "pend_alpha",
    "pend_beta",
) + DELAY_FIELDS

#: The structured dtype of the state record (all float64).
STATE_DTYPE = np.dtype([(name, np.float64) for name in STATE_FIELDS])


def initial_state(
    i_d: float = 0.0,
    i_q: float = 0.0,
    w_m: float = 0.0,
    theta_e: float = 0.0,
    w_L: float | None = None,
    theta_sh: float = 0.0,
) -> np.ndarray:
    """A plant state at the given values, everything else zero.

    Parameters
    ----------
    i_d, i_q : float
        dq currents (A).
    w_m : float
        Motor-side mechanical speed (rad/s).
    theta_e : float
        Electrical angle (rad).
    w_L : float, optional
        Load-side speed (rad/s); ``w_m`` when omitted.
    theta_sh : float
        Shaft twist ``θ_M − θ_L`` (rad, mechanical).

    Returns
    -------
    numpy.ndarray
        Shape (1,), dtype :data:`STATE_DTYPE`; the kernel advances ``x[0]`` in place.
    """
    x = np.zeros(1, dtype=STATE_DTYPE)
    s = x[0]
    s["i_d"], s["i_q"], s["w_m"], s["theta_e"] = i_d, i_q, w_m, theta_e
    s["w_L"] = w_m if w_L is None else w_L
    s["theta_sh"] = theta_sh
    return x


def as_state(x: np.ndarray) -> np.ndarray:
    """A copy of ``x`` as a state record array (accepts a record array of this dtype).

    Parameters
    ----------
    x : numpy.ndarray
        A state from :func:`initial_state` or a snapshot.
    """
    x = np.asarray(x)
    if x.dtype != STATE_DTYPE or x.shape != (1,):
        raise ParameterError(
            "x0",
            f"must be a plant state from initial_state() (a record "
            f"array of shape (1,) with the fields i_d, i_q, w_m, theta_e, "
            f"...), got dtype {x.dtype} shape {x.shape}",
        )
    return x.copy()


def state_to_floats(x: np.ndarray) -> list[float]:
    """The state record as a flat list of floats in :data:`STATE_FIELDS` order (for JSON and
    for worker processes); :func:`state_from_floats` is its inverse.

    Parameters
    ----------
    x : numpy.ndarray
        A state record array.
    """
    return np.ascontiguousarray(x).view(np.float64).tolist()


def state_from_floats(values) -> np.ndarray:
    """The state record array of a list from :func:`state_to_floats`.

    Parameters
    ----------
    values : sequence of float
        ``STATE_DTYPE.itemsize / 8`` numbers.
    """
    v = np.array(values, dtype=np.float64)
    n = STATE_DTYPE.itemsize // 8
    if v.shape != (n,):
        raise ParameterError(
            "snapshot.x", f"must have {n} numbers ({', '.join(STATE_FIELDS)}), got shape {v.shape}"
        )
    return v.view(STATE_DTYPE).copy()
