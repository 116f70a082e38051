"""Forcing functions of the seed report's tests (Gum 1973, Section III): step, pulse, doublet,
sine and frequency sweep, each sampled on a given time vector.

All return an array of the shape of ``t``; amplitudes are in whatever unit the caller feeds the
model (rad/s^2 for a canal, m/s^2 for an otolith, N for the seat).
"""

from __future__ import annotations

import numpy as np

from cueing import validation
from cueing.errors import InputError


def _times(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or not np.isfinite(t).all():
        raise InputError(f"t: expected a finite 1-D array of times [s], got shape {t.shape}")
    return t


def step(t, amplitude: float = 1.0, start: float = 0.0) -> np.ndarray:
    """``amplitude`` from ``start`` [s] on, zero before."""
    t = _times(t)
    return np.where(t >= start, float(amplitude), 0.0)


def pulse(t, amplitude: float = 1.0, start: float = 0.0, duration: float = 1.0) -> np.ndarray:
    """Rectangular pulse: ``amplitude`` for ``start <= t < start + duration``.

    This is the seed's "impulse" of a given duration (e.g. the 5-s angular-acceleration impulse
    of its Figure 30).
    """
    duration = validation.positive(duration, "duration")
    t = _times(t)
    return np.where((t >= start) & (t < start + duration), float(amplitude), 0.0)


def doublet(t, amplitude: float = 1.0, start: float = 0.0, duration: float = 2.0) -> np.ndarray:
    """Doublet of total length ``duration`` [s]: +amplitude for the first half, -amplitude for the second.

    The seed's "10-second doublet" (Figure 31) is ``duration=10``: two 5-s lobes, matching its
    5-s impulse; likewise 40 s for the otolith (Figure 33) and 8 s for the seat (Figure 37).
    """
    duration = validation.positive(duration, "duration")
    half = duration / 2.0
    return pulse(t, amplitude, start, half) - pulse(t, amplitude, start + half, half)


def sine(t, amplitude: float = 1.0, frequency_rad_s: float = 1.0, phase_rad: float = 0.0) -> np.ndarray:
    """``amplitude * sin(frequency_rad_s * t + phase_rad)``."""
    frequency_rad_s = validation.positive(frequency_rad_s, "frequency_rad_s")
    return float(amplitude) * np.sin(frequency_rad_s * _times(t) + phase_rad)


def sweep(t, amplitude: float = 1.0, start_rad_s: float = 0.1, end_rad_s: float = 10.0,
          logarithmic: bool = True) -> np.ndarray:
    """Frequency sweep from ``start_rad_s`` at ``t[0]`` to ``end_rad_s`` at ``t[-1]``.

    The phase is the integral of the instantaneous frequency, so the sweep is continuous;
    ``logarithmic`` spends equal time per decade (exponential chirp), else the frequency is linear
    in time.
    """
    w0 = validation.positive(start_rad_s, "start_rad_s")
    w1 = validation.positive(end_rad_s, "end_rad_s")
    t = _times(t)
    tau = t - t[0]
    span = max(float(tau[-1]), np.finfo(float).tiny)
    if logarithmic and w1 != w0:
        k = np.log(w1 / w0) / span
        phase = w0 * np.expm1(k * tau) / k
    else:
        phase = w0 * tau + 0.5 * (w1 - w0) / span * tau**2
    return float(amplitude) * np.sin(phase)
