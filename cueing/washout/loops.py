"""The classical washout's per-sample loops, in C where a compiler is at hand.

Three loops carry state from one sample to the next, so NumPy cannot vectorise them:

- :func:`spring`: a stiffening channel's 2nd-order high-pass, ``x'' = h - 2 zeta w x' - w^2 x``
  with ``w = hp_omega sqrt(1 + (x / e)^2)``, by the trapezoidal rule with ``w`` taken at the
  position a sample before (the input given as per-sample impulses);
- :func:`rate_limited`: the tilt following its target within the rate limit;
- :func:`smooth_limited`: the same within the rate and the acceleration limits.

As plain Python they took about 17 ms a spring channel and 15-20 ms a smooth tilt axis over a tune
candidate's 52,000 samples: with three stiffening channels and the acceleration limit, about 40 %
of the candidate's time. ``loops.c`` holds the same loops, built once per machine with the system's
C compiler (:func:`~cueing.washout.compiler.shared_library`); without one, or if the build fails,
the Python loops run. The two give the same doubles (the same operations in the same order, no
fused multiply-add; tested), so ``ClassicalWashout.step``, which runs one sample in Python, equals
``run`` bit for bit either way. Each loop takes its constants, its state (returned updated) and
its inputs.
"""

from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path

import numpy as np

from cueing.washout.compiler import shared_library

_SOURCE = Path(__file__).with_name("loops.c")
#: No fused multiply-add, so that the C loops round as the Python ones do.
_FLAGS = ("-O2", "-ffp-contract=off")
_DOUBLES = ctypes.POINTER(ctypes.c_double)
#: C function -> number of constants.
_FUNCTIONS = {"cueing_spring": 5, "cueing_rate_limited": 1, "cueing_smooth_limited": 4}


@functools.lru_cache(maxsize=1)
def _library() -> dict | None:
    """The compiled loops ({C name: ctypes function}), or None."""
    path = shared_library(_SOURCE, _FLAGS)
    if path is None:
        return None
    try:
        library = ctypes.CDLL(str(path))
        functions = {name: getattr(library, name) for name in _FUNCTIONS}
    except (OSError, AttributeError):  # a library that cannot be loaded
        return None
    for name, constants in _FUNCTIONS.items():
        functions[name].restype = None
        functions[name].argtypes = [_DOUBLES, ctypes.c_long, _DOUBLES, _DOUBLES] + [ctypes.c_double] * constants
    return functions


def compiled() -> bool:
    """Whether the loops run compiled here."""
    return _library() is not None


def spring_python(constants: tuple, state: tuple, impulses) -> tuple[list, tuple]:
    """The spring in Python: positions after each impulse, and the new ``(x, v)``.

    ``constants`` = ``(a, stiff_0, stiff_per_x2, two_zeta, two_over_a)``: the half step ``a``
    [s], ``(hp_omega a)^2``, that over ``e^2`` [1/m^2 or 1/rad^2], ``2 hp_zeta`` and ``2 / a``
    [1/s].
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


def rate_limited_python(constants: tuple, state: tuple, targets) -> tuple[list, tuple]:
    """The rate-limited tilt in Python: angles [rad] after each target, and the new
    ``(angle, step)``; ``constants`` = ``(max_step,)``, the rate limit times dt [rad]."""
    (max_step,) = constants
    angle, step = state
    out = []
    append = out.append
    for target in targets:
        # Clamp written out: builtins min/max cost twice as much in this hot loop.
        delta = target - angle
        if delta > max_step:
            delta = max_step
        elif delta < -max_step:
            delta = -max_step
        angle += delta
        append(angle)
    return out, (angle, step)


def smooth_limited_python(constants: tuple, state: tuple, targets) -> tuple[list, tuple]:
    """The tilt within the rate and acceleration limits in Python: angles [rad] after each
    target, and the new ``(angle, step)`` (step: the rate times dt [rad]).

    Each sample the step moves by at most ``q = a dt^2`` towards the largest step that still
    stops at the target, at most ``step_max`` (the rate limit times dt) and no more than the error
    left. Braking from step s by q a sample covers ``s^2 / (2 q) + s / 2``; the largest s that
    stops within the error e is therefore ``q (sqrt(1/4 + 2 e / q) - 1/2)``. ``constants`` =
    ``(step_max, q, 2 / q, far)``, ``far`` the error beyond which the full step still stops in time.
    """
    step_max, q, two_over_q, far = constants
    sqrt = math.sqrt
    angle, step = state
    out = []
    append = out.append
    for target in targets:
        error = target - angle
        if error >= 0.0:
            if error >= far:
                wanted = step_max
            else:
                wanted = q * (sqrt(0.25 + two_over_q * error) - 0.5)
                if wanted > error:
                    wanted = error
        elif error <= -far:
            wanted = -step_max
        else:
            wanted = -q * (sqrt(0.25 - two_over_q * error) - 0.5)
            if wanted < error:
                wanted = error
        change = wanted - step
        if change > q:
            step += q
        elif change < -q:
            step -= q
        else:
            step = wanted
        angle += step
        append(angle)
    return out, (angle, step)


def _run(name: str, python, constants: tuple, state: tuple, inputs) -> tuple[np.ndarray, tuple]:
    """Loop ``name`` over a whole array of inputs, compiled where it can be, else ``python``."""
    functions = _library()
    inputs = np.ascontiguousarray(inputs, dtype=float)
    if functions is None:
        out, state = python(constants, state, inputs.tolist())
        return np.array(out), state
    out = np.empty_like(inputs)
    held = (ctypes.c_double * len(state))(*state)
    functions[name](inputs.ctypes.data_as(_DOUBLES), len(inputs), out.ctypes.data_as(_DOUBLES), held, *constants)
    return out, tuple(held)


def spring(constants: tuple, state: tuple, impulses) -> tuple[np.ndarray, tuple]:
    """:func:`spring_python` over a whole maneuver, compiled where it can be."""
    return _run("cueing_spring", spring_python, constants, state, impulses)


def rate_limited(constants: tuple, state: tuple, targets) -> tuple[np.ndarray, tuple]:
    """:func:`rate_limited_python` over a whole maneuver, compiled where it can be."""
    return _run("cueing_rate_limited", rate_limited_python, constants, state, targets)


def smooth_limited(constants: tuple, state: tuple, targets) -> tuple[np.ndarray, tuple]:
    """:func:`smooth_limited_python` over a whole maneuver, compiled where it can be."""
    return _run("cueing_smooth_limited", smooth_limited_python, constants, state, targets)
