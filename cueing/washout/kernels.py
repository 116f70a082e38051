"""One-sample kernels of the real-time step, in C where a compiler is at hand.

:meth:`SafetyLimiter.step <cueing.washout.limiter.SafetyLimiter.step>` and
:meth:`ClassicalWashout.step <cueing.washout.classical.ClassicalWashout.step>` run one sample in
plain Python floats. Two pieces of that were about a third of the classical step's time: the
limiter's leg lengths and admissibility test, and the residual seat's felt force at the head.
Compiled, the step on the 737 turbulence took a median of 21-22 us against 33-35 us, a 99th
percentile of 39-48 us against 52-60 us (``benchmarks/bench_classical.py``, three runs of each in
turn, December 2026; the target is 50 us). ``kernels.c`` holds the same arithmetic, built once per
machine with the system's C compiler (:func:`~cueing.washout.compiler.shared_library`), called
through ctypes on buffers that the caller keeps; without a compiler, or if the build fails, the
Python runs. The two give the same doubles (the same operations in the same order, no fused
multiply-add, the C library's sin, cos and sqrt that Python's ``math`` calls; tested), so a
compiled step still equals ``run`` bit for bit.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

from cueing.washout.compiler import shared_library

_SOURCE = Path(__file__).with_name("kernels.c")
#: No fused multiply-add, and no sin/cos pair merged into one sincos call: the C must round as
#: the Python does.
_FLAGS = ("-O2", "-ffp-contract=off", "-fno-builtin-sin", "-fno-builtin-cos")

#: Length of the limiter kernel's buffers: constants, and in/out (q, L, v in; Ld, its speeds out).
LIMITER_CONSTANTS, LIMITER_IO = 7, 30


@functools.lru_cache(maxsize=1)
def _library():
    """The compiled kernels (a ctypes library), or None."""
    path = shared_library(_SOURCE, _FLAGS)
    if path is None:
        return None
    try:
        library = ctypes.CDLL(str(path))
        limiter, felt = library.cueing_limiter_legs, library.cueing_felt_backward
    except (OSError, AttributeError):  # a library that cannot be loaded
        return None
    # No argtypes: the callers pass ctypes arrays and c_double values, which ctypes then hands over
    # without a per-call conversion (about 1 us of a 2-us call).
    limiter.restype = ctypes.c_int
    felt.restype = None
    return library


def compiled() -> bool:
    """Whether the kernels run compiled here."""
    return _library() is not None


def limiter_legs():
    """``cueing_limiter_legs(geometry, constants, io) -> int`` (see ``kernels.c``), or None."""
    library = _library()
    return None if library is None else library.cueing_limiter_legs


def felt_backward():
    """``cueing_felt_backward(poses, dt, g, head, f)`` (see ``kernels.c``), or None."""
    library = _library()
    return None if library is None else library.cueing_felt_backward


def doubles(values) -> ctypes.Array:
    """A ctypes array of doubles holding ``values``."""
    values = [float(v) for v in values]
    return (ctypes.c_double * len(values))(*values)
