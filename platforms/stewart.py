"""Stewart (6-6 hexapod) platform: inverse and forward kinematics, Jacobian, envelope check.

Frames and pose
---------------
Base frame and platform frame both use the project's axes, x forward, y right, z down. At the
neutral pose the platform frame is parallel to the base frame with its origin at
``neutral_position`` (in the base frame; negative z, i.e. above the base). A pose is the 6-vector
``q = [x, y, z, roll, pitch, yaw]`` of the platform frame relative to that neutral pose, expressed in
the base frame, with ZYX Euler angles::

    R(q) = Rz(yaw) Ry(pitch) Rx(roll)          (platform frame -> base frame)
    o(q) = neutral_position + [x, y, z]        (platform origin in the base frame)

Leg ``i`` (0-based, ``i = 0..5``) joins base joint ``b_i`` (base frame) to platform joint ``p_i``
(platform frame); its vector and length are ``l_i = o + R p_i - b_i`` and ``L_i = |l_i|``.

Everything is vectorised over time-major pose arrays ``(T, 6)``: no loop over legs or samples.
Internally leg vectors are kept component-major, ``(3, T, 6)`` (component, sample, leg), rather
than ``(T, 6, 3)``: elementwise numpy operations then run over long contiguous blocks instead of a
last axis of length 3, which makes the Jacobian about 3x and the inverse kinematics about 2x faster.
The public :meth:`StewartPlatform.leg_vectors` returns the usual ``(T, 6, 3)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from platforms.errors import InputError, SolverError
from platforms.trajectory import PoseTrajectory

__all__ = [
    "StewartPlatform",
    "EnvelopeReport",
    "Violation",
    "ExcursionLimits",
    "DOF_NAMES",
    "VIOLATION_KINDS",
    "rotation_matrix",
]

#: Names of the six degrees of freedom, in pose order.
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")

#: The kinds of :class:`Violation`.
VIOLATION_KINDS = ("stroke_min", "stroke_max", "speed", "acceleration")

#: Default relative tolerance of the envelope check (see :meth:`StewartPlatform.check`).
ENVELOPE_RTOL = 1e-9

#: Two joints closer than this [m] count as the same joint.
_JOINT_EPS = 1e-6


# --------------------------------------------------------------------------- helpers

def _brief(value) -> str:
    """``value``'s repr, cut to 80 characters (a message names a bad argument, it does not print it)."""
    try:
        text = repr(value)
    except ValueError:  # an int of more digits than Python converts to text (4300)
        return "an integer of more than 4300 digits"
    return text if len(text) <= 80 else text[:77] + "..."


def _as_pose(pose, name: str = "pose") -> tuple[np.ndarray, bool]:
    """``pose`` as a finite float (T, 6) array and whether it was a single (6,) pose."""
    try:
        a = np.asarray(pose, dtype=float)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int no float holds
        raise InputError(f"{name}: expected numbers of shape (6,) or (T, 6), got {_brief(pose)}") from None
    single = a.ndim == 1
    if not ((a.ndim == 1 and a.shape[0] == 6) or (a.ndim == 2 and a.shape[1] == 6)):
        raise InputError(f"{name}: expected shape (6,) or (T, 6), got {a.shape}")
    if single:
        a = a[None, :]
    if not np.isfinite(a).all():  # the method: np.all's dispatch is most of a single pose's check
        k = int(np.argwhere(~np.isfinite(a))[0, 0])
        where = "" if single else f" at sample {k}"
        raise InputError(f"{name}: expected finite values, got a non-finite value{where}")
    return a, single


def _geometry_array(value, name: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{name}: expected a numeric array of shape {shape}, got {value!r}") from exc
    if a.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite values, got {a.tolist()}")
    a.setflags(write=False)
    return a


def _positive(value, name: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{name}: expected a positive number [{unit}], got {value!r}") from exc
    if not (np.isfinite(v) and v > 0):
        raise InputError(f"{name}: expected a positive finite number [{unit}], got {value!r}")
    return v


#: What ``float`` takes but a tolerance must not be (as ``cueing.validation``'s, which platforms
#: does not import).
_NOT_NUMBERS = (str, bytes, bool, np.bool_)


def _relative_tolerance(value, name: str) -> float:
    """A non-negative finite relative tolerance (not a string or a bool), else InputError."""
    if not isinstance(value, _NOT_NUMBERS):
        try:
            v = float(value)
        except (TypeError, ValueError, OverflowError):
            pass
        else:
            if np.isfinite(v) and v >= 0:
                return v
    raise InputError(f"{name}: expected a non-negative relative tolerance, got {value!r}")


def _whole(value, name: str, minimum: int) -> int:
    """A whole number (a Python or NumPy integer, not a bool) of at least ``minimum``, else InputError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name}: expected a whole number >= {minimum}, got {value!r}")
    return int(value)


def rotation_matrix(angles) -> np.ndarray:
    """Rotation matrices ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (platform frame -> base frame).

    Parameters
    ----------
    angles : array_like, shape (3,) or (T, 3)
        ``[roll, pitch, yaw]`` [rad].

    Returns
    -------
    ndarray, shape (3, 3) or (T, 3, 3)
    """
    try:
        a = np.asarray(angles, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"angles: expected numbers of shape (3,) or (T, 3), got {_brief(angles)}") from None
    if not (a.ndim in (1, 2) and a.shape[-1] == 3):
        raise InputError(f"angles: expected shape (3,) or (T, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError("angles: expected finite values, got a non-finite value")
    R = _rotation(a.reshape(-1, 3))
    return R[0] if a.ndim == 1 else R


def _rotation(angles: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(T, 3, 3) ZYX rotation matrices of (T, 3) [roll, pitch, yaw] (into ``out`` if given)."""
    c = np.cos(angles)
    s = np.sin(angles)
    cr, cp, cy = c[:, 0], c[:, 1], c[:, 2]
    sr, sp, sy = s[:, 0], s[:, 1], s[:, 2]
    R = np.empty((angles.shape[0], 3, 3)) if out is None else out
    spsr = sp * sr
    spcr = sp * cr
    R[:, 0, 0] = cy * cp
    R[:, 0, 1] = cy * spsr - sy * cr
    R[:, 0, 2] = cy * spcr + sy * sr
    R[:, 1, 0] = sy * cp
    R[:, 1, 1] = sy * spsr + cy * cr
    R[:, 1, 2] = sy * spcr - cy * sr
    R[:, 2, 0] = -sp
    R[:, 2, 1] = cp * sr
    R[:, 2, 2] = cp * cr
    return R


def _norms(legs: np.ndarray) -> np.ndarray:
    """Leg lengths (T, 6) of component-major leg vectors (3, T, 6)."""
    L = np.square(legs[0])
    L += np.square(legs[1])
    L += np.square(legs[2])
    return np.sqrt(L, out=L)


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contiguous runs of True in each column of a (N, 6) mask.

    Returns ``(leg, start, stop)`` arrays, one entry per run, with ``start`` and ``stop``
    (exclusive) row indices.
    """
    n, m = mask.shape
    padded = np.zeros((m, n + 2), dtype=np.int8)
    padded[:, 1:-1] = mask.T
    d = np.diff(padded, axis=1)  # (m, n + 1)
    leg, start = np.nonzero(d == 1)
    _, stop = np.nonzero(d == -1)
    # np.nonzero walks row-major, so starts and stops pair up in order.
    return leg, start, stop


# --------------------------------------------------------------------------- reports

@dataclass(frozen=True)
class Violation:
    """One envelope violation: a contiguous run of samples of one leg beyond one limit.

    Attributes
    ----------
    leg : int
        Leg index, 0-based (0..5), in the order of the platform's joint arrays.
    kind : str
        ``"stroke_min"``, ``"stroke_max"``, ``"speed"`` or ``"acceleration"``.
    time : float
        Time [s] of the worst sample of the run.
    size : float
        By how much the limit is exceeded at the worst sample, in SI: [m] below ``leg_min`` or above
        ``leg_max``, [m/s] above ``leg_speed_max``, [m/s^2] above ``leg_accel_max``. Positive.
    value : float
        The leg length [m], |speed| [m/s] or |acceleration| [m/s^2] at the worst sample.
    limit : float
        The limit that was exceeded, same unit as ``value``.
    index : int
        Sample index of the worst sample in the trajectory (``time == t[index]``).
    start, stop : float
        Times [s] of the first and last violating samples of the run.
    """

    leg: int
    kind: str
    time: float
    size: float
    value: float
    limit: float
    index: int
    start: float
    stop: float

    def __str__(self) -> str:
        unit = {"speed": "m/s", "acceleration": "m/s^2"}.get(self.kind, "m")
        return (f"leg {self.leg} {self.kind}: {self.value:.6g} {unit} vs limit {self.limit:.6g} {unit} "
                f"(exceeded by {self.size:.3g} {unit}) at t = {self.time:.6g} s "
                f"[run {self.start:.6g}-{self.stop:.6g} s]")


def _peak_use(stroke_use, speed_use, acceleration_use) -> dict:
    """The largest of each per-leg use, as floats, by limit."""
    return {"stroke": float(np.max(stroke_use)), "speed": float(np.max(speed_use)),
            "acceleration": float(np.max(acceleration_use))}


@dataclass(frozen=True, eq=False)
class EnvelopeReport:
    """What a trajectory asks of each leg, against the platform's limits.

    All per-leg arrays have shape (6,), indexed by 0-based leg.

    Attributes
    ----------
    ok : bool
        True when no limit is exceeded beyond the relative tolerance ``rtol``.
    length_min, length_max : ndarray
        Shortest and longest leg length used [m] (the stroke used is between them).
    peak_speed : ndarray
        Largest |leg speed| [m/s] (backward difference, see :meth:`StewartPlatform.check`).
    peak_acceleration : ndarray
        Largest |leg acceleration| [m/s^2] (second backward difference).
    stroke_margin : ndarray
        ``min(length_min - leg_min, leg_max - length_max)`` [m]; negative when violated.
    speed_margin : ndarray
        ``leg_speed_max - peak_speed`` [m/s]; negative when violated.
    acceleration_margin : ndarray
        ``leg_accel_max - peak_acceleration`` [m/s^2]; negative when violated.
    stroke_use : ndarray
        Largest fraction of the travel available from neutral, in the direction moved:
        ``max_t max((L - L0)/(leg_max - L0), (L0 - L)/(L0 - leg_min))`` with ``L0`` the neutral leg
        length. 0 at neutral, 1 at a stroke limit, > 1 beyond it. For a leg whose neutral is at
        mid-stroke this is the peak excursion over the half-stroke.
    speed_use, acceleration_use : ndarray
        ``peak_speed / leg_speed_max`` and ``peak_acceleration / leg_accel_max``.
    violations : tuple of Violation
        Every violation, one per contiguous run of samples per leg and kind, at its worst sample;
        sorted by time, then leg.
    rtol : float
        The relative tolerance the check used.
    """

    ok: bool
    length_min: np.ndarray
    length_max: np.ndarray
    peak_speed: np.ndarray
    peak_acceleration: np.ndarray
    stroke_margin: np.ndarray
    speed_margin: np.ndarray
    acceleration_margin: np.ndarray
    stroke_use: np.ndarray
    speed_use: np.ndarray
    acceleration_use: np.ndarray
    violations: tuple[Violation, ...]
    rtol: float

    def peak_use(self) -> dict:
        """The largest of each use over the legs: ``{"stroke": .., "speed": .., "acceleration": ..}``
        (:meth:`StewartPlatform.peak_use` without the report)."""
        return _peak_use(self.stroke_use, self.speed_use, self.acceleration_use)

    def violations_of(self, kind: str | None = None, leg: int | None = None) -> tuple[Violation, ...]:
        """The violations of one ``kind`` and/or one ``leg`` (None: any)."""
        return tuple(v for v in self.violations
                     if (kind is None or v.kind == kind) and (leg is None or v.leg == leg))

    def summary(self) -> str:
        """A few human-readable lines: use of each limit per leg and the violations."""
        lines = [f"envelope {'ok' if self.ok else 'VIOLATED'} ({len(self.violations)} violation(s))",
                 "leg  stroke_use  speed_use  accel_use  stroke_margin[m]"]
        for i in range(6):
            lines.append(f"{i:>3}  {self.stroke_use[i]:>10.3f}  {self.speed_use[i]:>9.3f}  "
                         f"{self.acceleration_use[i]:>9.3f}  {self.stroke_margin[i]:>16.4g}")
        lines.extend(str(v) for v in self.violations)
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class ExcursionLimits:
    """Single-DOF excursion limits of a platform from its neutral pose (leg stroke only).

    Attributes
    ----------
    negative, positive : ndarray, shape (6,)
        For each DOF in ``DOF_NAMES`` (surge, sway, heave [m]; roll, pitch, yaw [rad]) the most
        negative (<= 0) and most positive (>= 0) value of that pose component, all others zero,
        reachable before a leg first reaches ``leg_min`` or ``leg_max``. ``-inf``/``inf`` when no
        leg reaches a limit within the searched range (translations up to ``3 leg_max``, angles up
        to pi).
    negative_leg, positive_leg : ndarray of int, shape (6,)
        The (0-based) leg that reaches a limit first; -1 where the limit is infinite.
    """

    negative: np.ndarray
    positive: np.ndarray
    negative_leg: np.ndarray
    positive_leg: np.ndarray

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """``{dof name: (negative, positive)}`` in SI."""
        return {n: (float(lo), float(hi)) for n, lo, hi in zip(DOF_NAMES, self.negative, self.positive)}

    def __str__(self) -> str:
        rows = []
        for k, n in enumerate(DOF_NAMES):
            scale, unit = (1.0, "m") if k < 3 else (180.0 / np.pi, "deg")
            rows.append(f"{n:<6} {self.negative[k] * scale:+9.4f} {self.positive[k] * scale:+9.4f} {unit}")
        return "\n".join(rows)


# --------------------------------------------------------------------------- platform

@dataclass(frozen=True, eq=False)
class StewartPlatform:
    """A 6-6 Stewart platform (hexapod): geometry, actuator limits and kinematics.

    Parameters
    ----------
    name : str
        Name of the platform, e.g. ``"hexapod-1.2m"``.
    base_joints : array_like, shape (6, 3)
        Base joint centres ``b_i`` [m] in the base frame (x forward, y right, z down).
    platform_joints : array_like, shape (6, 3)
        Platform joint centres ``p_i`` [m] in the platform frame (x forward, y right, z down). Row
        ``i`` of both arrays is leg ``i``.
    neutral_position : array_like, shape (3,)
        Origin of the platform frame at the neutral pose [m], in the base frame. The platform frame
        is parallel to the base frame at neutral.
    leg_min, leg_max : float
        Shortest and longest leg length (joint centre to joint centre) [m].
    leg_speed_max : float
        Largest leg extension speed magnitude [m/s].
    leg_accel_max : float
        Largest leg acceleration magnitude [m/s^2].
    description : str, optional
        Where the numbers come from.

    Attributes
    ----------
    neutral_legs : ndarray, shape (6,)
        Leg lengths at the neutral pose [m].
    stroke : float
        ``leg_max - leg_min`` [m].

    Raises
    ------
    InputError
        On a wrong shape or a non-finite value, two coincident joints on one side, a non-positive
        limit, ``leg_min >= leg_max``, a neutral leg not strictly inside ``(leg_min, leg_max)``, the
        platform's joints below the base's at neutral (a z-up geometry given as z down), or a
        geometry singular at the neutral pose.

    Notes
    -----
    Inverse kinematics, with ``q = [x, y, z, phi, theta, psi]``::

        l_i = neutral_position + [x, y, z] + R(phi, theta, psi) p_i - b_i,    L_i = |l_i|

    All methods are vectorised over (T, 6) pose arrays. See the module docstring for the frames.

    References
    ----------
    .. [1] D. Stewart, "A platform with six degrees of freedom", Proc. IMechE 180(1), 1965.
    .. [2] B. Dasgupta, T. S. Mruthyunjaya, "The Stewart platform manipulator: a review",
       Mechanism and Machine Theory 35(1), 2000.
    """

    name: str
    base_joints: np.ndarray
    platform_joints: np.ndarray
    neutral_position: np.ndarray
    leg_min: float
    leg_max: float
    leg_speed_max: float
    leg_accel_max: float
    description: str = ""
    neutral_legs: np.ndarray = field(init=False, repr=False)
    stroke: float = field(init=False, repr=False)
    _neutral_inverse_jacobian: np.ndarray = field(init=False, repr=False)
    _joint_matrix: np.ndarray = field(init=False, repr=False)
    _joint_offset: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"name: expected a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise InputError(f"description: expected a string, got {type(self.description).__name__}")
        base = _geometry_array(self.base_joints, "base_joints", (6, 3))
        plat = _geometry_array(self.platform_joints, "platform_joints", (6, 3))
        neutral = _geometry_array(self.neutral_position, "neutral_position", (3,))
        # The platform's joints above the base's (z down: smaller z); level, it is singular (below).
        height = float(np.mean(base[:, 2]) - np.mean(neutral[2] + plat[:, 2]))
        if height < 0.0:
            raise InputError(f"neutral_position: expected the platform's joints above the base's (z down), got them "
                             f"{-height:g} m below; a file in z-up axes says axes = \"x-forward-y-left-z-up\"")
        for name, joints in (("base_joints", base), ("platform_joints", plat)):
            dist = np.linalg.norm(joints[:, None, :] - joints[None, :, :], axis=-1)
            dist[np.diag_indices(6)] = np.inf
            if dist.min() <= _JOINT_EPS:
                i, j = sorted(np.unravel_index(np.argmin(dist), dist.shape))
                raise InputError(f"{name}: expected six distinct joints, got rows {i} and {j} "
                                 f"{dist[i, j]:.3g} m apart (at {joints[i].tolist()})")
        leg_min = _positive(self.leg_min, "leg_min", "m")
        leg_max = _positive(self.leg_max, "leg_max", "m")
        if not leg_max > leg_min:
            raise InputError(f"leg_max: expected more than leg_min = {leg_min!r} m, got {leg_max!r}")
        speed = _positive(self.leg_speed_max, "leg_speed_max", "m/s")
        accel = _positive(self.leg_accel_max, "leg_accel_max", "m/s^2")
        for name, value in (("name", self.name), ("base_joints", base), ("platform_joints", plat),
                            ("neutral_position", neutral), ("leg_min", leg_min), ("leg_max", leg_max),
                            ("leg_speed_max", speed), ("leg_accel_max", accel)):
            object.__setattr__(self, name, value)

        W = np.vstack([plat.T, np.ones((1, 6))])  # (4, 6): [p_k; 1]
        C = (neutral - base).T.copy()  # (3, 6): o0 - b_k, component-major
        W.setflags(write=False)
        C.setflags(write=False)
        object.__setattr__(self, "_joint_matrix", W)
        object.__setattr__(self, "_joint_offset", C)
        object.__setattr__(self, "_joint_offsets", tuple(map(tuple, C.T.tolist())))  # per leg, for _one_pose

        legs = np.linalg.norm(neutral + plat - base, axis=1)
        outside = (legs <= leg_min) | (legs >= leg_max)
        if outside.any():
            i = int(np.argmax(outside))
            raise InputError(f"neutral_position: expected every neutral leg strictly inside "
                             f"(leg_min, leg_max) = ({leg_min:g}, {leg_max:g}) m, got leg {i} = {legs[i]:.6g} m")
        legs.setflags(write=False)
        object.__setattr__(self, "neutral_legs", legs)
        object.__setattr__(self, "stroke", leg_max - leg_min)

        J0 = self.jacobian(np.zeros(6))
        if np.linalg.cond(J0) > 1e10:
            raise InputError("base_joints, platform_joints: expected a geometry that is not singular at the "
                             f"neutral pose, got a Jacobian with condition number {np.linalg.cond(J0):.3g}")
        Jinv = np.linalg.inv(J0)
        Jinv.setflags(write=False)
        object.__setattr__(self, "_neutral_inverse_jacobian", Jinv)

    # ----------------------------------------------------------------- kinematics

    def _legs(self, q: np.ndarray) -> np.ndarray:
        """Leg vectors of (T, 6) poses, component-major: ``out[i, t, k]`` = component i of leg k.

        One matrix product does rotation and translation: with ``M[i, t] = [R[t, i, :], q[t, i]]``
        (3, T, 4) and ``W = [p_k; 1]`` (4, 6), ``l[i, t, k] = (M W)[i, t, k] + (o0 - b_k)_i``.
        The (3, T, 6) layout makes every later elementwise operation run over long contiguous
        (T, 6) blocks, which is several times faster than over the short last axis of (T, 6, 3).
        """
        T = q.shape[0]
        M = np.empty((3, T, 4))
        _rotation(q[:, 3:], out=M.transpose(1, 0, 2)[:, :, :3])
        M[:, :, 3] = q[:, :3].T
        legs = np.matmul(M.reshape(3 * T, 4), self._joint_matrix).reshape(3, T, 6)
        legs += self._joint_offset[:, None, :]
        return legs

    def _one_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Leg lengths (6,) and Jacobian (6, 6) of one pose (6,) without the per-array overhead of
        :meth:`_legs`, :func:`_norms` and :meth:`_jacobian_from` (the MPC's real-time step needs
        both at two poses a sample: 23 us against 130 us for the two calls, December 2026).

        The same doubles as the batched path on a batch of one pose (tested): the joint product
        is NumPy's on the same (3, 4) by (4, 6) shapes, and the rest the same IEEE operations in
        the same order, here in Python floats (neither fuses a multiply-add). The three angles'
        sines and cosines come from one NumPy call, as in :func:`_rotation`; :meth:`_jacobian_from`
        takes pitch's and yaw's from calls of its own, which give the same doubles where NumPy's
        sine and cosine do not depend on the array's length (on this machine they equal the C
        library's). A longer batch agrees to rounding, and here exactly (its product is one BLAS
        call over all rows)."""
        c, s = np.cos(q[3:]), np.sin(q[3:])  # as _rotation: the three angles at once
        cr, cp, cy = c.tolist()
        sr, sp, sy = s.tolist()
        spsr, spcr = sp * sr, sp * cr
        x, y, z = q[:3].tolist()
        M = np.array([[cy * cp, cy * spsr - sy * cr, cy * spcr + sy * sr, x],
                      [sy * cp, sy * spsr + cy * cr, sy * spcr - cy * sr, y],
                      [-sp, cp * sr, cp * cr, z]])
        legs = (M @ self._joint_matrix).tolist()  # (3, 6), as _legs's product at T = 1
        lengths, rows = [], []
        for k, (ox, oy, oz) in enumerate(self._joint_offsets):
            lx, ly, lz = legs[0][k] + ox, legs[1][k] + oy, legs[2][k] + oz
            n = math.sqrt((lx * lx + ly * ly) + lz * lz)
            ux, uy, uz = lx / n, ly / n, lz / n
            ax, ay, az = ox + x, oy + y, oz + z
            wx, wy, wz = az * uy - ay * uz, ax * uz - az * ux, ay * ux - ax * uy
            lengths.append(n)
            rows.append((ux, uy, uz, cp * (cy * wx + sy * wy) - sp * wz, cy * wy - sy * wx, wz))
        return np.array(lengths), np.array(rows)

    def leg_vectors(self, pose) -> np.ndarray:
        """Leg vectors ``l_i`` from base joint to platform joint, in the base frame.

        Parameters
        ----------
        pose : array_like, shape (6,) or (T, 6)
            Pose(s) relative to neutral [m, m, m, rad, rad, rad].

        Returns
        -------
        ndarray, shape (6, 3) or (T, 6, 3)
            ``l_i = neutral_position + [x, y, z] + R p_i - b_i`` [m].
        """
        q, single = _as_pose(pose)
        legs = np.ascontiguousarray(self._legs(q).transpose(1, 2, 0))
        return legs[0] if single else legs

    def leg_lengths(self, pose) -> np.ndarray:
        """Leg lengths for pose(s): exact inverse kinematics.

        Parameters
        ----------
        pose : array_like, shape (6,) or (T, 6)
            Pose(s) ``[x, y, z, roll, pitch, yaw]`` relative to neutral [m, m, m, rad, rad, rad].

        Returns
        -------
        ndarray, shape (6,) or (T, 6)
            Leg lengths ``L_i = |neutral_position + [x, y, z] + R p_i - b_i|`` [m]. Not checked
            against the stroke (see :meth:`within_stroke` and :meth:`check`).
        """
        q, single = _as_pose(pose)
        if single:
            return self._one_pose(q[0])[0]
        legs = self._legs(q)
        np.square(legs, out=legs)  # in place: fewer fresh pages for large T
        L = np.add(legs[0], legs[1])
        L += legs[2]
        return np.sqrt(L, out=L)

    def _jacobian_from(self, q: np.ndarray, legs: np.ndarray, L: np.ndarray) -> np.ndarray:
        """(T, 6, 6) Jacobian from poses (T, 6), component-major legs (3, T, 6) and lengths (T, 6).

        Built column by column in a (6, T, 6) array (contiguous (T, 6) blocks) and returned as
        the (T, 6, 6) view ``J[t, leg, dof]``.
        """
        T = q.shape[0]
        Jc = np.empty((6, T, 6))
        u = Jc[:3]
        np.divide(legs, L, out=u)
        ux, uy, uz = u
        # w_k = r_k x u_k with r_k = R p_k; since l_k x u_k = 0 and l_k = o + r_k - b_k,
        # w_k = (b_k - o) x u_k with o = o0 + [x, y, z].
        arm = self._joint_offset[:, None, :] + q[:, :3].T[:, :, None]  # o - b_k, (3, T, 6); w = u x arm
        ax, ay, az = arm
        wx = az * uy - ay * uz
        wy = ax * uz - az * ux
        wz = ay * ux - ax * uy
        pitch, yaw = q[:, 4:5], q[:, 5:6]
        cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
        # w^T E with the columns of E: Rz Ry e_x = [cy cp, sy cp, -sp], Rz e_y = [-sy, cy, 0], e_z.
        np.multiply(cp, cy * wx + sy * wy, out=Jc[3])
        Jc[3] -= sp * wz
        np.subtract(cy * wy, sy * wx, out=Jc[4])
        Jc[5] = wz
        return Jc.transpose(1, 2, 0)

    def jacobian(self, pose) -> np.ndarray:
        """Jacobian of the leg lengths with respect to the pose vector.

        Parameters
        ----------
        pose : array_like, shape (6,) or (T, 6)
            Pose(s) relative to neutral [m, m, m, rad, rad, rad].

        Returns
        -------
        ndarray, shape (6, 6) or (T, 6, 6)
            ``J[i, k] = dL_i / dq_k`` [m/m for k < 3, m/rad for k >= 3].

        Notes
        -----
        With ``u_i = l_i / L_i`` the unit leg vector and ``r_i = R p_i``::

            dL_i/d[x, y, z]            = u_i^T
            dL_i/d[roll, pitch, yaw]   = (r_i x u_i)^T E(pitch, yaw)

        where ``E = [Rz Ry e_x, Rz e_y, e_z]`` maps ZYX Euler-angle rates to the angular velocity in
        the base frame (``dR/dq_k p = E[:, k] x (R p)``). E, hence J, is singular at pitch = ±90°.
        """
        return self.lengths_and_jacobian(pose)[1]

    def lengths_and_jacobian(self, pose) -> tuple[np.ndarray, np.ndarray]:
        """Leg lengths and Jacobian from one inverse kinematics.

        The same doubles as :meth:`leg_lengths` and :meth:`jacobian` (the MPC's step needs both,
        at two poses): the legs are computed once, and a single pose without NumPy's per-array
        overhead (:meth:`_one_pose`).

        Parameters
        ----------
        pose : array_like, shape (6,) or (T, 6)
            Pose(s) relative to neutral [m, m, m, rad, rad, rad].

        Returns
        -------
        lengths : ndarray, shape (6,) or (T, 6)
            Leg lengths [m].
        jacobian : ndarray, shape (6, 6) or (T, 6, 6)
            ``dL_i / dq_k`` [m/m, m/rad].
        """
        q, single = _as_pose(pose)
        if single:
            return self._one_pose(q[0])
        legs = self._legs(q)
        L = _norms(legs)
        return L, np.ascontiguousarray(self._jacobian_from(q, legs, L))

    def forward_kinematics(self, lengths, guess=None, tol: float = 1e-12, max_iter: int = 30,
                           check_stroke: bool = True) -> np.ndarray:
        """Pose(s) from leg lengths by Newton iteration with the analytic Jacobian.

        Parameters
        ----------
        lengths : array_like, shape (6,) or (T, 6)
            Leg lengths [m].
        guess : array_like, shape (6,) or (T, 6), optional
            Starting pose(s). Default: the linear prediction from the neutral pose,
            ``q0 = J(0)^-1 (lengths - neutral_legs)``, for each sample independently.
        tol : float
            Convergence tolerance on ``max_i |L_i(q) - lengths_i|`` [m], per sample.
        max_iter : int
            Largest number of Newton steps.
        check_stroke : bool
            When True (default) lengths outside ``[leg_min, leg_max]`` (relative tolerance 1e-9)
            raise InputError; when False they are solved all the same.

        Returns
        -------
        ndarray, shape (6,) or (T, 6)
            Pose(s) with ``max_i |L_i(q) - lengths_i| <= tol`` for every sample.

        Raises
        ------
        InputError
            On a wrong shape, a non-finite value, a length outside the stroke (``check_stroke``), or
            a bad ``guess``/``tol``/``max_iter``.
        SolverError
            When any sample has not converged after ``max_iter`` steps (or hits a singular
            Jacobian); the message names the first such sample and its residual. No unconverged
            pose is ever returned.

        Notes
        -----
        Newton's method ``J(q_k) dq = lengths - L(q_k)``, ``q_{k+1} = q_k + dq``, runs on all samples
        at once (batched :func:`numpy.linalg.solve`); converged samples drop out of the active set.
        The linear warm start is within a few mm/mrad of the answer over the usual workspace, so
        3-5 steps reach 1e-12 m. Newton converges to the assembly mode nearest to the start; the
        start from neutral picks the physical one (platform above the base) for poses in the
        workspace.
        """
        target, single = _as_pose(lengths, "lengths")
        if isinstance(tol, _NOT_NUMBERS):
            raise InputError(f"tol: expected a positive number [m], got {tol!r}")
        tol = _positive(tol, "tol", "m")
        max_iter = _whole(max_iter, "max_iter", 1)
        if np.any(target <= 0):
            k = int(np.argwhere(target <= 0)[0, 0])
            raise InputError(f"lengths: expected positive leg lengths, got {target[k].tolist()} at sample {k}")
        if check_stroke:
            bad = (target < self.leg_min * (1 - ENVELOPE_RTOL)) | (target > self.leg_max * (1 + ENVELOPE_RTOL))
            if bad.any():
                k, i = (int(v) for v in np.argwhere(bad)[0])
                where = "" if single else f" at sample {k}"
                raise InputError(f"lengths: expected leg lengths within [leg_min, leg_max] = "
                                 f"[{self.leg_min:g}, {self.leg_max:g}] m, got leg {i} = {target[k, i]:.6g} m{where} "
                                 f"({int(bad.any(axis=1).sum())} sample(s) outside; pass check_stroke=False to solve anyway)")
        T = target.shape[0]
        if guess is None:
            q = (target - self.neutral_legs) @ self._neutral_inverse_jacobian.T
        else:
            g, g_single = _as_pose(guess, "guess")
            if not g_single and g.shape[0] != T:
                raise InputError(f"guess: expected shape (6,) or ({T}, 6), got {g.shape}")
            q = np.array(np.broadcast_to(g, (T, 6)))

        active = np.arange(T)
        qa = q
        ta = target
        err = np.zeros(0)
        for it in range(max_iter + 1):
            legs = self._legs(qa)
            L = _norms(legs)
            res = ta - L
            err = np.abs(res).max(axis=1)
            done = err <= tol
            if done.any():
                q[active[done]] = qa[done]
                keep = ~done
                if not keep.any():
                    active = active[keep]
                    break
                active, qa, ta, res, err = active[keep], qa[keep], ta[keep], res[keep], err[keep]
                legs, L = legs[:, keep], L[keep]
            if it == max_iter:
                break
            J = self._jacobian_from(qa, legs, L)
            try:
                dq = np.linalg.solve(J, res[..., None])[..., 0]
            except np.linalg.LinAlgError:
                det = np.abs(np.linalg.det(J))
                k = int(np.argmin(det))
                raise SolverError(f"forward_kinematics: singular Jacobian at sample {int(active[k])} "
                                  f"(pose {qa[k].tolist()}, residual {err[k]:.3g} m)") from None
            qa = qa + dq
        if active.size:
            bad = np.isfinite(err)
            k = int(np.argmax(np.where(bad, err, np.inf)))
            raise SolverError(f"forward_kinematics: {active.size} of {T} sample(s) did not converge to "
                              f"tol = {tol:g} m in {max_iter} Newton steps; worst at sample {int(active[k])} "
                              f"(residual {err[k]:.3g} m); first at sample {int(active[0])}")
        return q[0] if single else q

    # ----------------------------------------------------------------- envelope

    def within_stroke(self, pose, rtol: float = ENVELOPE_RTOL) -> np.ndarray | bool:
        """Whether every leg is within ``[leg_min, leg_max]`` (relative tolerance ``rtol``).

        Parameters
        ----------
        pose : array_like, shape (6,) or (T, 6)
        rtol : float
            Relative tolerance on the limits: ``leg_min (1 - rtol) <= L_i <= leg_max (1 + rtol)``.

        Returns
        -------
        bool or ndarray of bool, shape (T,)
        """
        rtol = _relative_tolerance(rtol, "rtol")
        L = np.atleast_2d(self.leg_lengths(pose))
        ok = np.all((L >= self.leg_min * (1 - rtol)) & (L <= self.leg_max * (1 + rtol)), axis=1)
        return bool(ok[0]) if np.ndim(pose) == 1 else ok

    def check(self, trajectory: PoseTrajectory, rtol: float = ENVELOPE_RTOL, from_rest: bool = False) -> EnvelopeReport:
        """Check a pose trajectory against leg stroke, speed and acceleration limits.

        Reports; never raises for a violation.

        Parameters
        ----------
        trajectory : PoseTrajectory
            Poses on a uniform time base ``t`` (T,) with sample time ``dt``.
        rtol : float
            Relative tolerance: a value counts as a violation only when it exceeds its limit by more
            than ``rtol * limit`` (default 1e-9), so float noise on a command that a limiter clamped
            exactly to a limit is not a violation. Margins and sizes use the limits themselves.
        from_rest : bool
            The legs were at neutral, at rest, before ``t[0]`` (two samples there): the speed and
            acceleration are checked from the first sample on, so a first pose away from neutral,
            or moving, is the jump it is. Right for a filter's whole run (every filter starts at
            neutral at rest); default False (a log may start anywhere).

        Returns
        -------
        EnvelopeReport

        Notes
        -----
        With ``L[k]`` the leg lengths at ``t[k]`` (exact inverse kinematics), the discrete
        quantities checked are exactly::

            stroke:        leg_min <= L[k] <= leg_max                        k = 0 .. T-1
            speed:         v[k] = (L[k] - L[k-1]) / dt,             |v[k]| <= leg_speed_max,   k = 1 .. T-1
            acceleration:  a[k] = (L[k] - 2 L[k-1] + L[k-2]) / dt^2, |a[k]| <= leg_accel_max,  k = 2 .. T-1

        each attributed to time ``t[k]``, the sample at which a causal (real-time) limiter acting on
        ``L[k]`` would have to intervene. The speed and acceleration at the first one or two samples
        (which would need samples before ``t[0]``) are not checked, unless ``from_rest``: then
        ``L[-1] = L[-2]`` are the neutral legs and ``k`` starts at 0 for both. The trajectory's own
        ``velocity``/``acceleration`` fields are not used.

        Each contiguous run of samples beyond one limit, for one leg, is one :class:`Violation`,
        reported at its worst sample, so no violating sample goes unreported: its run is listed.
        """
        if not isinstance(trajectory, PoseTrajectory):
            raise InputError(f"trajectory: expected a PoseTrajectory, got {type(trajectory).__name__}")
        rtol = _relative_tolerance(rtol, "rtol")
        t = trajectory.t
        L, speed, accel, length_min, length_max, peak_speed, peak_accel, stroke_use = self._leg_use(trajectory, from_rest)
        first = (0, 0) if from_rest else (1, 2)  # the sample of the first speed and acceleration
        stroke_margin = np.minimum(length_min - self.leg_min, self.leg_max - length_max)

        violations: list[Violation] = []
        # (kind, excess over the limit (N, 6), value (N, 6), limit, first sample index of row 0)
        checks = (
            ("stroke_min", self.leg_min - L, L, self.leg_min, 0),
            ("stroke_max", L - self.leg_max, L, self.leg_max, 0),
            ("speed", speed - self.leg_speed_max, speed, self.leg_speed_max, first[0]),
            ("acceleration", accel - self.leg_accel_max, accel, self.leg_accel_max, first[1]),
        )
        for kind, excess, value, limit, offset in checks:
            mask = excess > rtol * limit
            if not mask.any():
                continue
            for leg, start, stop in zip(*_runs(mask)):
                k = start + int(np.argmax(excess[start:stop, leg]))
                violations.append(Violation(
                    leg=int(leg), kind=kind, time=float(t[k + offset]), size=float(excess[k, leg]),
                    value=float(value[k, leg]), limit=float(limit), index=int(k + offset),
                    start=float(t[start + offset]), stop=float(t[stop - 1 + offset])))
        violations.sort(key=lambda x: (x.time, x.leg, VIOLATION_KINDS.index(x.kind)))

        def ro(x):
            x = np.asarray(x, dtype=float)
            x.setflags(write=False)
            return x

        return EnvelopeReport(
            ok=not violations,
            length_min=ro(length_min), length_max=ro(length_max),
            peak_speed=ro(peak_speed), peak_acceleration=ro(peak_accel),
            stroke_margin=ro(stroke_margin),
            speed_margin=ro(self.leg_speed_max - peak_speed),
            acceleration_margin=ro(self.leg_accel_max - peak_accel),
            stroke_use=ro(stroke_use),
            speed_use=ro(peak_speed / self.leg_speed_max),
            acceleration_use=ro(peak_accel / self.leg_accel_max),
            violations=tuple(violations), rtol=float(rtol))

    def _leg_use(self, trajectory: PoseTrajectory, from_rest: bool = False) -> tuple:
        """What :meth:`check` and :meth:`peak_use` compute from the leg lengths: ``(L, |v|, |a|,
        min L, max L, peak |v|, peak |a|, stroke use)``, the last five per leg (``from_rest``:
        as :meth:`check`)."""
        if not isinstance(from_rest, bool):
            raise InputError(f"from_rest: expected True or False, got {from_rest!r}")
        dt = trajectory.dt
        pose = trajectory.pose
        if from_rest:  # two neutral poses first: their legs are the same doubles as a neutral pose's
            pose = np.vstack([np.zeros((2, 6)), pose])
        legs = self.leg_lengths(pose)
        first = 2 if from_rest else 0  # the trajectory's own first sample
        speed = np.abs(np.diff(legs[max(first - 1, 0):], axis=0) / dt)
        accel = np.abs(np.diff(legs, n=2, axis=0) / dt ** 2)
        L = legs[first:]
        L0 = self.neutral_legs
        length_min, length_max = L.min(axis=0), L.max(axis=0)
        peak_speed = speed.max(axis=0) if speed.shape[0] else np.zeros(6)
        peak_accel = accel.max(axis=0) if accel.shape[0] else np.zeros(6)
        stroke_use = np.maximum((length_max - L0) / (self.leg_max - L0), (L0 - length_min) / (L0 - self.leg_min))
        return L, speed, accel, length_min, length_max, peak_speed, peak_accel, stroke_use

    def peak_use(self, trajectory: PoseTrajectory, from_rest: bool = False) -> dict:
        """The largest use of each leg limit over the trajectory and the legs, 1 = at the limit:
        ``{"stroke": .., "speed": .., "acceleration": ..}``, the maxima of :meth:`check`'s
        ``stroke_use``, ``speed_use`` and ``acceleration_use`` (the same doubles), without its
        list of violations: what a tune asks of every candidate, in about a third less time (2.2 against
        3.6 ms on 6000 samples, medians).
        """
        if not isinstance(trajectory, PoseTrajectory):
            raise InputError(f"trajectory: expected a PoseTrajectory, got {type(trajectory).__name__}")
        _, _, _, _, _, peak_speed, peak_accel, stroke_use = self._leg_use(trajectory, from_rest)
        return _peak_use(stroke_use, peak_speed / self.leg_speed_max, peak_accel / self.leg_accel_max)

    def excursion_limits(self, n_grid: int = 400) -> ExcursionLimits:
        """Single-DOF excursion limits from neutral (leg stroke only).

        For each DOF k and each direction, the largest ``|s|`` such that the pose ``s e_k`` (all
        other components zero) keeps every leg within ``[leg_min, leg_max]``.

        Parameters
        ----------
        n_grid : int
            Grid points per direction used to bracket the first crossing (translations up to
            ``3 leg_max`` m, angles up to pi rad) before Brent's method refines it to ~1e-13; at
            least 10.

        Returns
        -------
        ExcursionLimits

        Notes
        -----
        ``g(s) = max_i max(L_i(s e_k) - leg_max, leg_min - L_i(s e_k))`` is negative at s = 0; the
        limit is its first root along each direction. Legs only: speed/acceleration limits, joint
        angles and leg interference are not considered. For documentation and box-limited filters.
        """
        from scipy.optimize import brentq

        # 0 or 1 left every limit at inf, "no limit" to what boxes with them; 2 stepped over the
        # first crossing (a heave limit of 2 m on hexapod-1.2m, whose legs allow 0.21)
        n_grid = _whole(n_grid, "n_grid", 10)

        def g(s, k):
            q = np.zeros((np.size(s), 6))
            q[:, k] = s
            L = self.leg_lengths(q)
            return np.maximum(L - self.leg_max, self.leg_min - L).max(axis=1)

        lim = np.full((2, 6), np.inf)
        leg = np.full((2, 6), -1, dtype=int)
        for k in range(6):
            reach = 3.0 * self.leg_max if k < 3 else np.pi
            for d, sign in enumerate((-1.0, 1.0)):
                s = sign * np.linspace(0.0, reach, n_grid + 1)
                gs = g(s, k)
                cross = np.nonzero(gs > 0)[0]
                if cross.size == 0:
                    continue
                j = int(cross[0])
                root = brentq(lambda x: float(g(np.array([x]), k)[0]), s[j - 1], s[j], xtol=1e-14, rtol=1e-15)
                q = np.zeros(6)
                q[k] = root
                L = self.leg_lengths(q)
                lim[d, k] = root
                leg[d, k] = int(np.argmax(np.maximum(L - self.leg_max, self.leg_min - L)))
        lim[0] = np.where(np.isinf(lim[0]), -np.inf, lim[0])
        for a in (*lim, *leg):
            a.setflags(write=False)
        return ExcursionLimits(negative=lim[0], positive=lim[1], negative_leg=leg[0], positive_leg=leg[1])

    # ----------------------------------------------------------------- misc

    def with_limits(self, **changes) -> "StewartPlatform":
        """A copy with some of ``leg_min``, ``leg_max``, ``leg_speed_max``, ``leg_accel_max``,
        ``name`` or ``description`` replaced (validated again)."""
        allowed = {"name", "leg_min", "leg_max", "leg_speed_max", "leg_accel_max", "description"}
        unknown = set(changes) - allowed
        if unknown:
            raise InputError(f"with_limits: expected keywords among {sorted(allowed)}, got {sorted(unknown)}")
        kw = dict(name=self.name, base_joints=self.base_joints, platform_joints=self.platform_joints,
                  neutral_position=self.neutral_position, leg_min=self.leg_min, leg_max=self.leg_max,
                  leg_speed_max=self.leg_speed_max, leg_accel_max=self.leg_accel_max,
                  description=self.description)
        kw.update(changes)
        return StewartPlatform(**kw)

    def __eq__(self, other) -> bool:
        if not isinstance(other, StewartPlatform):
            return NotImplemented
        return (self.name == other.name and self.description == other.description
                and np.array_equal(self.base_joints, other.base_joints)
                and np.array_equal(self.platform_joints, other.platform_joints)
                and np.array_equal(self.neutral_position, other.neutral_position)
                and (self.leg_min, self.leg_max, self.leg_speed_max, self.leg_accel_max)
                == (other.leg_min, other.leg_max, other.leg_speed_max, other.leg_accel_max))

    __hash__ = None  # arrays inside: not hashable

