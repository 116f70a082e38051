"""A SISO linear filter discretised once, stepped sample by sample or run over a whole signal.

The washout's linear channels must give the same answer in the real-time loop (``step``) and on
a whole maneuver (``run``): both use the same Tustin coefficients in direct form II transposed,
the form ``scipy.signal.lfilter`` computes, so the two agree to round-off.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import signal as sps


def _binomial_product(m: int, n: int) -> list:
    """Coefficients of (z - 1)^m (z + 1)^(n - m), highest power first."""
    out = [1.0]
    for root in [1.0] * m + [-1.0] * (n - m):  # multiply by (z - root)
        out = [hi - root * lo for hi, lo in zip(out + [0.0], [0.0] + out)]
    return out


@functools.lru_cache(maxsize=16)
def _tustin_basis(order: int) -> np.ndarray:
    """Row i: (z - 1)^(order - i) (z + 1)^i, highest power first (read-only)."""
    basis = np.array([_binomial_product(order - i, order) for i in range(order + 1)])
    basis.flags.writeable = False
    return basis


def tustin(num, den, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Tustin (bilinear) discretisation of ``num(s) / den(s)`` at sample time ``dt`` [s].

    ``s = (2 / dt) (z - 1) / (z + 1)``; returns ``(b, a)`` in powers of ``z^-1`` of equal length,
    ``a[0] = 1``. The same transform as ``scipy.signal.bilinear`` (equal to round-off, tested),
    written out for the low orders of the washout's channels: SciPy's general one took about
    0.8 ms a filter, a tenth of a tune candidate's time.

    Raises
    ------
    ValueError
        An all-zero denominator, or a numerator of higher degree (improper).
    """
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    if den.size == 0:
        raise ValueError("den: expected a nonzero polynomial")
    if num.size > den.size:
        raise ValueError(f"num: expected degree <= the denominator's {den.size - 1}, got {num.size - 1}")
    order = den.size - 1
    num = np.concatenate([np.zeros(den.size - num.size), num])
    c = 2.0 / dt
    # p(s) (z + 1)^N = sum_i p_i c^(N - i) (z - 1)^(N - i) (z + 1)^i, p_i the coefficient of s^(N - i).
    basis = _tustin_basis(order)
    scale = c ** np.arange(order, -1, -1.0)
    b = (num * scale) @ basis
    a = (den * scale) @ basis
    return b / a[0], a / a[0]


class DiscreteFilter:
    """Tustin discretisation of ``num(s) / den(s)`` at sample time ``dt``, starting at rest.

    Parameters
    ----------
    num, den : sequence of float
        Continuous-time polynomial coefficients, highest power first (proper: len(num) <= len(den)).
    dt : float
        Sample time [s].
    """

    def __init__(self, num, den, dt: float):
        b, a = tustin(num, den, dt)
        self.b, self.a = b, a
        self._b = [float(x) for x in b]
        self._a = [float(x) for x in a]
        self._order = len(a) - 1
        self.reset()

    def reset(self) -> None:
        """Back to rest (zero state)."""
        self._z = [0.0] * self._order

    def step(self, x: float) -> float:
        """One sample (direct form II transposed, plain floats for the real-time loop).

        Orders 2 and 3, the washout channels' and the tilt's, are unrolled (the same operations in
        the same order as the loop, so the same doubles): half the time of the loop, which was a
        fifth of :meth:`ClassicalWashout.step`'s.
        """
        b, a, z = self._b, self._a, self._z
        order = self._order
        if order == 3:
            y = b[0] * x + z[0]
            z[0] = b[1] * x + z[1] - a[1] * y
            z[1] = b[2] * x + z[2] - a[2] * y
            z[2] = b[3] * x - a[3] * y
            return y
        if order == 2:
            y = b[0] * x + z[0]
            z[0] = b[1] * x + z[1] - a[1] * y
            z[1] = b[2] * x - a[2] * y
            return y
        y = b[0] * x + (z[0] if order else 0.0)
        for i in range(order - 1):
            z[i] = b[i + 1] * x + z[i + 1] - a[i + 1] * y
        if order:
            z[-1] = b[-1] * x - a[-1] * y
        return y

    def run(self, x: np.ndarray) -> np.ndarray:
        """A whole signal from rest (does not touch the stepping state)."""
        return sps.lfilter(self.b, self.a, x)


def high_pass_2(omega: float, zeta: float):
    """s^2 / (s^2 + 2 zeta omega s + omega^2) as (num, den)."""
    return [1.0, 0.0, 0.0], [1.0, 2.0 * zeta * omega, omega**2]


def low_pass_2(omega: float, zeta: float):
    """omega^2 / (s^2 + 2 zeta omega s + omega^2) as (num, den)."""
    return [omega**2], [1.0, 2.0 * zeta * omega, omega**2]


def series(*tfs):
    """Product of (num, den) pairs."""
    num, den = np.array([1.0]), np.array([1.0])
    for n, d in tfs:
        num, den = np.polymul(num, n), np.polymul(den, d)
    return num, den
