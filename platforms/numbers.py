"""Arrays of numbers from user input: the one conversion both packages use.

NumPy converts more than numbers to float: booleans (to 0 and 1), text (``"0.01"``), and dates and
time deltas (to counts of their unit: a pandas time index in nanoseconds since 1970 became
1.7e18 "seconds"). Each of those is refused here by name; ``cueing`` uses the same function
(:mod:`cueing.validation`).
"""

from __future__ import annotations

import datetime
import reprlib

import numpy as np

from platforms.errors import InputError

#: What ``float`` takes but a number given by a user must not be: ``"0.5"`` or ``True`` (in a TOML
#: file, a typo).
NOT_NUMBERS = (str, bytes, bool, np.bool_)
#: The types of a real number (a bool is an int, and is excepted: :func:`is_real`).
_REAL_TYPES = (int, float, np.integer, np.floating)

#: NumPy kinds taken as numbers: signed and unsigned integers, floats, and objects (Python
#: integers beyond int64, Fractions: ``float`` decides).
NUMBER_KINDS = "iufO"

_KIND_NAMES = {"b": "booleans", "U": "text", "S": "bytes", "M": "dates", "m": "time deltas", "c": "complex numbers"}
_KIND_NAME = {"b": "a boolean", "U": "text", "S": "bytes", "M": "a date", "m": "a time delta", "c": "a complex number"}
#: Elements of an object array that are no numbers, though ``float`` takes some of them (a pandas
#: text or nullable-boolean column arrives as an object array).
_NOT_NUMBER_ELEMENTS = {str: "U", bytes: "S", bool: "b", np.bool_: "b", datetime.date: "M", np.datetime64: "M",
                        datetime.timedelta: "m", np.timedelta64: "m", complex: "c"}
#: What a date or a time delta is to become instead: seconds from the first sample.
_TIME_HINT = " (times as seconds from the start: (t - t[0]) / np.timedelta64(1, 's'))"


def is_real(value) -> bool:
    """``value`` is one real number: a Python or NumPy integer or float, not a bool."""
    return isinstance(value, _REAL_TYPES) and not isinstance(value, bool)


def float_array(value, name: str, expected: str, copy: bool = False) -> np.ndarray:
    """``value`` as a float64 array, else an InputError ``"<name>: expected <expected>, got ..."``.

    Parameters
    ----------
    value : array_like
        Numbers (any shape: the caller checks it).
    name : str
        The argument's name in the message.
    expected : str
        What it should hold, e.g. ``"an array of times [s]"``.
    copy : bool
        Always a fresh array (one the caller may own), not a view of ``value`` when it is already
        float64.

    Raises
    ------
    InputError
        ``value`` does not convert to float, or it holds booleans, text, bytes, dates, time deltas
        or complex numbers, which NumPy would convert.
    """
    try:
        raw = np.asarray(value)
        kind = raw.dtype.kind
        if kind == "O":  # the kind of its first element that is no number, if any
            kind = next((k for v in raw.flat for cls, k in _NOT_NUMBER_ELEMENTS.items() if isinstance(v, cls)), "O")
        if kind in NUMBER_KINDS:
            return np.array(raw, dtype=float) if copy else np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int no float holds
        raise InputError(f"{name}: expected {expected}, got {reprlib.repr(value)}") from None
    described = (_KIND_NAME if raw.ndim == 0 else _KIND_NAMES).get(kind, f"an array of {raw.dtype}")
    hint = _TIME_HINT if kind in "Mm" else ""
    raise InputError(f"{name}: expected {expected}, got {described}{hint}: {reprlib.repr(value)}")
