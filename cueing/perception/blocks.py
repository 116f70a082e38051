"""The shared building blocks of every sensor model: an LTI part, a pure delay and a threshold.

Each sensor model of Gum 1973 is "linear dynamics -> central delay -> threshold" (Figures 9, 10,
15, 16). The linear dynamics are written once per model as a continuous ``control.StateSpace``
(physical states, named inputs and outputs); :class:`LinearPart` simulates it fast and exactly
enough for whole maneuvers, and :class:`Delay` and :class:`Threshold` are the memoryless and
time-shift elements that follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import control
import numpy as np
from scipy import signal as sps

from cueing import validation
from cueing.errors import InputError


def _trimmed(num: np.ndarray) -> np.ndarray:
    """Drop leading numerator coefficients that are round-off (ss2tf leaves ~1e-16 s^n terms)."""
    scale = np.max(np.abs(num)) if num.size else 0.0
    if scale == 0.0:
        return np.zeros(1)
    nonzero = np.flatnonzero(np.abs(num) > 1e-12 * scale)
    return num[nonzero[0]:]


@lru_cache(maxsize=512)
def _path_sos(a: bytes, b: bytes, c: bytes, d: bytes, shape: tuple, dt: float):
    """Second-order sections, per (output, input) path, of the Tustin discretisation of a
    continuous state-space system given as raw bytes (hashable for the cache)."""
    n, m, p = shape
    A = np.frombuffer(a).reshape(n, n)
    B = np.frombuffer(b).reshape(n, m)
    C = np.frombuffer(c).reshape(p, n)
    D = np.frombuffer(d).reshape(p, m)
    paths = {}
    for j in range(m):
        if n == 0:
            nums, den = D[:, j:j + 1], np.ones(1)
        else:
            nums, den = sps.ss2tf(A, B, C, D, input=j)
        for i in range(p):
            num = _trimmed(np.atleast_1d(nums[i]))
            if not np.any(num):
                continue
            z = np.roots(num)
            poles = np.roots(den)
            k = num[0] / den[0]
            zd, pd, kd = sps.bilinear_zpk(z, poles, k, fs=1.0 / dt)
            sos = sps.zpk2sos(zd, pd, kd)
            zi = sps.sosfilt_zi(sos)
            paths[(i, j)] = (sos, zi)
    return paths


class LinearPart:
    """A continuous MIMO LTI system simulated on uniform samples.

    Parameters
    ----------
    system : control.StateSpace
        Continuous-time model with named inputs and outputs.

    Notes
    -----
    Each (output, input) path is discretised with the bilinear (Tustin) transform in pole-zero
    form and run as second-order sections (``scipy.signal.sosfilt``), vectorised over time.
    Tustin maps a series of blocks to the series of their maps, keeps stable poles stable and is
    second-order accurate for sampled smooth inputs; the pole-zero form keeps the slow canal
    poles (0.033 and 0.0625 rad/s, i.e. z within 1e-3 of 1 at 100 Hz) well conditioned where a
    polynomial form would not. The discretisation is cached per sample time.

    By default every path starts in the steady state of the first input sample: the sensors are
    adapted to the motion they start in (a pilot sitting still is not "surprised" by 1 g).
    """

    def __init__(self, system: control.StateSpace):
        if not isinstance(system, control.StateSpace) or not system.isctime():
            raise InputError(f"system: expected a continuous control.StateSpace, got {system!r}")
        self.system = system
        self.input_names = list(system.input_labels)
        self.output_names = list(system.output_labels)
        A, B, C, D = (np.ascontiguousarray(np.asarray(x, dtype=float)) for x in
                      (system.A, system.B, system.C, system.D))
        self._key = (A.tobytes(), B.tobytes(), C.tobytes(), D.tobytes(),
                     (A.shape[0], B.shape[1], C.shape[0]))

    def paths(self, dt: float) -> dict:
        """``{(output index, input index): (sos, zi)}`` of the nonzero paths at sample time ``dt``."""
        return _path_sos(*self._key, float(dt))

    def simulate(self, u: np.ndarray, dt: float, outputs=None, steady_start: bool = True,
                 initial=None) -> np.ndarray:
        """Outputs for the inputs ``u``.

        Parameters
        ----------
        u : ndarray, shape (T, m)
            Inputs, one column per input in ``input_names`` order (already validated).
        dt : float
            Sample time [s].
        outputs : sequence of str, optional
            Output names to compute (default all), in the order wanted.
        steady_start : bool
            Start every path at the steady state of ``initial`` (default) or at rest (zero state).
        initial : array_like, shape (m,), optional
            The constant input of the steady past; default ``u[0]``. An acceleration input's
            steady past is 0 (constant velocity), whatever its first sample.

        Returns
        -------
        ndarray, shape (T, len(outputs))
        """
        names = self.output_names if outputs is None else list(outputs)
        index = [self.output_names.index(name) for name in names]
        paths = self.paths(dt)
        past = u[0] if initial is None else np.asarray(initial, dtype=float)
        y = np.zeros((u.shape[0], len(index)))
        for col, i in enumerate(index):
            for j in range(u.shape[1]):
                entry = paths.get((i, j))
                if entry is None:
                    continue
                uj = u[:, j]
                if steady_start:
                    if past[j] == 0.0 and not uj.any():
                        continue  # at rest and staying there; a steady past of its own decays
                    sos, zi = entry
                    # sosfilt wants writable buffers; the cached sections are never modified.
                    y[:, col] += sps.sosfilt(sos, uj, zi=zi * past[j])[0]
                else:
                    y[:, col] += sps.sosfilt(entry[0], uj)
        return y


@dataclass(frozen=True)
class Delay:
    """Pure time delay ``y(t) = x(t - seconds)``, linearly interpolated between samples.

    Before the first sample the signal is held at its first value (the same steady past that
    :class:`LinearPart` assumes).
    """

    seconds: float

    def __post_init__(self):
        validation.positive(self.seconds, "delay", allow_zero=True)

    def apply(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Delay ``x`` of shape (T,) or (T, n) sampled every ``dt`` [s]."""
        if self.seconds == 0.0:
            return x
        shift = self.seconds / dt
        if abs(shift - round(shift)) < 1e-9:
            shift = float(round(shift))  # 0.3 / 0.1 is 2.9999999999999996
        whole = int(np.floor(shift))
        frac = shift - whole
        x2 = x.reshape(x.shape[0], -1)
        padded = np.concatenate([np.repeat(x2[:1], whole + 1, axis=0), x2], axis=0)
        n = x.shape[0]
        # padded[k + whole + 1] = x[k]; y[k] = x(k - shift) = (1-frac) x[k-whole] + frac x[k-whole-1]
        y = (1.0 - frac) * padded[1:n + 1] + frac * padded[0:n]
        return y.reshape(x.shape)


@dataclass(frozen=True)
class Threshold:
    """Dead zone: what a sensor passes on of a signal beyond its threshold.

    ``y = x - upper`` for ``x > upper``, ``y = x + lower`` for ``x < -lower``, else 0, with
    ``upper`` and ``lower`` the (non-negative) thresholds for positive and negative signals
    (equal for the vestibular models; the seat's "offset threshold favouring stressing" has
    ``upper < lower``, Gum 1973 Figure 16).

    Notes
    -----
    Gum 1973 names the element "threshold nonlinearity" without its shape; the dead zone is the
    usual form (Young & Oman), continuous, and keeps a supra-threshold cue's slope at 1.
    """

    upper: float
    lower: float | None = None

    def __post_init__(self):
        validation.positive(self.upper, "threshold", allow_zero=True)
        if self.lower is None:
            object.__setattr__(self, "lower", float(self.upper))
        validation.positive(self.lower, "threshold (negative side)", allow_zero=True)

    def apply(self, x: np.ndarray) -> np.ndarray:
        if self.upper == 0.0 and self.lower == 0.0:
            return x
        return np.where(x > self.upper, x - self.upper, np.where(x < -self.lower, x + self.lower, 0.0))


def velocity_input(system: control.StateSpace, inputs: list[str]) -> control.StateSpace:
    """The same system driven by the integrals of some of its inputs (rate instead of acceleration).

    For an input ``alpha = d(omega)/dt`` with ``D[:, j] = 0`` the substitution
    ``z = x - B_j omega`` gives ``z' = A z + A B_j omega`` and ``y = C z + C B_j omega``: the
    transfer function from ``omega`` is ``s`` times the one from ``alpha``, realised without
    differentiating anything.

    Parameters
    ----------
    system : control.StateSpace
    inputs : list of str
        Names of the acceleration inputs to replace by their integrals; each needs a zero
        column in D. The new inputs keep the order and are renamed by the caller if wanted.
    """
    A, B, C, D = (np.array(x, dtype=float) for x in (system.A, system.B, system.C, system.D))
    labels = list(system.input_labels)
    for name in inputs:
        j = labels.index(name)
        if np.any(D[:, j]):
            raise InputError(f"inputs: {name!r} has a direct feedthrough; its rate form would be improper")
        bj = B[:, j].copy()
        B[:, j] = A @ bj
        D[:, j] = C @ bj
    return control.StateSpace(A, B, C, D, inputs=labels, outputs=list(system.output_labels))
