"""One-sample kernels of the real-time step, in C where a compiler is at hand.

:meth:`SafetyLimiter.step <cueing.washout.limiter.SafetyLimiter.step>` and
:meth:`ClassicalWashout.step <cueing.washout.classical.ClassicalWashout.step>` run one sample in
plain Python floats. Two pieces of that were about a third of the classical step's time: the
limiter's leg lengths and admissibility test, and the residual seat's felt force at the head.
Compiled, the step on the 737 turbulence took a median of 21-24 us against 33-35 us, a 99th
percentile of 39-48 us against 52-70 us (``benchmarks/bench_classical.py``, 7-8 runs of each in
turn, December 2026; the target is 50 us). ``kernels.c`` holds the same arithmetic, built once per
machine with the system's C compiler (:func:`~cueing.washout.compiler.shared_library`), called
through ctypes on buffers that the caller keeps; without a compiler, if the build fails, or if the
built kernels do not give the Python's doubles on fixed inputs (a compiler that fuses
multiply-adds or assumes fast math), the Python runs. The two give the same doubles (the same
operations in the same order, no fused multiply-add, the C library's sin, cos and sqrt that
Python's ``math`` calls; tested), so a compiled step still equals ``run`` bit for bit.
"""

from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path

import numpy as np

from cueing.washout.compiler import shared_library

_SOURCE = Path(__file__).with_name("kernels.c")
#: No fused multiply-add, and no sin/cos pair merged into one sincos call: the C must round as
#: the Python does.
_FLAGS = ("-O2", "-ffp-contract=off", "-fno-builtin-sin", "-fno-builtin-cos", "-fno-builtin-asin")
#: :func:`elementwise`'s functions: cueing_libm's index, NumPy's function.
_LIBM = {"asin": (0, np.arcsin), "sin": (1, np.sin), "cos": (2, np.cos)}
_DOUBLES = ctypes.POINTER(ctypes.c_double)

#: Length of the limiter kernel's in/out buffer (q, L, v in; Ld, its speeds out).
LIMITER_IO = 30


@functools.lru_cache(maxsize=1)
def _library():
    """The compiled kernels (a ctypes library), or None."""
    path = shared_library(_SOURCE, _FLAGS)
    if path is None:
        return None
    try:
        library = ctypes.CDLL(str(path))
        limiter, felt, libm = library.cueing_limiter_legs, library.cueing_felt_backward, library.cueing_libm
    except (OSError, AttributeError):  # a library that cannot be loaded
        return None
    libm.restype = None
    libm.argtypes = [ctypes.c_int, ctypes.c_long, _DOUBLES, _DOUBLES]
    # No argtypes: the callers pass ctypes arrays and c_double values, which ctypes then hands over
    # without a per-call conversion (about 1 us of a 2-us call).
    limiter.restype = ctypes.c_int
    felt.restype = None
    return library if _agrees(library) else None


def _agrees(library) -> bool:
    """Whether the built kernels give the Python's doubles on fixed inputs: a compiler that
    contracts to FMA or assumes fast math (``CC=icx`` does by default) does not, and then the
    Python runs."""
    from cueing.felt_motion import felt_backward_sample  # here: not needed to load the rest
    from cueing.motion import STANDARD_GRAVITY

    x = [0.3, -0.7, 0.9999, -0.0, 1e-9]
    y = (ctypes.c_double * len(x))()
    for which, name in enumerate(("asin", "sin", "cos")):
        library.cueing_libm(which, len(x), (ctypes.c_double * len(x))(*x), y)
        if y[:] != [getattr(math, name)(v) for v in x]:
            return False
    poses = [0.01, -0.02, 0.03, 0.04, -0.05, 0.06, 0.02, -0.01, 0.05, 0.07, -0.03, 0.02,
             0.04, 0.01, 0.06, 0.09, -0.02, -0.01]
    dt, g, head = 0.01, STANDARD_GRAVITY, [0.1, -0.2, -1.1]
    f = (ctypes.c_double * 3)()
    library.cueing_felt_backward(doubles(poses), ctypes.c_double(dt), ctypes.c_double(g), doubles(head), f)
    return f[:] == list(felt_backward_sample(poses[:6], poses[6:12], poses[12:], dt, head))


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


def elementwise(name: str, x) -> np.ndarray:
    """``name`` ("asin", "sin" or "cos") of each element of ``x`` [rad or -]: the C library's
    where the kernels are compiled, else NumPy's; :func:`one_sample` gives the same doubles.

    NumPy's loops may differ from the C library's in the last bit (a SIMD loop where the CPU has
    one), so a filter whose ``run`` takes NumPy's must take NumPy's in ``step`` too, at about
    0.35 us a call against 0.08 us for ``math``'s.
    """
    which, numpy_function = _LIBM[name]
    library = _library()
    x = np.asarray(x, dtype=float)
    if library is None:
        return numpy_function(x)
    flat = np.ascontiguousarray(x.ravel())
    y = np.empty_like(flat)
    library.cueing_libm(which, flat.size, flat.ctypes.data_as(_DOUBLES), y.ctypes.data_as(_DOUBLES))
    return y.reshape(x.shape)


def one_sample(name: str):
    """The function of one float that gives :func:`elementwise`'s doubles: ``math``'s (the C
    library's) where the kernels are compiled, else NumPy's on one element."""
    if _library() is not None:
        return getattr(math, name)
    numpy_function = _LIBM[name][1]
    return lambda x: float(numpy_function(x))
