"""The stiffening washout channel's spring loop, in C where a compiler is at hand.

``x'' = h - 2 zeta w x' - w^2 x`` with ``w = hp_omega sqrt(1 + (x / e)^2)``, by the trapezoidal
rule with ``w`` taken at the position a sample before (:class:`~cueing.washout.ClassicalWashout`
gives the input as per-sample impulses and holds the constants). The loop is sequential in its
samples, so NumPy cannot vectorise it: as plain Python it took about 17 ms a channel over a tune
candidate's 52,000 samples, a fifth of the candidate's time with three stiffening channels.
``spring.c`` is the same loop, built once per machine with the system's C compiler
(:func:`~cueing.washout.compiler.shared_library`); without one, or if the build fails, the
Python loop runs. The two give the same doubles (the same operations in the same order, no fused
multiply-add; tested), so ``ClassicalWashout.step``, which runs one sample in Python, equals
``run`` bit for bit either way.
"""

from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path

import numpy as np

from cueing.washout.compiler import shared_library

_SOURCE = Path(__file__).with_name("spring.c")
#: No fused multiply-add, so that the C loop rounds as the Python one does.
_FLAGS = ("-O2", "-ffp-contract=off")
_DOUBLES = ctypes.POINTER(ctypes.c_double)


@functools.lru_cache(maxsize=1)
def _library():
    """The compiled loop (ctypes function), or None."""
    path = shared_library(_SOURCE, _FLAGS)
    if path is None:
        return None
    try:
        function = ctypes.CDLL(str(path)).cueing_spring_track
    except (OSError, AttributeError):  # a library that cannot be loaded
        return None
    function.restype = None
    function.argtypes = [_DOUBLES, ctypes.c_long, _DOUBLES, _DOUBLES] + [ctypes.c_double] * 5
    return function


def compiled() -> bool:
    """Whether the loop runs compiled here."""
    return _library() is not None


def track_python(constants: tuple, state: tuple, impulses) -> tuple[list, tuple]:
    """The loop in Python: positions after each impulse, and the new ``(x, v)`` state.

    ``constants`` = ``(a, stiff_0, stiff_per_x2, two_zeta, two_over_a)``: the half step ``a``
    [s], ``(hp_omega a)^2``, that over ``e^2`` [1/m^2], ``2 hp_zeta`` and ``2 / a`` [1/s].
    """
    a, stiff_0, stiff_per_x2, two_zeta, two_over_a = constants
    sqrt = math.sqrt
    x, v = state
    out = []
    append = out.append
    for impulse in impulses:
        stiff = stiff_0 + stiff_per_x2 * x * x
        damp = two_zeta * sqrt(stiff)
        v1 = (v * (1.0 - damp - stiff) + impulse - two_over_a * stiff * x) / (1.0 + damp + stiff)
        x += a * (v + v1)
        v = v1
        append(x)
    return out, (x, v)


def track(constants: tuple, state: tuple, impulses: np.ndarray) -> tuple[np.ndarray, tuple]:
    """:func:`track_python` over a whole array of impulses, compiled where it can be."""
    function = _library()
    impulses = np.ascontiguousarray(impulses, dtype=float)
    if function is None:
        out, state = track_python(constants, state, impulses.tolist())
        return np.array(out), state
    out = np.empty_like(impulses)
    xv = (ctypes.c_double * 2)(*state)
    function(impulses.ctypes.data_as(_DOUBLES), len(impulses), out.ctypes.data_as(_DOUBLES), xv, *constants)
    return out, (xv[0], xv[1])
