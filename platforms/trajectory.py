"""Platform pose trajectories on a uniform time base.

A :class:`PoseTrajectory` is what a washout filter hands to a motion platform: the pose of the
moving platform frame relative to its neutral pose, sampled uniformly in time, with its first and
second time derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from platforms.errors import InputError
from platforms.numbers import float_array, is_real

__all__ = ["PoseTrajectory", "POSE_NAMES"]

#: Names of the six pose components, in order, with their units.
POSE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")

#: Relative tolerance on the sample spacing for ``t`` to count as uniform.
UNIFORM_RTOL = 1e-6


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _as_signal(value, name: str, n: int, T: int | None) -> np.ndarray:
    """``value`` as a finite float array of shape ``(T, n)``, or an InputError naming ``name``."""
    a = float_array(value, name, f"a numeric array of shape (T, {n})", copy=True)  # the trajectory owns its data
    if a.ndim != 2 or a.shape[1] != n or (T is not None and a.shape[0] != T):
        rows = "T" if T is None else str(T)
        raise InputError(f"{name}: expected shape ({rows}, {n}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a))[0, 0])
        raise InputError(f"{name}: expected finite values, got a non-finite value at sample {k}")
    return a


@dataclass(frozen=True, eq=False)
class PoseTrajectory:
    """A platform pose trajectory sampled on a uniform time base.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times [s], strictly increasing and uniformly spaced (relative tolerance
        ``UNIFORM_RTOL`` = 1e-6 on the spacing), ``T >= 2``.
    pose : array_like, shape (T, 6)
        Pose ``[x, y, z, roll, pitch, yaw]`` [m, m, m, rad, rad, rad] of the moving platform frame
        relative to its neutral pose, expressed in the base frame (x forward, y right, z down);
        Euler angles in ZYX order, ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
    velocity : array_like, shape (T, 6), optional
        Time derivative of ``pose`` [m/s, rad/s] (Euler-angle *rates*, not the angular velocity).
        Derived with :func:`numpy.gradient` on the uniform time base when omitted.
    acceleration : array_like, shape (T, 6), optional
        Second time derivative of ``pose`` [m/s^2, rad/s^2]. Derived with :func:`numpy.gradient`
        of ``velocity`` when omitted: a five-point stencil, whose error on a sinusoid's
        acceleration is (omega dt)^2 / 3 inside (4 times the three-point second difference's), first
        order at the two ends, and which reads a sample-to-sample alternation as no acceleration
        (the envelope check's second difference does see it). Pass analytic derivatives when they
        are known.

    Attributes
    ----------
    dt : float
        Sample time [s], ``(t[-1] - t[0]) / (T - 1)``.

    Raises
    ------
    InputError
        On a wrong shape, a non-finite value, fewer than two samples, or a time base that is not
        strictly increasing and uniform.

    Notes
    -----
    Derived derivatives use second-order one-sided differences at the ends (``edge_order=2``) when
    ``T >= 3``. The envelope check of :class:`platforms.stewart.StewartPlatform` does not use them:
    it differentiates the *leg lengths* on the time base, which is what the actuators see.
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    dt: float = field(init=False)

    def __post_init__(self):
        t = float_array(self.t, "t", "a numeric array of shape (T,)", copy=True)
        if t.ndim != 1:
            raise InputError(f"t: expected shape (T,), got {t.shape}")
        if t.size < 2:
            raise InputError(f"t: expected at least 2 samples, got {t.size}")
        if not np.all(np.isfinite(t)):
            raise InputError("t: expected finite values, got a non-finite value")
        steps = np.diff(t)
        if not np.all(steps > 0):
            k = int(np.argmax(steps <= 0))
            raise InputError(f"t: expected strictly increasing times, got t[{k + 1}] = {t[k + 1]!r} <= t[{k}] = {t[k]!r}")
        dt = (t[-1] - t[0]) / (t.size - 1)
        worst = int(np.argmax(np.abs(steps - dt)))
        # ... and of the times themselves (Unix-epoch stamps, 1.7e9 s, are 2.4e-7 s apart at most).
        if abs(steps[worst] - dt) > UNIFORM_RTOL * dt + 4.0 * float(np.spacing(np.abs(t).max())):
            raise InputError(f"t: expected a uniform time base (dt = {dt:.6g} s, relative tolerance {UNIFORM_RTOL:g}), "
                             f"got a step of {steps[worst]:.6g} s at sample {worst + 1}")
        T = t.size
        pose = _as_signal(self.pose, "pose", 6, T)
        edge = 2 if T >= 3 else 1
        if self.velocity is None:
            velocity = np.gradient(pose, dt, axis=0, edge_order=edge)
        else:
            velocity = _as_signal(self.velocity, "velocity", 6, T)
        if self.acceleration is None:
            acceleration = np.gradient(velocity, dt, axis=0, edge_order=edge)
        else:
            acceleration = _as_signal(self.acceleration, "acceleration", 6, T)
        for name, value in (("t", t), ("pose", pose), ("velocity", velocity), ("acceleration", acceleration)):
            object.__setattr__(self, name, _readonly(value))
        object.__setattr__(self, "dt", float(dt))

    def __len__(self) -> int:
        return self.t.size

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def from_samples(cls, pose, dt: float, t0: float = 0.0) -> "PoseTrajectory":
        """A trajectory of ``pose`` (T, 6) sampled every ``dt`` [s] from ``t0`` [s]."""
        for name, value in (("dt", dt), ("t0", t0)):  # (a str or None raised numpy's TypeError)
            if not is_real(value):
                raise InputError(f"{name}: expected a number [s], got {value!r}")
        try:
            step, start = float(dt), float(t0)
        except OverflowError:  # an int no float holds
            raise InputError(f"dt, t0: expected numbers a float holds [s], got {dt!r}, {t0!r}") from None
        if not (np.isfinite(step) and step > 0):
            raise InputError(f"dt: expected a positive finite sample time [s], got {dt!r}")
        n = np.shape(pose)[0] if np.ndim(pose) >= 1 else 0
        with np.errstate(over="ignore"):
            t = start + step * np.arange(n)
        if not np.isfinite(t).all():
            raise InputError(f"dt: expected a sample time whose {n} samples from t0 = {t0!r} s are finite times, "
                             f"got {dt!r} s")
        return cls(t, pose)
