"""Checks of user input shared by every public constructor and ``simulate``.

Each raises :class:`~cueing.errors.InputError` with the argument's name, what was expected and
what came, so that a message reads ``"t: expected strictly increasing samples, got t[4] <= t[3]"``.
"""

from __future__ import annotations

import math

import numpy as np

from cueing.errors import InputError
from platforms.numbers import NOT_NUMBERS, float_array

#: Relative tolerance on the spacing of a uniform time base (float round-off of t = k * dt).
UNIFORM_TIME_RTOL = 1e-6
#: Shortest sample time [s] (100 kHz, far above any simulator's rate): the filters divide by its
#: square (a log with dt = 1e-300 s raised ZeroDivisionError in the safety limiter).
MIN_SAMPLE_TIME = 1e-5
#: Longest sample time [s] of a filter or a safety limiter: commands at 10 Hz or more (the server's
#: least rate too). The limiter's guarantee holds between commands one ``dt`` apart: a ``dt`` of 10
#: meant as 10 ms, with the commands sent every 10 ms, let a leg move 5 m a command at 0.5 m/s.
MAX_COMMAND_SAMPLE_TIME = 0.1


def uniform_tolerance(dt: float, t: np.ndarray) -> float:
    """How far [s] a step of a uniform time base ``t`` may stray from its sample time ``dt``: the
    round-off of t = k dt relative to dt, and that of the times themselves (Unix-epoch time
    stamps, about 1.7e9 s, are 2.4e-7 s apart at most: 2.4e-5 of a 100-Hz step)."""
    return UNIFORM_TIME_RTOL * dt + 1e-12 + 4.0 * float(np.spacing(np.abs(t).max()))


def increasing_times(t, name: str = "t", minimum: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``(t, steps)``: ``t`` [s] as a float (T,) array of at least ``minimum`` finite, strictly
    increasing times, and its steps ``np.diff(t)``; else an InputError naming ``name``. What
    :func:`time_base` checks before uniformity (a log's uniformity may be judged otherwise)."""
    t = float_array(t, name, "an array of times [s]")
    if t.ndim != 1:
        raise InputError(f"{name}: expected shape (T,), got {t.shape}")
    if t.size < minimum:
        raise InputError(f"{name}: expected at least {minimum} samples, got {t.size}")
    bad = ~np.isfinite(t)
    if bad.any():
        raise InputError(f"{name}: expected finite times, got {t[bad][0].item()} at index {int(np.argmax(bad))}")
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"{name}: expected strictly increasing samples, got {name}[{k}] = {t[k]!r} "
                         f"<= {name}[{k - 1}] = {t[k - 1]!r}")
    return t, steps


def time_base(t, name: str = "t") -> tuple[np.ndarray, float]:
    """Validate a uniform, strictly increasing time vector.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times [s], at least two samples.
    name : str
        Argument name used in error messages.

    Returns
    -------
    t : ndarray, shape (T,)
        As float64.
    dt : float
        Sample time [s].
    """
    t, steps = increasing_times(t, name)
    dt = float((t[-1] - t[0]) / (t.size - 1))
    if dt < MIN_SAMPLE_TIME:
        raise InputError(f"{name}: expected samples at least {MIN_SAMPLE_TIME:g} s apart (100 kHz), got dt = {dt:.6g} s")
    off = np.abs(steps - dt) > uniform_tolerance(dt, t)
    if off.any():
        k = int(np.argmax(off))
        raise InputError(f"{name}: expected uniform sampling (dt = {dt:.6g} s), got a step of "
                         f"{steps[k]:.6g} s between samples {k} and {k + 1}; resample explicitly")
    return t, dt


def signal(x, n_samples: int, width: int | None, name: str) -> np.ndarray:
    """Validate a time-major signal of ``n_samples`` rows and ``width`` columns (None: 1-D).

    Returns the signal as float64; NaN or inf raise with the first bad sample's index.
    """
    x = float_array(x, name, "numbers")
    expected = (n_samples,) if width is None else (n_samples, width)
    if x.shape != expected:
        shape = "(T,)" if width is None else f"(T, {width})"
        raise InputError(f"{name}: expected shape {shape} with T = {n_samples}, got {x.shape}")
    bad = ~np.isfinite(x)
    if bad.any():
        k = int(np.argmax(bad.reshape(n_samples, -1).any(axis=1)))
        raise InputError(f"{name}: expected finite values, got {x[k].tolist()} at sample {k}")
    return x


def positive(value, name: str, allow_zero: bool = False) -> float:
    """A finite positive (or non-negative) scalar parameter, else InputError (a string or a bool is
    no number here, though ``float`` would take it: a TOML ``gain = "0.5"`` or ``true`` is a typo)."""
    if isinstance(value, NOT_NUMBERS):
        raise InputError(f"{name}: expected a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int no float holds
        raise InputError(f"{name}: expected a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        expected = "a finite value >= 0" if allow_zero else "a finite value > 0"
        raise InputError(f"{name}: expected {expected}, got {value!r}")
    return v


def finite(value, name: str, unit: str) -> float:
    """A finite scalar (not a string or a bool) as a float, else InputError naming ``unit``."""
    if not isinstance(value, NOT_NUMBERS):
        try:
            v = float(value)
        except (TypeError, ValueError, OverflowError):  # OverflowError: an int no float holds
            pass
        else:
            if math.isfinite(v):  # (np.isfinite costs 1 us on a float: a real-time step's)
                return v
    raise InputError(f"{name}: expected a finite number [{unit}], got {value!r}")


def flag(value, name: str) -> bool:
    """``value`` if it is True or False (not 1, "yes" or a NumPy bool), else InputError."""
    if not isinstance(value, bool):
        raise InputError(f"{name}: expected True or False, got {value!r}")
    return value


def whole(value, name: str, minimum: int) -> int:
    """A whole number (a Python or NumPy integer, not a bool) of at least ``minimum``, else InputError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name}: expected a whole number >= {minimum}, got {value!r}")
    return int(value)


def sample_time(dt, name: str = "dt") -> float:
    """A finite sample time [s] of at least :data:`MIN_SAMPLE_TIME`."""
    dt = positive(dt, name)
    if dt < MIN_SAMPLE_TIME:
        raise InputError(f"{name}: expected a sample time of at least {MIN_SAMPLE_TIME:g} s (100 kHz), got {dt!r} s")
    return dt


def command_sample_time(dt, name: str = "dt") -> float:
    """A filter's or a safety limiter's sample time [s]: :func:`sample_time`, and at most
    :data:`MAX_COMMAND_SAMPLE_TIME`."""
    dt = sample_time(dt, name)
    # With the uniform-time tolerance: a 10-Hz log of Unix-epoch stamps averages 0.1 + 3e-10 s.
    if dt > MAX_COMMAND_SAMPLE_TIME * (1.0 + UNIFORM_TIME_RTOL):
        raise InputError(f"{name}: expected a sample time of at most {MAX_COMMAND_SAMPLE_TIME:g} s (commands at "
                         f"{1 / MAX_COMMAND_SAMPLE_TIME:g} Hz or more; a filter steps at its maneuver's sample "
                         f"time), got {dt!r} s (sample times are in seconds: 0.01 for 100 Hz)")
    return dt
