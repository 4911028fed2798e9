"""The Park convention of eq. (4), written once and used by plant and modulator."""

import numpy as np
import pytest

from pmsmlab.plant.transforms import (
    abc_to_dq,
    clarke,
    dq_to_abc,
    inverse_clarke,
    inverse_park,
    park,
)


def test_eq4_magnet_flux_maps_to_d_axis():
    th = np.linspace(0, 4 * np.pi, 37)
    lam = 0.7
    abc = lam * np.stack(
        [np.sin(th), np.sin(th - 2 * np.pi / 3), np.sin(th + 2 * np.pi / 3)], axis=-1
    )
    dq = abc_to_dq(abc, th)
    np.testing.assert_allclose(dq[:, 0], lam, atol=1e-14)
    np.testing.assert_allclose(dq[:, 1], 0.0, atol=1e-14)


def test_balanced_set_maps_to_constants_and_round_trips():
    rng = np.random.default_rng(1)
    th = rng.uniform(-10, 10, 50)
    dq = rng.normal(size=(50, 2))
    abc = dq_to_abc(dq, th)
    np.testing.assert_allclose(abc.sum(axis=1), 0.0, atol=1e-13)
    np.testing.assert_allclose(abc_to_dq(abc, th), dq, atol=1e-13)


@pytest.mark.parametrize("theta", [0.0, 0.3, 2.0, -4.0])
def test_scalar_kernels_match_eq4(theta):
    a, b, c = 1.3, -0.2, -1.1
    al, be = clarke(a, b, c)
    d, q = park(al, be, theta)
    np.testing.assert_allclose([d, q], abc_to_dq(np.array([a, b, c]), theta), atol=1e-14)
    np.testing.assert_allclose(inverse_park(d, q, theta), (al, be), atol=1e-14)
    zero_seq = (a + b + c) / 3
    np.testing.assert_allclose(
        inverse_clarke(al, be), (a - zero_seq, b - zero_seq, c - zero_seq), atol=1e-14
    )
