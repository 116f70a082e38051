"""A SISO linear filter discretised once, stepped sample by sample or run over a whole signal.

The washout's linear channels must give the same answer in the real-time loop (``step``) and on
a whole maneuver (``run``): both use the same Tustin coefficients in direct form II transposed,
the form ``scipy.signal.lfilter`` computes, so the two agree to round-off.
"""

from __future__ import annotations

import numpy as np
from scipy import signal as sps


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
        b, a = sps.bilinear(np.atleast_1d(np.asarray(num, dtype=float)),
                            np.atleast_1d(np.asarray(den, dtype=float)), fs=1.0 / dt)
        b = np.concatenate([np.zeros(len(a) - len(b)), b]) / a[0]
        a = a / a[0]
        self.b, self.a = b, a
        self._b = [float(x) for x in b]
        self._a = [float(x) for x in a]
        self._order = len(a) - 1
        self.reset()

    def reset(self) -> None:
        """Back to rest (zero state)."""
        self._z = [0.0] * self._order

    def step(self, x: float) -> float:
        """One sample (direct form II transposed, plain floats for the real-time loop)."""
        b, a, z = self._b, self._a, self._z
        y = b[0] * x + (z[0] if self._order else 0.0)
        for i in range(self._order - 1):
            z[i] = b[i + 1] * x + z[i + 1] - a[i + 1] * y
        if self._order:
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
