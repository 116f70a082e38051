"""Felt motion: what a pilot rigidly seated on a motion platform feels at the head.

:func:`felt_motion` turns a platform :class:`~platforms.trajectory.PoseTrajectory` into the
:class:`~cueing.motion.HeadMotion` at the pilot's head (specific force, angular velocity and angular
acceleration in head axes), by exact rigid-body kinematics: no small-angle approximation.
:func:`euler_rates` is the inverse of the angular-velocity map (body rates back to ZYX Euler-angle
rates).
"""

from __future__ import annotations

import math

import numpy as np

from cueing.errors import InputError
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from platforms.stewart import rotation_matrix
from platforms.trajectory import PoseTrajectory

__all__ = ["felt_motion", "felt_at_head", "felt_sample", "felt_backward_sample", "rest_specific_force", "euler_rates",
           "DEFAULT_HEAD_POSITION"]

#: Gravity vector in the base frame (z down, so gravity points along +z) [m/s^2].
GRAVITY_BASE = np.array([0.0, 0.0, STANDARD_GRAVITY])

#: Pilot's head in the platform frame [m]: 1 m above the upper joint plane (z down), centred. A
#: seated pilot's eye height over a cockpit floor mounted on the joint plane [U]; pass your own.
DEFAULT_HEAD_POSITION = (0.0, 0.0, -1.0)
#: The farthest the pilot's head may be from the platform frame's origin [m]: a cockpit's pilot
#: sits within a metre or two of it (millimetres typed for metres scored 9000 times the error, and
#: a head at 1e308 m asked the seat for 2e306 g).
MAX_HEAD_DISTANCE = 5.0

#: Smallest |cos(pitch)| for which :func:`euler_rates` inverts the Euler-rate map (gimbal lock).
GIMBAL_LOCK_COS = 1e-9


def rest_specific_force(pose) -> np.ndarray:
    """Specific force [m/s^2] in head axes on a platform at rest at ``pose`` (shape (6,)): gravity
    in its attitude, ``-R^T g``; no rotation, so the same at every head position."""
    return -rotation_matrix(np.asarray(pose, dtype=float)[3:6]).T @ GRAVITY_BASE


def felt_motion(trajectory: PoseTrajectory, head_position) -> HeadMotion:
    """Specific force and angular motion at the pilot's head, in head axes.

    The head is rigidly fixed to the cockpit, so head axes are platform axes (x forward, y right,
    z down), and the head sits at a fixed point of the platform frame.

    Parameters
    ----------
    trajectory : PoseTrajectory
        Platform pose ``[x, y, z, roll, pitch, yaw]`` relative to the neutral pose in the base
        frame, with its first and second time derivatives (``velocity``, ``acceleration``; these
        are Euler-angle rates and accelerations, not body rates). Analytic derivatives give exact
        results; derivatives the trajectory derived by ``numpy.gradient`` carry its error (see
        :class:`~platforms.trajectory.PoseTrajectory`: second order inside, first order at the two
        ends; on the built-in maneuvers it moves the perception error by at most 0.1 %).
    head_position : array_like, shape (3,)
        Position of the pilot's head in the platform frame [m], e.g. ``(0, 0, -1.0)`` for a head
        1 m above the platform frame origin (z down). Required: it depends on the cockpit and
        the platform definition, and a wrong default would silently drop the rotation-induced
        (tangential and centripetal) terms that an offset head feels.

    Returns
    -------
    HeadMotion
        On the trajectory's time base: ``specific_force`` (T, 3) [m/s^2], ``angular_velocity``
        (T, 3) [rad/s] and ``angular_acceleration`` (T, 3) [rad/s^2], all in head axes.

    Raises
    ------
    InputError
        ``trajectory`` not a PoseTrajectory; ``head_position`` not a finite 3-vector.

    Notes
    -----
    With roll φ, pitch θ, yaw ψ (ZYX, ``R = Rz(ψ) Ry(θ) Rx(φ)``, platform -> base), the body
    angular velocity ω = (p, q, r) is

    .. math::

        p &= \\dot φ - \\dot ψ \\sin θ \\\\
        q &= \\dot θ \\cos φ + \\dot ψ \\sin φ \\cos θ \\\\
        r &= -\\dot θ \\sin φ + \\dot ψ \\cos φ \\cos θ

    and the angular acceleration α = dω/dt is its exact time derivative (product rule, using the
    Euler-angle accelerations; no finite differences). The head, at ``r_h`` in the platform frame,
    is at ``p + R r_h`` in the base frame, so its inertial acceleration is

    .. math:: a = \\ddot p + R (α × r_h + ω × (ω × r_h))

    and the specific force in head axes is ``f = R^T (a - g)`` with ``g = (0, 0, +g0)`` in the
    z-down base frame, g0 = 9.80665 m/s^2. Upright at rest, f = (0, 0, -g0); statically tilted,
    f = g0 (sin θ, -sin φ cos θ, -cos φ cos θ): nose up (θ > 0) gives a forward f_x, the tilt
    coordination cue of a sustained forward acceleration.

    The base frame is taken as inertial and level (its z axis along gravity), and at the neutral
    pose the platform axes coincide with the base axes.
    """
    if not isinstance(trajectory, PoseTrajectory):
        raise InputError(f"trajectory: expected a PoseTrajectory, got {type(trajectory).__name__}")
    r_h = checked_head_position(head_position)
    f, omega, alpha = felt_at_head(trajectory.pose, trajectory.velocity, trajectory.acceleration, r_h)
    return HeadMotion(trajectory.t, f, omega, alpha)


def felt_at_head(pose: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
                 head_position: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kinematics of :func:`felt_motion` on plain arrays, without checks (for per-sample use).

    Parameters
    ----------
    pose, velocity, acceleration : ndarray, shape (T, 6)
        Pose [m, rad], its rates and accelerations (Euler-angle rates), as in ``PoseTrajectory``.
    head_position : ndarray, shape (3,)
        Head in the platform frame [m].

    Returns
    -------
    (specific_force, angular_velocity, angular_acceleration) : ndarrays, shape (T, 3)
        At the head, in head axes [m/s^2, rad/s, rad/s^2].
    """
    # Component-wise (_at_head): np.cross, einsum over (T, 3, 3) rotation matrices and the angles'
    # sines taken twice cost 1.8x as much, and a tune candidate computes this for every maneuver
    # twice (the seat's residual, the cost).
    phi, theta, psi = np.ascontiguousarray(pose[:, 3:].T)
    rates = np.ascontiguousarray(velocity[:, 3:].T)
    accels = np.ascontiguousarray(acceleration[:, 3:].T)
    linear = np.ascontiguousarray((acceleration[:, :3] - GRAVITY_BASE).T)
    trig = (np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi))
    f, omega, alpha = _at_head(trig, rates, accels, linear, [float(v) for v in head_position])
    return np.column_stack(f), np.column_stack(omega), np.column_stack(alpha)


def felt_sample(pose, velocity, acceleration, head_position) -> tuple[tuple, tuple]:
    """:func:`felt_at_head` for one sample, on plain floats (for a real-time ``step``).

    The same arithmetic as :func:`felt_at_head` (so the same doubles), on ``math``'s sines and
    cosines: one sample through numpy costs about ten times as much in array set-up as in
    arithmetic.

    Parameters
    ----------
    pose, velocity, acceleration : sequence of 6 floats
        Pose [m, rad], its rates and accelerations (Euler-angle rates).
    head_position : sequence of 3 floats
        Head in the platform frame [m].

    Returns
    -------
    (specific_force, angular_velocity) : tuple of 3 floats each
        At the head, in head axes [m/s^2, rad/s].
    """
    phi, theta, psi = pose[3], pose[4], pose[5]
    trig = (math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta), math.sin(psi), math.cos(psi))
    linear = (acceleration[0], acceleration[1], acceleration[2] - STANDARD_GRAVITY)
    f, omega, _ = _at_head(trig, velocity[3:6], acceleration[3:6], linear, head_position)
    return f, omega


def felt_backward_sample(before, last, pose, dt: float, head_position) -> tuple:
    """The specific force at the head [m/s^2] (head axes) of the newest of three poses
    ``before``, ``last``, ``pose`` (6 floats each) one ``dt`` [s] apart: :func:`felt_sample` with
    the rates and accelerations by backward differences over them (what a real-time step knows of
    the motion it commanded; ``cueing.washout.kernels.c`` computes the same doubles)."""
    velocity = [(c - b) / dt for b, c in zip(last, pose)]
    acceleration = [((c - b) - (b - a)) / (dt * dt) for a, b, c in zip(before, last, pose)]
    return felt_sample(pose, velocity, acceleration, head_position)[0]


def _at_head(trig, rates, accels, linear, head) -> tuple[tuple, tuple, tuple]:
    """Specific force, angular velocity and acceleration at the head, in head axes, component by
    component (floats or arrays alike).

    ``trig`` = sin and cos of roll, pitch and yaw; ``rates``, ``accels``: the ZYX Euler angles'
    rates and accelerations; ``linear``: the platform origin's acceleration less gravity, base
    axes [m/s^2]; ``head``: the head in the platform frame [m]. Each is three components.
    """
    sf, cf, st, ct, sy, cy = trig
    dphi, dtheta, dpsi = rates
    ddphi, ddtheta, ddpsi = accels
    # Body rates and their exact derivative from the Euler angles, rates and accelerations.
    p = dphi - dpsi * st
    q = dtheta * cf + dpsi * sf * ct
    r = -dtheta * sf + dpsi * cf * ct
    ap = ddphi - ddpsi * st - dpsi * dtheta * ct
    aq = ddtheta * cf - dtheta * dphi * sf + ddpsi * sf * ct + dpsi * (dphi * cf * ct - dtheta * sf * st)
    ar = -ddtheta * sf - dtheta * dphi * cf + ddpsi * cf * ct - dpsi * (dphi * sf * ct + dtheta * cf * st)
    # The head's acceleration relative to the platform origin, in platform axes:
    # alpha x r_h + omega x (omega x r_h).
    hx, hy, hz = head
    wx, wy, wz = q * hz - r * hy, r * hx - p * hz, p * hy - q * hx
    rel_x = (aq * hz - ar * hy) + (q * wz - r * wy)
    rel_y = (ar * hx - ap * hz) + (r * wx - p * wz)
    rel_z = (ap * hy - aq * hx) + (p * wy - q * wx)
    # f = R^T (p'' - g) + rel, R = Rz(psi) Ry(theta) Rx(phi) (platform -> base), its entries as
    # platforms.stewart.rotation_matrix forms them.
    ax, ay, az = linear
    spsr, spcr = st * sf, st * cf
    fx = (cy * ct) * ax + (sy * ct) * ay + (-st) * az
    fy = (cy * spsr - sy * cf) * ax + (sy * spsr + cy * cf) * ay + (ct * sf) * az
    fz = (cy * spcr + sy * sf) * ax + (sy * spcr - cy * sf) * ay + (ct * cf) * az
    return (fx + rel_x, fy + rel_y, fz + rel_z), (p, q, r), (ap, aq, ar)


def euler_rates(angles, angular_velocity) -> np.ndarray:
    """ZYX Euler-angle rates from body angular velocity: the inverse of the map in :func:`felt_motion`.

    Parameters
    ----------
    angles : array_like, shape (T, 3)
        ``[roll, pitch, yaw]`` [rad].
    angular_velocity : array_like, shape (T, 3)
        Body rates ``(p, q, r)`` [rad/s] about the platform (head) axes.

    Returns
    -------
    ndarray, shape (T, 3)
        ``[roll', pitch', yaw']`` [rad/s].

    Raises
    ------
    InputError
        Wrong shapes, non-finite values, or pitch at ±90 deg (gimbal lock: |cos θ| < 1e-9).

    Notes
    -----
    .. math::

        \\dot φ &= p + (q \\sin φ + r \\cos φ) \\tan θ \\\\
        \\dot θ &= q \\cos φ - r \\sin φ \\\\
        \\dot ψ &= (q \\sin φ + r \\cos φ) / \\cos θ
    """
    a = _matrix(angles, "angles")
    w = _matrix(angular_velocity, "angular_velocity", a.shape[0])
    phi, theta = a[:, 0], a[:, 1]
    ct = np.cos(theta)
    bad = np.abs(ct) < GIMBAL_LOCK_COS
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"angles: expected pitch away from +-90 deg (gimbal lock), got pitch = "
                         f"{theta[k]!r} rad at sample {k}")
    sf, cf = np.sin(phi), np.cos(phi)
    p, q, r = w.T
    qr = q * sf + r * cf
    return np.column_stack([p + qr * np.sin(theta) / ct, q * cf - r * sf, qr / ct])


def checked_head_position(value) -> np.ndarray:
    """``value`` as the pilot's head position, a float (3,) array [m] in the platform frame, else an
    InputError naming ``head_position``: three finite numbers within :data:`MAX_HEAD_DISTANCE`."""
    try:
        r = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"head_position: expected a 3-vector [m], got {value!r}") from None
    if r.shape != (3,):
        raise InputError(f"head_position: expected shape (3,), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise InputError(f"head_position: expected finite values, got {r.tolist()}")
    if math.hypot(*r) > MAX_HEAD_DISTANCE:
        raise InputError(f"head_position: expected a head within {MAX_HEAD_DISTANCE:g} m of the platform frame's "
                         f"origin (in metres, not millimetres), got {r.tolist()}")
    return r


def _matrix(value, name: str, rows: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name}: expected a numeric array of shape (T, 3), got {type(value).__name__}") from None
    if a.ndim != 2 or a.shape[1] != 3 or (rows is not None and a.shape[0] != rows):
        expected = "(T, 3)" if rows is None else f"({rows}, 3)"
        raise InputError(f"{name}: expected shape {expected}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a))[0, 0])
        raise InputError(f"{name}: expected finite values, got a non-finite value at sample {k}")
    return a
