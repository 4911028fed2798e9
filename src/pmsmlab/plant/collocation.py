"""The three-stage Gauss–Legendre collocation (order 6) of the exact integrator's shaft:
nodes ``c_k``, weights ``w_k``, and the integrals of the Lagrange basis ``ℓ_j`` of the nodes
that equations (E4) and (E5) of :mod:`pmsmlab.plant.exact` use::

    A_kj = ∫_0^{c_k} ℓ_j,   Ā_kj = ∫_0^{c_k} (c_k − y) ℓ_j(y) dy,
    K_kjm = ∫_0^{c_k} (c_k − y)^m Q_j(y) dy,   Q_j(y) = ∫_0^y (y − x) ℓ_j(x) dx

computed once at import with NumPy's polynomials (checked against the closed forms in
``tests/plant/test_exact_integrator.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import Polynomial


def _collocation() -> tuple:
    """Nodes, weights and the integrals (E4), (E5) of the three-stage Gauss collocation."""
    c = 0.5 + np.array([-1.0, 0.0, 1.0]) * math.sqrt(15.0) / 10.0
    w = np.array([5.0, 8.0, 5.0]) / 18.0
    A = np.zeros((3, 3))
    Ab = np.zeros((3, 3))
    K = np.zeros((3, 3, 4))
    y = Polynomial([0.0, 1.0])
    for j in range(3):
        ell = Polynomial([1.0])
        for m in range(3):
            if m != j:
                ell = ell * (y - c[m]) / (c[j] - c[m])
        first = ell.integ()  # ∫_0^y ℓ_j
        Q = first.integ()  # ∫_0^y (y − x) ℓ_j(x) dx = ∫_0^y ∫_0^x ℓ_j
        for k in range(3):
            A[k, j] = first(c[k])
            Ab[k, j] = Q(c[k])
            for m in range(4):
                K[k, j, m] = ((Polynomial([c[k], -1.0]) ** m) * Q).integ()(c[k])
    return c, w, A, Ab, K


_c, _w, _A, _Ab, _K = _collocation()
#: The nodes ``c_k`` (fractions of the step).
C1, C2, C3 = (float(v) for v in _c)
#: Offset of the outer nodes from the middle: ``c_{1,3} = 1/2 ∓ S15``.
S15 = math.sqrt(15.0) / 10.0
#: The Gauss weights ``w_k``.
W1, W2, W3 = (float(v) for v in _w)
#: Collocation matrices (E4), as constants of the compiled code (the moments (E5): KF_GL).
A_GL = _A
AB_GL = _Ab
#: The moments with the Taylor factors ``1/m!`` folded in.
KF_GL = _K / np.array([1.0, 1.0, 2.0, 6.0])
