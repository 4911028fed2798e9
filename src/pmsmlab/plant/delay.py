"""The computation delay's line of αβ voltages (docs/model.md, "Inverter non-idealities"): with a
delay of ``N`` periods the plant applies the voltage computed ``N`` periods ago; the ones
computed but not yet applied are held in the state record's ``pend_*`` and ``queue_*_j``
fields (:mod:`pmsmlab.plant.state`).

Compiled with ``cache=True``; :func:`pmsmlab.plant.kernel.interpreted` rebuilds it from its
Python source.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True)
def delay_line(s, v_alpha, v_beta, n_delay):
    """Push the new αβ voltage (V) into the delay line of ``n_delay`` periods (1 …
    ``N_DELAY_MAX``) and return the one to apply now. The line is ``pend_*`` then
    ``queue_*_1 … queue_*_7`` (scalar record fields, so written out).

    Parameters
    ----------
    s : record
        ``x[0]`` of a plant state array (:mod:`pmsmlab.plant.state`): its ``pend_alpha,
        pend_beta`` and ``queue_alpha_j, queue_beta_j`` shifted in place.
    v_alpha, v_beta : float
        The αβ voltage computed this period (V).
    n_delay : int
        The computation delay ``N_delay`` (periods, 1 … ``N_DELAY_MAX``).

    Returns
    -------
    v_alpha, v_beta : float
        The αβ voltage computed ``n_delay`` periods ago, to apply now (V).
    """
    v_a, v_b = s["pend_alpha"], s["pend_beta"]
    if n_delay == 1:
        s["pend_alpha"], s["pend_beta"] = v_alpha, v_beta
        return v_a, v_b
    s["pend_alpha"], s["pend_beta"] = s["queue_alpha_1"], s["queue_beta_1"]
    if n_delay == 2:
        s["queue_alpha_1"], s["queue_beta_1"] = v_alpha, v_beta
        return v_a, v_b
    s["queue_alpha_1"], s["queue_beta_1"] = s["queue_alpha_2"], s["queue_beta_2"]
    if n_delay == 3:
        s["queue_alpha_2"], s["queue_beta_2"] = v_alpha, v_beta
        return v_a, v_b
    s["queue_alpha_2"], s["queue_beta_2"] = s["queue_alpha_3"], s["queue_beta_3"]
    if n_delay == 4:
        s["queue_alpha_3"], s["queue_beta_3"] = v_alpha, v_beta
        return v_a, v_b
    s["queue_alpha_3"], s["queue_beta_3"] = s["queue_alpha_4"], s["queue_beta_4"]
    if n_delay == 5:
        s["queue_alpha_4"], s["queue_beta_4"] = v_alpha, v_beta
        return v_a, v_b
    s["queue_alpha_4"], s["queue_beta_4"] = s["queue_alpha_5"], s["queue_beta_5"]
    if n_delay == 6:
        s["queue_alpha_5"], s["queue_beta_5"] = v_alpha, v_beta
        return v_a, v_b
    s["queue_alpha_5"], s["queue_beta_5"] = s["queue_alpha_6"], s["queue_beta_6"]
    if n_delay == 7:
        s["queue_alpha_6"], s["queue_beta_6"] = v_alpha, v_beta
        return v_a, v_b
    s["queue_alpha_6"], s["queue_beta_6"] = s["queue_alpha_7"], s["queue_beta_7"]
    s["queue_alpha_7"], s["queue_beta_7"] = v_alpha, v_beta
    return v_a, v_b
