"""Motion at the pilot's head: the common currency of every part of the toolkit."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cueing import validation

#: Standard gravity [m/s^2] (ISO 80000-3).
STANDARD_GRAVITY = 9.80665
#: Largest plausible specific-force component at the pilot's head [m/s^2] (50 g) and
#: angular-velocity component [rad/s]. Beyond them a sample is not motion but garbage (a corrupt
#: packet, a unit error, a diverged model): a fighter pulls 9 g, an ejection seat about 20 g, and a
#: spinning aircraft turns at a few rad/s. A motion file is rejected beyond them, the filters' real-
#: time ``step`` takes such a sample as invalid, and the motion server drops such a packet.
MAX_SPECIFIC_FORCE = 50.0 * STANDARD_GRAVITY
MAX_ANGULAR_VELOCITY = 50.0
#: Largest plausible angular-acceleration component [rad/s^2] of a motion file's optional
#: columns: 50 rad/s reached in 50 ms (a log in deg/s^2, or a corrupt cell of 1e6, passed and
#: was scored at a cost of 9e15).
MAX_ANGULAR_ACCELERATION = 1000.0


@dataclass(frozen=True, eq=False)
class HeadMotion:
    """Specific force and angular motion at the pilot's head, in head axes, over a uniform time base.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times [s], strictly increasing and uniform.
    specific_force : array_like, shape (T, 3)
        Specific force f = a - g [m/s^2] in head axes (x forward, y right, z down). Sitting still
        upright, f = (0, 0, -9.80665).
    angular_velocity : array_like, shape (T, 3)
        Head angular velocity [rad/s] about the head axes (roll p, pitch q, yaw r rates).
    angular_acceleration : array_like, shape (T, 3), optional
        Angular acceleration [rad/s^2]; derived from ``angular_velocity`` by central differences
        (``numpy.gradient``: second order inside, first order at the two ends) when not given.

    Attributes
    ----------
    dt : float
        Sample time [s].

    Raises
    ------
    InputError
        Wrong shapes, NaN or inf samples, time not strictly increasing or not uniform. (Any finite
        size is accepted: the felt motion of a platform trajectory that leaves its envelope may
        be absurd, and is scored as such. Motion read from a file is held to
        :data:`MAX_SPECIFIC_FORCE` and :data:`MAX_ANGULAR_VELOCITY`: :func:`cueing.io.read_motion`.)
    """

    t: np.ndarray
    specific_force: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray | None = None
    dt: float = field(init=False)

    def __post_init__(self):
        t, dt = validation.time_base(self.t, "t")
        n = t.size
        f = validation.signal(self.specific_force, n, 3, "specific_force")
        w = validation.signal(self.angular_velocity, n, 3, "angular_velocity")
        if self.angular_acceleration is None:
            alpha = np.gradient(w, dt, axis=0)
        else:
            alpha = validation.signal(self.angular_acceleration, n, 3, "angular_acceleration")
        for name, value in (("t", t), ("specific_force", f), ("angular_velocity", w),
                            ("angular_acceleration", alpha), ("dt", dt)):
            if isinstance(value, np.ndarray):
                if value.flags.writeable and value is getattr(self, name):
                    value = value.copy()  # the caller's own array: freeze a copy, not theirs
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return self.t.size

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def at_rest(cls, t) -> "HeadMotion":
        """Sitting still upright for the samples ``t``: f = (0, 0, -g), no rotation."""
        t = np.asarray(t, dtype=float)
        f = np.zeros((t.size, 3))
        f[:, 2] = -STANDARD_GRAVITY
        return cls(t, f, np.zeros((t.size, 3)), np.zeros((t.size, 3)))
