"""Classical washout (Reid & Nahon structure) in six degrees of freedom, with the sustained-force seat.

::

    f - f_rest --gain, limit--> high-pass (2nd order*, 1st order) --1/s^2--> x, y, z
               --tilt gain--> low-pass (2nd order) --asin(f/g)--> angle limit, rate limit --+
                          tilt pivot k: x, y, z += k (r - R_tilt r), r the head's position |
    omega      --gain, limit--> high-pass (2nd order*, 1st order) --1/s----------> angles <-+
    f - felt f of the applied pose (what the platform does not deliver) --> seat load, lateral [g]
    pose ----------------------------------------------------------------> safety limiter --> platform

    * optionally stiffening with the channel's position or angle (``stiffening_excursion``;
      the spring loop of :mod:`cueing.washout.loops`, compiled where a C compiler is)

The channels work in the platform's base frame with head axes taken as base axes (the
Reid & Nahon transformations L_IS and T_s taken as the identity). That also leaves out the
gravity that the rotational channels' own angles tilt into the felt force, g sin(angle): first
order in the angle, the order of the cues (on the C172 roll into a turn the defaults' roll
gives up to 0.65 m/s^2 of false lateral force, against the vehicle's 0.47). The felt motion
(:func:`cueing.felt_motion.felt_motion`) is exact, so the perception error scores it, and the
residual seat drive makes up part of it.

References
----------
Reid, L. D. & Nahon, M. A. (1985). Flight simulation motion-base drive algorithms: part 1.
UTIAS Report 296. literature.md section 3.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from cueing import toml_io, validation
from cueing.errors import InputError
from cueing.felt_motion import DEFAULT_HEAD_POSITION, checked_head_position, felt_at_head, felt_backward_sample
from cueing.motion import MAX_ANGULAR_VELOCITY, MAX_SPECIFIC_FORCE, STANDARD_GRAVITY, HeadMotion
from cueing.washout import kernels, loops
from cueing.washout.discrete import DiscreteFilter, low_pass_2, series
from cueing.washout.limiter import SafetyLimiter
from cueing.washout.step_clock import StepClock
from platforms import PoseTrajectory, StewartPlatform, SustainedForceSeat, load_platform
from platforms.numbers import NOT_NUMBERS, is_real


#: Largest break frequency [rad/s] and damping ratio [-] of a channel's filters, smallest
#: stiffening excursion [m or rad] and tilt acceleration limit [rad/s^2]: far beyond any washout (a
#: 1000-rad/s filter is 160 Hz, above the Nyquist frequency of a 100-Hz filter), and where the
#: discretised filters stay finite (hp_omega = 1e200 overflowed, hp_zeta = 1e300 gave NaN
#: coefficients and a washout stuck at neutral without a word, an excursion of 1e-170 divided by
#: zero, and so did an acceleration limit of 5e-324, whose limit * dt^2 is 0).
MAX_BREAK_FREQUENCY = 1000.0
MAX_DAMPING = 100.0
MIN_EXCURSION = 1e-4
MIN_TILT_ACCELERATION = 1e-4
#: Largest tilt rate limit [rad/s] (28.6 deg/s): tilt coordination is kept near the 2-3 deg/s
#: rotation threshold, so a limit of 3 is one in deg/s (172 deg/s read as rad/s, no limit at all).
MAX_TILT_RATE = 0.5
_MAXIMA = {"hp_omega": (MAX_BREAK_FREQUENCY, "rad/s"), "hp_omega_b": (MAX_BREAK_FREQUENCY, "rad/s"),
           "lp_omega": (MAX_BREAK_FREQUENCY, "rad/s"), "hp_zeta": (MAX_DAMPING, "-"), "lp_zeta": (MAX_DAMPING, "-")}


def _check_channel(channel, name, fields_positive, fields_nonnegative):
    for f in fields_positive + fields_nonnegative:
        v = validation.positive(getattr(channel, f), f"{name}.{f}", allow_zero=f in fields_nonnegative)
        if f in _MAXIMA and v > _MAXIMA[f][0]:
            most, unit = _MAXIMA[f]
            raise InputError(f"{name}.{f}: expected at most {most:g} [{unit}], got {getattr(channel, f)!r}")
        _store_float(channel, f, v)


def _store_float(channel, field_name: str, value: float) -> None:
    """Keep a checked value as a Python float: a NumPy float32 was accepted, and to_toml then
    raised TypeError (not TOML serializable)."""
    object.__setattr__(channel, field_name, float(value))


def _real(value) -> float | None:
    """``value`` as a float if it is a real number (Python's or NumPy's, not a bool) a float holds, else None."""
    if not is_real(value):
        return None
    try:
        return float(value)
    except OverflowError:  # an int no float holds
        return None


def _check_excursion(channel, name: str, unit: str) -> None:
    e = _real(channel.stiffening_excursion)
    if e is None or not e >= MIN_EXCURSION:  # (NaN fails it)
        raise InputError(f"{name}.stiffening_excursion: expected a value >= {MIN_EXCURSION:g} [{unit}] (inf: none, "
                         f"a linear washout), got {channel.stiffening_excursion!r}")
    _store_float(channel, "stiffening_excursion", e)


class _Stiffening:
    """What a translational and a rotational channel share: the 2nd-order high-pass that may
    stiffen with the channel's excursion, behind an optional linear 1st-order high-pass."""

    @property
    def stiffens(self) -> bool:
        return self.stiffening_excursion < math.inf

    def first_order_filter(self):
        """(num, den) of the extra 1st-order high-pass, or None (``hp_omega_b`` 0)."""
        return ([1.0, 0.0], [1.0, self.hp_omega_b]) if self.hp_omega_b > 0 else None


@dataclass(frozen=True)
class TranslationalChannel(_Stiffening):
    """One translational channel (surge, sway or heave).

    Parameters
    ----------
    gain : float
        Scale on the specific-force deviation from rest [-].
    limit : float
        Limit on the scaled specific force [m/s^2].
    hp_omega : float
        Break frequency of the 2nd-order high-pass [rad/s].
    hp_zeta : float
        Damping of the 2nd-order high-pass [-].
    hp_omega_b : float
        Break frequency of the extra 1st-order high-pass [rad/s]; 0 = none (then a sustained
        acceleration leaves a constant offset of f / hp_omega^2).
    stiffening_excursion : float
        Excursion [m] at which the 2nd-order high-pass's break frequency has grown by sqrt(2);
        ``inf`` (default) = none, a linear washout. The break frequency is
        ``hp_omega sqrt(1 + (x / stiffening_excursion)^2)`` at the channel's position ``x`` (its
        damping ratio kept), a spring that stiffens with the stroke in use: small, broadband motion
        (turbulence) is washed out slowly and so reproduced with little false cue, large sustained
        inputs are pushed back as hard as a fast linear washout would. Measured (December 2026),
        the default tune with the three excursions free (0.01 to 1 m): tuning / held-out mean cuts
        18.8 / 10.2 % (seeds 1, 2: 20.4 / 8.0 %, 19.2 / 9.6 %) against 17.1 / 7.9 % (18.4 / 4.6 %,
        17.5 / 2.8 %) with linear channels; every seed stiffens all three (heave 16-39 mm, sway
        42-80 mm), seed 0 with a sway washout of 0.34 rad/s where the linear tune had 1.5. (With
        the tune polish's combined moves: 20.8 / 10.3 %.)
    """

    gain: float = 0.5
    limit: float = 10.0
    hp_omega: float = 2.0
    hp_zeta: float = 1.0
    hp_omega_b: float = 0.5
    stiffening_excursion: float = math.inf

    def check(self, name: str) -> None:
        _check_channel(self, name, ("limit", "hp_omega", "hp_zeta"), ("gain", "hp_omega_b"))
        _check_excursion(self, name, "m")

    def position_filter(self):
        """(num, den) from scaled specific force [m/s^2] to position [m]: high-passes then 1/s^2."""
        hp2 = ([1.0], [1.0, 2.0 * self.hp_zeta * self.hp_omega, self.hp_omega**2])  # s^2 cancelled
        first = self.first_order_filter()
        return hp2 if first is None else series(hp2, first)


@dataclass(frozen=True)
class RotationalChannel(_Stiffening):
    """One rotational channel (roll, pitch or yaw).

    Parameters
    ----------
    gain : float
        Scale on the angular rate [-].
    limit : float
        Limit on the scaled rate [rad/s].
    hp_omega, hp_zeta : float
        2nd-order high-pass on the rate [rad/s], [-].
    hp_omega_b : float
        Extra 1st-order high-pass [rad/s]; 0 = none.
    stiffening_excursion : float
        Angle [rad] at which the 2nd-order high-pass's break frequency has grown by sqrt(2);
        ``inf`` (default) = none, a linear washout. As
        :attr:`TranslationalChannel.stiffening_excursion`, with the channel's angle for its
        position: small rotations are washed out slowly, large ones pushed back hard.
    """

    gain: float = 0.5
    limit: float = 1.0
    hp_omega: float = 1.0
    hp_zeta: float = 1.0
    hp_omega_b: float = 0.0
    stiffening_excursion: float = math.inf

    def check(self, name: str) -> None:
        _check_channel(self, name, ("limit", "hp_omega", "hp_zeta"), ("gain", "hp_omega_b"))
        _check_excursion(self, name, "rad")

    def angle_filter(self):
        """(num, den) from scaled rate [rad/s] to angle [rad]: high-passes then 1/s."""
        hp2 = ([1.0, 0.0], [1.0, 2.0 * self.hp_zeta * self.hp_omega, self.hp_omega**2])  # one s cancelled
        first = self.first_order_filter()
        return hp2 if first is None else series(hp2, first)


@dataclass(frozen=True)
class TiltChannel:
    """Tilt coordination: the sustained surge and sway specific force through gravity.

    Parameters
    ----------
    gain : float
        Scale on the longitudinal / lateral specific-force deviation [-].
    lp_omega, lp_zeta : float
        2nd-order low-pass [rad/s], [-].
    rate_limit : float
        Tilt rate limit [rad/s]; kept near the rotation threshold so the tilt is not felt as rotation.
    angle_limit : float
        Tilt angle limit [rad].
    acceleration_limit : float
        Tilt acceleration limit [rad/s^2]; ``inf`` (default) = none. Without one, the rate limit
        switches the tilt rate within a sample whenever the target outruns it, and each switch is
        an angular-acceleration impulse that the head feels as a lateral (or longitudinal) force
        through its lever arm: measured on the 737 turbulence with a tune's fast tilt (low-pass
        3.4 rad/s), 4.7 rad/s^2 peaks, 2.8 m/s^2 of felt f_y at a head 1 m above the platform
        against the vehicle's 0.3 rms. With a limit the tilt follows its target by the fastest
        motion within both limits that stops at it (the rate still never above ``rate_limit``).
    pivot : float
        Where the tilt turns the cockpit, as a fraction of the way from the platform's centre (0,
        default: the pose's own origin, as Reid & Nahon) to the pilot's head (1) [-]. At 1 the
        platform translates with each tilt so that the tilt alone does not move the head: its
        onset then gives the head no lateral (or longitudinal) acceleration in the wrong direction,
        and the rate limiter's switches no impulse of felt force. The cost is stroke: about the
        head's height times the tilt angle (0.1 m for 5.7 deg, a 0.1-g sustained force, at 1 m).
        Measured (December 2026), the default tune's parameters (seed 0) with only the pivot
        changed from 0 to 1: mean cost / default cost 0.839 -> 0.827 on the tuning maneuvers and
        0.977 -> 0.900 on the held-out ones (737 turbulence 0.984 -> 0.876, Dutch roll 0.996 ->
        0.873), none worse; the defaults with a pivot of 1: 0.997 / 0.955.
    """

    gain: float = 0.5
    lp_omega: float = 1.5
    lp_zeta: float = 1.0
    rate_limit: float = math.radians(3.0)
    angle_limit: float = math.radians(15.0)
    acceleration_limit: float = math.inf
    pivot: float = 0.0

    def check(self, name: str) -> None:
        _check_channel(self, name, ("lp_omega", "lp_zeta", "rate_limit", "angle_limit"), ("gain",))
        k = _real(self.pivot)
        if k is None or not 0.0 <= k <= 1.0:
            raise InputError(f"{name}.pivot: expected a fraction in [0, 1] (0: the platform's centre, 1: the "
                             f"pilot's head), got {self.pivot!r}")
        _store_float(self, "pivot", k)
        a = _real(self.acceleration_limit)
        if a is None or not a >= MIN_TILT_ACCELERATION:  # (NaN fails it)
            raise InputError(f"{name}.acceleration_limit: expected a value >= {MIN_TILT_ACCELERATION:g} [rad/s^2] "
                             f"(inf: none), got {self.acceleration_limit!r}")
        _store_float(self, "acceleration_limit", a)
        if self.angle_limit >= math.pi / 2:
            raise InputError(f"{name}.angle_limit: expected below pi/2 rad, got {self.angle_limit!r}")
        if self.rate_limit > MAX_TILT_RATE:
            raise InputError(f"{name}.rate_limit: expected at most {MAX_TILT_RATE:g} rad/s "
                             f"({math.degrees(MAX_TILT_RATE):.1f} deg/s; tilt coordination stays near the 2-3 deg/s "
                             f"rotation threshold: a value in deg/s?), got {self.rate_limit!r}")


#: What the sustained-force seat can be driven by (``ClassicalWashout(seat_drive=...)``).
_SEAT_DRIVES = ("residual", "sustained")


def _rotational(**kw):
    return field(default_factory=lambda: RotationalChannel(**kw))


@dataclass(frozen=True)
class ClassicalParams(toml_io.TomlParams):
    """All parameters of the classical washout; defaults are the issue's starting point for hexapod-1.2m.

    Translational gain 0.5, hp_omega 2.0 rad/s, hp_zeta 1.0, hp_omega_b 0.5 rad/s, no
    stiffening; rotational gain 0.5, hp_omega 1.0 rad/s, hp_zeta 1.0, hp_omega_b 0; tilt gain
    0.5, lp_omega 1.5 rad/s, lp_zeta 1.0, rate limit 3 deg/s, angle limit 15 deg, no tilt
    acceleration limit. Input limits: 10 m/s^2 and 1 rad/s (a choice: they clip only the
    violent, which the safety limiter catches anyway).
    ``to_toml``/``from_toml`` write and read one table per channel.
    """

    surge: TranslationalChannel = field(default_factory=TranslationalChannel)
    sway: TranslationalChannel = field(default_factory=TranslationalChannel)
    heave: TranslationalChannel = field(default_factory=TranslationalChannel)
    roll: RotationalChannel = field(default_factory=RotationalChannel)
    pitch: RotationalChannel = field(default_factory=RotationalChannel)
    yaw: RotationalChannel = field(default_factory=RotationalChannel)
    tilt: TiltChannel = field(default_factory=TiltChannel)

    def __post_init__(self):
        kinds = {"surge": TranslationalChannel, "sway": TranslationalChannel, "heave": TranslationalChannel,
                 "roll": RotationalChannel, "pitch": RotationalChannel, "yaw": RotationalChannel,
                 "tilt": TiltChannel}
        for name, kind in kinds.items():
            channel = getattr(self, name)
            if not isinstance(channel, kind):
                raise InputError(f"{name}: expected {kind.__name__}, got {type(channel).__name__}")
            channel.check(name)



class WashoutCommand(NamedTuple):
    """One real-time command (a named tuple: cheap to make 1000 times a second).

    Attributes
    ----------
    t : float
        Sample time [s].
    pose : ndarray, shape (6,)
        Platform pose [x, y, z, roll, pitch, yaw] [m, rad], inside the envelope (the safety
        limiter's output; only a black box scored with ``limit=False`` passes its own poses).
    seat_load_g, seat_lateral_g : float
        Sustained-force seat command [g] (1 g = sitting still), NaN without a seat. The load is
        within the seat's range of operation; the lateral force is as asked, and the seat's
        allocation (:meth:`~platforms.seat.SustainedForceSeat.allocate`) scales it down to what
        the seat can give at that load.
    limited : bool
        The safety limiter changed the pose.
    valid_input : bool
        False when the sample was missing, not finite or beyond the plausible (50 g, 50 rad/s:
        :func:`vehicle_sample`) and was taken as no motion.
    """

    t: float
    pose: np.ndarray
    seat_load_g: float
    seat_lateral_g: float
    limited: bool
    valid_input: bool


def vehicle_sample(specific_force, angular_velocity) -> tuple[float, ...] | None:
    """One real-time input sample as six floats ``(fx, fy, fz, wx, wy, wz)`` [m/s^2, rad/s], or None
    when it is missing, malformed, not finite or beyond the plausible (a specific-force component
    beyond :data:`~cueing.motion.MAX_SPECIFIC_FORCE`, a rate beyond
    :data:`~cueing.motion.MAX_ANGULAR_VELOCITY`); the filters then take it as no motion and count
    it in ``invalid_samples``. Left in, one absurd sample would swamp a filter's state for minutes
    (a 1e300 lateral force held the classical tilt at its limit for 466 s). Text, bools and
    unordered containers are malformed too: ``"1"`` is no measurement, and a set's order is none."""
    # (type() first: the usual lists, tuples and arrays of floats pass without the isinstance checks
    # of every value, which tripled this function's 0.55 us)
    if ((type(specific_force) not in _VECTORS and isinstance(specific_force, _NOT_VECTORS))
            or (type(angular_velocity) not in _VECTORS and isinstance(angular_velocity, _NOT_VECTORS))):
        return None
    try:
        fx, fy, fz = specific_force
        wx, wy, wz = angular_velocity
        for v in (fx, fy, fz, wx, wy, wz):
            if type(v) not in _NUMBERS and isinstance(v, NOT_NUMBERS):
                return None
        fx, fy, fz, wx, wy, wz = float(fx), float(fy), float(fz), float(wx), float(wy), float(wz)
    except (TypeError, ValueError, OverflowError):  # 10**400 is an int no float holds
        return None
    f_max, w_max = MAX_SPECIFIC_FORCE, MAX_ANGULAR_VELOCITY
    # On the floats: abs() of the raw values overflowed for NumPy's most negative integers (an
    # int32 "no data" marker passed as -2.1e9 m/s^2). NaN fails every comparison, so it is
    # rejected with inf and the out-of-range values.
    if (abs(fx) <= f_max and abs(fy) <= f_max and abs(fz) <= f_max
            and abs(wx) <= w_max and abs(wy) <= w_max and abs(wz) <= w_max):
        return fx, fy, fz, wx, wy, wz
    return None


#: What vehicle_sample refuses as a sample's vector (and as one of its numbers, NOT_NUMBERS); and
#: the usual types of each, which it need not check.
_NOT_VECTORS = (str, bytes, set, frozenset, dict)
_VECTORS = (list, tuple, np.ndarray)
_NUMBERS = (float, np.float64, int)


def implausible_samples(motion: HeadMotion) -> np.ndarray:
    """(T,) bool: the samples of ``motion`` that :func:`vehicle_sample` rejects (a component beyond
    :data:`~cueing.motion.MAX_SPECIFIC_FORCE` or :data:`~cueing.motion.MAX_ANGULAR_VELOCITY`)."""
    f, w = np.abs(motion.specific_force), np.abs(motion.angular_velocity)
    if f.max(initial=0.0) <= MAX_SPECIFIC_FORCE and w.max(initial=0.0) <= MAX_ANGULAR_VELOCITY:
        return np.zeros(len(motion), dtype=bool)  # the usual case; the row test below is 10x slower
    return (f > MAX_SPECIFIC_FORCE).any(axis=1) | (w > MAX_ANGULAR_VELOCITY).any(axis=1)


def checked_motion(motion, dt: float) -> HeadMotion:
    """``motion`` itself if it is a :class:`HeadMotion` sampled at a filter's ``dt`` [s], else an
    InputError naming ``motion`` (what a filter's ``run`` and preview take: no resampling)."""
    if not isinstance(motion, HeadMotion):
        raise InputError(f"motion: expected HeadMotion, got {type(motion).__name__}")
    if abs(motion.dt - dt) > 1e-9 * dt:
        raise InputError(f"motion: expected dt = {dt} s (the filter's), got {motion.dt} s; resample explicitly")
    return motion


def plausible_motion(motion: HeadMotion) -> HeadMotion:
    """``motion`` with each sample that :func:`vehicle_sample` rejects (a component beyond
    :data:`~cueing.motion.MAX_SPECIFIC_FORCE` or :data:`~cueing.motion.MAX_ANGULAR_VELOCITY`) as
    rest: upright, no rotation, no angular acceleration; ``motion`` itself when there is none. What
    a filter's ``run`` takes, so that it gives what ``step`` gives sample by sample. (A
    ``HeadMotion`` may hold any finite size: the felt motion of a platform that leaves its
    envelope can be absurd, and is scored as such.)"""
    beyond = implausible_samples(motion)
    if not beyond.any():
        return motion
    f, w = motion.specific_force, motion.angular_velocity
    f, w, alpha = f.copy(), w.copy(), motion.angular_acceleration.copy()
    f[beyond] = (0.0, 0.0, -STANDARD_GRAVITY)
    w[beyond] = 0.0
    alpha[beyond] = 0.0
    return HeadMotion(motion.t, f, w, alpha)


class Request(NamedTuple):
    """What a classical washout asks of the platform over a maneuver, before the safety limiter."""

    poses: np.ndarray  #: (T, 6) requested poses [m, rad]
    roll_tilt: np.ndarray  #: (T,) the tilt channel's share of the roll [rad] (the seat's "sustained" drive)


@dataclass(frozen=True, eq=False)
class SeatCommand:
    """Sustained-force seat command over a maneuver: ``t`` [s], ``load_g`` and ``lateral_g`` [g], (T,)."""

    t: np.ndarray
    load_g: np.ndarray
    lateral_g: np.ndarray


_TRANSLATIONS = ("surge", "sway", "heave")
_ROTATIONS = ("roll", "pitch", "yaw")


class ClassicalWashout:
    """Classical washout filter with tilt coordination, a sustained-force seat and a safety limiter.

    Parameters
    ----------
    params : ClassicalParams
    platform : StewartPlatform or str
        Platform (or its name / file); default ``"hexapod-1.2m"``.
    dt : float
        Sample time [s] of ``step`` and of the maneuvers given to ``run``, 1e-5 to 0.1 s.
    seat : SustainedForceSeat or None
        The seat to drive (default one with the seed's parameters); None: no seat.
    seat_drive : {"residual", "sustained"}
        What the seat makes up. ``"residual"`` (default): the vertical and lateral specific force
        at the head that the platform does not deliver, the vehicle's less the platform's felt
        (exact kinematics of the applied poses, rates and accelerations by backward differences, so
        causal), as the MPC's seat does; so the seat also makes up what the heave gain and the
        high-pass leave of the fast part. ``"sustained"`` (the default until December 2026): the
        vehicle's sustained vertical force (a low-pass at the heave channel's break frequency,
        complementary to its high-pass) and the sustained lateral force the roll tilt does not
        deliver. Measured over the 16 built-in maneuvers with the default parameters, residual
        against sustained: lower or equal on every one, mean cost ratio 0.982; the seat channels'
        error 4-12x lower (737 Dutch roll 18.4 -> 3.4 of a total 155.5 -> 140.5, c172x
        turbulence 29.1 -> 6.5 of 593 -> 571, common lateral force 14.7 -> 2.0 of 498.5 -> 485.9;
        the sustained steps unchanged, throttle step 879.5 both). (Under the seat-pressure model
        before ``SeatPressureParams.tuberosity_share``, with the body's load 3.1x too perceptible,
        the mean ratio was 0.913.) A ``step`` costs about 5 us more (the exact felt kinematics of
        one sample on plain floats, :func:`cueing.felt_motion.felt_sample`; 737 turbulence, median
        37 us against 32 us).
    head_position : array_like, shape (3,)
        Pilot's head in the platform frame [m], where ``"residual"`` takes the platform's felt
        force (default 1 m above the joint plane, as :func:`cueing.evaluation.evaluate`).
    real_time : bool
        True (default): :meth:`step` refuses calls that come faster than once per ``dt`` of real
        time (:mod:`cueing.washout.step_clock`: they would move a platform faster than its
        limits). False: for a filter stepped offline, with no platform (a recorded run, a batch
        study). :meth:`run` is never checked.

    Notes
    -----
    ``step`` and ``run`` give the same commands (to round-off): the linear channels share their
    Tustin coefficients, the tilt rate limit and the safety limiter run the same per-sample code.
    The filter starts at rest: the vehicle at 1 g without rotation, the platform at neutral.
    A missing, non-finite or implausible sample (:func:`vehicle_sample`; ``run`` the same,
    :func:`plausible_motion`) is taken as no motion (rest), so the platform washes out.
    """

    def __init__(self, params: ClassicalParams | None = None, platform="hexapod-1.2m", dt: float = 0.01,
                 seat: SustainedForceSeat | None = SustainedForceSeat(), seat_drive: str = "residual",
                 head_position=DEFAULT_HEAD_POSITION, *, real_time: bool = True):
        params = ClassicalParams() if params is None else params
        real_time = validation.flag(real_time, "real_time")
        if seat_drive not in _SEAT_DRIVES:
            raise InputError(f"seat_drive: expected one of {', '.join(map(repr, _SEAT_DRIVES))}, got {seat_drive!r}")
        self.seat_drive = seat_drive
        self.head_position = checked_head_position(head_position)
        self._head = self.head_position.tolist()
        self._felt_buffers = None  # the compiled felt kernel's (_residual_seat_step), made on first use
        if not isinstance(params, ClassicalParams):
            raise InputError(f"params: expected ClassicalParams, got {type(params).__name__}")
        if not isinstance(platform, StewartPlatform):
            platform = load_platform(platform, "platform")
        if seat is not None and not isinstance(seat, SustainedForceSeat):
            raise InputError(f"seat: expected SustainedForceSeat or None, got {type(seat).__name__}")
        self.params = params
        self.platform = platform
        self.dt = validation.command_sample_time(dt)
        self.seat = seat
        p = params
        self._translational = [DiscreteFilter(*getattr(p, n).position_filter(), self.dt) for n in _TRANSLATIONS]
        # A stiffening channel (translational 0-2, rotational 3-5): its linear 1st-order high-pass
        # (or none), then the spring loop, whose per-sample constants are set here, not on every step.
        self._stiffening = [getattr(p, n).stiffens for n in _TRANSLATIONS + _ROTATIONS]
        self._first_order = []
        self._spring_constants = []
        for n in _TRANSLATIONS + _ROTATIONS:
            ch = getattr(p, n)
            first = ch.first_order_filter() if ch.stiffens else None
            self._first_order.append(None if first is None else DiscreteFilter(*first, self.dt))
            # In units of the half step a: stiff = (w a)^2, damp = 2 zeta w a (fewer operations a sample).
            a = 0.5 * self.dt
            stiff_0 = (ch.hp_omega * a) ** 2
            self._spring_constants.append((a, stiff_0, stiff_0 / (ch.stiffening_excursion * ch.stiffening_excursion),
                                           2.0 * ch.hp_zeta, 2.0 / a))
        self._rotational = [DiscreteFilter(*getattr(p, n).angle_filter(), self.dt) for n in _ROTATIONS]
        # The tilt's tracking loop (Python for a step, compiled for a run) and its constants.
        step_max = p.tilt.rate_limit * self.dt
        if p.tilt.acceleration_limit < math.inf:
            q = p.tilt.acceleration_limit * self.dt * self.dt
            # Beyond this error the full step still stops in time (and is no larger than the error).
            far = max(step_max * step_max / (2.0 * q) + 0.5 * step_max, step_max)
            self._tilt_loop = (loops.smooth_limited_python, loops.smooth_limited, (step_max, q, 2.0 / q, far))
        else:
            self._tilt_loop = (loops.rate_limited_python, loops.rate_limited, (step_max,))
        self._tilt_lp = [DiscreteFilter(*low_pass_2(p.tilt.lp_omega, p.tilt.lp_zeta), self.dt) for _ in range(2)]
        # The sustained part of the vehicle's force: what the heave and tilt channels pass to the seat.
        self._sustained_lp = [DiscreteFilter(*low_pass_2(p.tilt.lp_omega, p.tilt.lp_zeta), self.dt),
                              DiscreteFilter(*low_pass_2(p.heave.hp_omega, p.heave.hp_zeta), self.dt)]
        self._gains_t = [getattr(p, n).gain for n in _TRANSLATIONS]
        self._limits_t = [getattr(p, n).limit for n in _TRANSLATIONS]
        self._gains_r = [getattr(p, n).gain for n in _ROTATIONS]
        self._limits_r = [getattr(p, n).limit for n in _ROTATIONS]
        if seat is not None:
            span = seat.operating_range()
            self._seat_range = (span.min_load_g, span.max_load_g)
        self.limiter = SafetyLimiter(platform, self.dt)
        self._clock = StepClock(self.dt, enabled=real_time)
        self.real_time = real_time
        self.reset()

    def __getstate__(self):
        # ctypes buffers do not pickle; they are made again on first use.
        return {**self.__dict__, "_felt_buffers": None}

    def reset(self) -> None:
        """The filter back to rest at neutral; its safety limiter keeps the platform's state, so
        commands after a reset while the platform moves brake it back to neutral within the
        limits. (Whole maneuvers, :meth:`run`, start the limiter at neutral at rest and give it
        back its state after.)"""
        for f in (*self._translational, *self._rotational, *self._tilt_lp, *self._sustained_lp,
                  *(first for first in self._first_order if first is not None)):
            f.reset()
        self._tilt = [(0.0, 0.0), (0.0, 0.0)]  # roll, pitch tilt: angle [rad], its step (rate x dt)
        self._spring = [(0.0, 0.0)] * 6  # stiffening channels: position (or angle), its rate
        self._spring_input = [0.0] * 6  # and their last input
        # The limiter keeps the platform's state: after a reset mid-motion the commands brake back
        # to neutral within the limits (a reset of it too made one 16-m/s jump there).
        self.limiter.reset_counts()
        # The last two applied poses (the residual seat's felt motion), where the limiter says the
        # platform is: at rest at neutral, unless the reset came mid-motion (then from neutral the
        # seat read a 0.16-m jump, a 3.1-g command).
        pose, rate = self.limiter.motion_state()
        self._applied = ((pose - rate * self.dt).tolist(), pose.tolist())
        self.invalid_samples = 0
        self.last_desired_pose = None
        self._clock.reset()

    def with_params(self, params: ClassicalParams, *, continue_motion: bool = False) -> "ClassicalWashout":
        """A fresh filter with other parameters on the same platform, seat and dt.

        Parameters
        ----------
        params : ClassicalParams
        continue_motion : bool
            Start where this filter's commands left the platform
            (:meth:`~cueing.washout.limiter.SafetyLimiter.take_over`), for a switch while it moves:
            the new filter's commands brake from there within the limits. Default False: at
            neutral at rest, as a new filter (switched to mid-motion, its first commands would ask
            the platform for a jump back to neutral: 33 times the leg speed limit after 3 s of 0.3 g of
            surge and 0.4 g of sway).
        """
        washout = ClassicalWashout(params, self.platform, self.dt, self.seat, self.seat_drive, self.head_position,
                                   real_time=self.real_time)
        if continue_motion:
            washout.limiter.take_over(self.limiter)
            washout.reset()
        return washout

    # -- the per-sample nonlinear parts, shared by step and run ------------------------------
    def _tilt_step(self, axis: int, target: float) -> float:
        """The tilt angle [rad] of ``axis`` (0 roll, 1 pitch) after one sample following ``target``
        [rad] (within the angle limit: :meth:`_tilt_targets`) within the rate limit, and the
        acceleration limit if there is one (:mod:`cueing.washout.loops`, in Python)."""
        python, _, constants = self._tilt_loop
        out, self._tilt[axis] = python(constants, self._tilt[axis], (target,))
        return out[0]

    def _tilt_run(self, axis: int, targets) -> np.ndarray:
        """:meth:`_tilt_step` over a whole maneuver's targets (compiled where it can be), the same
        doubles."""
        _, compiled, constants = self._tilt_loop
        out, self._tilt[axis] = compiled(constants, self._tilt[axis], targets)
        return out

    def _spring_impulses(self, axis: int, inputs: np.ndarray) -> np.ndarray:
        """What ``inputs`` (after the 1st-order high-pass) add to the stiffening channel ``axis``'s
        rate over each sample: the trapezoid ``a (h[k-1] + h[k])`` of the translational channel's
        force [m/s], or the rotational channel's rate step ``q[k] - q[k-1]`` [rad/s] (the trapezoid
        of the ``q'`` that drives its angle). The same operations as :meth:`_spring_impulse`."""
        previous = np.empty_like(inputs)
        previous[0] = self._spring_input[axis]
        previous[1:] = inputs[:-1]
        self._spring_input[axis] = float(inputs[-1])
        if axis < 3:
            return self._spring_constants[axis][0] * (previous + inputs)
        return inputs - previous

    def _spring_impulse(self, axis: int, h: float) -> float:
        """:meth:`_spring_impulses` of one sample (``step``), on plain floats."""
        previous, self._spring_input[axis] = self._spring_input[axis], h
        return self._spring_constants[axis][0] * (previous + h) if axis < 3 else h - previous

    def _spring_step(self, axis: int, u: float) -> float:
        """One sample of the stiffening channel ``axis`` (0-5) on its scaled, limited input ``u``."""
        first = self._first_order[axis]
        h = first.step(u) if first is not None else u
        out, self._spring[axis] = loops.spring_python(self._spring_constants[axis], self._spring[axis],
                                                      (self._spring_impulse(axis, h),))
        return out[0]

    def _channel_run(self, axis: int, u: np.ndarray) -> np.ndarray:
        """Channel ``axis`` (0-5) over a whole maneuver's scaled, limited inputs ``u``."""
        if not self._stiffening[axis]:
            linear = self._translational[axis] if axis < 3 else self._rotational[axis - 3]
            return linear.run(u)
        first = self._first_order[axis]
        h = first.run(u) if first is not None else u
        out, self._spring[axis] = loops.spring(self._spring_constants[axis], self._spring[axis],
                                               self._spring_impulses(axis, np.asarray(h, dtype=float)))
        return out

    def _pivot_shift(self, cr, sr, cp, sp) -> tuple:
        """(x, y, z) translation [m] that moves the tilt's centre of rotation from the pose's
        origin to ``pivot`` of the way to the head: ``pivot (r - R r)`` with ``r`` the head's
        position and ``R = Ry(pitch) Rx(roll)`` the tilt's rotation, from the cosines and sines of
        the tilt's roll and pitch: floats in ``step``, arrays in ``run``, the same operations
        (and :mod:`~cueing.washout.kernels`' cos and sin in both), so both agree to the last bit."""
        x, y, z = self._head
        k = self.params.tilt.pivot
        return (k * (x - (cp * x + sp * sr * y + sp * cr * z)), k * (y - (cr * y - sr * z)),
                k * (z - (-sp * x + cp * sr * y + cp * cr * z)))

    def _tilt_targets(self, lp_sway, lp_surge) -> tuple[np.ndarray, np.ndarray]:
        """Tilt angles [rad] whose gravity component gives the low-passed specific force [m/s^2],
        within the angle limit (arrays, one sample or all).

        Nose-up pitch theta gives f_x = g sin(theta); right roll phi gives f_y = -g sin(phi)
        (ZYX angles give -g sin(phi) cos(theta): with both tilts the roll delivers 2-3 % less
        lateral force than the target, at the 15-deg limit on both 3.4 %; left as is).
        The arcsine is :func:`cueing.washout.kernels.elementwise`'s, in both ``step`` and ``run``
        (the C library's where the kernels are compiled, else NumPy's): the two then agree to the
        last bit on any machine, whatever NumPy's SIMD loop is there.
        """
        g, limit = STANDARD_GRAVITY, self.params.tilt.angle_limit
        roll = np.negative(kernels.elementwise("asin", np.clip(np.asarray(lp_sway) / g, -1.0, 1.0)))
        pitch = kernels.elementwise("asin", np.clip(np.asarray(lp_surge) / g, -1.0, 1.0))
        return np.clip(roll, -limit, limit), np.clip(pitch, -limit, limit)

    def _tilt_target_step(self, lp_sway: float, lp_surge: float) -> tuple[float, float]:
        """:meth:`_tilt_targets` of one sample on plain floats (``step``; a quarter of its time was
        the array calls). The same doubles: ``min``/``max`` clip finite floats as ``np.clip`` does,
        and the arcsine is the one of :func:`~cueing.washout.kernels.one_sample`."""
        g, limit = STANDARD_GRAVITY, float(self.params.tilt.angle_limit)
        asin = kernels.one_sample("asin")
        roll = -asin(min(max(lp_sway / g, -1.0), 1.0))
        pitch = asin(min(max(lp_surge / g, -1.0), 1.0))
        return min(max(roll, -limit), limit), min(max(pitch, -limit), limit)

    def _seat_command(self, sustained_y: float, sustained_z: float, roll_tilt: float) -> tuple[float, float]:
        if self.seat is None:
            return math.nan, math.nan
        g = STANDARD_GRAVITY
        load = min(max(1.0 - sustained_z / g, self._seat_range[0]), self._seat_range[1])
        delivered_y = -g * math.sin(roll_tilt)
        return load, (sustained_y - delivered_y) / g

    def _platform_felt(self, poses) -> np.ndarray:
        """Felt specific-force deviation ``f - f_rest`` [m/s^2] at the head, one row per applied
        pose of ``poses`` after its first two (the two before: rates and accelerations by backward
        differences, so what the platform has done so far, causally)."""
        dt = self.dt
        v = np.diff(poses, axis=0)[1:] / dt
        a = np.diff(poses, n=2, axis=0) / (dt * dt)
        f = felt_at_head(poses[2:], v, a, self.head_position)[0]
        return f + np.array([0.0, 0.0, STANDARD_GRAVITY])

    def _residual_seat(self, missing_y, missing_z):
        """Seat load and lateral command [g] for the lateral and vertical specific force [m/s^2] the
        platform leaves undelivered (``seat_drive="residual"``), within the seat's range."""
        g = STANDARD_GRAVITY
        return np.clip(1.0 - np.asarray(missing_z) / g, *self._seat_range), np.asarray(missing_y) / g

    def _residual_seat_step(self, dev, pose: list) -> tuple[float, float]:
        """``_residual_seat`` of one sample, on plain floats (the real-time path of ``step``): the
        felt force of the applied ``pose`` with rates and accelerations by backward differences over
        the last two, as ``_platform_felt`` computes them for a whole maneuver."""
        before, last = self._applied
        g = STANDARD_GRAVITY
        kernel = kernels.felt_backward()
        if kernel is None:
            felt = felt_backward_sample(before, last, pose, self.dt, self._head)
        else:  # the same doubles, compiled (a tenth of this step's time in Python)
            if self._felt_buffers is None:
                self._felt_buffers = (kernels.doubles([0.0] * 18), ctypes.c_double(self.dt), ctypes.c_double(g),
                                      kernels.doubles(self._head), kernels.doubles([0.0] * 3))
            poses, dt, gravity, head, felt = self._felt_buffers
            poses[0:18] = before + last + pose
            kernel(poses, dt, gravity, head, felt)
        self._applied = (last, pose)
        missing_y, missing_z = dev[1] - felt[1], dev[2] - (felt[2] + g)
        load = min(max(1.0 - missing_z / g, self._seat_range[0]), self._seat_range[1])
        return load, missing_y / g

    # -- real time ---------------------------------------------------------------------------
    def step(self, t: float, specific_force, angular_velocity, angular_acceleration=None) -> WashoutCommand:
        """One sample of the real-time loop.

        Parameters
        ----------
        t : float
            Sample time [s] (reported back; the filter advances by ``dt`` per call). Calls that
            come under half ``dt`` apart in real time on average over 50 calls (a fifth over 10)
            are refused, unless the filter was made with ``real_time=False``
            (:mod:`cueing.washout.step_clock`).
        specific_force : array_like, shape (3,)
            Vehicle specific force at the pilot's head [m/s^2], head axes.
        angular_velocity : array_like, shape (3,)
            Vehicle angular velocity [rad/s], head axes.
        angular_acceleration : ignored
            Accepted for the washout protocol; the classical washout uses rates only.

        Raises
        ------
        InputError
            ``t`` not a finite number, or the calls come at twice the filter's rate or faster
            (:class:`~cueing.washout.step_clock.StepClock`); before the filter has taken the sample.
        """
        t = validation.finite(t, "t", "s")
        self._clock.check(t)
        sample = vehicle_sample(specific_force, angular_velocity)
        valid = sample is not None
        if not valid:
            self.invalid_samples += 1
            sample = 0.0, 0.0, -STANDARD_GRAVITY, 0.0, 0.0, 0.0
        fx, fy, fz, wx, wy, wz = sample
        dev = (fx, fy, fz + STANDARD_GRAVITY)
        pose = [0.0] * 6
        for i in range(3):
            u = min(max(self._gains_t[i] * dev[i], -self._limits_t[i]), self._limits_t[i])
            pose[i] = self._spring_step(i, u) if self._stiffening[i] else self._translational[i].step(u)
        for i, w in enumerate((wx, wy, wz)):
            u = min(max(self._gains_r[i] * w, -self._limits_r[i]), self._limits_r[i])
            pose[3 + i] = self._spring_step(3 + i, u) if self._stiffening[3 + i] else self._rotational[i].step(u)
        gain, g = self.params.tilt.gain, STANDARD_GRAVITY
        lp_sway = self._tilt_lp[0].step(min(max(gain * dev[1], -g), g))  # see request()
        lp_surge = self._tilt_lp[1].step(min(max(gain * dev[0], -g), g))
        roll_target, pitch_target = self._tilt_target_step(lp_sway, lp_surge)
        roll_tilt = self._tilt_step(0, roll_target)
        pitch_tilt = self._tilt_step(1, pitch_target)
        pose[3] += roll_tilt
        pose[4] += pitch_tilt
        if self.params.tilt.pivot:
            cos, sin = kernels.one_sample("cos"), kernels.one_sample("sin")  # run's (elementwise) doubles
            shift = self._pivot_shift(cos(roll_tilt), sin(roll_tilt), cos(pitch_tilt), sin(pitch_tilt))
            pose[0] += shift[0]
            pose[1] += shift[1]
            pose[2] += shift[2]
        safe = self.limiter.step(np.array(pose))
        if self.seat_drive == "residual" and self.seat is not None:
            load, lateral = self._residual_seat_step(dev, safe.tolist())
        else:
            sustained_y = self._sustained_lp[0].step(dev[1])
            sustained_z = self._sustained_lp[1].step(dev[2])
            load, lateral = self._seat_command(sustained_y, sustained_z, roll_tilt)
        return WashoutCommand(t=t, pose=safe, seat_load_g=load, seat_lateral_g=lateral,
                              limited=bool(self.limiter.last_limited), valid_input=valid)

    # -- whole maneuvers ---------------------------------------------------------------------
    def run_with_seat(self, motion: HeadMotion) -> tuple[PoseTrajectory, SeatCommand | None]:
        """The platform trajectory and the seat command for a whole maneuver (from rest; resets first)."""
        return self.limit_with_seat(motion, self.request(motion))

    def request(self, motion: HeadMotion) -> "Request":
        """What the filter asks of the platform over a whole maneuver, before the safety limiter
        (from rest; resets first; the poses also as ``last_desired_pose``).

        A tune checks the request against the envelope first and calls :meth:`limit_with_seat`
        only for a candidate whose requests all stay inside: the limiter acting on the requests
        of one that does not took about half of such a candidate's time.
        """
        checked_motion(motion, self.dt)
        self.reset()
        self.invalid_samples = int(np.count_nonzero(implausible_samples(motion)))  # as step counts them
        motion = plausible_motion(motion)
        n = len(motion)
        dev = motion.specific_force + np.array([0.0, 0.0, STANDARD_GRAVITY])
        poses = np.zeros((n, 6))
        for i in range(3):
            u = np.clip(self._gains_t[i] * dev[:, i], -self._limits_t[i], self._limits_t[i])
            poses[:, i] = self._channel_run(i, u)
            w = np.clip(self._gains_r[i] * motion.angular_velocity[:, i], -self._limits_r[i], self._limits_r[i])
            poses[:, 3 + i] = self._channel_run(3 + i, w)
        # The tilt's input is clipped at 1 g: no tilt gives more (asin saturates), and more kept
        # the low-pass high long after the force had gone. It changes the response to inputs
        # beyond 1 g only (none in the built-in maneuvers, whose commands are bit-identical): on a
        # 2-s 3.5-g surge the pitch 5.4 s after it is 1.1 deg instead of 3.6, its peak 7.87
        # instead of 7.88 deg; a one-sample 40-g lateral spike rolls 0.32 deg instead of 4.3.
        gain, g = self.params.tilt.gain, STANDARD_GRAVITY
        lp_sway = self._tilt_lp[0].run(np.clip(gain * dev[:, 1], -g, g))
        lp_surge = self._tilt_lp[1].run(np.clip(gain * dev[:, 0], -g, g))
        roll_target, pitch_target = self._tilt_targets(lp_sway, lp_surge)
        tilt = np.column_stack([self._tilt_run(0, roll_target), self._tilt_run(1, pitch_target)])
        poses[:, 3:5] += tilt
        if self.params.tilt.pivot:
            c, s = kernels.elementwise("cos", tilt), kernels.elementwise("sin", tilt)
            poses[:, :3] += np.column_stack(self._pivot_shift(c[:, 0], s[:, 0], c[:, 1], s[:, 1]))
        # What the filter asked for before the safety limiter: tuning must keep this inside the
        # envelope, so that the limiter is never what holds a tuned filter in.
        self.last_desired_pose = poses
        return Request(poses, tilt[:, 0])

    def limit_with_seat(self, motion: HeadMotion, request: "Request") -> tuple[PoseTrajectory, SeatCommand | None]:
        """The safety limiter (from rest) and the seat command on ``request``, this filter's
        :meth:`request` of ``motion``: the platform trajectory and the seat command."""
        poses = request.poses
        self.last_desired_pose = poses
        dev = plausible_motion(motion).specific_force + np.array([0.0, 0.0, STANDARD_GRAVITY])
        with self.limiter.from_neutral():
            safe = self.limiter.run(poses)
        trajectory = PoseTrajectory(motion.t, safe)
        if self.seat is None:
            return trajectory, None
        if self.seat_drive == "residual":
            felt = self._platform_felt(np.vstack([np.zeros((2, 6)), safe]))
            load, lateral = self._residual_seat(dev[:, 1] - felt[:, 1], dev[:, 2] - felt[:, 2])
            return trajectory, SeatCommand(motion.t, load, lateral)
        sustained_y = self._sustained_lp[0].run(dev[:, 1])
        sustained_z = self._sustained_lp[1].run(dev[:, 2])
        g = STANDARD_GRAVITY
        load = np.clip(1.0 - sustained_z / g, *self._seat_range)
        lateral = (sustained_y + g * np.sin(request.roll_tilt)) / g
        return trajectory, SeatCommand(motion.t, load, lateral)

    def run(self, motion: HeadMotion) -> PoseTrajectory:
        """The platform trajectory for a whole maneuver (from rest; resets first).

        After it the limiter's counters and flags (``limiter.limited_count``, ``limiter.last_run``)
        and ``invalid_samples`` describe the run, and the limiter is back in the state it had
        before (a platform being stepped is where it was); the filter's stepping state does not
        continue the run: call :meth:`reset` before stepping again.
        """
        return self.run_with_seat(motion)[0]
