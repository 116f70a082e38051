"""Safety limiter: the last element of every washout filter, in front of the platform.

Whatever a washout filter (or a bug, or a network glitch) asks for, the commanded legs stay
inside their stroke, speed and acceleration limits, measured exactly the way
:meth:`platforms.stewart.StewartPlatform.check` measures them on the output trajectory. Inside the
limits the limiter is transparent: it returns the requested pose unchanged, bit for bit (an angle
beyond +/-pi as its equivalent within it).

The limiter works in leg space, one leg at a time, with plain Python floats (it runs in the
real-time loop: a few microseconds when transparent, a forward-kinematics solve when limiting).
:meth:`SafetyLimiter.run` gives exactly the same result for a whole sequence, but passes the
transparent stretches through in one vectorised pass and steps only around the limited samples.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv

from cueing import validation
from cueing.errors import InputError, SolverError
from cueing.washout import kernels
from platforms.stewart import StewartPlatform

__all__ = ["SafetyLimiter", "LimiterRecord", "conditioned_margin", "pose_reach"]

#: Relative margin on the speed and acceleration limits, on top of the check's own 1e-9 tolerance.
LIMIT_RTOL = 1e-9

#: Convergence tolerance [m] of the limiter's forward kinematics (max leg-length residual).
FK_TOL = 1e-12

#: Largest leg-length error [m] between the legs the limiter plans and the legs the envelope check
#: recomputes from the output pose: the FK residual plus a few ulps of inverse kinematics. The
#: speed and acceleration limits are reduced by ``LENGTH_NOISE / dt`` and ``LENGTH_NOISE / dt^2``.
LENGTH_NOISE = 2.0 * FK_TOL

#: Newton steps of the limiter's forward kinematics (it converges in 1-3 from the previous pose).
FK_MAX_ITER = 8

#: Bound [m] on the difference between the leg lengths of :meth:`SafetyLimiter.run`'s vectorised
#: inverse kinematics and those of :meth:`SafetyLimiter.step`. The two do the same float operations
#: in the same order, so they differ at most by numpy's ``cos``/``sin`` against ``math.cos``/
#: ``math.sin`` (numpy may use its own SIMD versions, a few ulp): at most about 1e-15 m on 1-m legs.
#: The vectorised scan passes a sample through only when it is transparent with this much to spare;
#: any sample closer to a bound is left to step() itself.
SCAN_TOL = 1e-12

#: Least ``|det J| / |det J(neutral)|`` the limiter's leg box may reach (see
#: :func:`conditioned_margin`): well away from a singular pose, where forward kinematics fails.
MIN_JACOBIAN_RATIO = 0.15

#: Step [m] by which :func:`conditioned_margin` narrows the leg box.
CONDITIONED_STEP = 1e-3

#: Share of each pose coordinate's span by which :func:`pose_reach` widens it on both sides.
REACH_WIDENING = 0.05

_CONDITIONED = {}  # platform geometry -> (conditioned_margin, the poses of its box's corners and edges)


def _leg_box_points(low: float, high: float) -> np.ndarray:
    """(640, 6) leg vectors of the box [low, high]^6: its 64 corners and three points on each of
    its 192 edges."""
    unit = [np.array(c, dtype=float) for c in itertools.product((0.0, 1.0), repeat=6)]
    edges = []
    for corner in unit:
        for j in np.flatnonzero(corner == 0.0):
            for f in (0.25, 0.5, 0.75):
                p = corner.copy()
                p[j] = f
                edges.append(p)
    return low + np.array(unit + edges) * (high - low)


def conditioned_margin(platform: StewartPlatform) -> float:
    """Distance [m] from each stroke end that keeps every leg vector of the limiter well-conditioned.

    The limiter lets each leg go anywhere in its stroke, so every combination of the six must be a
    pose it can solve for, well away from a singular one. Checked on the box's corners and edges
    (:func:`_leg_box_points`): forward kinematics, continued out from neutral, converges, with ``|det J|`` at least
    :data:`MIN_JACOBIAN_RATIO` of neutral's and the angles within 90 deg (the physical assembly).
    The box is narrowed by the fewest steps of :data:`CONDITIONED_STEP` for which that holds
    (found by doubling, then halving, the number of steps): 0 on ``hexapod-1.2m`` (its
    corners at 0.54), 10 mm on ``hexapod-24in``, whose whole stroke box reaches past a singular
    surface (a request held there drove the limiter to a pose its forward kinematics could not
    solve, and the held pose of the fallback gave 18.8 m/s^2 against 6.9). Cached per geometry.

    Raises
    ------
    InputError
        Even a quarter of the stroke in from each end is not well-conditioned.
    """
    return _conditioned_box(platform)[0]


def pose_reach(platform: StewartPlatform) -> tuple[np.ndarray, np.ndarray]:
    """(low, high), shape (6,) each: the range of each pose coordinate [m, rad] over the limiter's
    leg box (the stroke less :func:`conditioned_margin`), widened by :data:`REACH_WIDENING` of its
    span on both sides: what a command of the limiter may reach on each axis with the others
    free. From the poses of the box's corners and edges (the extremes of a coordinate are at
    legs on their limits); 4000 random leg vectors of the box stay inside it on the built-in
    platforms. On ``hexapod-1.2m`` it reaches up to 27 % past the single-axis excursion limits.
    """
    poses = _conditioned_box(platform)[1]
    low, high = poses.min(axis=0), poses.max(axis=0)
    span = high - low
    return low - REACH_WIDENING * span, high + REACH_WIDENING * span


def _conditioned_box(platform: StewartPlatform) -> tuple[float, np.ndarray]:
    """(:func:`conditioned_margin`, the (640, 6) poses of that box's corners and edge points)."""
    key = (np.asarray(platform.base_joints, dtype=float).tobytes(),
           np.asarray(platform.platform_joints, dtype=float).tobytes(),
           np.asarray(platform.neutral_position, dtype=float).tobytes(), float(platform.leg_min),
           float(platform.leg_max))
    if key in _CONDITIONED:
        return _CONDITIONED[key]
    neutral = abs(float(np.linalg.det(platform.jacobian(np.zeros(6)))))
    quarter = 0.25 * (platform.leg_max - platform.leg_min)

    def box_poses(steps: int):
        """The poses of the box ``steps`` CONDITIONED_STEPs in from each end, None if not well-conditioned."""
        margin = steps * CONDITIONED_STEP
        legs = _leg_box_points(platform.leg_min + margin, platform.leg_max - margin)
        poses = np.zeros((legs.shape[0], 6))
        try:  # continued out from neutral, so that each solve stays on the physical assembly
            for f in (0.25, 0.5, 0.75, 1.0):
                poses = platform.forward_kinematics(platform.neutral_legs + f * (legs - platform.neutral_legs),
                                                    guess=poses, max_iter=50)
        except SolverError:
            return None
        if np.abs(poses[:, 3:]).max() >= 0.5 * math.pi:
            return None
        ratio = np.abs(np.linalg.det(platform.jacobian(poses))) / neutral
        return poses if ratio.min() >= MIN_JACOBIAN_RATIO else None

    # The fewest steps that are well-conditioned: doubling, then halving the interval between the
    # last bad and the first good (a smaller box is better conditioned). One step at a time took
    # hours on a stroke of kilometres (a platform file's leg_max in millimetres).
    last = int(quarter / CONDITIONED_STEP + 1e-9)
    bad, steps, good = -1, 0, None   # bad: the most steps known not to do
    while (poses := box_poses(steps)) is None:
        if steps >= last:
            break
        bad, steps = steps, min(max(1, 2 * steps), last)
    else:
        good = steps, poses
    if good is not None:
        while good[0] - bad > 1:
            mid = (bad + good[0]) // 2
            poses = box_poses(mid)
            bad, good = (mid, good) if poses is None else (bad, (mid, poses))
        margin = good[0] * CONDITIONED_STEP
        _CONDITIONED[key] = margin, good[1]
        return margin, good[1]
    raise InputError(f"platform: expected a stroke whose legs can take every combination of lengths away from a "
                     f"singular pose, got {platform.name!r}, singular or unsolvable even {quarter:.3g} m in from "
                     f"each stroke end (leg Jacobian at neutral: condition number "
                     f"{np.linalg.cond(platform.jacobian(np.zeros(6))):.3g}); spread its joints (each pair's two "
                     f"joints farther apart, the base's and the platform's circles of different radii) or shorten "
                     f"its stroke. 'cueing platform check' shows its geometry")


@dataclass(frozen=True, eq=False)
class LimiterRecord:
    """What the limiter did on each sample of the last :meth:`SafetyLimiter.run`.

    Attributes
    ----------
    limited : ndarray of bool, shape (T,)
        The output differs from the request (at least one leg was clipped, or the request was
        invalid and neutral could not be reached in one sample).
    invalid : ndarray of bool, shape (T,)
        The request was not a finite (6,) pose and was replaced by the neutral pose.
    fallback : ndarray of bool, shape (T,)
        Forward kinematics failed on the clipped legs (see :class:`SafetyLimiter`, Notes).
    """

    limited: np.ndarray
    invalid: np.ndarray
    fallback: np.ndarray


def _wrapped_angles(angles) -> list[float]:
    """Each angle [rad] beyond +/-pi as its equivalent within it (the same rotation: adding 2 pi to
    one Euler angle changes nothing), the others as they are. A request of roll 2 pi + 0.1 has the
    legs of roll 0.1: passed through as it came, it was a one-sample 2 pi jump of the commanded
    pose (and 314 rad/s in the felt motion) between two limited samples."""
    return [math.remainder(v, 2.0 * math.pi) if abs(v) > math.pi else v for v in angles]


class SafetyLimiter:
    """Per-leg stroke, speed and acceleration limiter for a Stewart platform, sample by sample.

    Parameters
    ----------
    platform : platforms.stewart.StewartPlatform
        The platform whose limits are enforced.
    dt : float
        Sample time [s] of the output (the platform's command rate). Poses are assumed to arrive
        one per ``dt``; the envelope is defined on that uniform time base.
    margin : float, optional
        Distance [m] kept from each stroke end: legs stay in ``[leg_min + margin, leg_max -
        margin]``. Default 1e-6 m, enough that the envelope check never sees float noise.

    Attributes
    ----------
    platform : StewartPlatform
    dt : float
        Sample time [s].
    length_min, length_max : float
        Stroke used by the limiter, ``leg_min + margin`` and ``leg_max - margin`` [m].
    speed_max : float
        Leg speed limit used [m/s]: ``leg_speed_max (1 - 1e-9) - LENGTH_NOISE / dt``.
    accel_max : float
        Leg acceleration limit used [m/s^2]: ``leg_accel_max (1 - 1e-9) - LENGTH_NOISE / dt^2``.
        These five are read-only: the compiled check (:meth:`_legs_of`) holds copies, and a limit
        narrowed after the first step would have been checked against the old one.
    last_limited : bool
        The last :meth:`step` changed the request (some leg was clipped).
    last_invalid : bool
        The last request was not a finite (6,) pose; it was replaced by the neutral pose.
    last_fallback : bool
        Forward kinematics failed on the last step (see Notes); the limiter braked instead.
    limited_count, invalid_count, fallback_count : int
        Number of such steps since :meth:`reset`.
    last_run : LimiterRecord or None
        Per-sample flags of the last :meth:`run`, or of the last whole maneuver of a filter that
        steps the limiter (``MPCWashout.run_with_seat`` records it).

    Raises
    ------
    InputError
        ``platform`` not a StewartPlatform, ``dt`` or ``margin`` not a positive finite number (0
        allowed for ``margin``), a margin that leaves a neutral leg outside the stroke used, a
        ``dt`` outside 1e-5 to 0.1 s (:func:`cueing.validation.command_sample_time`), or one so
        short that the noise margins eat half of a limit.

    Notes
    -----
    **State and measure.** With ``L[k]`` the leg lengths of output ``k`` (exact inverse kinematics
    of the output pose, as the envelope check computes them), the limiter holds ``L[k-1]`` and
    ``v[k-1] = (L[k-1] - L[k-2]) / dt``, and starts at neutral at rest, ``L[-1] = L[-2] =
    neutral``. It enforces, for every leg, exactly what the check measures::

        Lmin <= L[k] <= Lmax,   |v[k]| <= V,   |v[k] - v[k-1]| <= A dt,   v[k] = (L[k] - L[k-1]) / dt

    with ``Lmin, Lmax, V, A`` the slightly reduced limits of the Attributes.

    **One step.** The request ``q`` gives desired legs ``Ld = IK(q)`` and the desired velocity
    ``vd = (Ld - L[k-1]) / dt``. If every leg's ``vd`` lies in its admissible interval (below) the
    request is passed on unchanged (no forward kinematics). Otherwise each leg's velocity is chosen
    as ``v = clip(vr, lo, hi)``, with the admissible interval::

        lo = max(v[k-1] - A dt, -V, -b(L[k-1] - Lmin))
        hi = min(v[k-1] + A dt,  V,  b(Lmax - L[k-1]))

    ``L[k] = L[k-1] + v dt``, and the output pose is ``FK(L[k])``, Newton's method warm-started
    from the previous output pose. The reference velocity ``vr`` is ``vd`` except that it does not
    overshoot the desired leg: with ``vt = (Ld[k] - Ld[k-1]) / dt`` the desired leg's own velocity
    and ``e = Ld[k] - L[k-1] - vt dt``, ``vr = vt + sign(e) b(|e|)`` (approach the moving desired
    leg no faster than one can brake onto it). On track (``L[k-1] = Ld[k-1]``) ``e = 0`` and
    ``vr = vt = vd``; close to it (``|e| << A dt^2``) ``b(|e|) ~ |e| / dt`` and ``vr ~ vd``. After a
    step it removes the ringing a plain ``clip(vd)`` shows (about 15 % overshoot, three swings);
    what remains is a few mm of pose overshoot from the per-leg clipping, settled in ~0.3 s.

    **The braking bound.** ``b(D)`` is the largest velocity ``v >= 0`` for which a leg at distance
    ``D >= 0`` from a stroke end, moving ``v dt`` towards it in this step, can still stop before the
    end decelerating at ``A``::

        v dt + v^2 / (2 A) <= D   <=>   v <= b(D) = 2 D / (dt + sqrt(dt^2 + 2 D / A))

    (the positive root of the quadratic, written without cancellation; ``b(D) = 0`` for ``D <= 0``).
    ``v^2 / (2 A)`` bounds the discrete stopping distance: braking at ``A`` from ``v`` gives the
    velocities ``v - j A dt`` (``j >= 1``, until 0) and the distance ``sum_j max(v - j A dt, 0) dt``,
    a right Riemann sum of the decreasing function ``max(v - A t, 0)``, hence at most its integral
    ``v^2 / (2 A)``. The bound also holds the stroke: ``L[k] = L[k-1] + v dt <= Lmax - v^2/(2A)``.

    **Recursive feasibility.** Call the state safe when ``Lmin <= L[k-1] <= Lmax``, ``|v[k-1]| <= V``
    and the stopping point ``s = L[k-1] + v[k-1] |v[k-1]| / (2 A)`` lies in ``[Lmin, Lmax]``. The
    initial state (neutral, at rest) is safe. From a safe state the maximum-braking velocity
    ``vb = sign(v[k-1]) max(|v[k-1]| - A dt, 0)`` is admissible: it changes the velocity by at most
    ``A dt``; ``|vb| <= |v[k-1]| <= V``; and for ``v[k-1] >= A dt`` (the case ``vb = 0`` is trivial,
    ``D >= 0``) ``vb dt + vb^2 / (2 A) = v[k-1]^2 / (2 A) - A dt^2 / 2 <= Lmax - L[k-1]`` (the other
    stroke end is not approached). So ``lo <= vb <= hi``: the interval is never empty, and any
    velocity in it leads again to a safe state (its stopping point is inside by the braking bound).
    By induction every output obeys all three limits. Should rounding ever make ``lo > hi``, the
    limiter uses ``vb``, which keeps the acceleration and speed limits and stops inside the stroke.

    **Float noise.** The check recomputes the legs from the output pose: transparent outputs give
    the same legs to a few ulps, FK outputs to ``FK_TOL`` = 1e-12 m. The limiter keeps as its state
    the legs it computed from the output pose (not the planned ones), so this error enters only the
    current sample's speed and acceleration, which the reduced limits ``V`` and ``A`` absorb, and the
    1e-6 m stroke margin absorbs it on the stroke.

    **Invalid requests.** A request that is not a finite (6,) pose (NaN, inf, wrong shape, not
    numeric) is replaced by the neutral pose and counted: the platform brakes and returns to
    neutral within the limits. Translations beyond 100 platform sizes are clamped before the
    inverse kinematics (only to keep the arithmetic finite; such a pose is far outside the stroke
    and is clipped anyway).

    **Forward-kinematics failure.** If Newton's method does not converge on the clipped legs
    (``SolverError``, e.g. near a singular pose), the limiter tries the maximum-braking legs
    ``L[k-1] + vb dt``; if that fails too it holds the previous pose (``v[k] = 0``, which keeps the
    stroke and the speed limit but may exceed the acceleration limit when the legs were moving).
    Both are flagged (``last_fallback``) and counted. To keep them out of reach the limiter's leg
    box is the stroke narrowed by :func:`conditioned_margin`, so that every combination of legs in
    it is a well-conditioned pose: ``hexapod-24in``'s whole stroke box reaches past a singular
    surface (about 4 mm from three of its corners), where a request held at
    ``[0.67, 0, 0.381, 0, 0.51, 0]`` drove the limiter to a pose it could not solve for and the
    held pose gave 18.8 m/s^2 against its 6.9; with 10 mm in from each end it holds. (The box is
    checked on its corners and edges, not everywhere: a platform whose singular surface cuts
    into the box's interior only would still reach the fallback.)

    **What limiting does to the motion.** Clipping each leg on its own changes the shape of the
    pose (a pure surge request may come out with some pitch and heave), not only its size. That is
    the price of a last-resort limiter that must hold in every case; a washout filter that keeps
    its commands inside the envelope never sees it.

    Examples
    --------
    >>> from platforms.loading import load_platform
    >>> limiter = SafetyLimiter(load_platform("hexapod-1.2m"), dt=0.01)
    >>> pose = limiter.step(np.array([0.5, 0, 0, 0, 0, 0]))     # a 0.5 m surge step
    >>> limiter.last_limited
    True
    """

    def __init__(self, platform: StewartPlatform, dt: float, margin: float = 1e-6):
        if not isinstance(platform, StewartPlatform):
            raise InputError(f"platform: expected a StewartPlatform, got {type(platform).__name__}")
        dt = validation.command_sample_time(dt)
        try:
            margin = float(margin)
        except (TypeError, ValueError, OverflowError) as exc:
            raise InputError(f"margin: expected a non-negative number [m], got {margin!r}") from exc
        if not (math.isfinite(margin) and margin >= 0):
            raise InputError(f"margin: expected a non-negative finite number [m], got {margin!r}")
        self.platform = platform
        self._dt = dt
        self.margin = margin
        # Every combination of legs in the box must be a well-conditioned pose (conditioned_margin).
        self.conditioned_margin = conditioned_margin(platform)
        self._length_min = platform.leg_min + margin + self.conditioned_margin
        self._length_max = platform.leg_max - margin - self.conditioned_margin
        neutral = platform.neutral_legs
        if not (neutral.min() > self._length_min and neutral.max() < self._length_max):
            inward = f" (with the conditioned margin of {self.conditioned_margin:g} m)" if self.conditioned_margin else ""
            raise InputError(f"margin: expected a margin that keeps every neutral leg inside the stroke "
                             f"[{platform.leg_min:g} + margin, {platform.leg_max:g} - margin] m{inward}, got {margin!r} m")
        self._speed_max = platform.leg_speed_max * (1.0 - LIMIT_RTOL) - LENGTH_NOISE / dt
        self._accel_max = platform.leg_accel_max * (1.0 - LIMIT_RTOL) - LENGTH_NOISE / dt**2
        if self._speed_max < 0.5 * platform.leg_speed_max or self._accel_max < 0.5 * platform.leg_accel_max:
            # dt, or a platform whose limits move a leg almost nothing in one sample (one made in code)
            raise InputError(f"dt: expected a sample time in which the platform's leg_speed_max = "
                             f"{platform.leg_speed_max:g} m/s and leg_accel_max = {platform.leg_accel_max:g} m/s^2 "
                             f"move a leg well beyond the {LENGTH_NOISE:g} m float-noise margin (about 10 us or more "
                             f"for a real platform), got {dt!r} s")

        # Geometry as plain floats: per leg (px, py, pz, cx, cy, cz) with p the platform joint
        # (platform frame) and c = neutral_position - base joint (base frame).
        c = np.asarray(platform.neutral_position) - np.asarray(platform.base_joints)
        self._geometry = tuple(tuple(float(v) for v in (*p, *ci))
                               for p, ci in zip(np.asarray(platform.platform_joints), c))
        self._geometry_columns = tuple(np.array(col)[:, None] for col in zip(*self._geometry))  # (6, 1) each
        size = float(np.abs(platform.base_joints).max() + np.abs(platform.platform_joints).max()
                     + np.abs(platform.neutral_position).max() + platform.leg_max)
        self._clamp = 100.0 * size
        self._neutral_pose = (0.0,) * 6
        self._neutral_legs = self._lengths(self._neutral_pose)
        self._kernel_buffers = None  # the compiled leg kernel's buffers (_legs_of), made on first use
        self.last_run: LimiterRecord | None = None
        self.reset()

    dt = property(lambda self: self._dt, doc="Sample time [s] (read-only).")
    length_min = property(lambda self: self._length_min, doc="Shortest leg the limiter allows [m] (read-only).")
    length_max = property(lambda self: self._length_max, doc="Longest leg the limiter allows [m] (read-only).")
    speed_max = property(lambda self: self._speed_max, doc="Leg speed limit used [m/s] (read-only).")
    accel_max = property(lambda self: self._accel_max, doc="Leg acceleration limit used [m/s^2] (read-only).")

    # ------------------------------------------------------------------ state

    def reset(self) -> None:
        """Back to the neutral pose at rest (``L[-1] = L[-2] = neutral legs``); counters to zero.

        Only for a platform that is at neutral and at rest: the next command starts from there.
        A filter's own ``reset`` keeps the limiter's state (:meth:`reset_counts`), so a reset
        while the platform moves brakes it back to neutral rather than jumping there.
        """
        self._L = list(self._neutral_legs)  # L[k-1]
        self._v = [0.0] * 6  # v[k-1] = (L[k-1] - L[k-2]) / dt
        self._Ld = list(self._neutral_legs)  # desired legs of the previous request
        self._pose = self._neutral_pose  # previous output pose (FK warm start)
        self.reset_counts()

    @contextlib.contextmanager
    def from_neutral(self):
        """Within: the limiter starts at neutral at rest (a whole maneuver, offline); after: back
        in the state it had before (the platform's, if one is being stepped), with the run's
        counters, flags and :attr:`last_run`."""
        saved = (list(self._L), list(self._v), list(self._Ld), self._pose)
        self.reset()
        try:
            yield self
        finally:
            self._L, self._v, self._Ld, self._pose = saved

    def take_over(self, other: "SafetyLimiter") -> None:
        """Continue from where ``other``'s last command left the platform (legs, their speeds, the
        last request and pose), for a switch of filters while the platform moves: the commands
        after it brake from there within the limits, where a limiter at neutral would ask for a
        jump. Then the new filter's ``reset()`` starts its own state there too::

            new = ClassicalWashout(other_params, platform, dt)   # or an MPCWashout
            new.limiter.take_over(old.limiter)
            new.reset()

        (``with_params(..., continue_motion=True)`` does this.) Counters and flags stay this limiter's.

        Raises
        ------
        InputError
            ``other`` is not a SafetyLimiter of the same platform, sample time and margin (the
            legs it left may be outside another margin's stroke).
        """
        if not isinstance(other, SafetyLimiter):
            raise InputError(f"other: expected a SafetyLimiter, got {type(other).__name__}")
        if other.platform != self.platform or other.dt != self.dt or other.margin != self.margin:
            raise InputError(f"other: expected the limiter of a filter on the same platform at the same dt and "
                             f"margin ({self.platform.name}, {self.dt:g} s, {self.margin:g} m), got one on "
                             f"{other.platform.name} at {other.dt:g} s, {other.margin:g} m")
        self._L, self._v, self._Ld, self._pose = list(other._L), list(other._v), list(other._Ld), other._pose

    def motion_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(pose [m, rad], pose rate [m/s, rad/s]) of the last command: where the platform is and
        how it moves, the rate from the legs' speeds through the Jacobian at that pose."""
        pose = np.array(self._pose, dtype=float)
        rate = np.linalg.solve(self.platform.jacobian(pose), np.array(self._v, dtype=float))
        return pose, rate

    def reset_counts(self) -> None:
        """Counters and flags to zero; the state (the platform's last commands) stays."""
        self.last_limited = False
        self.last_invalid = False
        self.last_fallback = False
        self.limited_count = 0
        self.invalid_count = 0
        self.fallback_count = 0

    @property
    def legs(self) -> np.ndarray:
        """Leg lengths ``L[k-1]`` of the last output [m], shape (6,)."""
        return np.array(self._L)

    @property
    def leg_velocity(self) -> np.ndarray:
        """Leg velocities ``(L[k-1] - L[k-2]) / dt`` of the last output [m/s], shape (6,)."""
        return np.array(self._v)

    @property
    def pose(self) -> np.ndarray:
        """The last output pose, shape (6,) (the neutral pose after :meth:`reset`)."""
        return np.array(self._pose)

    # ------------------------------------------------------------------ kinematics (one pose)

    def _lengths(self, q) -> list[float]:
        """Leg lengths of one pose (plain floats), translations clamped to keep them finite."""
        x, y, z, roll, pitch, yaw = q
        big = self._clamp
        x = min(max(x, -big), big)
        y = min(max(y, -big), big)
        z = min(max(z, -big), big)
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        spsr, spcr = sp * sr, sp * cr
        r00, r01, r02 = cy * cp, cy * spsr - sy * cr, cy * spcr + sy * sr
        r10, r11, r12 = sy * cp, sy * spsr + cy * cr, sy * spcr - cy * sr
        r20, r21, r22 = -sp, cp * sr, cp * cr
        out = []
        for px, py, pz, cx, cyy, cz in self._geometry:
            lx = r00 * px + r01 * py + r02 * pz + cx + x
            ly = r10 * px + r11 * py + r12 * pz + cyy + y
            lz = r20 * px + r21 * py + r22 * pz + cz + z
            out.append(math.sqrt(lx * lx + ly * ly + lz * lz))
        return out

    def _legs_of(self, q) -> tuple[list[float], bool, list[float] | None]:
        """The legs of the pose ``q`` (:meth:`_lengths`), whether every leg can move to them now
        (:meth:`_transparent`), and the leg speeds of that move where the compiled kernel gave
        them (else None): one call of the kernel where there is one (:mod:`cueing.washout.kernels`,
        the same doubles; in Python the two took about a sixth of :meth:`ClassicalWashout.step
        <cueing.washout.classical.ClassicalWashout.step>`)."""
        kernel = kernels.limiter_legs()
        if kernel is None:
            Ld = self._lengths(q)
            return Ld, self._transparent(Ld), None
        if self._kernel_buffers is None:
            constants = (self._clamp, 1.0 / self._dt, self._accel_max * self._dt, 0.5 / self._accel_max,
                         self._length_min, self._length_max, self._speed_max)  # those of _transparent
            self._kernel_buffers = (kernels.doubles(itertools.chain.from_iterable(self._geometry)),
                                    kernels.doubles(constants), kernels.doubles([0.0] * kernels.LIMITER_IO))
        geometry, constants, io = self._kernel_buffers
        io[0:6] = q
        io[6:12] = self._L
        io[12:18] = self._v
        transparent = kernel(geometry, constants, io) == 1
        return io[18:24], transparent, io[24:30]

    def __getstate__(self):
        # ctypes buffers do not pickle; they are made again on first use.
        return {**self.__dict__, "_kernel_buffers": None}

    def _lengths_many(self, q: np.ndarray) -> np.ndarray:
        """Leg lengths of finite poses, both DOF-major: ``q`` (6, T) (rows x, y, z, roll, pitch,
        yaw) gives (6, T) (row i = leg i). :meth:`_lengths` vectorised, the same float operations
        in the same order (only ``np.cos``/``np.sin`` may differ from ``math.cos``/``math.sin``,
        see ``SCAN_TOL``). DOF-major because numpy runs over long contiguous rows, and broadcasts a
        (6, 1) column against a (T,) row, several times faster than over a short last axis."""
        big = self._clamp
        x, y, z = (np.minimum(np.maximum(q[i], -big), big) for i in range(3))
        roll, pitch, yaw = q[3], q[4], q[5]
        cr, sr = np.cos(roll), np.sin(roll)
        cp, sp = np.cos(pitch), np.sin(pitch)
        cy, sy = np.cos(yaw), np.sin(yaw)
        spsr, spcr = sp * sr, sp * cr
        r00, r01, r02 = cy * cp, cy * spsr - sy * cr, cy * spcr + sy * sr
        r10, r11, r12 = sy * cp, sy * spsr + cy * cr, sy * spcr - cy * sr
        r20, r21, r22 = -sp, cp * sr, cp * cr
        px, py, pz, cx, cyy, cz = self._geometry_columns  # each (6, 1)
        # In place (fewer fresh arrays), in _lengths' order: a += b computes the same a + b.
        lx = r00 * px
        lx += r01 * py
        lx += r02 * pz
        lx += cx
        lx += x
        ly = r10 * px
        ly += r11 * py
        ly += r12 * pz
        ly += cyy
        ly += y
        lz = r20 * px
        lz += r21 * py
        lz += r22 * pz
        lz += cz
        lz += z
        lx *= lx
        ly *= ly
        lz *= lz
        lx += ly
        lx += lz
        return np.sqrt(lx, out=lx)  # sqrt(lx*lx + ly*ly + lz*lz)

    def _legs_and_jacobian(self, q) -> tuple[list[float], list[list[float]]]:
        """Leg lengths and the (6, 6) Jacobian dL/dq of one pose (the formula of
        :meth:`StewartPlatform.jacobian`), as plain floats."""
        x, y, z, roll, pitch, yaw = q
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        spsr, spcr = sp * sr, sp * cr
        r00, r01, r02 = cy * cp, cy * spsr - sy * cr, cy * spcr + sy * sr
        r10, r11, r12 = sy * cp, sy * spsr + cy * cr, sy * spcr - cy * sr
        r20, r21, r22 = -sp, cp * sr, cp * cr
        lengths, J = [], []
        for px, py, pz, cx, cyy, cz in self._geometry:
            ax, ay, az = cx + x, cyy + y, cz + z  # o - b
            lx = r00 * px + r01 * py + r02 * pz + ax
            ly = r10 * px + r11 * py + r12 * pz + ay
            lz = r20 * px + r21 * py + r22 * pz + az
            L = math.sqrt(lx * lx + ly * ly + lz * lz)
            ux, uy, uz = lx / L, ly / L, lz / L
            wx = az * uy - ay * uz
            wy = ax * uz - az * ux
            wz = ay * ux - ax * uy
            lengths.append(L)
            J.append([ux, uy, uz, cp * (cy * wx + sy * wy) - sp * wz, cy * wy - sy * wx, wz])
        return lengths, J

    def _forward_kinematics(self, target: list[float], guess) -> tuple[tuple[float, ...], list[float]]:
        """Pose with legs ``target`` (to FK_TOL) by Newton from ``guess``, and its leg lengths."""
        # Angles beyond pi (a request that wrapped) would cost the guess its precision: wrap them.
        q = [v if k < 3 or abs(v) <= math.pi else math.remainder(v, math.tau) for k, v in enumerate(guess)]
        err = math.inf
        for it in range(FK_MAX_ITER + 1):
            lengths, J = self._legs_and_jacobian(q)
            res = [t - L for t, L in zip(target, lengths)]
            err = max(abs(r) for r in res)
            if not math.isfinite(sum(res)):  # max() can hide a NaN; a sum cannot
                break
            if err <= FK_TOL:
                return tuple(q), lengths
            if it == FK_MAX_ITER:
                break
            dq, info = _dgesv(J, res)[2:]  # LAPACK directly: a third of numpy.linalg.solve's overhead
            q = [a + b for a, b in zip(q, dq.tolist())]
            if info != 0 or not math.isfinite(sum(q)):
                break  # singular Jacobian or divergence (and math.cos(inf) would raise)
        raise SolverError(f"SafetyLimiter: forward kinematics did not converge to {FK_TOL:g} m in "
                          f"{FK_MAX_ITER} Newton steps (residual {err:.3g} m)")

    # ------------------------------------------------------------------ limiting

    def _brake(self, distance: float) -> float:
        """``b(D)``: largest velocity towards a stroke end ``D`` away that can still stop before it."""
        if distance <= 0.0:
            return 0.0
        dt = self._dt
        return 2.0 * distance / (dt + math.sqrt(dt * dt + 2.0 * distance / self._accel_max))

    def _parse(self, pose) -> tuple[float, ...] | None:
        """The request as six finite floats, or None when it is not a finite (6,) pose; angles
        beyond +/-pi as their equivalent within it (:func:`_wrapped_angles`)."""
        if type(pose) is np.ndarray and pose.shape == (6,) and pose.dtype == np.float64:
            q = tuple(pose.tolist())
        else:
            try:
                a = np.asarray(pose, dtype=float)
            except (TypeError, ValueError, OverflowError):  # 10**400 is an int no float holds
                return None
            if a.shape != (6,):
                return None
            q = tuple(a.tolist())
        for v in q:
            if not math.isfinite(v):
                return None
        if abs(q[3]) > math.pi or abs(q[4]) > math.pi or abs(q[5]) > math.pi:
            q = q[:3] + tuple(_wrapped_angles(q[3:]))
        return q

    def _transparent(self, Ld) -> bool:
        """Every leg's velocity towards the legs ``Ld`` is admissible (the same interval as in
        :meth:`step`, the braking bound written as "the stopping point is inside the stroke")."""
        L, vp = self._L, self._v
        inv_dt, adt, inv_2a = 1.0 / self._dt, self._accel_max * self._dt, 0.5 / self._accel_max
        lo_end, hi_end, V = self._length_min, self._length_max, self._speed_max
        for i in range(6):
            v = (Ld[i] - L[i]) * inv_dt
            if not (abs(v - vp[i]) <= adt and abs(v) <= V and lo_end <= Ld[i] + v * abs(v) * inv_2a <= hi_end):
                return False
        return True

    def admits(self, pose_desired) -> bool:
        """Whether :meth:`step` would pass ``pose_desired`` unlimited now (it changes no state).

        Parameters
        ----------
        pose_desired : array_like, shape (6,)
            Requested pose [m, m, m, rad, rad, rad], as for :meth:`step`.

        Returns
        -------
        bool
            True when the request is a finite pose every leg can reach this sample within the
            speed, acceleration and braking bounds (:meth:`step` then returns it, its angles
            beyond +/-pi as their equivalents within); False otherwise (an invalid request too).
        """
        q = self._parse(pose_desired)
        # In Python, not the compiled kernel: admits writes nothing, not even the kernel's buffer,
        # which a step in another thread may be using (measured: that let 1655 of 200,000
        # concurrent steps pass a 0.3-m jump unlimited).
        return q is not None and self._transparent(self._lengths(q))

    def step(self, pose_desired) -> np.ndarray:
        """Limit one requested pose; the pose to command now.

        Parameters
        ----------
        pose_desired : array_like, shape (6,)
            Requested pose ``[x, y, z, roll, pitch, yaw]`` relative to neutral [m, m, m, rad, rad,
            rad]. Anything that is not a finite (6,) pose is taken as a request for neutral and
            counted (``last_invalid``, ``invalid_count``); it never raises.

        Returns
        -------
        ndarray, shape (6,)
            The request itself (same values) when it is within the limits, else a pose whose legs
            are the clipped legs (see Notes of the class). Always finite, always inside the
            envelope.

        Notes
        -----
        One thread steps a limiter (its state is the platform's last commands, and the compiled
        check works in a buffer of the limiter's); :meth:`admits` may be called from another.
        """
        q = self._parse(pose_desired)
        invalid = q is None
        if invalid:
            q = self._neutral_pose
            Ld = self._neutral_legs
            transparent, speeds = self._transparent(Ld), None
        else:
            Ld, transparent, speeds = self._legs_of(q)
        L, vp = self._L, self._v
        dt, A, V = self._dt, self._accel_max, self._speed_max
        inv_dt, adt = 1.0 / dt, A * dt
        lo_end, hi_end = self._length_min, self._length_max
        fallback = False
        if transparent:
            out, realised = q, Ld
        else:
            planned, braking = [], []
            Ld_prev = self._Ld
            brake = self._brake
            for i in range(6):
                Li, vi = L[i], vp[i]
                vt = (Ld[i] - Ld_prev[i]) * inv_dt
                e = Ld[i] - Li - vt * dt
                vr = vt + math.copysign(brake(abs(e)), e)
                lo = max(vi - adt, -V, -brake(Li - lo_end))
                hi = min(vi + adt, V, brake(hi_end - Li))
                vb = vi - adt if vi > adt else (vi + adt if vi < -adt else 0.0)
                v = min(max(vr, lo), hi) if lo <= hi else vb
                planned.append(Li + v * dt)
                braking.append(Li + vb * dt)
            try:
                out, realised = self._forward_kinematics(planned, self._pose)
            except SolverError:
                fallback = True
                try:
                    out, realised = self._forward_kinematics(braking, self._pose)
                except SolverError:
                    out, realised = self._pose, list(L)

        # The kernel's speeds are those of a move to Ld, the same doubles as these when it is realised.
        self._v = speeds if transparent and speeds is not None else [(a - b) * inv_dt for a, b in zip(realised, L)]
        self._L = list(realised)
        self._Ld = list(Ld)
        self._pose = out
        self.last_limited = not transparent
        self.last_invalid = invalid
        self.last_fallback = fallback
        self.limited_count += not transparent
        self.invalid_count += invalid
        self.fallback_count += fallback
        return np.array(out)

    def run(self, poses) -> np.ndarray:
        """Limit a whole sequence of requests: exactly repeated :meth:`step`, from the current state.

        Parameters
        ----------
        poses : array_like, shape (T, 6)
            Requested poses, one per ``dt``. Non-finite rows are requests for neutral (as in
            :meth:`step`).

        Returns
        -------
        ndarray, shape (T, 6)
            The poses to command. The per-sample flags are in :attr:`last_run`.

        Raises
        ------
        InputError
            ``poses`` not a numeric (T, 6) array (a whole array of the wrong shape is a programming
            error, unlike one bad sample in the real-time loop).

        Notes
        -----
        Starts from the limiter's current state and leaves it at the end of the sequence; call
        :meth:`reset` first for a run from neutral at rest. The result (poses, flags, counters and
        the final state) is bit-identical to calling :meth:`step` on every row, but the transparent
        stretches cost no step():

        1. The desired legs of all rows are computed at once (:meth:`_lengths_many`) and every
           sample is tested for transparency (:meth:`_surely_transparent`) on the assumption that
           every earlier sample was passed through, i.e. that the state before sample ``k`` is
           ``L = Ld[k-1]``, ``v = (Ld[k-1] - Ld[k-2]) / dt`` (samples 0 and 1 use the actual state).
        2. From the current sample up to the next one that is not surely transparent, the rows are
           passed through at once and the state is set to what step() would have left (its legs
           and velocity recomputed with step()'s own scalar inverse kinematics, so they are
           bit-identical).
        3. That sample and the following ones go through step() itself, until two consecutive
           valid requests came out unchanged: the state is then again ``L = Ld[k-1]``, ``v =
           (Ld[k-1] - Ld[k-2]) / dt``, and 2. resumes.

        The test of 1. has ``SCAN_TOL`` to spare on every bound, so it can only be stricter than
        step()'s: a sample within about 1e-12 m (1e-10 m/s at 100 Hz) of a bound, or one that is
        invalid, is simply left to step(), which then decides exactly. A transparent 6000-sample
        run costs about 1.5 ms (35 ms as 6000 step() calls); each limited sample adds its step(),
        20-100 us, and the two clean ones after a burst 6 us each.
        """
        try:
            a = np.asarray(poses, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int no float holds
            raise InputError(f"poses: expected a numeric array of shape (T, 6), got {type(poses).__name__}") from exc
        if a.ndim != 2 or a.shape[1] != 6:
            raise InputError(f"poses: expected shape (T, 6), got {a.shape}")
        beyond = (np.abs(a[:, 3:]) > math.pi).any(axis=1) & np.isfinite(a).all(axis=1)
        if beyond.any():  # step()'s _parse, on the (valid) rows that need it
            a = a.copy()
            for k in np.flatnonzero(beyond).tolist():
                a[k, 3:] = _wrapped_angles(a[k, 3:].tolist())
        n = a.shape[0]
        out = np.empty((n, 6))
        limited = np.zeros(n, dtype=bool)
        invalid = np.zeros(n, dtype=bool)
        fallback = np.zeros(n, dtype=bool)
        stops = np.flatnonzero(~self._surely_transparent(a)).tolist()  # the samples left to step()
        stops.append(n)
        step = self.step
        k = 0
        for stop in stops:
            if stop < k:
                continue  # already stepped
            if stop > k:  # rows k .. stop-1 pass through
                out[k:stop] = a[k:stop]
                self._pass_through(a, k, stop)
                k = stop
            clean = 0  # consecutive valid, unlimited steps
            while k < n and clean < 2:
                out[k] = step(a[k])
                limited[k] = self.last_limited
                invalid[k] = self.last_invalid
                fallback[k] = self.last_fallback
                clean = clean + 1 if not (self.last_limited or self.last_invalid) else 0
                k += 1
        self.last_run = LimiterRecord(limited=limited, invalid=invalid, fallback=fallback)
        return out

    def _surely_transparent(self, a: np.ndarray) -> np.ndarray:
        """(T,) bool: sample ``k`` of ``a`` (T, 6) is a valid request that :meth:`step` passes
        through unchanged, provided every earlier sample of ``a`` was passed through (from the
        current state), with ``SCAN_TOL`` to spare on every bound (see :meth:`run`)."""
        n = a.shape[0]
        if n == 0:
            return np.zeros(0, dtype=bool)
        q = np.ascontiguousarray(a.T)  # (6, T)
        valid = np.isfinite(q).all(axis=0)
        Ld = self._lengths_many(np.where(valid, q, 0.0))  # (6, T), invalid rows as neutral
        dt, A, V = self._dt, self._accel_max, self._speed_max
        inv_dt, adt, inv_2a = 1.0 / dt, A * dt, 0.5 / A
        # The legs before each sample (the state's for sample 0) and the velocities, as in step().
        prev = np.empty_like(Ld)
        prev[:, 0] = self._L
        prev[:, 1:] = Ld[:, :-1]
        v = (Ld - prev) * inv_dt
        vp = np.empty_like(Ld)
        vp[:, 0] = self._v
        vp[:, 1:] = v[:, :-1]
        # Each leg is off by at most SCAN_TOL, so each velocity by at most dv, each velocity change
        # by 2 dv, and the stopping point L + v |v| / (2 A) by at most stop_tol.
        dv = 2.0 * SCAN_TOL * inv_dt
        speed = np.abs(v)
        stop = Ld + v * speed * inv_2a
        stop_tol = SCAN_TOL + (2.0 * speed + dv) * (dv * inv_2a)
        ok = np.abs(v - vp) <= adt - 2.0 * dv
        ok &= speed <= V - dv
        ok &= stop - stop_tol >= self._length_min
        ok &= stop + stop_tol <= self._length_max
        return ok.all(axis=0) & valid

    def _pass_through(self, a: np.ndarray, start: int, stop: int) -> None:
        """Leave the state as :meth:`step` on the valid, transparent rows ``a[start:stop]`` would."""
        last = tuple(a[stop - 1].tolist())
        L = self._lengths(last)  # step()'s own arithmetic: the state is bit-identical
        before = self._lengths(tuple(a[stop - 2].tolist())) if stop - start >= 2 else self._L
        inv_dt = 1.0 / self._dt
        self._v = [(x - y) * inv_dt for x, y in zip(L, before)]
        self._L = L
        self._Ld = list(L)
        self._pose = last
        self.last_limited = self.last_invalid = self.last_fallback = False
