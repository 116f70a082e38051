"""The washout's Tustin filters: the transform written out against SciPy's and against closed forms."""

import numpy as np
import pytest
from scipy import signal as sps

from cueing.washout.discrete import DiscreteFilter, high_pass_2, low_pass_2, series, tustin


def _shapes(omega, zeta, omega_b):
    """The channel shapes of the classical washout: 2nd-order high- and low-pass, the 3rd-order
    high-pass, the same with the integrator of a position channel, the seat's first-order lag."""
    hp3 = series(high_pass_2(omega, zeta), ([1.0, 0.0], [1.0, omega_b]))
    return [high_pass_2(omega, zeta), low_pass_2(omega, zeta), hp3, series(hp3, ([1.0], [1.0, 0.0])),
            ([1.0], [0.079, 1.0])]


@pytest.mark.parametrize("dt", [0.001, 0.01, 0.02])
def test_tustin_equals_scipys_bilinear(dt):
    rng = np.random.default_rng(3)
    for _ in range(200):
        shapes = _shapes(10 ** rng.uniform(-2, 1.5), rng.uniform(0.3, 2.0), 10 ** rng.uniform(-2, 0.5))
        for num, den in shapes:
            b_ref, a_ref = sps.bilinear(num, den, fs=1.0 / dt)
            b_ref = np.concatenate([np.zeros(len(a_ref) - len(b_ref)), b_ref]) / a_ref[0]
            a_ref = a_ref / a_ref[0]
            b, a = tustin(num, den, dt)
            assert a[0] == 1.0
            np.testing.assert_allclose(b, b_ref, rtol=0, atol=1e-13 * np.abs(b_ref).max())
            np.testing.assert_allclose(a, a_ref, rtol=0, atol=1e-13 * np.abs(a_ref).max())


def test_tustin_of_a_first_order_lag_is_the_closed_form():
    tau, dt = 0.079, 0.01
    b, a = tustin([1.0], [tau, 1.0], dt)
    k = dt / (2.0 * tau + dt)
    np.testing.assert_allclose(b, [k, k], rtol=1e-15)
    np.testing.assert_allclose(a, [1.0, (dt - 2.0 * tau) / (2.0 * tau + dt)], rtol=1e-15)


def test_tustin_keeps_the_gain_at_dc_and_the_zeros_at_dc():
    # s = 0 maps to z = 1: a low-pass keeps unit DC gain, a high-pass's s^2 becomes a double zero at z = 1.
    b, a = tustin(*low_pass_2(2.0, 0.7), 0.01)
    assert b.sum() / a.sum() == pytest.approx(1.0, rel=1e-12)
    b, _ = tustin(*high_pass_2(2.0, 0.7), 0.01)
    assert np.polyval(b, 1.0) == pytest.approx(0.0, abs=1e-15)
    assert np.polyval(np.polyder(b), 1.0) == pytest.approx(0.0, abs=1e-14)


def test_leading_zeros_are_dropped_and_bad_polynomials_named():
    b, a = tustin([0.0, 0.0, 1.0], [0.0, 0.079, 1.0], 0.01)
    np.testing.assert_allclose((b, a), tustin([1.0], [0.079, 1.0], 0.01), rtol=1e-15)
    with pytest.raises(ValueError, match="den"):
        tustin([1.0], [0.0, 0.0], 0.01)
    with pytest.raises(ValueError, match="num"):
        tustin([1.0, 0.0, 0.0], [1.0, 1.0], 0.01)


def test_step_equals_run():
    f = DiscreteFilter(*series(high_pass_2(1.5, 0.8), ([1.0, 0.0], [1.0, 0.3])), 0.01)
    x = np.sin(np.linspace(0.0, 20.0, 2000)) + np.random.default_rng(0).normal(0.0, 0.1, 2000)
    stepped = np.array([f.step(v) for v in x])
    np.testing.assert_allclose(stepped, f.run(x), rtol=0, atol=1e-12)


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
def test_step_is_direct_form_two_transposed_to_the_last_bit(order):
    # The unrolled orders 2 and 3 against the textbook recursion written out here: the same doubles.
    rng = np.random.default_rng(order)
    den = np.poly(-rng.uniform(0.5, 5.0, order)) if order else np.array([1.0])
    f = DiscreteFilter(rng.normal(size=order + 1), den, 0.01)
    b, a = f.b.tolist(), f.a.tolist()
    z = [0.0] * order
    x = rng.normal(size=500).tolist()
    expected = []
    for v in x:
        y = b[0] * v + (z[0] if order else 0.0)
        for i in range(order):
            z[i] = b[i + 1] * v + (z[i + 1] if i + 1 < order else 0.0) - a[i + 1] * y
        expected.append(y)
    assert [f.step(v) for v in x] == expected
    np.testing.assert_allclose(expected, f.run(np.array(x)), rtol=1e-9, atol=1e-9)
