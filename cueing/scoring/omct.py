"""Objective Motion Cueing Test (OMCT): the frequency response of a complete cueing system.

The OMCT (ICAO Doc 9625, Amendment 3, Attachment F, the "frequency-domain motion cueing system
performance test" [V]) measures the cueing algorithm, the platform and the felt motion at the pilot
reference point together, as gain and phase against the aircraft motion that was commanded, at
twelve frequencies ``0.1 * 10**(k/5)`` rad/s, k = 0..11 (0.100 ... 15.85 rad/s; 1 rad/s is k = 5).
It works for any filter with the washout protocol (``reset()``, ``step(...)``, ``run(motion) ->
PoseTrajectory``, attributes ``platform`` and ``dt``), and on recorded runs of a real simulator
(:func:`omct_from_logs`).

The ten tests and their definitions are **this project's choice**; the literature's test list is
[U] (literature.md section 4: the purpose and the frequency grid are [V], the list, the amplitudes
and the fidelity boundaries are not).

Conventions
-----------
Axes are the project's (x forward, y right, z down; specific force f = a - g, f = (0, 0, -g) at
rest, g = 9.80665 m/s^2; ZYX Euler angles). Every test is one sinusoidal run of one aircraft degree
of freedom (the *input DOF*) about the **pilot reference point**: the aircraft motion fed to the
filter is the exact :class:`~cueing.motion.HeadMotion` at that point.

- Rotational input DOF (roll phi, pitch theta or yaw psi): the aircraft really rotates. The angle is
  ``a(t) = A w(t) sin(omega t)``; the angular velocity is the exact body rate about that axis
  (``p = phi'``, ``q = theta'`` or ``r = psi'``, single-axis so body rate = Euler rate), the angular
  acceleration its exact derivative, and the specific force is gravity rotated into head axes,
  ``f = R^T (0, 0, -g)``: pitch gives ``f = g (sin theta, 0, -cos theta)``, roll
  ``f = g (0, -sin phi, -cos phi)``, yaw ``f = (0, 0, -g)``. No translation (the aircraft rotates
  about the pilot reference point, so no lever arm in the aircraft).
- Translational input DOF (surge, sway, heave): a specific-force sinusoid on top of rest,
  ``f = (0, 0, -g) + A w(t) sin(omega t) e_k``, no rotation.
- ``w(t)`` is a smooth onset, ``sin^2(pi t / (2 T_on))`` for ``t < T_on`` and 1 after, with
  ``T_on = min(one period, settle / 2)``: no rate step at t = 0 to kick the platform into its
  limits. Inside the measurement window the input is a pure sinusoid.

The simulator's output is its **felt motion at the pilot reference point**: the platform trajectory
the filter commands, through :func:`cueing.felt_motion.felt_motion` with ``head_position`` (default
:data:`cueing.evaluation.DEFAULT_HEAD_POSITION`, 1 m above the platform frame origin; the lever-arm
terms of the simulator's rotation about its own origin are part of what is measured). Its velocity
and acceleration are fourth-order central differences of the commanded poses (``numpy.gradient``'s
second-order stencil would lose ``(omega dt)^2 / 3`` of the gain: 0.8 % at 15.85 rad/s, 100 Hz).

======================  ====================================  =====================================
test                    input (aircraft)                      output (simulator)
======================  ====================================  =====================================
pitch, roll, yaw        angle theta, phi, psi [rad]           platform angle about that axis [rad]
surge, sway, heave      f_x, f_y, f_z + g [m/s^2]             felt f_x, f_y, f_z + g at the head
pitch->surge            aircraft f_x = g sin theta (pitch     felt f_x at the head
                        run)
roll->sway              aircraft f_y = -g sin phi (roll run)  felt f_y at the head
surge->pitch            aircraft f_x (surge run)              g * platform pitch [m/s^2]
sway->roll              aircraft f_y (sway run)               -g * platform roll [m/s^2]
======================  ====================================  =====================================

So every gain is dimensionless. A simulator that copies the aircraft's motion 1:1 (its rotation and
its translation, with room for both) has gain 1, phase 0 in the six direct tests and in the cross
couplings, since it reproduces the aircraft's gravity-tilt force (at the centre of its rotation;
with the head 1 m above it the lever arm makes the cross couplings' gain ``1 + omega^2 / g``), and
gain 0 in the tilt-coordination tests, since it renders a specific force by translation, not by
tilt. Those measure how much of a translational input is rendered by tilt: gain 1, phase 0 for a
simulator that renders it all so, because a nose-up pitch theta gives ``f_x = g sin theta ~ g theta``
and a right roll phi gives ``f_y = -g sin phi ~ -g phi`` (the signs of
:func:`~cueing.felt_motion.felt_motion`). For the
rotational tests the ratio of angles equals the ratio of rates (identical sinusoids). The phase is
``arg(Y / U)`` in degrees, positive when the simulator leads, wrapped into (-180, 180]: what the
DFT measures, without guessing 360-degree turns between grid points 0.2 decades apart
(:meth:`OMCTResult.unwrapped_phase_deg` unwraps from the highest frequency down, for plots). Where
the output's amplitude is at most :data:`PHASE_MIN_GAIN` (1e-9) of the input's the phase is NaN:
a zero output has a gain of 0 and no phase (its DFT is round-off, whose angle is anything).
The amplitude of a rotational input is an angle [rad] (also for pitch->surge and roll->sway), of a
translational input a specific force [m/s^2].

Method
------
Each (input DOF, frequency, amplitude) is one ``washout.run`` (vectorised; the cross-coupling and
tilt tests reuse the direct run when their amplitudes agree, as the defaults do) of
``settle + window`` samples:

- ``settle = max(SETTLE_PERIODS periods, settle_time)``, default 2 periods and 20 s: 10 times the
  slowest time constant of the default classical washout (2 s, its 0.5 rad/s first-order high-pass),
  so its transients are down to e^-10 ~ 5e-5. Raise ``settle_time`` for a slower filter.
- ``window`` = ``m`` whole periods, ``m = max(1, ceil(MEASURE_TIME / period))`` (at least 4 s),
  rounded to whole samples, so the window is an integer number of periods up to half a sample.
- Gain and phase come from the single-frequency DFT of both signals over the window
  (:func:`sinusoid_phasor`), with its leakage corrected: it solves the 3x3 least-squares problem on
  (cos, sin, 1), which *is* the plain DFT when the window holds whole periods and otherwise removes
  the leakage of the mean and of the negative-frequency image. A pure sinusoid plus offset is
  recovered exactly whatever the window; for a linear filter the result is the discrete system's
  frequency response (to the fourth-order pose differences, ~(omega dt)^4 / 90). Against the
  continuous-time transfer function what remains is the filter's own discretisation: for the
  classical washout's Tustin double integration ``(omega / omega_w)^2``, ``omega_w = (2/dt)
  tan(omega dt / 2)``, 0.4 % in gain at 15.85 rad/s and 100 Hz.

Linearity. :attr:`OMCTResult.touched_limit` is True where, inside the measurement window, the
filter's safety limiter changed the command (``washout.limiter.last_run.limited``, when the filter
has one) or the platform's envelope check of the trajectory was not ok, and also where a filter
with its own constraint handling reports, after the run, that it bent its command anywhere in the
run (``washout.stats.soft_violations`` or ``washout.stats.fallbacks`` above zero: the MPC's samples
whose bounds it had to widen and its fallbacks to the shifted plan or braking; the MPC resets its
stats at the start of each run, so these count the whole run, settling included, not only the
window); such a point is not the response of the linear filter. (The MPC at 40 deg of pitch and
6.31 rad/s follows with a gain of about 0.25 against 0.66 at the default amplitude, with a
distortion below the tolerance and its limiter idle: only its stats tell.)
:attr:`OMCTResult.distortion` is the rms of what the output holds besides its mean and the
test-frequency sinusoid, over the rms of the input sinusoid: 0 for a linear system in steady
state; a filter's own nonlinearities (the classical washout's tilt-rate limit, an input clip) show
there even with no platform limit touched. :attr:`OMCTResult.linear` combines both
(``distortion <= DISTORTION_TOL``).

Default amplitudes (:func:`default_amplitude`, a documented choice, overridable per test and
frequency): with ``X``, ``V``, ``Acc`` the platform's single-DOF excursion limit from
``platform.excursion_limits()`` (the smaller side) and the speed and acceleration that use the
legs' speed and acceleration limits (estimated as ``leg_speed_max * X / h`` and
``leg_accel_max * X / h``, ``h`` the smallest half stroke from neutral), the amplitude keeps the
expected platform motion at ``AMPLITUDE_FRACTION`` (1/4) of each:

- rotational inputs: ``A = min(ANGLE_CAP, f * min(X, V / omega, Acc / omega^2))`` [rad], the
  excursion of a unity-gain simulator, capped at 3 deg;
- translational inputs: ``A = min(FORCE_CAP, f * (omega^2 + omega_w^2) * min(X, V / omega,
  Acc / omega^2))`` [m/s^2], capped at 1 m/s^2, with the excursion ``A / (omega^2 + omega_w^2)``
  of a reference washout, a unity-gain second-order high-pass with break ``omega_w = 1 rad/s`` and
  damping 1 (below its break the excursion of such a filter stops growing).

On hexapod-1.2m that is 3 deg up to 4 rad/s, falling to 0.74 deg (pitch, roll; yaw 0.80 deg) at
15.85 rad/s, and 0.065 m/s^2 (surge; sway 0.059, heave 0.053) at 0.1 rad/s, rising to 1 m/s^2 from
6.3 rad/s; the default classical washout stays inside its envelope and its tilt-rate limit at every
point (no limit touched, distortion below 2e-4).

Fidelity (:func:`fidelity`): Sinacori's criterion as refined by Schroeder (NASA/TP-1999-208766)
judges each DOF by its gain and phase distortion at 1 rad/s. The boundaries are [U] (from memory,
unverified): high about gain >= 0.8 with phase distortion <= 10 deg, medium gain >= 0.5 with phase
<= 30 deg, low otherwise; they are the fields of :class:`FidelityBoundaries`, to be replaced when
the paper's figures are read.

References
----------
ICAO Doc 9625, Manual of Criteria for the Qualification of Flight Simulation Training Devices,
Amendment 3, Attachment F. Hosman, R. & Advani, S. (2016), nomenclature of the OMCT.
Schroeder, J. A. (1999). Helicopter flight simulation motion platform requirements.
NASA/TP-1999-208766. literature.md section 4.
"""

from __future__ import annotations

import csv
import math
import numbers
import reprlib
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from cueing import validation
from cueing.errors import CueingError, InputError
from cueing.evaluation import DEFAULT_HEAD_POSITION
from cueing.felt_motion import felt_motion
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from platforms import PoseTrajectory, StewartPlatform

__all__ = [
    "TESTS", "OMCT_FREQUENCIES", "OMCTResult", "OMCTLog", "FidelityBoundaries", "FidelityPoint",
    "run_omct", "omct_from_logs", "default_amplitude", "sinusoid_phasor", "fidelity", "plot_omct",
    "measurement_window",
]

#: The ten tests, in report order.
TESTS = ("pitch", "roll", "yaw", "surge", "sway", "heave", "pitch->surge", "roll->sway", "surge->pitch",
         "sway->roll")

#: The twelve test frequencies 0.1 * 10**(k/5) rad/s, k = 0..11 [rad/s].
OMCT_FREQUENCIES = 0.1 * 10.0 ** (np.arange(12) / 5.0)
OMCT_FREQUENCIES.setflags(write=False)

#: Input DOF of each test (the aircraft motion of its run).
TEST_INPUT_DOF = {"pitch": "pitch", "roll": "roll", "yaw": "yaw", "surge": "surge", "sway": "sway",
                  "heave": "heave", "pitch->surge": "pitch", "roll->sway": "roll", "surge->pitch": "surge",
                  "sway->roll": "sway"}

#: What each test compares, for reports: (input, output).
TEST_SIGNALS = {
    "pitch": ("aircraft pitch angle [rad]", "platform pitch angle [rad]"),
    "roll": ("aircraft roll angle [rad]", "platform roll angle [rad]"),
    "yaw": ("aircraft yaw angle [rad]", "platform yaw angle [rad]"),
    "surge": ("aircraft f_x [m/s^2]", "felt f_x [m/s^2]"),
    "sway": ("aircraft f_y [m/s^2]", "felt f_y [m/s^2]"),
    "heave": ("aircraft f_z + g [m/s^2]", "felt f_z + g [m/s^2]"),
    "pitch->surge": ("aircraft f_x = g sin(pitch) [m/s^2]", "felt f_x [m/s^2]"),
    "roll->sway": ("aircraft f_y = -g sin(roll) [m/s^2]", "felt f_y [m/s^2]"),
    "surge->pitch": ("aircraft f_x [m/s^2]", "g * platform pitch [m/s^2]"),
    "sway->roll": ("aircraft f_y [m/s^2]", "-g * platform roll [m/s^2]"),
}

_ROTATIONAL_DOFS = ("roll", "pitch", "yaw")
_DOF_INDEX = {"surge": 0, "sway": 1, "heave": 2, "roll": 3, "pitch": 4, "yaw": 5}

#: Fraction of the platform's excursion, speed and acceleration the default amplitudes aim at.
AMPLITUDE_FRACTION = 0.25
#: Largest default rotational amplitude [rad] (3 deg).
ANGLE_CAP = math.radians(3.0)
#: Largest default translational amplitude [m/s^2].
FORCE_CAP = 1.0
#: Break frequency [rad/s] of the reference washout behind the translational default amplitudes.
REFERENCE_BREAK = 1.0

#: Settling: at least this many periods ...
SETTLE_PERIODS = 2
#: ... and at least this long [s] (default of ``settle_time``).
SETTLE_TIME = 20.0
#: The measurement window is the smallest whole number of periods at least this long [s] (and >= 1).
MEASURE_TIME = 4.0
#: Largest :attr:`OMCTResult.distortion` still called linear.
DISTORTION_TOL = 0.01
#: Output amplitude over input amplitude [-] at or below which a test has no phase (NaN): far below
#: any gain a cueing filter means (1e-9 is -180 dB), far above the round-off of a zero output (about
#: 1e-14 of the signals' size), whose angle would be anything (+-180 deg for an exact zero).
PHASE_MIN_GAIN = 1e-9
#: Largest relative difference of a log's time step from its median step (:class:`OMCTLog`): a
#: logged clock printed to 4-6 significant decimals of the step passes (the tolerance of
#: :data:`cueing.scoring.blackbox.TIME_RTOL`), a dropped or doubled sample (off by a whole step)
#: does not. The 1e-6 of :data:`cueing.validation.UNIFORM_TIME_RTOL` is for computed time bases;
#: an epoch clock (t = 1.7e9 s, where one float step is 2.4e-7 s) or one printed to the microsecond
#: misses it by a factor of 24 to 100 at 100 Hz.
LOG_TIME_RTOL = 1e-3

#: Extra samples run after the window so the pose differences inside it are all central.
_PAD = 3


def _unit(test: str) -> str:
    return "rad" if TEST_INPUT_DOF[test] in _ROTATIONAL_DOFS else "m/s^2"


# --------------------------------------------------------------------------- DFT

def sinusoid_phasor(t, x, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Single-frequency DFT with leakage correction: ``x(t) ~ mean + Re(X exp(j omega t))``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s] (the window; uniform or not).
    x : array_like, shape (N,) or (N, k)
        Signal(s).
    omega : float
        Frequency [rad/s].

    Returns
    -------
    phasor : complex ndarray, shape () or (k,)
        ``X = |X| exp(j phi)``: amplitude ``|X|`` and phase ``phi`` [rad] of ``|X| cos(omega t + phi)``.
    mean : ndarray, shape () or (k,)
        The constant part.
    residual_rms : ndarray, shape () or (k,)
        Rms of ``x`` minus the fitted sinusoid and mean.

    Notes
    -----
    The least-squares fit of ``c cos(omega t) + s sin(omega t) + m``: over a whole number of periods
    on a uniform grid the normal equations are diagonal and ``X = (2/N) sum x exp(-j omega t)``, the
    plain single-frequency DFT; otherwise the 3x3 solve removes the leakage of the mean and of the
    negative-frequency image, so a pure sinusoid plus offset is recovered exactly on any window.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise InputError(f"t: expected shape (N,) with N >= 3, got {t.shape}")
    if x.shape[0] != t.size or x.ndim > 2:
        raise InputError(f"x: expected shape ({t.size},) or ({t.size}, k), got {x.shape}")
    omega = validation.positive(omega, "omega")
    phase = omega * (t - t[0])  # referenced to the window start: well conditioned; shifted back below
    basis = np.column_stack([np.cos(phase), np.sin(phase), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, x.reshape(t.size, -1), rcond=None)
    residual = x.reshape(t.size, -1) - basis @ coef
    c, s, m = coef
    phasor = (c - 1j * s) * np.exp(-1j * omega * t[0])
    rms = np.sqrt(np.mean(residual**2, axis=0))
    if x.ndim == 1:
        return phasor[0], m[0], rms[0]
    return phasor, m, rms


def measurement_window(omega: float, dt: float, settle_time: float = SETTLE_TIME) -> tuple[int, int, int]:
    """Sample counts ``(settle, window, periods)`` of one OMCT run at ``omega`` [rad/s].

    ``settle`` covers ``max(SETTLE_PERIODS periods, settle_time)``; ``window`` is ``periods`` whole
    periods rounded to whole samples, ``periods = max(1, ceil(MEASURE_TIME / period))``; ``dt`` [s].
    """
    omega, dt = validation.positive(omega, "omega"), validation.sample_time(dt)
    settle_time = validation.positive(settle_time, "settle_time", allow_zero=True)
    period = 2.0 * math.pi / omega
    settle = _settle_samples(omega, dt, settle_time)
    periods = max(1, int(math.ceil(MEASURE_TIME / period - 1e-9)))
    window = int(round(periods * period / dt))
    return settle, window, periods


def _settle_samples(omega: float, dt: float, settle_time: float, slack: float = 1e-9) -> int:
    """Samples covering ``max(SETTLE_PERIODS periods, settle_time)``, to ``slack`` samples."""
    return int(math.ceil(max(SETTLE_PERIODS * 2.0 * math.pi / omega, settle_time) / dt - slack))


def _last_whole_periods(n_avail: int, dt: float, omega: float) -> int:
    """Largest sample count ``round(m period / dt) <= n_avail`` for whole ``m >= 1`` (0 if none)."""
    period = 2.0 * math.pi / omega
    m = int(math.floor((n_avail + 0.5) * dt / period))
    while m >= 1 and int(round(m * period / dt)) > n_avail:
        m -= 1
    return int(round(m * period / dt)) if m >= 1 else 0


def _response(t_win, u, y, omega):
    """(gain, phase [deg, in (-180, 180], NaN for no output], distortion) of output y against input u."""
    pu, _, _ = sinusoid_phasor(t_win, u, omega)
    py, _, ry = sinusoid_phasor(t_win, y, omega)
    if abs(pu) == 0.0:
        return math.nan, math.nan, math.nan
    ratio = py / pu
    gain = float(abs(ratio))
    # np.angle gives -180 for -1 - 0j, and any angle for the round-off of a zero output.
    phase = _wrap(np.degrees(np.angle(ratio))) if gain > PHASE_MIN_GAIN else math.nan
    return gain, phase, float(ry / (abs(pu) / math.sqrt(2.0)))


# --------------------------------------------------------------------------- amplitudes

def default_amplitude(test: str, omega: float, platform: StewartPlatform) -> float:
    """The default input amplitude of ``test`` at ``omega`` [rad/s] on ``platform``.

    Rotational inputs (pitch, roll, yaw, pitch->surge, roll->sway): an angle [rad]; translational
    (surge, sway, heave, surge->pitch, sway->roll): a specific force [m/s^2]. See the module
    docstring for the rule.
    """
    if test not in TEST_INPUT_DOF:
        raise InputError(f"test: expected one of {list(TESTS)}, got {test!r}")
    omega = validation.positive(omega, "omega")
    if not isinstance(platform, StewartPlatform):
        raise InputError(f"platform: expected a StewartPlatform, got {type(platform).__name__}")
    caps = _platform_caps(platform)
    dof = TEST_INPUT_DOF[test]
    x, v, a = caps[dof]
    reach = AMPLITUDE_FRACTION * min(x, v / omega, a / omega**2)
    if dof in _ROTATIONAL_DOFS:
        return float(min(ANGLE_CAP, reach))
    return float(min(FORCE_CAP, reach * (omega**2 + REFERENCE_BREAK**2)))


_CAPS_CACHE: dict[int, tuple[StewartPlatform, dict]] = {}


def _platform_caps(platform: StewartPlatform) -> dict[str, tuple[float, float, float]]:
    """Per DOF: (excursion, speed, acceleration) a single-DOF motion can use [SI], estimated."""
    hit = _CAPS_CACHE.get(id(platform))
    if hit is not None and hit[0] is platform:
        return hit[1]
    lim = platform.excursion_limits()
    L0 = np.asarray(platform.neutral_legs)
    half = float(min(np.min(platform.leg_max - L0), np.min(L0 - platform.leg_min)))
    caps = {}
    for dof, k in _DOF_INDEX.items():
        x = float(min(-lim.negative[k], lim.positive[k]))
        if not np.isfinite(x):
            x = math.pi / 2 if k >= 3 else 1.0
        caps[dof] = (x, platform.leg_speed_max * x / half, platform.leg_accel_max * x / half)
    _CAPS_CACHE[id(platform)] = (platform, caps)
    return caps


def _per_frequency(value, name: str, nf: int, unit: str | None) -> np.ndarray:
    """``value``, one or ``nf`` of them, as an (nf,) array: positive finite amplitudes in ``unit``
    (float), or with ``unit`` None flags (bool); else an InputError naming ``name``."""
    try:
        a = None if isinstance(value, (str, bytes)) else np.asarray(value)
    except (TypeError, ValueError, OverflowError):  # ragged
        a = None
    # np.asarray takes "1.5" and True as numbers and "no" as a flag: only real numbers or bools here.
    ok = a is not None and a.ndim <= 1 and a.size in (1, nf) and a.dtype.kind in ("b" if unit is None else "iuf")
    if ok and unit is not None:
        a = a.astype(float)
        ok = bool(np.all(np.isfinite(a)) and np.all(a > 0))
    if not ok:
        what = "a bool" if unit is None else f"a positive finite amplitude [{unit}]"
        raise InputError(f"{name}: expected {what} or {nf} of them, got {reprlib.repr(value)}")
    return np.broadcast_to(a, (nf,)).copy()


def _amplitude_table(amplitudes, platform, frequencies) -> dict[str, np.ndarray]:
    out = {}
    if amplitudes is not None and not (callable(amplitudes) or isinstance(amplitudes, Mapping)):
        raise InputError(f"amplitudes: expected None, a dict {{test: amplitude}} or a callable (test, omega), "
                         f"got {type(amplitudes).__name__}")
    if isinstance(amplitudes, Mapping):
        unknown = set(amplitudes) - set(TESTS)
        if unknown:
            raise InputError(f"amplitudes: expected keys among {list(TESTS)}, got {sorted(unknown)}")
    nf = frequencies.size
    for test in TESTS:
        if callable(amplitudes):
            values, name = [amplitudes(test, float(w)) for w in frequencies], f"amplitudes({test!r}, omega)"
        elif isinstance(amplitudes, Mapping) and test in amplitudes:
            values, name = amplitudes[test], f"amplitudes[{test!r}]"
        else:
            values = [default_amplitude(test, float(w), platform) for w in frequencies]
            name = f"default_amplitude({test!r}, omega)"
        out[test] = _per_frequency(values, name, nf, _unit(test))
    return out


# --------------------------------------------------------------------------- result

@dataclass(frozen=True)
class FidelityBoundaries:
    """Sinacori/Schroeder fidelity regions at 1 rad/s. All numbers [U]: from memory, unverified.

    Parameters
    ----------
    high_min_gain : float
        Smallest gain of high fidelity [-] (about 0.8 [U]).
    high_max_phase_deg : float
        Largest phase distortion |phase| of high fidelity [deg] (about 10 [U]).
    medium_min_gain : float
        Smallest gain of medium fidelity [-] (about 0.5 [U]).
    medium_max_phase_deg : float
        Largest phase distortion of medium fidelity [deg] (about 30 [U]).
    max_gain : float
        Largest gain of high and medium fidelity [-]; inf (no bound) by default, since the recalled
        boundaries say nothing about gains above 1 [U].
    frequency : float
        Where the criterion is read [rad/s] (1 rad/s).
    """

    high_min_gain: float = 0.8
    high_max_phase_deg: float = 10.0
    medium_min_gain: float = 0.5
    medium_max_phase_deg: float = 30.0
    max_gain: float = math.inf
    frequency: float = 1.0

    def region(self, gain: float, phase_deg: float) -> str:
        """``"high"``, ``"medium"`` or ``"low"`` for one gain [-] and phase [deg] (wrapped to +-180)."""
        if not (np.isfinite(gain) and np.isfinite(phase_deg)):
            return "low"
        distortion = abs(_wrap(phase_deg))
        if gain > self.max_gain:
            return "low"
        if gain >= self.high_min_gain and distortion <= self.high_max_phase_deg:
            return "high"
        if gain >= self.medium_min_gain and distortion <= self.medium_max_phase_deg:
            return "medium"
        return "low"


@dataclass(frozen=True)
class FidelityPoint:
    """One DOF's fidelity: ``gain`` [-] and ``phase_deg`` at ``frequency`` [rad/s], and its ``region``."""

    test: str
    frequency: float
    gain: float
    phase_deg: float
    region: str


#: The DOFs the fidelity criterion judges (the direct tests).
FIDELITY_TESTS = ("pitch", "roll", "yaw", "surge", "sway", "heave")


def _wrap(deg):
    """Into (-180, 180] [deg]."""
    w = -((180.0 - np.asarray(deg, dtype=float)) % 360.0 - 180.0)
    return w if np.ndim(deg) else float(w)


def _frequency_grid(frequencies) -> np.ndarray:
    """Strictly increasing positive finite frequencies [rad/s] (what ``at``, the interpolation and
    the unwrapping from the top assume), as a float array, else an InputError."""
    try:
        f = np.array(frequencies, dtype=float)
    except (TypeError, ValueError, OverflowError):
        f = None
    if (f is None or f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0)
            or np.any(np.diff(f) <= 0)):
        raise InputError(f"frequencies: expected strictly increasing, positive, finite frequencies [rad/s] of "
                         f"shape (F,), got {reprlib.repr(frequencies if f is None else f.tolist())}")
    return f


def _on_grid(frequencies: np.ndarray, omega: float) -> bool:
    """``omega`` [rad/s] within the grid (to round-off in log frequency)."""
    x = math.log10(omega)
    return bool(math.log10(frequencies[0]) - 1e-12 <= x <= math.log10(frequencies[-1]) + 1e-12)


def _log_time(t) -> np.ndarray:
    """A log's sample times [s]: finite, strictly increasing, each step within :data:`LOG_TIME_RTOL`
    of the median step, else an InputError naming ``t``."""
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"t: expected numbers [s], got {reprlib.repr(t)}") from None
    t, steps = validation.increasing_times(t, "t", minimum=3)
    # The median is the sample time even when a dropped sample moves the mean off every step; the
    # float resolution of the stamps themselves (2 ulps of the largest) is allowed on top, so the
    # size of t (an epoch clock) does not defeat the tolerance at any sample rate.
    median = float(np.median(steps))
    tol = LOG_TIME_RTOL * median + 2.0 * float(np.spacing(max(abs(t[0]), abs(t[-1]))))
    off = np.abs(steps - median) > tol
    if off.any():
        k = int(np.argmax(off))
        raise InputError(f"t: expected uniform sampling (dt = {median:.6g} s, relative tolerance {LOG_TIME_RTOL:g}), "
                         f"got a step of {steps[k]:.6g} s between samples {k} and {k + 1}")
    return t


@dataclass(frozen=True, eq=False)
class OMCTLog:
    """One recorded sinusoid run: the vehicle input and the simulator output on one time base.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times [s], strictly increasing and uniform: each step within :data:`LOG_TIME_RTOL`
        (1e-3) of the median step, plus the float resolution of the stamps (so an epoch clock
        passes).
    vehicle : array_like, shape (T,)
        The test's input signal (see the table in the module docstring: e.g. the aircraft pitch angle
        [rad] for ``"pitch"``, the aircraft f_x [m/s^2] for ``"surge->pitch"``).
    simulator : array_like, shape (T,)
        The test's output signal measured on the simulator, same unit.
    """

    t: np.ndarray
    vehicle: np.ndarray
    simulator: np.ndarray

    def __post_init__(self):
        t = _log_time(self.t)
        for name in ("vehicle", "simulator"):
            object.__setattr__(self, name, validation.signal(getattr(self, name), t.size, None, name))
        object.__setattr__(self, "t", t)

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @classmethod
    def from_csv(cls, path) -> "OMCTLog":
        """Read a CSV file with a header row naming the columns ``t``, ``vehicle`` and ``simulator``."""
        path = Path(path)
        try:
            with path.open(newline="") as fh:
                rows = list(csv.DictReader(fh))
        except OSError as exc:
            raise InputError(f"path: cannot read {path}: {exc}") from exc
        if not rows or not {"t", "vehicle", "simulator"} <= set(rows[0]):
            got = sorted(rows[0]) if rows else []
            raise InputError(f"{path}: expected columns t, vehicle, simulator, got {got}")
        try:
            cols = {k: np.array([float(r[k]) for r in rows]) for k in ("t", "vehicle", "simulator")}
        except (TypeError, ValueError, OverflowError) as exc:
            raise InputError(f"{path}: expected numbers in t, vehicle, simulator: {exc}") from exc
        return cls(**cols)

    def to_csv(self, path) -> Path:
        """Write the three columns ``t, vehicle, simulator`` with a header row."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t", "vehicle", "simulator"])
            for row in zip(self.t, self.vehicle, self.simulator):
                w.writerow([repr(float(v)) for v in row])
        return path


@dataclass(frozen=True, eq=False)
class OMCTResult:
    """Gain and phase of the ten OMCT tests at the twelve frequencies.

    Attributes
    ----------
    frequencies : ndarray, shape (F,)
        Test frequencies [rad/s], strictly increasing (the twelve OMCT frequencies unless given
        otherwise).
    tests : tuple of str
        :data:`TESTS`.
    gain : dict str -> ndarray (F,)
        |output / input| [-] (NaN where not measured).
    phase_deg : dict str -> ndarray (F,)
        arg(output / input) [deg], wrapped into (-180, 180] (see :meth:`unwrapped_phase_deg`); NaN
        where not measured and where the gain is at most :data:`PHASE_MIN_GAIN` (no output).
    amplitude : dict str -> ndarray (F,)
        Input amplitude [rad for rotational inputs, m/s^2 for translational; see :attr:`units`].
    touched_limit : dict str -> ndarray of bool (F,)
        The safety limiter acted or the envelope check failed inside the measurement window, or the
        filter's ``stats`` counted soft-constraint widenings or fallbacks during the run (the MPC's
        own constraint handling at its limit; see the module docstring).
    distortion : dict str -> ndarray (F,)
        Rms of the output beyond mean and fundamental over the input fundamental's rms [-].
    units : dict str -> str
        Unit of each test's amplitude.
    info : dict
        Filter, platform, ``dt``, head position, settle time (for reports).
    signals : dict str -> list of OMCTLog, or None
        The measured signals per test and frequency (``run_omct(..., keep_signals=True)``).
    failures : dict str -> list of (str or None)
        Per test that has one, the error of each frequency's run that failed (``run_omct(...,
        keep_going=True)``), None where it ran; a failed point's gain and phase are NaN.
    """

    frequencies: np.ndarray
    tests: tuple
    gain: dict
    phase_deg: dict
    amplitude: dict
    touched_limit: dict
    distortion: dict
    units: dict = field(default_factory=lambda: {t: _unit(t) for t in TESTS})
    info: dict = field(default_factory=dict)
    signals: dict | None = None
    failures: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "frequencies", _frequency_grid(self.frequencies))

    @property
    def linear(self) -> dict:
        """Per test (F,) bool: no limit touched and ``distortion <= DISTORTION_TOL``."""
        return {t: ~self.touched_limit[t] & (np.nan_to_num(self.distortion[t], nan=np.inf) <= DISTORTION_TOL)
                for t in self.tests}

    def failed(self, test: str) -> np.ndarray:
        """(F,) bool: where ``test``'s run failed (see :attr:`failures`)."""
        reasons = self.failures.get(test)
        return np.zeros(self.frequencies.size, dtype=bool) if reasons is None else np.array(
            [r is not None for r in reasons], dtype=bool)

    def failed_runs(self) -> list[tuple[str, float, str]]:
        """The failed runs, in test order: (the tests it served, joined by ', '; frequency [rad/s]; the error)."""
        runs: dict[tuple[int, str], list[str]] = {}
        for test in self.tests:
            for k, reason in enumerate(self.failures.get(test) or ()):
                if reason is not None:
                    runs.setdefault((k, reason), []).append(test)
        return [(", ".join(tests), float(self.frequencies[k]), reason) for (k, reason), tests in runs.items()]

    def unwrapped_phase_deg(self, test: str) -> np.ndarray:
        """Phase of ``test`` [deg] unwrapped along frequency, anchored (wrapped) at the highest frequency.

        A guess where the phase turns by more than 180 deg between neighbouring grid points.
        """
        return _unwrap_from_top(self.phase_deg[test])

    def at(self, test: str, omega: float) -> tuple[float, float]:
        """(gain, phase_deg) of ``test`` at ``omega`` [rad/s], linear in log frequency between grid points.

        The phase is interpolated on :meth:`unwrapped_phase_deg` and wrapped back into (-180, 180].
        """
        if test not in self.gain:
            raise InputError(f"test: expected one of {list(self.tests)}, got {test!r}")
        omega = validation.positive(omega, "omega")
        lw = np.log10(self.frequencies)
        x = math.log10(omega)
        if not _on_grid(self.frequencies, omega):
            raise InputError(f"omega: expected within {self.frequencies[0]:.4g}..{self.frequencies[-1]:.4g} rad/s, "
                             f"got {omega!r}")
        phase = float(np.interp(x, lw, self.unwrapped_phase_deg(test)))
        return float(np.interp(x, lw, self.gain[test])), _wrap(phase)

    def fidelity(self, boundaries: FidelityBoundaries | None = None) -> dict[str, FidelityPoint]:
        """Sinacori/Schroeder fidelity of each DOF (:data:`FIDELITY_TESTS`); see :func:`fidelity`."""
        return fidelity(self, boundaries)

    def table(self) -> str:
        """Text table: one gain line and one phase line per test, one column per frequency.

        A ``!`` after a gain marks a point that touched a limit, a ``~`` one that is distorted
        (``distortion > DISTORTION_TOL``) without touching a platform limit. ``n/a`` is a point not
        measured (a test not recorded is one line of them) or a phase of no output; ``FAILED`` a point
        whose run failed, each such run listed below the table with its error (its first line); the
        fidelity line rates the direct tests measured at 1 rad/s and names the others n/a.
        """
        head = f"{'test':<13}{'':<6}" + "".join(f"{w:>9.3g}" for w in self.frequencies)
        source = _source(self.info)
        lines = ["OMCT gain [-] and phase [deg] against frequency [rad/s]" + (f" ({source})" if source else ""), head]
        na, failed_cell = f"{'n/a':>8} ", f"{'FAILED':>8} "
        for test in self.tests:
            gain, phase, failed = self.gain[test], self.phase_deg[test], self.failed(test)
            if not np.isfinite(gain).any() and not failed.any():
                lines.append(f"{test:<13}{'':<6}" + na * gain.size)
                continue
            cells = []
            for k, g in enumerate(gain):
                if failed[k] or not np.isfinite(g):
                    cells.append(failed_cell if failed[k] else na)
                    continue
                mark = "!" if self.touched_limit[test][k] else " " if self.distortion[test][k] <= DISTORTION_TOL else "~"
                cells.append(f"{g:>8.3f}{mark}")
            phases = "".join(failed_cell if failed[k] else f"{p:>8.1f} " if np.isfinite(p) else na
                             for k, p in enumerate(phase))
            lines.append(f"{test:<13}{'gain':<6}{''.join(cells)}")
            lines.append(f"{'':<13}{'phase':<6}{phases}")
        lines.append("! touched a limit (not linear)   ~ distorted output (filter nonlinearity)   "
                     "n/a not measured (a phase: no output)" + ("   FAILED the filter's run failed (below)"
                                                                 if self.failures else ""))
        runs = self.failed_runs()
        if runs:
            points = sum(int(self.failed(t).sum()) for t in self.tests)
            lines.append(f"FAILED: {points} of {len(self.tests) * self.frequencies.size} points, {len(runs)} run(s):")
            lines.extend(f"  {tests} at {omega:.3g} rad/s: {reason.splitlines()[0]}" for tests, omega, reason in runs)
        lines.append(self._fidelity_line())
        return "\n".join(lines)

    def _fidelity_line(self) -> str:
        b = FidelityBoundaries()
        start = f"fidelity at {b.frequency:g} rad/s [U boundaries]: "
        if not _on_grid(self.frequencies, b.frequency):
            return (start + f"n/a ({b.frequency:g} rad/s is outside the measured {self.frequencies[0]:.4g}.."
                    f"{self.frequencies[-1]:.4g} rad/s)")
        fid = self.fidelity(b)
        rated = ", ".join(f"{p.test} {p.region} ({p.gain:.2f}, "
                          + (f"{round(p.phase_deg) + 0.0:+.0f} deg)" if np.isfinite(p.phase_deg) else "no phase)")
                          for p in fid.values())
        missing = [t for t in FIDELITY_TESTS if t in self.gain and t not in fid]
        failed = [t for t in missing if self._failed_at(t, b.frequency)]
        parts = [rated] if rated else []
        if failed:
            parts.append("n/a (FAILED): " + ", ".join(failed))
        if len(failed) < len(missing):
            parts.append("n/a (not measured): " + ", ".join(t for t in missing if t not in failed))
        return start + "; ".join(parts)

    def _failed_at(self, test: str, omega: float) -> bool:
        """A failed run at ``omega`` [rad/s], or at a grid point either side of it (what :meth:`at` reads)."""
        failed = self.failed(test)
        on = np.isclose(self.frequencies, omega, rtol=1e-9, atol=0.0)
        if on.any():
            return bool(failed[on].any())
        k = int(np.searchsorted(self.frequencies, omega))
        return bool(failed[max(k - 1, 0):k + 1].any())

    def to_json_dict(self) -> dict:
        """Plain JSON-ready dict (NaN as None); frequencies [rad/s], phases [deg].

        Each direct test has a ``fidelity`` entry; where it is not available (not measured at 1 rad/s,
        or 1 rad/s outside the frequencies) its gain, phase and region are None and ``not_available``
        says why.
        """

        def clean(a):
            return [None if (isinstance(v, float) and not math.isfinite(v)) else v for v in np.asarray(a).tolist()]

        return {
            "frequencies_rad_s": clean(self.frequencies),
            "info": {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.info.items()},
            "tests": {t: {"input": TEST_SIGNALS[t][0], "output": TEST_SIGNALS[t][1],
                          "gain": clean(self.gain[t]), "phase_deg": clean(self.phase_deg[t]),
                          "amplitude": clean(self.amplitude[t]), "amplitude_unit": self.units[t],
                          "touched_limit": [bool(v) for v in self.touched_limit[t]],
                          "distortion": clean(self.distortion[t]),
                          "linear": [bool(v) for v in self.linear[t]],
                          "failed": list(self.failures.get(t) or [None] * self.frequencies.size)}
                      for t in self.tests},
            "fidelity": self._fidelity_json(clean),
        }

    def _fidelity_json(self, clean) -> dict:
        """Per direct test its fidelity point, or one of None values and the reason it is not available."""
        b = FidelityBoundaries()
        fid = self.fidelity(b)
        reason = ("not measured" if _on_grid(self.frequencies, b.frequency) else
                  f"{b.frequency:g} rad/s is outside the measured {self.frequencies[0]:.4g}..{self.frequencies[-1]:.4g} "
                  f"rad/s")
        out = {}
        for test in FIDELITY_TESTS:
            if test not in self.gain:
                continue
            p = fid.get(test)
            entry = {"frequency_rad_s": float(b.frequency), "gain": None, "phase_deg": None, "region": None,
                     "boundaries": "U (unverified)"}
            if p is None:
                entry["not_available"] = "the run failed" if self._failed_at(test, b.frequency) else reason
            else:
                entry.update(gain=clean([p.gain])[0], phase_deg=clean([p.phase_deg])[0], region=p.region)
            out[test] = entry
        return out


def fidelity(result: OMCTResult, boundaries: FidelityBoundaries | None = None) -> dict[str, FidelityPoint]:
    """Fidelity region of each direct test (pitch, roll, yaw, surge, sway, heave) at 1 rad/s.

    The gain and phase are read at ``boundaries.frequency`` (1 rad/s: the grid point k = 5, otherwise
    interpolated linearly in log frequency) and mapped by :meth:`FidelityBoundaries.region`. A test
    not measured there (NaN gain: not recorded) is left out, and so is every test when that
    frequency is outside the result's frequencies. A measured gain with no phase (no output) is low.
    """
    b = FidelityBoundaries() if boundaries is None else boundaries
    out = {}
    if not _on_grid(result.frequencies, validation.positive(b.frequency, "boundaries.frequency")):
        return out
    for test in FIDELITY_TESTS:
        if test not in result.gain:
            continue
        g, p = result.at(test, b.frequency)
        if not np.isfinite(g):
            continue
        out[test] = FidelityPoint(test, float(b.frequency), g, float(_wrap(p)) if np.isfinite(p) else p,
                                  b.region(g, p))
    return out


def _source(info: dict) -> str:
    """``"filter on platform"`` for report headers, without the parts ``info`` does not name."""
    filt, platform = str(info.get("filter", "") or ""), str(info.get("platform", "") or "")
    return f"{filt} on {platform}" if filt and platform else filt or (f"on {platform}" if platform else "")


def _unwrap_from_top(phase_deg: np.ndarray) -> np.ndarray:
    """Unwrap along frequency, anchored (wrapped into (-180, 180]) at the highest finite frequency."""
    p = np.array(phase_deg, dtype=float)
    ok = np.isfinite(p)
    if ok.sum() == 0:
        return p
    idx = np.nonzero(ok)[0][::-1]
    p[idx] = np.degrees(np.unwrap(np.radians(p[idx])))
    return p


# --------------------------------------------------------------------------- the runs

def _onset(t: np.ndarray, t_on: float):
    """Smooth onset w(t) = sin^2(pi t / (2 t_on)) up to t_on, then 1; and its two derivatives."""
    on = t < t_on
    k = math.pi / (2.0 * t_on)
    w = np.where(on, np.sin(k * t) ** 2, 1.0)
    dw = np.where(on, k * np.sin(2 * k * t), 0.0)
    ddw = np.where(on, 2 * k * k * np.cos(2 * k * t), 0.0)
    return w, dw, ddw


def _aircraft(dof: str, omega: float, amplitude: float, n: int, dt: float, t_on: float):
    """The aircraft's HeadMotion at the pilot reference point, its angles (T, 3) and f + g e_z (T, 3)."""
    t = dt * np.arange(n)
    w, dw, ddw = _onset(t, t_on)
    s, c = np.sin(omega * t), np.cos(omega * t)
    a = amplitude * w * s
    da = amplitude * (dw * s + omega * w * c)
    dda = amplitude * (ddw * s + 2 * omega * dw * c - omega**2 * w * s)
    g = STANDARD_GRAVITY
    angles = np.zeros((n, 3))
    rates = np.zeros((n, 3))
    accels = np.zeros((n, 3))
    f = np.zeros((n, 3))
    f[:, 2] = -g
    if dof in _ROTATIONAL_DOFS:
        k = _ROTATIONAL_DOFS.index(dof)
        angles[:, k], rates[:, k], accels[:, k] = a, da, dda
        if dof == "pitch":
            f[:, 0], f[:, 2] = g * np.sin(a), -g * np.cos(a)
        elif dof == "roll":
            f[:, 1], f[:, 2] = -g * np.sin(a), -g * np.cos(a)
    else:
        f[:, _DOF_INDEX[dof]] += a
    motion = HeadMotion(t, f, rates, accels)
    dev = f.copy()
    dev[:, 2] += g
    return motion, angles, dev


def _derivatives(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of (T, 6) samples: 4th-order central differences inside."""
    v = np.gradient(x, dt, axis=0, edge_order=2)
    a = np.gradient(v, dt, axis=0, edge_order=2)
    if x.shape[0] >= 5:
        v[2:-2] = (x[:-4] - 8 * x[1:-3] + 8 * x[3:-1] - x[4:]) / (12 * dt)
        a[2:-2] = (-x[:-4] + 16 * x[1:-3] - 30 * x[2:-2] + 16 * x[3:-1] - x[4:]) / (12 * dt * dt)
    return v, a


def _test_signals(test, air_angles, air_dev, sim_angles, sim_dev):
    g = STANDARD_GRAVITY
    if test in _ROTATIONAL_DOFS:
        k = _ROTATIONAL_DOFS.index(test)
        return air_angles[:, k], sim_angles[:, k]
    if test in ("surge", "sway", "heave"):
        k = _DOF_INDEX[test]
        return air_dev[:, k], sim_dev[:, k]
    if test == "pitch->surge":
        return air_dev[:, 0], sim_dev[:, 0]
    if test == "roll->sway":
        return air_dev[:, 1], sim_dev[:, 1]
    if test == "surge->pitch":
        return air_dev[:, 0], g * sim_angles[:, 1]
    if test == "sway->roll":
        return air_dev[:, 1], -g * sim_angles[:, 0]
    raise InputError(f"test: expected one of {list(TESTS)}, got {test!r}")  # pragma: no cover


def _progress_fn(progress):
    if progress is None or progress is False:
        return None
    if progress is True:
        return lambda msg: print(msg, file=sys.stderr, flush=True)
    if callable(progress):
        return progress
    raise InputError(f"progress: expected None, True or a callable(str), got {type(progress).__name__}")


def run_omct(washout, platform: StewartPlatform | None = None, head_position=DEFAULT_HEAD_POSITION,
             amplitudes=None, progress=None, *, settle_time: float = SETTLE_TIME,
             keep_signals: bool = False, keep_going: bool = False) -> OMCTResult:
    """The ten OMCT tests at the twelve frequencies for a filter with the washout protocol.

    Parameters
    ----------
    washout
        A filter with ``reset()``, ``run(motion: HeadMotion) -> PoseTrajectory`` and attributes
        ``dt`` [s] and ``platform``; when it has ``limiter.last_run.limited`` (the project's safety
        limiter) that is read after each run, and so are ``stats.soft_violations`` and
        ``stats.fallbacks`` (the MPC's), any of them above zero marking the run as having touched a
        limit (:attr:`OMCTResult.touched_limit`).
    platform : StewartPlatform, optional
        The platform whose envelope each trajectory is checked against; default ``washout.platform``.
    head_position : array_like, shape (3,)
        The pilot reference point in the platform frame [m] (default 1 m above the platform origin).
    amplitudes : None, dict or callable
        Input amplitudes: ``{test: number or (12,) numbers}`` for some tests (others keep the default),
        or ``f(test, omega) -> amplitude`` for all; rad for rotational inputs, m/s^2 for
        translational. Default :func:`default_amplitude`.
    progress : None, True or callable(str)
        A line per test when done (True prints to stderr).
    settle_time : float
        Least settling time before the window [s], >= 0 (see module docstring; at least 2 periods too).
    keep_signals : bool
        Keep the input/output signal of every test and frequency (:attr:`OMCTResult.signals`, as
        :class:`OMCTLog`, up to the end of the window) e.g. to check :func:`omct_from_logs`.
    keep_going : bool
        False (default): a run whose filter raises (an :class:`InputError` or :class:`SolverError`:
        an external program's pose beyond the plausible, a time-out, a crash) ends the OMCT with that
        error. True: that run's points are marked failed (:attr:`OMCTResult.failures`, NaN gain and
        phase) and the other runs go on; only a failure of the very first run still ends it (a filter
        that fails before anything is measured, one that does not start or speaks another protocol,
        would fail every run).

    Returns
    -------
    OMCTResult

    Raises
    ------
    InputError, SolverError
        A filter without ``run``/``dt`` or with a ``dt`` that is not a positive time, no platform, bad
        amplitudes, head position or settle time; a run whose filter failed (see ``keep_going``), the
        message starting with the OMCT tests and the frequency of that run (``"OMCT surge,
        surge->pitch at 0.1 rad/s: ..."``).
    """
    if not hasattr(washout, "run") or not hasattr(washout, "dt"):
        raise InputError(f"washout: expected a filter with run(motion) and dt, got {type(washout).__name__}")
    dt = validation.sample_time(washout.dt, "washout.dt")
    if platform is None:
        platform = getattr(washout, "platform", None)
    if not isinstance(platform, StewartPlatform):
        raise InputError(f"platform: expected a StewartPlatform (or a washout with one), got {type(platform).__name__}")
    settle_time = validation.positive(settle_time, "settle_time", allow_zero=True)
    head = np.asarray(head_position, dtype=float)
    if head.shape != (3,) or not np.all(np.isfinite(head)):
        raise InputError(f"head_position: expected a finite 3-vector [m], got {head_position!r}")
    report = _progress_fn(progress)
    freqs = np.array(OMCT_FREQUENCIES)
    amps = _amplitude_table(amplitudes, platform, freqs)
    nf = freqs.size
    gain = {t: np.full(nf, np.nan) for t in TESTS}
    phase = {t: np.full(nf, np.nan) for t in TESTS}
    touched = {t: np.zeros(nf, dtype=bool) for t in TESTS}
    distortion = {t: np.full(nf, np.nan) for t in TESTS}
    signals = {t: [None] * nf for t in TESTS} if keep_signals else None
    failures: dict[str, list] = {}
    cache: dict[tuple, tuple | str] = {}
    limiter = getattr(washout, "limiter", None)
    start_all = time.perf_counter()
    for test in TESTS:
        start = time.perf_counter()
        dof = TEST_INPUT_DOF[test]
        for k, omega in enumerate(freqs):
            amp = float(amps[test][k])
            key = (dof, k, amp)
            if key not in cache:
                try:
                    cache[key] = _one_run(washout, platform, limiter, head, dof, float(omega), amp, dt, settle_time)
                except CueingError as error:
                    # Which tests and frequency: the error itself names only a sample of the run.
                    served = ", ".join(t for t in TESTS if TEST_INPUT_DOF[t] == dof and float(amps[t][k]) == amp)
                    where = f"OMCT {served} at {omega:.3g} rad/s"
                    if not keep_going or not cache:  # (an empty cache: this is the first run)
                        try:
                            again = type(error)(f"{where}: {error}")
                        except TypeError:  # an error class with another signature: as it came
                            raise error from None
                        raise again from error
                    cache[key] = str(error)
            if isinstance(cache[key], str):  # a failed run
                failures.setdefault(test, [None] * nf)[k] = cache[key]
                continue
            n_settle, n_win, air_angles, air_dev, sim_angles, sim_dev, hit = cache[key]
            u, y = _test_signals(test, air_angles, air_dev, sim_angles, sim_dev)
            t_all = dt * np.arange(u.size)
            win = slice(n_settle, n_settle + n_win)
            gain[test][k], phase[test][k], distortion[test][k] = _response(t_all[win], u[win], y[win], float(omega))
            touched[test][k] = hit
            if keep_signals:
                end = n_settle + n_win
                signals[test][k] = OMCTLog(t_all[:end], u[:end], y[:end])
        if report is not None:
            failed = sum(r is not None for r in failures.get(test, ()))
            report(f"omct: {test:<13} {nf} frequencies, {time.perf_counter() - start:.2f} s"
                   + (f", {int(touched[test].sum())} touched a limit" if touched[test].any() else "")
                   + (f", {failed} FAILED" if failed else ""))
    info = {"filter": type(washout).__name__, "platform": getattr(platform, "name", ""), "dt": dt,
            "head_position_m": [float(v) for v in head], "settle_time_s": float(settle_time),
            "elapsed_s": round(time.perf_counter() - start_all, 3)}
    return OMCTResult(frequencies=freqs, tests=TESTS, gain=gain, phase_deg=phase, amplitude=amps,
                      touched_limit=touched, distortion=distortion, info=info, signals=signals, failures=failures)


def _one_run(washout, platform, limiter, head, dof, omega, amp, dt, settle_time):
    n_settle, n_win, _ = measurement_window(omega, dt, settle_time)
    n = n_settle + n_win + _PAD
    period = 2.0 * math.pi / omega
    t_on = min(period, 0.5 * n_settle * dt)
    motion, air_angles, air_dev = _aircraft(dof, omega, amp, n, dt, t_on)
    trajectory = washout.run(motion)
    if not isinstance(trajectory, PoseTrajectory) or len(trajectory) != n:
        raise InputError(f"washout.run: expected a PoseTrajectory of {n} samples, got {type(trajectory).__name__}")
    pose = np.asarray(trajectory.pose)
    win = slice(n_settle, n_settle + n_win)
    hit = False
    record = getattr(limiter, "last_run", None) if limiter is not None else None
    limited = getattr(record, "limited", None)
    if limited is not None and np.asarray(limited).shape == (n,):
        hit = bool(np.asarray(limited)[win].any())
    # The envelope check on the window (two samples before it, so speed and acceleration are checked
    # at every window sample).
    lo = max(0, n_settle - 2)
    check = platform.check(PoseTrajectory(trajectory.t[lo:n_settle + n_win], pose[lo:n_settle + n_win]))
    hit = hit or not check.ok
    # A filter with its own constraint handling (the MPC) can bend its command with the limiter idle;
    # its stats count the whole run (the MPC resets them when a run starts), not only the window.
    stats = getattr(washout, "stats", None)
    for name in ("soft_violations", "fallbacks"):
        count = getattr(stats, name, 0)
        hit = hit or (isinstance(count, numbers.Real) and count > 0)
    v, a = _derivatives(pose, dt)
    felt = felt_motion(PoseTrajectory(trajectory.t, pose, v, a), head)
    sim_dev = np.array(felt.specific_force)
    sim_dev[:, 2] += STANDARD_GRAVITY
    sim_angles = pose[:, 3:6]
    end = n_settle + n_win
    return (n_settle, n_win, air_angles[:end], air_dev[:end], sim_angles[:end], sim_dev[:end], hit)


# --------------------------------------------------------------------------- logs

def _as_log(entry, where: str) -> OMCTLog | None:
    if entry is None or isinstance(entry, OMCTLog):
        return entry
    if isinstance(entry, (str, Path)):
        return OMCTLog.from_csv(entry)
    if isinstance(entry, Mapping):
        missing = {"t", "vehicle", "simulator"} - set(entry)
        if missing:
            raise InputError(f"{where}: expected keys t, vehicle, simulator, missing {sorted(missing)}")
        return OMCTLog(entry["t"], entry["vehicle"], entry["simulator"])
    if isinstance(entry, (tuple, list)) and len(entry) == 3:
        return OMCTLog(*entry)
    raise InputError(f"{where}: expected an OMCTLog, a (t, vehicle, simulator) tuple, a dict with those keys, "
                     f"a CSV path or None, got {type(entry).__name__}")


def omct_from_logs(logs: Mapping[str, Sequence], frequencies=None, amplitudes=None, *,
                   settle_time: float = SETTLE_TIME, touched_limit=None) -> OMCTResult:
    """Gain and phase from recorded sinusoid runs on a real simulator (the same DFT as :func:`run_omct`).

    Parameters
    ----------
    logs : dict test -> sequence of F entries
        For each recorded test (any subset of :data:`TESTS`), one entry per frequency in the order of
        ``frequencies``: an :class:`OMCTLog`, a ``(t, vehicle, simulator)`` tuple of arrays, a dict
        with those keys, a CSV path (:meth:`OMCTLog.from_csv`), or None for a run not recorded
        (NaN in the result). ``vehicle`` is the test's input signal and ``simulator`` its measured
        output, as defined in the module docstring (e.g. for ``"surge->pitch"``: the aircraft f_x
        and g times the measured platform pitch).
    frequencies : array_like (F,), optional
        The frequency of each entry [rad/s], strictly increasing; default the twelve OMCT frequencies.
        Without 1 rad/s inside them the fidelity is not available (reported as n/a).
    amplitudes : dict test -> number or (F,), optional
        Reported input amplitudes; default measured, ``|X|`` of the vehicle signal's phasor, in the
        signal's unit (so m/s^2 for pitch->surge and roll->sway, whose input signal is the aircraft's
        gravity-tilt force; :attr:`OMCTResult.units` says so); positive and finite.
    settle_time : float
        At least 0 [s]. The first ``max(2 periods, settle_time)`` seconds of each record (to half a
        sample) are skipped; the window is the largest whole number of periods at the end of what
        remains (as :func:`run_omct` does).
    touched_limit : dict test -> bool or (F,) bool, optional
        What the simulator's own logs say about limits; default all False.

    Returns
    -------
    OMCTResult
        Tests not in ``logs`` are NaN.

    Raises
    ------
    InputError
        Unknown tests, a wrong number of entries, bad signals, a record without one whole period after
        the settling time, frequencies not strictly increasing, bad amplitudes, flags or settle time.
    """
    freqs = _frequency_grid(OMCT_FREQUENCIES if frequencies is None else frequencies)
    settle_time = validation.positive(settle_time, "settle_time", allow_zero=True)
    if not isinstance(logs, Mapping):
        raise InputError(f"logs: expected a dict {{test: [entry per frequency]}}, got {type(logs).__name__}")
    unknown = set(logs) - set(TESTS)
    if unknown:
        raise InputError(f"logs: expected tests among {list(TESTS)}, got {sorted(unknown)}")
    for name, value in (("amplitudes", amplitudes), ("touched_limit", touched_limit)):
        if value is not None and not isinstance(value, Mapping):
            raise InputError(f"{name}: expected None or a dict {{test: value}}, got {type(value).__name__}")
    nf = freqs.size
    gain = {t: np.full(nf, np.nan) for t in TESTS}
    phase = {t: np.full(nf, np.nan) for t in TESTS}
    amp = {t: np.full(nf, np.nan) for t in TESTS}
    distortion = {t: np.full(nf, np.nan) for t in TESTS}
    touched = {t: np.zeros(nf, dtype=bool) for t in TESTS}
    units = {t: _unit(t) for t in TESTS}
    for test in ("pitch->surge", "roll->sway"):
        if amplitudes is None or test not in amplitudes:
            units[test] = "m/s^2"
    for test, entries in logs.items():
        if isinstance(entries, (str, bytes, Mapping)) or not hasattr(entries, "__len__"):
            raise InputError(f"logs[{test!r}]: expected a sequence of {nf} entries (one per frequency), "
                             f"got {type(entries).__name__}")
        if len(entries) != nf:
            raise InputError(f"logs[{test!r}]: expected {nf} entries (one per frequency), got {len(entries)}")
        for k, entry in enumerate(entries):
            log = _as_log(entry, f"logs[{test!r}][{k}]")
            if log is None:
                continue
            omega = float(freqs[k])
            dt = log.dt
            period = 2.0 * math.pi / omega
            # To half a sample: a log's dt, the mean of its steps, is not exact (an epoch clock's
            # 2e-7 s resolution moves 20 s by 1e-5 samples), and a tight record would lose its window.
            n_settle = _settle_samples(omega, dt, settle_time, slack=0.5)
            n_win = _last_whole_periods(log.t.size - n_settle, dt, omega)
            if n_win < 3:
                raise InputError(f"logs[{test!r}][{k}]: expected at least one whole period ({period:.4g} s) after "
                                 f"the settling time ({n_settle * dt:.4g} s), got a record of "
                                 f"{log.t[-1] - log.t[0]:.4g} s")
            win = slice(log.t.size - n_win, log.t.size)
            gain[test][k], phase[test][k], distortion[test][k] = _response(log.t[win], log.vehicle[win],
                                                                           log.simulator[win], omega)
            amp[test][k] = abs(sinusoid_phasor(log.t[win], log.vehicle[win], omega)[0])
    if amplitudes is not None:
        for test, value in amplitudes.items():
            if test not in TESTS:
                raise InputError(f"amplitudes: expected tests among {list(TESTS)}, got {test!r}")
            amp[test] = _per_frequency(value, f"amplitudes[{test!r}]", nf, units[test])
    if touched_limit is not None:
        for test, value in touched_limit.items():
            if test not in TESTS:
                raise InputError(f"touched_limit: expected tests among {list(TESTS)}, got {test!r}")
            touched[test] = _per_frequency(value, f"touched_limit[{test!r}]", nf, None)
    return OMCTResult(frequencies=freqs, tests=TESTS, gain=gain, phase_deg=phase, amplitude=amp,
                      touched_limit=touched, distortion=distortion, units=units,
                      info={"filter": "recorded", "platform": "", "settle_time_s": float(settle_time)})


# --------------------------------------------------------------------------- plot

def plot_omct(result: OMCTResult, path, title: str = "") -> Path:
    """PNG of gain and phase against frequency (log axis), one panel pair per test.

    Points that touched a limit are marked with a red cross.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cueing import plots

    path = Path(path)
    tests = list(result.tests)
    ncol = 5
    nrow_tests = int(math.ceil(len(tests) / ncol))
    fig, axes = plt.subplots(2 * nrow_tests, ncol, figsize=(4.0 * ncol, 3.2 * nrow_tests * 2), sharex=True,
                             squeeze=False)
    w = result.frequencies
    for i, test in enumerate(tests):
        r, c = divmod(i, ncol)
        ax_g, ax_p = axes[2 * r, c], axes[2 * r + 1, c]
        g, p, hit = result.gain[test], result.phase_deg[test], result.touched_limit[test]
        ax_g.semilogx(w, g, "o-", ms=3, lw=1.2)
        # No line across a wrap of the phase (a jump of more than 180 deg between grid points).
        jump = np.abs(np.diff(p)) > 180.0
        ww = np.insert(w.astype(float), np.nonzero(jump)[0] + 1, np.nan)
        pp = np.insert(p.astype(float), np.nonzero(jump)[0] + 1, np.nan)
        ax_p.semilogx(ww, pp, "o-", ms=3, lw=1.0)
        ax_p.set_ylim(-190, 190)
        ax_p.set_yticks([-180, -90, 0, 90, 180])
        if np.any(hit):
            ax_g.semilogx(w[hit], g[hit], "rx", ms=8, label="touched a limit")
            ax_p.semilogx(w[hit], p[hit], "rx", ms=8)
            ax_g.legend(fontsize=7)
        ax_g.axhline(1.0, color="grey", lw=0.8, ls="--")
        ax_p.axhline(0.0, color="grey", lw=0.8, ls="--")
        ax_g.set_title(test, fontsize=10)
        ax_g.set_ylabel("gain [-]", fontsize=8)
        ax_p.set_ylabel("phase [deg]", fontsize=8)
        for ax in (ax_g, ax_p):
            ax.grid(True, which="both", alpha=0.3)
            ax.tick_params(labelsize=7)
        ax_p.set_xlabel("frequency [rad/s]", fontsize=8)
    for j in range(len(tests), nrow_tests * ncol):
        r, c = divmod(j, ncol)
        axes[2 * r, c].set_visible(False)
        axes[2 * r + 1, c].set_visible(False)
    source = _source(result.info)
    fig.suptitle(plots.printable(title or "Objective Motion Cueing Test" + (f": {source}" if source else "")))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
