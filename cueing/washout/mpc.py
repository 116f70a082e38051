"""Model-predictive washout: a condensed, move-blocked QP on the pilot's perception, solved by OSQP.

::

    vehicle sample --> vehicle pilot state xv --> reference perception over the horizon
                                                  (held input, or the known future: preview)
    platform state (q, q', simulator pilot state xs) --> condensed prediction  --> QP (OSQP)
         ^                                                                          |
         |        first block's pose acceleration, double integrated over dt  <-----+
         +------- safety limiter <-- pose;  seat <-- what the platform leaves of f_y, f_z

Every sample the filter predicts, over a horizon of 2 s (3 s with preview) on a coarse grid of
move blocks, what the pilot would perceive in the simulator (the pilot's linear perception model
driven by the platform's felt motion) against what they perceive in the vehicle, and picks the
piecewise-constant pose accelerations that minimise the perception error in threshold units plus
washout and smoothness terms, subject to the platform's envelope. Only the first block (one sample
long) is applied; the next sample solves again (receding horizon). Live (causal), the vehicle's
future is a prediction: each input's sustained part held, the rest decaying at a rate fitted to
that input's own recent past (``adaptive_reference``).

The measured figures in this module's docstrings quote "mean cost / default-classical cost": the
classical washout with its default parameters and the seat law it had by default when they were
measured, ``seat_drive="sustained"`` (the default is ``"residual"`` since December 2026). They
were also measured under the seat-pressure model before
:attr:`~cueing.perception.SeatPressureParams.tuberosity_share` (December 2026), which made the
body's load changes 3.1x too perceptible in the seat channels against the thresholds and the
seat's pressures; the MPC's seat gain is derived from the pilot's models and follows the change.
And they were measured with the simulator's pilot started in the steady state of the first
sample's felt motion; since 22 December 2026 it starts at the platform's rest
(:func:`cueing.evaluation.simulator_perception`), which moved the 16-maneuver means to 0.783
causal and 0.478 with preview (the 737 Dutch roll with preview 29.8 -> 2.40, the 737 speed brake
causal 226 -> 258). The causal figures measured before 23 December 2026 are with the fixed decay
of the causal reference (``adaptive_reference=False`` now).

References
----------
Dagdelen, M. et al. (2009). Model-based predictive motion cueing strategy for vehicle driving
simulators. Control Engineering Practice 17(9).
Stellato, B. et al. (2020). OSQP: an operator splitting solver for quadratic programs. Math. Prog.
Comp. 12.
"""

from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass, fields

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from cueing import toml_io, validation
from cueing.cost import CostWeights
from cueing.errors import InputError
from cueing.felt_motion import checked_head_position
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception import CHANNELS, Pilot
from cueing.washout.classical import (DEFAULT_HEAD_POSITION, SeatCommand, WashoutCommand, checked_motion,
                                      plausible_motion, vehicle_sample)
from cueing.washout.limiter import LimiterRecord, SafetyLimiter
from cueing.washout.step_clock import StepClock
from platforms import PoseTrajectory, StewartPlatform, SustainedForceSeat, load_platform
from platforms.numbers import is_real

__all__ = ["MPCWeights", "MPCWashout", "MPCStats"]


_G = STANDARD_GRAVITY
_DEFAULT_CHANNEL_WEIGHTS = CostWeights()

#: A bound the braking plan exceeds by more than this (m, m/s, m/s^2 or rad/s, by row) counts as a
#: soft-constraint violation; smaller ones are the legs' re-linearisation at a stroke end (a
#: Jacobian kept within ``jacobian_tol`` = 0.01 of the current one, over the few cm the plan
#: looks ahead, is off by up to about 1 mm).
WIDEN_TOL = 1e-3

#: OSQP statuses whose solution the filter uses (``solved`` and ``solved inaccurate``).
_USABLE_STATUS = (1, 2)
#: OSQP's status of a solve it stopped on a Ctrl-C (``OSQP_SIGINT``): its own SIGINT handler took the
#: signal, so the filter raises it again for the program's (see :meth:`MPCWashout._solve`).
_INTERRUPTED_STATUS = 10

#: Least time [s] left of a step's budget for which the QP is still given to OSQP; with less the
#: sample falls back at once (a solve cut after an iteration or two is no better than the fallback).
MIN_SOLVE_TIME = 2e-4

#: The tilt band's half-width: the fraction of the canal threshold a rotation the vehicle does not
#: make may reach (the rest is OSQP's tolerance: at the full threshold the applied rates came to
#: 1.0002-1.0006 of it). Measured (24 December 2026, no time budget), 0.99 against 0.9, mean cut
#: against the default classical over the 16 built-in maneuvers, causal 27.5 -> 28.8 % (tuning /
#: held-out 25.2 / 37.2 -> 26.8 / 37.1 %: 737 speed brake 257.7 -> 240.4, common lateral force
#: 443.6 -> 407.8, otolith doublet 225.6 -> 207.0, otolith impulse 62.0 -> 56.4; worse the lateral
#: aircraft 6.42 -> 7.15, 737 Dutch roll 56.0 -> 56.5, c172x Dutch roll 95.3 -> 95.5), with preview
#: 53.8 -> 54.5 % (737 Dutch roll 2.62 -> 2.05, speed brake 111.3 -> 105.8, otolith doublet 27.1 ->
#: 16.8; the lateral aircraft 0.04 -> 0.11). 0.9 was the band until then, with no measured reason.
TILT_RATE_FRACTION = 0.99

#: Default horizon [s] and move blocks of the causal filter (live use).
CAUSAL_HORIZON, CAUSAL_BLOCKS = 2.0, 12

#: Default horizon [s] and move blocks with preview: the known future pays further ahead. Measured
#: December 2026 (no time budget), MPC with preview / offline optimum on the nine JSBSim flights,
#: 2 s and 12 blocks against 3 s and 16: 737 speed brake 1.51 -> 1.20, c172x turbulence 1.18 ->
#: 1.19, 737 turbulence 1.13 -> 1.13, c172x Dutch roll 1.02 -> 1.06, 737 Dutch roll 2.04 -> 2.22
#: (its optimum on the 0.05-s grid), the other four within 1 %; the mean cut against the default
#: classical over the 16 built-in maneuvers 52.2 -> 54.0 %. 4 s and 20 blocks: speed brake 1.15,
#: both turbulence flights 1.20-1.22; 6 s and 24: 737 turbulence 1.73. Worse on the stroke-filling
#: surge pulse of the default-weights test in ``tests/test_mpc.py``: 2.83 against 2.20 (the optimum
#: 0.0084). The ratio table's mean cut, tuning / held-out: 49.9 / 61.9 % -> 52.2 / 61.7 %.
PREVIEW_HORIZON, PREVIEW_BLOCKS = 3.0, 16
#: Longest horizon in samples (10 min at 100 Hz, about 300 MB to build): a 1e6-s horizon asked
#: for 40 GB, a MemoryError.
MAX_HORIZON_SAMPLES = 60_000

#: The causal reference's adaptive decay (``adaptive_reference``): lag [s] of the autocorrelation
#: each input's transient part is fitted by, the exponential window of that fit [s], and the
#: weight of the prior (the fixed ``reference_decay``) as the rms transient, in the pilot's
#: thresholds, at which the data and the prior weigh alike. Measured with a prototype (23 December
#: 2026, causal, no time budget, 16 built-in maneuvers, mean cut against the default classical;
#: thresholds rounded to 0.05 m/s^2 and 0.035 rad/s, the decays without 0.5 s): prior 6 / 12 / 25
#: thresholds 23.2 / 24.4 / 24.5 %; with 12, window 6 s 24.1 %, lag 0.4 s 23.6 %; no prior 20.9 %
#: (a step's onset, with no past, read as white noise: the common lateral force 613 against 435).
#: The choice (12, 3 s, 0.2 s) as built: 25.0 %, against 21.7 % with the fixed decay. Since the
#: oscillation fit (below) the first-order fit regresses on the lagged sample (so a step's onset,
#: with no lagged data, is the prior's exactly): prior 3 / 12 / 25 thresholds 25.9 / 26.5 / 26.4 %.
ADAPTIVE_LAG, ADAPTIVE_WINDOW, ADAPTIVE_PRIOR = 0.2, 3.0, 12.0
#: The oscillation fit (``adaptive_reference``, a second-order autoregression at ``ADAPTIVE_LAG``
#: over the same window): the least rms transient it is trusted on, in the pilot's thresholds (an
#: oscillation the pilot would not feel is not chased), and the lowest angular frequency taken as
#: an oscillation [rad/s] (a slower one is a decay over the horizon; it also sets how far from
#: collinear the two lagged samples must be). Measured (23 December 2026, causal, no time budget,
#: 16 built-in maneuvers, mean cut against the default classical): least rms 3 / 1 / 0.3
#: thresholds 26.6 / 26.5 / 26.4 % (c172x Dutch roll 97.1 / 93.0 / 93.3); with 1, lowest frequency
#: 1.5 rad/s 26.5 %. A prototype that shrank the fit towards no oscillation instead of gating it
#: (26.5 % at 1 threshold) missed slow oscillations: at 1.2 rad/s, 0.24 rad a lag, a shrinkage of a
#: few per cent turns the roots real.
ADAPTIVE_OSCILLATION_RMS, ADAPTIVE_MIN_FREQUENCY = 1.0, 0.75


#: Largest weight of :class:`MPCWeights` [-]: they are relative, and a neck weight of 1e100 made
#: OSQP refuse the problem data at its set-up (a traceback; 1e10 still ran).
MAX_WEIGHT = 1e6


@dataclass(frozen=True)
class MPCWeights(toml_io.TomlParams):
    """Weights of the MPC's cost; every field >= 0.

    The cost is a time average over the horizon (each prediction node weighted by the length of its
    block, divided by the horizon), so a weight means the same whatever the block layout.

    Parameters
    ----------
    canal_roll ... seat_right : float
        Weight of each perceived channel's error in threshold units [-]; defaults are
        :class:`~cueing.cost.CostWeights`' (1 each), the weights of the scoring cost. The seat
        channels stay in the platform's cost with a sustained-force seat too (see :class:`MPCWashout`).
    position : float
        Washout weight on the platform's translation from neutral [1/m^2].
    angle : float
        Washout weight on roll and pitch [1/rad^2] (tilt is a cue, so small).
    yaw : float
        Washout weight on yaw [1/rad^2].
    velocity : float
        Weight on the translational velocity [s^2/m^2].
    angular_velocity : float
        Weight on the Euler-angle rates [s^2/rad^2].
    effort : float
        Weight on the pose accelerations [s^4/m^2, per rad^2 for the rotations].
    smoothness : float
        Weight on the jerk between successive blocks [s^6/m^2]. Default 0.03: below about 1e-3 the
        plan chatters from sample to sample (the neck and seat channels pay for it); measured over
        the 16 built-in maneuvers, mean cost / default-classical cost 0.77 at 1e-5, 0.71 at 1e-3,
        0.685 at 0.01, 0.684 at 0.03 (737 Dutch roll 223 -> 66, 737 turbulence 502 -> 338, c172x
        turbulence 1266 -> 898; the 737 speed brake 197 -> 226 and the lateral force 424 -> 447
        the other way).
    """

    canal_roll: float = _DEFAULT_CHANNEL_WEIGHTS.canal_roll
    canal_pitch: float = _DEFAULT_CHANNEL_WEIGHTS.canal_pitch
    canal_yaw: float = _DEFAULT_CHANNEL_WEIGHTS.canal_yaw
    otolith_x: float = _DEFAULT_CHANNEL_WEIGHTS.otolith_x
    otolith_y: float = _DEFAULT_CHANNEL_WEIGHTS.otolith_y
    otolith_z: float = _DEFAULT_CHANNEL_WEIGHTS.otolith_z
    neck: float = _DEFAULT_CHANNEL_WEIGHTS.neck
    seat_left: float = _DEFAULT_CHANNEL_WEIGHTS.seat_left
    seat_right: float = _DEFAULT_CHANNEL_WEIGHTS.seat_right
    position: float = 200.0
    angle: float = 2.0
    yaw: float = 50.0
    velocity: float = 20.0
    angular_velocity: float = 5.0
    effort: float = 0.05
    smoothness: float = 0.03

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not is_real(value):
                raise InputError(f"{f.name}: expected a number >= 0, got {value!r}")
            validation.positive(value, f.name, allow_zero=True)
            if value > MAX_WEIGHT:
                raise InputError(f"{f.name}: expected at most {MAX_WEIGHT:g} (the weights are relative), got {value!r}")
            object.__setattr__(self, f.name, float(value))
        if not any(getattr(self, name) > 0 for name in CHANNELS):  # here, so that a TOML file's error names it
            raise InputError(f"{CHANNELS[0]} .. {CHANNELS[-1]}: expected a nonzero weight on at least one perceived "
                             f"channel ({', '.join(CHANNELS)}), got all zero")

    def channel_weights(self) -> np.ndarray:
        """The nine channel weights in ``CHANNELS`` order."""
        return np.array([getattr(self, name) for name in CHANNELS])



@dataclass
class MPCStats:
    """What the MPC did since the last :meth:`MPCWashout.reset` (counts of samples).

    Attributes
    ----------
    steps : int
    solved : int
        Samples whose QP was solved (OSQP status ``solved`` or ``solved inaccurate``).
    shifted_plan : int
        Samples that used the previous plan shifted by one sample (solver failure, plan still valid).
    braking : int
        Samples that used the braking manoeuvre (solver failure, no valid plan).
    soft_violations : int
        Samples whose bounds had to be widened (by more than ``WIDEN_TOL``) to admit the braking plan.
    resolved : int
        Samples whose QP was solved again with the braking plan's own widening, after the
        stricter one (the legs' curvature at the first node not admitted) gave no usable first
        step (infeasible, or out of iterations).
    invalid_input : int
        Samples that were missing, not finite or beyond the plausible (50 g, 50 rad/s) and were
        taken as no motion.
    iterations : int
        Total OSQP iterations.
    last_status : str
        OSQP status of the last solve (or ``"error: ..."`` when the solver raised).
    """

    steps: int = 0
    solved: int = 0
    shifted_plan: int = 0
    braking: int = 0
    soft_violations: int = 0
    resolved: int = 0
    invalid_input: int = 0
    iterations: int = 0
    last_status: str = ""

    @property
    def fallbacks(self) -> int:
        return self.shifted_plan + self.braking


def _block_lengths(horizon_samples: int, n_blocks: int) -> np.ndarray:
    """Move-block lengths [samples]: the first one sample long, the rest growing linearly."""
    if n_blocks < 2 or horizon_samples < n_blocks:
        raise InputError(f"n_blocks: expected 2 .. {horizon_samples} (the horizon in samples; or a longer horizon), "
                         f"got {n_blocks}")
    rest = horizon_samples - 1
    w = np.arange(1, n_blocks, dtype=float)
    lengths = np.maximum(1, np.floor(rest * w / w.sum())).astype(int)
    lengths[-1] += rest - lengths.sum()
    while lengths[-1] < 1:  # pragma: no cover - only for horizons barely longer than n_blocks
        k = int(np.argmax(lengths))
        lengths[k] -= 1
        lengths[-1] += 1
    return np.concatenate([[1], lengths])


def _interval_means(m: np.ndarray) -> np.ndarray:
    """(T, n) inputs over the interval ending at each sample: the mean of its two end samples
    (the first sample, with no interval before it, as is)."""
    return np.vstack([m[:1], 0.5 * (m[1:] + m[:-1])])


def _zoh(A: np.ndarray, B: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of (A, B) over ``tau`` seconds."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = scipy.linalg.expm(M * tau)
    return E[:n, :n], E[:n, n:]


def _cross(a, b) -> np.ndarray:
    """a x b for 3-vectors (numpy.cross costs ten times more on one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _skew(r) -> np.ndarray:
    """S(r) with S(r) v = r x v."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class MPCWashout:
    """Model-predictive washout on the pilot's perception, with a safety limiter after it.

    Parameters
    ----------
    platform : StewartPlatform or str
        Platform (or its name / file); default ``"hexapod-1.2m"``.
    pilot : Pilot, optional
        The perception model of the prediction and of the reference (default ``Pilot()``).
    dt : float
        Sample time [s] of ``step`` and of the maneuvers given to ``run``, 1e-5 to 0.1 s. A step
        takes about as long at any dt (measured on the 2-core machine, idle: median 1.6 / 1.4 /
        1.5 / 1.4 ms and p99 3.4 / 3.4 / 2.9 / 2.5 ms at 0.01 / 0.005 / 0.002 / 0.001 s; 9-16 ms
        with the machine loaded), so the MPC is a real-time filter at 100-200 Hz, not at 1 kHz:
        past its ``time_limit`` a sample falls back (``stats``), with no mark on the command.
        Step it at 100 Hz and interpolate (``cueing serve --filter-rate``).
    horizon : float, optional
        Prediction horizon [s] (rounded to whole samples); at least 2 s is the intended use.
        Default :data:`CAUSAL_HORIZON` (2 s), with preview :data:`PREVIEW_HORIZON` (3 s). The
        figures measured with preview in these notes before December 22, 2026 are for 2 s and
        12 blocks.
    weights : MPCWeights, optional
    preview : bool
        False (default, causal, for live use): the vehicle's motion is held at the current sample
        over the horizon. True: the reference is the known future of the maneuver (``run`` loads it
        from the motion; for ``step`` call :meth:`set_preview` first).
    seat : SustainedForceSeat or None
        The seat to drive (default one with the seed's parameters); None: no seat, and the two
        seat-pressure channels are then part of the platform's cost.
    head_position : array_like, shape (3,)
        Pilot's head in the platform frame [m] (lever arm of the rotations), default 1 m above the
        joint plane as in :func:`cueing.evaluation.evaluate`.
    n_blocks : int, optional
        Number of move blocks over the horizon (default :data:`CAUSAL_BLOCKS`, 12: 72 decision
        variables; with preview and its default horizon :data:`PREVIEW_BLOCKS`, 16).
    time_limit : float
        Time budget of one :meth:`step`'s QP [s] (default 3 ms), counted from the step's start:
        OSQP gets what is left once the step has built the QP, for its update (the
        refactorisation after a Jacobian refresh counts) and its iterations; past it, or with less
        than ``MIN_SOLVE_TIME`` left, the sample falls back. So a step takes about ``time_limit``
        plus what follows the solve (a few tenths of a millisecond), or the part before the solve
        and a fallback when that part alone is slower. The budget is wall-clock: the commands
        depend on the machine's load (on the same input, 8.6 mm apart between two runs); a large
        one (``time_limit=1.0``, as the tuner and the ratio table use) makes them repeatable.
        (Until December 2026 the budget was OSQP's alone, and the step's own work came on
        top: the slowest steps of the 737 turbulence took 4.5-5.4 ms of CPU with 3 ms.)
    max_iter : int
        OSQP's iteration cap per sample.
    osqp_settings : dict, optional
        Further OSQP settings, overriding the defaults (e.g. ``{"max_iter": 1}`` to force the
        fallback in a test).
    stroke_margin : float
        Distance [m] the plan keeps from each stroke end (the limiter keeps 1e-6 m).
    limit_fraction : float
        Fraction of the leg speed and acceleration limits the plan may use (the rest covers the
        linearisation of the legs and the limiter's own margins).
    jacobian_tol : float
        How far [m or rad] the pose may move before the leg Jacobian is refreshed.
    reference_decay : float
        Causal reference: the vehicle's current input (or, with ``reference_split``, its
        transient part) is predicted to decay as ``exp(-t / reference_decay)`` [s] over the
        horizon (default 0.5 s); ``inf`` holds it constant. With ``adaptive_reference`` it is
        the prior each input's fitted decay starts from and is shrunk towards. Measured
        (December 2026, causal, no time budget) and not adopted: a vertical reference of its own, f_z's transient decaying
        in 0.05 s and its sustained part split at 1 rad/s (the other inputs as by default), lifts
        the mean cut against the default classical over the 16 built-in maneuvers from 21.7 to
        23.5 % (c172x turbulence 883 -> 617, below the tuned classical's 621; 737 turbulence 323
        -> 388, seat doublet 2984 -> 3068). On eight JSBSim flights outside the library
        (turbulence with other seeds and severities, an F-16 in turbulence, other turns, a c172x
        pull-up) it makes the same trade, c172x turbulence 1.23 -> 1.01 and 1.53 -> 1.05 of the tuned classical, 737
        turbulence 0.80 -> 1.02, F-16 turbulence 1.14 -> 1.17: no better on every flight.
    deadzone_reference : bool
        Pass the reference through a soft dead zone (cues the vehicle's pilot would not perceive
        are not chased).
    reference_split : float or None
        Corner [rad/s] of a first-order low-pass of the vehicle's input: its output (the
        sustained part) is held over the horizon, the rest decays with ``reference_decay``
        (default 0.5 rad/s). None: no split, the whole input is held or decays. Measured over
        the 16 built-in maneuvers (no time budget), the default split predictor against holding
        the input: mean cost / default-classical cost 0.77 against 0.92; c172x turbulence 1266
        against 2469, 737 turbulence 502 against 623, 737 Dutch roll 223 against 476, c172x
        Dutch roll 120 against 137, lateral force 424 against 510; worse on the otolith impulse
        (75 against 57), the otolith doublet (252 against 236) and the seat doublet (3071 against
        2928); sustained steps unchanged (throttle 475 against 473). Decaying the whole input
        instead (no split) breaks sustained steps (throttle step 6447).
    cost_interval : float or None
        Longest time [s] between the points where the predicted perception error and the washout
        terms are costed: inside each longer block, points this far apart besides its end (the
        state there is exact: the acceleration is constant over a block); the QP keeps its size,
        only ``q``'s update grows. None (default): the block ends only. Measured over the 16
        built-in maneuvers (no time budget), mean cost / default-classical cost, causal: 0.688
        (None), 0.683 (0.05 s), 0.681 (0.02 s) — c172x turbulence 1016 / 973 / 919, 737 turbulence
        347 / 337 / 329, the otolith doublet 249 / 251 / 255; with preview 0.457 (None) against
        0.459 (0.05 s: c172x turbulence 250 -> 226, 737 Dutch roll 25.6 -> 32.0). A gain on
        turbulence, a wash on the mean: not the default.
    adaptive_reference : bool
        Causal reference: predict each input's transient from its own recent past (default True;
        :meth:`_predicted_transient`, :attr:`reference_decays`, :attr:`reference_frequencies`;
        with preview there is nothing to predict, and a held input, ``reference_decay`` inf,
        stays held). Each input's transient part (less its sustained part, with
        ``reference_split``) is regressed on itself 0.2 s and 0.4 s before over the last 3 s
        (exponential window; :data:`ADAPTIVE_LAG`, :data:`ADAPTIVE_WINDOW`). Where the
        second-order fit finds an oscillation (complex roots above :data:`ADAPTIVE_MIN_FREQUENCY`,
        on a transient of at least :data:`ADAPTIVE_OSCILLATION_RMS` thresholds rms) the input is
        continued as that damped oscillation: a Dutch roll's sway and roll rate swing on over the
        horizon instead of dying away. Elsewhere it decays at the first-order fit's rate, shrunk
        towards ``reference_decay`` by a prior worth a transient of 12 thresholds rms
        (:data:`ADAPTIVE_PRIOR`): a gust decays in its own tens of milliseconds, a turn's rate or
        a step persists, and small or fresh inputs keep the fixed decay. The prior is what keeps a
        step's onset (no past yet) from reading as noise. The reference's response to the
        predicted transient is one precomputed convolution over the horizon's samples.
        Measured (23 December 2026, causal, no time budget), mean cut against the default
        classical over the 16 built-in maneuvers: 21.7 % with the fixed decay, 25.0 % with the
        first-order fit alone (the default until then: c172x turbulence 883 -> 547), 26.5 % with
        the oscillations (tuning / held-out 22.9 / 34.4 -> 24.9 / 33.5 %; c172x Dutch roll 103.6
        -> 93.0, below the tuned classical's 101.5; c172x turbulence 547 -> 485, seat doublet 2939
        -> 2886; worse: 737 Dutch roll 53.6 -> 56.2, 737 turbulence 319 -> 324, 737 speed brake
        257 -> 261). On eight JSBSim flights outside the library, against the tuned classical, fixed
        decay / first order / with the oscillations: c172x turbulence 1.25 / 0.95 / 0.91 and 1.58
        / 0.95 / 0.86, F-16 turbulence 1.10 / 0.99 / 0.99, the 737 in turbulence, the turns and
        the pull-up within 1 % of each other. Step (737 turbulence, ``bench_mpc``, four runs):
        median 1.09-1.18 ms, 99th percentile 2.67-3.22 ms; the first-order fit alone, run beside
        the last, 1.09 and 3.04 (about 0.07 ms more a step, the fit and a 108 x 1200 product).
        Building the filter takes about 30 ms, against about 115 ms for the first-order fit's
        grid of precomputed decays.
    terminal_rest : bool
        Keep the braking row ``q'_N = 0`` at the horizon's end (default True; see the Notes,
        **Constraints**). False leaves the end free: the stopping rows still hold.
    chase_sustained_vertical : bool or None
        False: the otolith_z reference leaves out the vertical load's sustained part, the
        ``reference_split`` low-pass of the vehicle's vertical specific force (its deviation from
        rest), which no platform holds: it is the vehicle pilot's response to the rest (the other
        channels, the seat's included, keep the whole input). True: the whole input, as before
        24 December 2026. None (default): False causal, True with preview or without a
        ``reference_split``; False without one is an :class:`~cueing.errors.InputError`. Why: an
        error the platform cannot remove enters the squared error's cross term, and over a finite
        horizon a planned push lowers that term, a push the receding plan never makes. Chasing a
        turn's load, the causal MPC parked the heave near the stroke's lower end (+0.226 m
        through the c172x roll into turn), ready to push up; the legs held there cost it the
        pitch that cues the turn's deceleration (otolith_x 7.2 against the tuned classical's 2.8;
        0.08 without the chase). Causal, the sustained part is held over the horizon as
        ``reference_split`` holds it, so what is left is the predicted transient and the pilot's
        state less its response to the sustained part; with preview the low-pass's response is
        taken from the known future's. Measured (24 December 2026, causal, no time budget), mean
        cut against the default classical over the 16 built-in maneuvers 26.4 -> 27.5 % (tuning /
        held-out 24.8 / 33.4 -> 25.2 / 37.2 %): c172x turbulence 485 -> 437, 737 turbulence 324 ->
        270, c172x roll into turn 1699.9 -> 1694.6 (below the tuned classical's 1698.5, so the
        causal MPC is below it on all nine JSBSim flights), 737 speed brake 261 -> 258, 737 Dutch
        roll 56.2 -> 56.0; worse: seat doublet 2886 -> 2961, c172x Dutch roll 93.0 -> 95.3, 737
        throttle step 475.6 -> 478.5, F-16 pull-up +0.13 %; the six other seed maneuvers have no
        vertical load and are unchanged. On eight JSBSim flights outside the library: turbulence
        (c172x, two seeds and severities, -8.2 and -7.0 %; 737, severity 4, -16.7 %; F-16 -11.5
        %), a 45-deg 737 turn -0.4 %, a larger 737 rudder doublet -1.9 %, a 20-deg c172x turn
        -0.04 %; a c172x pull-up +0.46 %. With preview it was mixed (737 Dutch roll 2.62 -> 2.33,
        c172x Dutch roll 77.9 -> 73.8; 737 turbulence 107 -> 119, c172x turbulence 220 -> 225;
        the 16 maneuvers' mean cut 53.8 % either way): the known future can give some of the slow
        vertical content.

    real_time : bool
        True (default): :meth:`step` refuses calls that come faster than once per ``dt`` of real
        time (:mod:`cueing.washout.step_clock`). False: for a filter stepped offline, with no
        platform. :meth:`run` is never checked.
    Attributes
    ----------
    platform, pilot, dt, seat, weights, preview, limiter
    blocks : ndarray of int
        Move-block lengths [samples]; the first is one sample.
    stats : MPCStats
        Counters since :meth:`reset` (solves, fallbacks, soft-constraint use, invalid samples).
    last_desired_pose : ndarray (T, 6) or None
        After :meth:`run`: the MPC's poses before the safety limiter.
    invalid_samples : int
        Samples taken as no motion since :meth:`reset`.

    Notes
    -----
    **Prediction model.** State ``s = [q, q', xs, sigma]``: the pose ``q`` (6), its rate ``q'``
    (Euler rates), the state ``xs`` of the pilot's linear perception model (``Pilot.linear_system()``
    reduced to the channels with a nonzero weight, and the states those see) and, with a seat, the
    seat's force ``sigma`` (2, see **Seat**). Input: the pose accelerations ``u = q''`` (6). The pilot
    is driven by the felt motion at the head, linearised for small angles::

        f_x = u_x + g theta + h_z u_theta - h_y u_psi ...   (f = a - g R^T e_z + alpha x r_h)
        f_y = u_y - g phi   + ...
        f_z - f_rest = u_z
        omega = [phi', theta', psi']

    with ``alpha x r_h`` the tangential acceleration of the head at ``r_h`` (the lever arm) and the
    centripetal term dropped. The pilot's own state is advanced every sample with the exact felt
    motion of the applied pose (:func:`cueing.felt_motion.felt_motion`'s equations, but for part
    of the body angular acceleration: it takes ``[u_phi, u_theta cos(phi), u_psi cos(phi) cos(theta)]``
    and leaves out the products of the rates and the cross terms ``-u_psi sin(theta)``,
    ``u_psi sin(phi) cos(theta)`` and ``-u_theta sin(phi)``; with the rates' products, measured
    over the 16 built-in maneuvers, every cost within 0.3 % but the 737 Dutch roll causal, 66.3 ->
    65.1, and the c172x Dutch roll with preview, 71.4 -> 73.0); the difference
    between the exact and the linearised felt motion at the current state is held over the horizon
    as a known disturbance, so the prediction starts right and the cos(tilt) loss of the vertical
    specific force is seen.

    **Move blocking.** ``u`` is piecewise constant over ``n_blocks`` blocks, the first one sample
    long (that one is applied), the others growing linearly to fill the horizon (e.g. 1, 3, 6, ...,
    35 samples for 2 s at 100 Hz). The combined LTI model is discretised exactly (zero-order hold)
    once per block length; the predicted states at the block ends (the nodes) are affine in the
    stacked decision ``U`` (6 n_blocks): ``s_j = Phi_j s_0 + Gamma_j U + Psi_j d``.

    **Cost** (a time average over the nodes, weight ``tau_j / horizon``; with ``cost_interval`` the
    perception and washout terms over the cost points instead, each weighted by the time it stands for)::

        sum_j w_j [ sum_c W_c ((y_c,j - r_c,j) / th_c)^2 + q_j' Wq q_j + q'_j' Wv q'_j + e |U_j|^2
                    + s |(U_j - U_{j-1}) / dt_j|^2 ]

    with ``th_c`` the pilot's channel thresholds (as :class:`~cueing.cost.PerceptionError`), so the
    Hessian is constant: OSQP is set up once, and each sample updates ``q`` (linear in the current
    state, the reference and the previous input: precomputed matrices), ``l``, ``u`` and the leg
    rows of ``A``.

    **Reference.** A running state of the vehicle's pilot model, advanced with each vehicle sample
    (the same reduced model, discretised at ``dt``). Causal: the vehicle's perception over the
    horizon is that state's response to a predicted input (precomputed matrices): the current
    sample's sustained part (a first-order low-pass at ``reference_split``) held, the rest
    continued as each input's own fitted damped oscillation or decay (``adaptive_reference``, its
    response a convolution over the horizon's samples with the pilot driven by interval means as
    the running state is) or decaying as ``exp(-t / reference_decay)``. Preview: the vehicle's
    perception at the node times, from the known future. Causal by default, the otolith_z
    reference leaves out the vertical load's sustained part (``chase_sustained_vertical``).

    **A step's onset, causally: a cue the wrong way first.** Measured (25 December 2026,
    hexapod-1.2m, defaults, no time budget) on a 2 m/s^2 surge step at 1 s from rest: at the onset
    the causal MPC accelerates the platform *back* (-1.17 m/s^2 after 40 ms; -100 mm after 1 s)
    while it pitches up at its tilt band, so the pilot feels -1.37 m/s^2 after 40 ms, at worst
    -1.79 and on average -0.23 over the first 0.5 s, against the vehicle's +2 (the classical
    washout: +0.26 on average, never below +0.08). It is the stroke the offline optimum wins
    *before* the onset (back to -200 mm, pre-tilted, then +2 felt from the onset on; cost 28.4),
    which a causal filter can only win after it; the cost, the squared error in threshold units,
    prefers that short false cue to the classical's lag (MPC 1307, classical 1647). On a 0.3-s
    pulse of the same size: -27 mm, -0.35 m/s^2 felt on average during the pulse (cost 39.3,
    classical 53.4). With preview the MPC moves back before the onset instead (-0.4 to -0.5
    m/s^2 felt for 0.6 s before it; cost 618). A rule against cues the wrong way (an asymmetric
    penalty, with slack variables in the QP) is not part of the cost.

    **Reference shaping.** Each reference channel passes through a soft dead zone
    (:meth:`_shape_reference`): cues the vehicle's pilot would not perceive are not chased.

    **Timing.** The pose returned for sample ``k`` is the state one sample on (the first block's
    acceleration applied), and :func:`cueing.evaluation.evaluate` differentiates the sampled poses
    by central differences: the acceleration it sees at ``k`` is the mean of the first two blocks',
    centred on the end of the first block. The vehicle's pilot model is therefore driven over each
    sample interval by the mean of the interval's two end samples, not by its last sample (a
    zero-order hold, half a sample late), so that the reference and the platform's input are
    centred on the same instant; so is the seat's command, and with preview the seat's model is
    given each block's mean vehicle input. Measured on a 0.8-Hz heave that the platform follows 1:1 (the
    cost on the perception channels only, no terminal rest, no dead zone): the felt heave led the
    vehicle's by 0.51 samples with the hold and by 0.01 with the mean; cost 0.038 -> 0.016, and at
    OSQP tolerances of 1e-7 0.025 -> 0.001. With the seat, on a surge, heave and yaw the platform
    follows 1:1, the seat channels' error fell from 4e-4 to 4e-6 (a seat commanded to make up a
    half-sample difference). Over the 16 built-in maneuvers (no time budget), mean cost /
    default-classical cost 0.7804 -> 0.7795 causal, 0.4923 -> 0.4922 with preview: a consistency,
    not a gain there. With it, on a maneuver the platform follows 1:1, preview on the perception
    cost alone (no washout terms, no terminal rest, no dead zone, OSQP to 1e-7, 30 blocks) costs
    1.48e-4 against the offline optimum's 2.03e-4 on its 0.05-s grid; the default weights cost 1.40
    (0.85 with the simulator's pilot started at the platform's rest).

    **Constraints**, with ``J`` the leg Jacobian at the current pose ``q0`` (refreshed when it has
    moved by more than ``jacobian_tol``; refreshing means an update of ``A``, i.e. a new KKT
    factorisation) and ``L0`` the exact current legs, ``L_j = L0 + J (q_j - q0)``, ``v_j = J q'_j``:

    - stroke at node 1: ``Lmin + m <= L_1 <= Lmax - m``;
    - stopping, every node: ``Lmin + m <= L_j + c v_j <= Lmax - m`` with ``c = V / A``: the point
      where a leg braking at ``A`` stops (``v^2 / 2A <= c |v| / 2``) is inside the stroke;
    - leg speed, every node: ``|v_j| <= f V``; leg acceleration, every block: ``|J U_j| <= f A``,
      and block 0 (one sample) also within 0.98 of the limiter's own acceleration limit for the
      second difference of the exact legs (the legs' curvature included);
    - tilt rate, every node: roll and pitch rate within ``[min(0, w_v) - th, max(0, w_v) + th]``
      with ``w_v`` the vehicle's rate and ``th`` :data:`TILT_RATE_FRACTION` (0.99) of the canal
      threshold: the platform rotates no faster than the vehicle, and any rotation the vehicle
      does not make (tilt coordination, washout) stays below the threshold;
    - braking (``terminal_rest``): at rest at the end of the horizon, ``q'_N = 0``. Not needed for
      safety (the stopping rows are), but it pays as a washout: measured over the 16 built-in
      maneuvers (no time budget, with the **Timing** above), mean cost / default-classical cost
      0.779 causal, 0.4921 with preview, against 0.797 and 0.4932 without it. With preview it is
      mixed: without it the 737 Dutch roll costs 8.9 against 29.3, the otolith impulse 2.95
      against 5.7, the seat doublet 2550 against 2631, but the common lateral force 88 against 48
      and the speed brake 140 against 127. With the simulator's pilot started at the platform's
      rest (December 2026) the Dutch roll's gain is gone (2.20 against 2.40 with the rest) and the
      mean with preview is 0.4957 without it against 0.4782 with it.

    The legs are linearised at the current pose for the whole horizon. On the 737 Dutch roll with
    preview, where the platform sways 40 cm in a second, that is up to 88 mm off a second ahead
    (on the MPC's own trajectory). Linearising each node at the last plan's predicted pose instead
    was measured (December 2026, no time budget, over the 16 built-in maneuvers) and not adopted:
    the 737 Dutch roll 2.62 -> 2.35 (1.82 -> 1.70 with 40 blocks and OSQP at 1e-5), the others
    within 1 % but the seed's lateral aircraft (0.04 -> 0.51) and otolith doublet (27.2 -> 28.1),
    and the braking plan, held at the current pose, then needs bounds widened on 20 to 2800
    samples per maneuver, so that the shifted-plan fallback is lost there.

    Sizes (defaults): causal 72 variables, 252 rows, about 7000 nonzeros in ``A``; with preview
    (16 blocks) 96 variables, 332 rows, about 12600.

    **Always feasible.** Each sample the braking plan (:meth:`_braking_plan`: the pose rates
    shrunk uniformly to zero, every leg decelerating at most at ``A``) is evaluated in the rows;
    any bound it would violate is widened just enough to admit it, so the QP always has a
    solution, and no slack variables are needed. Widening beyond ``WIDEN_TOL`` is counted
    (``stats.soft_violations``). At the first node the widening leaves out the legs' curvature
    where it points out of the stroke (the exact leg change of the free motion less the linear
    one): the braking plan keeps the direction of the pose rates, so a leg at rest is pushed
    outward by the others' motion, and admitting that push every sample let a leg at its row
    creep past it to the limiter's box (after a 1.5-s solver outage in a 0.6-g surge then sway
    the limiter then acted on 243 samples on hexapod-1.2m, 296 on hexapod-24in; now none). The
    QP must then counter the push, which a leg near its acceleration limit may not manage: if
    OSQP finds it infeasible (or runs out of iterations on it) and time is left, it is solved
    again with the braking plan's own widening (``stats.resolved``).

    **Recursive feasibility.** Suppose the current state meets the rows at node 1 (it was node 1
    of the last plan). Then the braking plan meets every row at every node, in the model: the
    accelerations are within ``A`` by construction; the rates shrink along their own direction,
    so the leg speeds and the tilt rates stay within bands that contain zero and the current
    values; and ``d(L + c v)/dt = v - c a <= v (1 - V / max|v|) <= 0`` for a leg moving towards a
    stroke end, so the stopping rows keep holding and the legs stop inside the stroke; the plan
    ends at rest. Hence no bound is widened, the QP's solution meets the rows at its node 1, and
    by induction every applied sample does. The induction leans on the model: re-linearised legs
    (the stroke margin ``m`` = 2 mm and ``WIDEN_TOL`` cover a Jacobian within ``jacobian_tol``),
    move blocks that do not shift with the samples (the braking plan, not the shifted plan, is
    the certificate, so this does not matter), and a tilt band that narrows when the vehicle
    stops rotating (then the band is widened to the braking plan, which brakes the rate at ``A``).
    The :class:`SafetyLimiter` after the MPC is the hard guarantee (``limiter.limited_count``
    measures how often it acted).

    **Fallback.** If OSQP fails (any status but ``solved``/``solved inaccurate``, including the
    time limit and the iteration cap, an exception, or a first step outside its own rows), the
    filter continues the last good plan (its acceleration at the samples elapsed) while that plan
    is still valid at the current state: it needed no widening, the limiter has not changed a pose
    since (so the state is where the plan put it), and its horizon has not run out; otherwise it
    brakes (:meth:`braking_acceleration`). The safety limiter follows in every case. ``run``
    equals repeated ``step`` exactly, unless the wall-clock time limit cuts a solve in one and not
    in the other (pass a large ``time_limit`` for reproducible runs).

    **Seat.** Each sample the seat is commanded, through the static seat allocation, to make up
    the change of tuberosity load between what the pilot's body model gives for the vehicle's
    specific force and for the platform's felt one (``seat_left - seat_right`` carries the
    lateral, their sum the vertical part), within the seat's range of operation. The prediction
    model knows it: the seat's force on each side is a state ``sigma`` with the seat's small-signal
    lag ``tau`` (its linearised pneumatics, about 79 ms), driven by that load change with the
    vehicle's input over the blocks as the reference predicts it (the causal predictor, or the
    known future with preview), and it drives the pilot's seat models
    (``Pilot.linear_system(seat_force_inputs=True)``); the seat channels stay in the cost. The
    running state ``sigma`` follows the seat as commanded (range and blocks that cannot pull
    included: :meth:`_seat_force`), tested against what :func:`cueing.evaluation.evaluate` derives
    from the commands. Measured over the 16 built-in maneuvers (no time budget): mean cost /
    default-classical cost 0.688 causal, 0.457 with preview, against 0.684 causal with the seat left
    out of the prediction (but its channels in the cost) and 0.77 with the seat channels left to the
    seat alone; causal better on the otolith impulse (68 against 78), the lateral force (441 against
    447), the seat doublet (3075 against 3091), worse on the c172x turbulence (1016 against 898).
    Holding the current vehicle input for the seat instead made preview worse on the JSBSim
    oscillations (737 Dutch roll 33.5 against 25.6). Low-passing the seat's command was worse.
    """

    def __init__(self, platform="hexapod-1.2m", pilot: Pilot | None = None, dt: float = 0.01,
                 horizon: float | None = None, weights: MPCWeights | None = None, preview: bool = False,
                 seat: SustainedForceSeat | None = SustainedForceSeat(), head_position=DEFAULT_HEAD_POSITION,
                 n_blocks: int | None = None, time_limit: float = 3e-3, max_iter: int = 400,
                 osqp_settings: dict | None = None, stroke_margin: float = 2e-3, limit_fraction: float = 0.9,
                 jacobian_tol: float = 0.01, reference_decay: float = 0.5, deadzone_reference: bool = True,
                 reference_split: float | None = 0.5, cost_interval: float | None = None,
                 terminal_rest: bool = True, adaptive_reference: bool = True,
                 chase_sustained_vertical: bool | None = None, *, real_time: bool = True):
        if not isinstance(platform, StewartPlatform):
            platform = load_platform(platform, "platform")
        pilot = Pilot() if pilot is None else pilot
        if not isinstance(pilot, Pilot):
            raise InputError(f"pilot: expected Pilot, got {type(pilot).__name__}")
        weights = MPCWeights() if weights is None else weights
        if not isinstance(weights, MPCWeights):
            raise InputError(f"weights: expected MPCWeights, got {type(weights).__name__}")
        if seat is not None and not isinstance(seat, SustainedForceSeat):
            raise InputError(f"seat: expected SustainedForceSeat or None, got {type(seat).__name__}")
        self.platform = platform
        self.pilot = pilot
        self.dt = validation.command_sample_time(dt)
        self.preview = bool(preview)
        if n_blocks is None:  # preview's blocks go with preview's horizon only
            n_blocks = PREVIEW_BLOCKS if self.preview and horizon is None else CAUSAL_BLOCKS
        if horizon is None:
            horizon = PREVIEW_HORIZON if self.preview else CAUSAL_HORIZON
        self.horizon = validation.positive(horizon, "horizon")
        self.weights = weights
        self.seat = seat
        self.head_position = checked_head_position(head_position)
        self.time_limit = validation.positive(time_limit, "time_limit")
        self.max_iter = validation.whole(max_iter, "max_iter", 1)
        try:
            self.osqp_settings = dict(osqp_settings or {})
        except (TypeError, ValueError):
            raise InputError(f"osqp_settings: expected a dict of OSQP settings or None, "
                             f"got {type(osqp_settings).__name__}") from None
        self.stroke_margin = validation.positive(stroke_margin, "stroke_margin", allow_zero=True)
        if validation.positive(limit_fraction, "limit_fraction") > 1:  # ('0.5' and None raised TypeError)
            raise InputError(f"limit_fraction: expected in (0, 1], got {limit_fraction!r}")
        self.limit_fraction = float(limit_fraction)
        self.jacobian_tol = validation.positive(jacobian_tol, "jacobian_tol", allow_zero=True)
        self.reference_decay = (math.inf if reference_decay == math.inf
                                else validation.positive(reference_decay, "reference_decay"))
        self.deadzone_reference = bool(deadzone_reference)
        self.reference_split = (None if reference_split is None
                                else validation.positive(reference_split, "reference_split"))
        self.cost_interval = None if cost_interval is None else validation.positive(cost_interval, "cost_interval")
        self.terminal_rest = bool(terminal_rest)
        self.adaptive_reference = bool(adaptive_reference)
        if chase_sustained_vertical is None:  # the mode's default
            chase_sustained_vertical = self.preview or self.reference_split is None
        self.chase_sustained_vertical = bool(chase_sustained_vertical)
        if not self.chase_sustained_vertical and self.reference_split is None:
            raise InputError("chase_sustained_vertical: False needs a reference_split (its low-pass is the "
                             "sustained part), got reference_split None")
        # The fit is the causal filter's (preview knows the future); a held input (inf) stays held.
        self._adaptive = self.adaptive_reference and not self.preview and math.isfinite(self.reference_decay)
        horizon_samples = int(round(self.horizon / self.dt))
        if not 2 <= horizon_samples <= MAX_HORIZON_SAMPLES:  # below: an n_blocks error; above: a MemoryError
            raise InputError(f"horizon: expected 2 to {MAX_HORIZON_SAMPLES} samples of dt = {self.dt:g} s, got "
                             f"{self.horizon!r} s ({horizon_samples} samples)")
        self.blocks = _block_lengths(horizon_samples, validation.whole(n_blocks, "n_blocks", 2))
        self.n_blocks = len(self.blocks)
        self.limiter = SafetyLimiter(platform, self.dt)
        self.real_time = validation.flag(real_time, "real_time")
        self._clock = StepClock(self.dt, enabled=real_time)
        self._build_model()
        self._build_qp()
        self._build_seat()
        self._preview_f = None
        self.reset()

    # ------------------------------------------------------------------ construction

    def with_weights(self, weights: MPCWeights, *, continue_motion: bool = False) -> "MPCWashout":
        """A fresh filter with other weights on the same platform, pilot, seat, dt and horizon;
        ``continue_motion`` as :meth:`ClassicalWashout.with_params`: start where this filter's
        commands left the platform, for a switch while it moves (default: at neutral at rest)."""
        washout = MPCWashout(self.platform, self.pilot, self.dt, self.horizon, weights, self.preview, self.seat,
                             self.head_position, self.n_blocks, self.time_limit, self.max_iter, self.osqp_settings,
                             self.stroke_margin, self.limit_fraction, self.jacobian_tol, self.reference_decay,
                             self.deadzone_reference, self.reference_split, self.cost_interval, self.terminal_rest,
                             self.adaptive_reference, self.chase_sustained_vertical, real_time=self.real_time)
        if continue_motion:
            washout.limiter.take_over(self.limiter)
            washout.reset()
        return washout

    def _build_model(self):
        w_all = self.weights.channel_weights()
        keep = [i for i in range(len(CHANNELS)) if w_all[i] > 0]  # one at least (MPCWeights)
        self._channels = keep
        # With a seat, the pilot model takes the seat's force on each side as two more inputs.
        seat_in = self.seat is not None
        full = self.pilot.linear_system(seat_force_inputs=seat_in)
        A, B, C, D = (np.asarray(x, dtype=float) for x in (full.A, full.B, full.C, full.D))
        C, D = C[keep], D[keep]
        # Keep the states the kept outputs see (structurally: those in C and those feeding them).
        states = set(np.flatnonzero(np.any(C != 0, axis=0)).tolist())
        while True:
            more = set(np.flatnonzero(np.any(A[sorted(states)] != 0, axis=0)).tolist()) - states
            if not more:
                break
            states |= more
        idx = sorted(states)
        self._Ap, self._Bp, self._Cp, self._Dp = A[np.ix_(idx, idx)], B[idx, :6], C[:, idx], D[:, :6]
        npil = len(idx)
        self._npil = npil
        th = np.array([self.pilot.thresholds[CHANNELS[i]][0] for i in keep])
        if (th <= 0).any():
            raise InputError("pilot: a weighted channel has a zero threshold; the error has no unit")
        self._wy = np.sqrt(w_all[keep]) / th  # sqrt weight / threshold per kept channel
        # The seat (its linearised pneumatics: the seat's small-signal lag tau): it makes up what
        # the platform leaves of the vehicle's tuberosity load, so its force on each side follows
        # sigma' = (Bbody (m_veh - m_sim) - sigma) / tau, Bbody the body model's load per specific
        # force (left, right); sigma drives the pilot's seat models (Bf, Df).
        nsig = 2 if seat_in else 0
        self._nsig = nsig
        if seat_in:
            pp = self.pilot.params
            self._Bbody = np.array([[0.0, pp.seat_lateral_transfer, -pp.seat.body_mass, 0.0, 0.0, 0.0],
                                    [0.0, -pp.seat_lateral_transfer, -pp.seat.body_mass, 0.0, 0.0, 0.0]])
            self._Bf, self._Df = B[idx, 6:8], D[:, 6:8]
            self._seat_tau = float(self.seat.time_constant)
        # Motion input of the pilot (f - f_rest, omega) from s = [q, q', xs, sigma] and u, linearised.
        g = _G
        ns = 12 + npil + nsig
        Ms = np.zeros((6, ns))
        Ms[0, 4] = g      # f_x = g theta
        Ms[1, 3] = -g     # f_y = -g phi
        Ms[3:6, 9:12] = np.eye(3)  # omega = Euler rates
        Mu = np.zeros((6, 6))
        Mu[0:3, 0:3] = np.eye(3)
        Mu[0:3, 3:6] = -_skew(self.head_position)  # alpha x r_h
        self._Ms, self._Mu = Ms, Mu
        self._ns = ns
        px = slice(12, 12 + npil)
        # Inputs: u (6); d (6), a constant extra pilot input; with a seat the vehicle input m_veh (6).
        ne = 12 if seat_in else 6
        Ac = np.zeros((ns, ns))
        Ac[0:6, 6:12] = np.eye(6)
        Ac[px, px] = self._Ap
        Ac[px, :] += self._Bp @ Ms
        Bc = np.zeros((ns, 6 + ne))
        Bc[6:12, 0:6] = np.eye(6)
        Bc[px, 0:6] = self._Bp @ Mu
        Bc[px, 6:12] = self._Bp
        if seat_in:
            ps = slice(12 + npil, ns)
            k = self._Bbody / self._seat_tau
            Ac[px, ps] = self._Bf
            Ac[ps, ps] = -np.eye(2) / self._seat_tau
            Ac[ps, :] -= k @ Ms
            Bc[ps, 0:6] = -k @ Mu
            Bc[ps, 6:12] = -k
            Bc[ps, 12:18] = k
        self._Ac, self._Bc = Ac, Bc
        # Pilot alone at dt (the vehicle's and the simulator's running pilot states).
        self._Ad_p, self._Bd_p = _zoh(self._Ap, self._Bp, self.dt)
        self._Ap_inv_Bp = np.linalg.solve(self._Ap, self._Bp)
        if seat_in:
            # The simulator's pilot with the seat: [xs, sigma] driven by (m_sim, m_veh) over dt.
            As = np.zeros((npil + 2, npil + 2))
            As[:npil, :npil] = self._Ap
            As[:npil, npil:] = self._Bf
            As[npil:, npil:] = -np.eye(2) / self._seat_tau
            Bs = np.zeros((npil + 2, 8))  # inputs: m_sim (6), the seat's force (2) as commanded
            Bs[:npil, 0:6] = self._Bp
            Bs[npil:, 6:8] = np.eye(2) / self._seat_tau
            self._Ad_s, self._Bd_s = _zoh(As, Bs, self.dt)

    def _decaying_input_response(self, tau: float):
        """The vehicle pilot's response at the cost points to its state and to an input decaying as
        ``exp(-t / tau)`` [s] from the current sample (``inf``: held; the pilot augmented with the
        input as a state, m' = -m / tau): ``(Rx, Rm, Rr, Rr_block)``, with the input's decay at
        the nodes and at the block starts."""
        dt, npil, ny, n_pts = self.dt, self._npil, self._ny, len(self._cost_samples)
        Aa = np.zeros((npil + 6, npil + 6))
        Aa[:npil, :npil], Aa[:npil, npil:], Aa[npil:, npil:] = self._Ap, self._Bp, -np.eye(6) / tau
        Rx = np.zeros((n_pts, ny, npil))
        Rm = np.zeros((n_pts, ny, 6))
        for i, n in enumerate(self._cost_samples):
            E = scipy.linalg.expm(Aa * (n - 1) * dt)
            Rx[i] = self._Cp @ E[:npil, :npil]
            Rm[i] = self._Cp @ E[:npil, npil:] + math.exp(-(n - 1) * dt / tau) * self._Dp
        return (Rx.reshape(n_pts * ny, npil), Rm.reshape(n_pts * ny, 6),
                np.exp(-(self._node_samples - 1) * dt / tau), np.exp(-self._block_starts * dt / tau))

    def _build_adaptive_reference(self):
        """The adaptive reference's convolution (see :meth:`_predicted_transient`): ``_ad_conv`` maps
        the vehicle input's predicted transient at the horizon's samples (``(N, 6)``, row-major,
        the current sample first) to the vehicle pilot's response at the cost points, the pilot
        driven over each interval by the mean of its two end samples as the running state is."""
        dt, ny, n_pts = self.dt, self._ny, len(self._cost_samples)
        n = int(max(self._cost_samples.max(), self._node_samples.max()))
        # P[p] = Cp Ad^p Bd: an interval's mean input seen p samples on.
        P = np.empty((max(n - 1, 1), ny, 6))
        X = self._Bd_p.copy()
        for p in range(P.shape[0]):
            P[p] = self._Cp @ X
            X = self._Ad_p @ X
        # y at cost sample c (offset c - 1 from the current sample) =
        #   sum_{i < c-1} Cp Ad^(c-2-i) Bd (m_i + m_(i+1)) / 2 + Dp m_(c-1).
        conv = np.zeros((n_pts, ny, n, 6))
        for a, c in enumerate(self._cost_samples):
            c = int(c)
            if c >= 2:
                seen = 0.5 * P[c - 2::-1].transpose(1, 0, 2)  # P[c-2-i], i = 0 .. c-2
                conv[a, :, :c - 1] += seen
                conv[a, :, 1:c] += seen
            conv[a, :, c - 1] += self._Dp
        self._ad_conv = conv.reshape(n_pts * ny, n * 6)
        self._ad_times = np.arange(n)[:, None] * dt  # (N, 1) the horizon's samples [s]
        self._ad_lags = self._ad_times / (self._ad_lag * dt)  # and in lags
        self._ad_gain = dt / ADAPTIVE_WINDOW
        # The priors' weights in squared input units: the inputs' thresholds (otolith, canals).
        th_in = np.array([self.pilot.thresholds[c][0] for c in ("otolith_x", "otolith_y", "otolith_z",
                                                                "canal_roll", "canal_pitch", "canal_yaw")])
        self._ad_prior = (ADAPTIVE_PRIOR * th_in) ** 2
        self._ad_osc_square = (ADAPTIVE_OSCILLATION_RMS * th_in) ** 2
        self._ad_rho_prior = math.exp(-self._ad_lag * dt / self.reference_decay)
        self._ad_min_phase = ADAPTIVE_MIN_FREQUENCY * self._ad_lag * dt
        self._ad_min_det = 0.5 * math.sin(min(self._ad_min_phase, 0.5 * math.pi)) ** 2

    def _build_qp(self):
        dt, nb, ns, npil = self.dt, self.n_blocks, self._ns, self._npil
        nu = 6 * nb
        self._nu = nu
        taus = self.blocks * dt
        self._node_samples = np.cumsum(self.blocks)  # node j at t_{k-1} + n_j dt
        cache = {}
        Phi = np.zeros((nb, ns, ns))
        Gam = np.zeros((nb, ns, nu))
        ne = 6  # the constant disturbance d
        Psi = np.zeros((nb, ns, ne))
        # With a seat: the vehicle's input m_veh, piecewise constant over the blocks like u.
        GamE = np.zeros((nb, ns, nu))
        s_phi, s_gam, s_psi, s_game = np.eye(ns), np.zeros((ns, nu)), np.zeros((ns, ne)), np.zeros((ns, nu))
        for j, n in enumerate(self.blocks):
            if n not in cache:
                cache[n] = _zoh(self._Ac, self._Bc, n * dt)
            Ad, Bd = cache[n]
            s_phi = Ad @ s_phi
            s_gam = Ad @ s_gam
            s_gam[:, 6 * j:6 * j + 6] += Bd[:, :6]
            s_psi = Ad @ s_psi + Bd[:, 6:12]
            if self._nsig:
                s_game = Ad @ s_game
                s_game[:, 6 * j:6 * j + 6] += Bd[:, 12:18]
            Phi[j], Gam[j], Psi[j], GamE[j] = s_phi, s_gam, s_psi, s_game
        # Block start offsets [samples] (the vehicle input the seat is given over each block).
        self._block_starts = self._node_samples - self.blocks
        # Cost points: every block end and, inside the longer blocks, points at most
        # ``cost_interval`` apart: the predicted state there is exact too (u is constant over a
        # block), so the cost sees what happens between nodes at no cost in QP size.
        points = []  # (block j, samples m into it)
        for j, n in enumerate(self.blocks):
            k = 1 if self.cost_interval is None else max(1, math.ceil(n * dt / self.cost_interval - 1e-9))
            points += [(j, int(round((i + 1) * n / k))) for i in range(k)]
        n_pts = len(points)
        self._cost_samples = np.array([self._block_starts[j] + m for j, m in points])  # from t_{k-1}
        span = np.diff(np.concatenate([[0], self._cost_samples]))  # samples each point stands for
        PhiC = np.zeros((n_pts, ns, ns))
        GamC = np.zeros((n_pts, ns, nu))
        PsiC = np.zeros((n_pts, ns, ne))
        GamEC = np.zeros((n_pts, ns, nu))
        for i, (j, m) in enumerate(points):
            if m not in cache:
                cache[m] = _zoh(self._Ac, self._Bc, m * dt)
            Ad, Bd = cache[m]
            p_phi = Ad @ Phi[j - 1] if j else Ad.copy()
            p_gam = Ad @ Gam[j - 1] if j else np.zeros((ns, nu))
            p_gam[:, 6 * j:6 * j + 6] += Bd[:, :6]
            p_psi = (Ad @ Psi[j - 1] if j else 0.0) + Bd[:, 6:12]
            p_game = Ad @ GamE[j - 1] if j else np.zeros((ns, nu))
            if self._nsig:
                p_game[:, 6 * j:6 * j + 6] += Bd[:, 12:18]
            PhiC[i], GamC[i], PsiC[i], GamEC[i] = p_phi, p_gam, p_psi, p_game
        self._PhiC, self._GamC, self._PsiC = PhiC, GamC, PsiC  # the state at the cost points
        # Vehicle reference, causal: free response of the vehicle pilot state under a held input,
        # from t_k (node 1) on: offsets (n - 1) dt.
        ny = len(self._channels)
        self._ny = ny
        # The held input decays as exp(-t / reference_decay) (inf: held constant): the vehicle pilot
        # augmented with the input as a state, m' = -m / tau_r.
        self._Rx, self._Rm, self._Rr, self._Rr_block = self._decaying_input_response(self.reference_decay)
        # The held (sustained) part's response, for reference_split: the same with no decay.
        self._Rm_hold = self._decaying_input_response(math.inf)[1]
        # The vertical load's sustained part (chase_sustained_vertical): the otolith_z rows' response to it, held.
        z = CHANNELS.index("otolith_z")
        self._z_pos = self._channels.index(z) if z in self._channels else None
        if self._z_pos is not None:
            self._z_rows = np.arange(self._z_pos, n_pts * ny, ny)
            self._Rx_z = self._Rx[self._z_rows]
            self._Rm_z = self._Rm_hold[self._z_rows, 2]
        self._drop_sustained_z = not self.chase_sustained_vertical and self._z_pos is not None
        self._ad_lag = max(1, int(round(ADAPTIVE_LAG / dt)))
        if self._adaptive:
            self._build_adaptive_reference()
        self._th_ref = np.tile(np.array([self.pilot.thresholds[CHANNELS[i]][0] for i in self._channels]), n_pts)
        # Residuals r = G z + Hs s0 + Hy Y + Hu u_prev + Hd d: per cost point the perception
        # error and the washout terms, per block the effort and the smoothness.
        w = self.weights
        point_w = np.sqrt(span / span.sum())
        block_w = np.sqrt(taus / taus.sum())
        Cy_s = np.zeros((ny, ns))
        Cy_s[:, 12:12 + npil] = self._Cp
        if self._nsig:
            Cy_s[:, 12 + npil:] = self._Df
        Cy_s += self._Dp @ self._Ms
        Cy_u = self._Dp @ self._Mu
        wq = np.sqrt(np.array([w.position] * 3 + [w.angle, w.angle, w.yaw]))
        wv = np.sqrt(np.array([w.velocity] * 3 + [w.angular_velocity] * 3))
        per_point, per_block = ny + 12, 12
        nr = n_pts * per_point + nb * per_block
        G = np.zeros((nr, nu))
        Hs = np.zeros((nr, ns))
        Hy = np.zeros((nr, n_pts * ny))
        Hu = np.zeros((nr, 6))
        Hd = np.zeros((nr, ne))
        He = np.zeros((nr, nu))
        for i, (j, _) in enumerate(points):
            r0 = i * per_point
            a = point_w[i]
            rows = slice(r0, r0 + ny)
            Wy = a * self._wy[:, None]
            G[rows] = Wy * (Cy_s @ GamC[i])
            G[rows, 6 * j:6 * j + 6] += Wy * Cy_u
            Hs[rows] = Wy * (Cy_s @ PhiC[i])
            Hd[rows] = Wy * (Cy_s @ PsiC[i] + self._Dp)
            He[rows] = Wy * (Cy_s @ GamEC[i])
            Hy[rows, i * ny:(i + 1) * ny] = -np.diag(a * self._wy)
            rows = slice(r0 + ny, r0 + ny + 6)
            G[rows] = (a * wq)[:, None] * GamC[i][0:6]
            Hs[rows] = (a * wq)[:, None] * PhiC[i][0:6]
            Hd[rows] = (a * wq)[:, None] * PsiC[i][0:6]
            rows = slice(r0 + ny + 6, r0 + ny + 12)
            G[rows] = (a * wv)[:, None] * GamC[i][6:12]
            Hs[rows] = (a * wv)[:, None] * PhiC[i][6:12]
            Hd[rows] = (a * wv)[:, None] * PsiC[i][6:12]
        for j in range(nb):
            r0 = n_pts * per_point + j * per_block
            a = block_w[j]
            rows = slice(r0, r0 + 6)
            G[rows, 6 * j:6 * j + 6] = a * math.sqrt(w.effort) * np.eye(6)
            rows = slice(r0 + 6, r0 + 12)
            gap = dt if j == 0 else 0.5 * (taus[j] + taus[j - 1])
            c = a * math.sqrt(w.smoothness) / gap
            G[rows, 6 * j:6 * j + 6] = c * np.eye(6)
            if j == 0:
                Hu[rows] = -c * np.eye(6)
            else:
                G[rows, 6 * (j - 1):6 * j] = -c * np.eye(6)
        nz = nu
        self._nz = nz
        P = 2.0 * G.T @ G + 1e-9 * np.eye(nu)  # strictly convex, whatever the weights
        self._P = sp.csc_matrix(np.triu(P))
        GT2 = 2.0 * G.T
        self._Qs, self._Qu, self._Qd = GT2 @ Hs, GT2 @ Hu, GT2 @ Hd
        self._Qe = GT2 @ He  # (nu, 6 nb): the vehicle input over the blocks, for the seat
        self._Qy = GT2 @ Hy  # (nu, n_points ny)
        self._q = np.zeros(nz)
        # Constraint rows: stroke, leg speed, leg acceleration (6 per node each), tilt rate
        # (roll, pitch per node), terminal rest (6).
        m6 = 6 * nb
        self._rows = {}
        start = 0
        for name, size in (("stroke", 6), ("stopping", m6), ("speed", m6), ("accel", m6), ("tilt", 2 * nb),
                           ("terminal", 6)):
            self._rows[name] = slice(start, start + size)
            start += size
        nc = start
        self._nc = nc
        # node 1's stroke, stopping and speed rows (their curvature, see _update_constraints), and
        # with block 0's acceleration rows the first step's
        self._node1_rows = np.concatenate([np.arange(self._rows[name].start, self._rows[name].start + 6)
                                           for name in ("stroke", "stopping", "speed")])
        self._first_rows = np.concatenate([self._node1_rows, np.arange(self._rows["accel"].start,
                                                                       self._rows["accel"].start + 6)])
        # Structural pattern: block lower triangular in U for the state rows.
        tri = np.zeros((nb, nu), dtype=bool)
        for j in range(nb):
            tri[j, :6 * (j + 1)] = True
        r = self._rows
        pattern = np.zeros((nc, nz), dtype=bool)
        pattern[r["stroke"]] = np.repeat(tri[:1], 6, axis=0)
        pattern[r["stopping"]] = np.repeat(tri, 6, axis=0)
        pattern[r["speed"]] = np.repeat(tri, 6, axis=0)
        for j in range(nb):
            pattern[r["accel"].start + 6 * j:r["accel"].start + 6 * j + 6, 6 * j:6 * j + 6] = True
        pattern[r["tilt"]] = np.repeat(tri, 2, axis=0)
        pattern[r["terminal"]] = True
        A = np.zeros((nc, nz))
        Gq = Gam[:, 0:6, :]   # (nb, 6, nu) pose
        Gv = Gam[:, 6:12, :]  # (nb, 6, nu) pose rate
        self._Gq, self._Gv = Gq, Gv
        self._Pq = Phi[:, 0:6, :]  # (nb, 6, ns)
        self._Pv = Phi[:, 6:12, :]
        A[r["tilt"]] = Gv[:, 3:5, :].reshape(2 * nb, nu)
        A[r["terminal"]] = Gv[-1]
        self._A_dense = A
        # CSC with every structural entry present: where each entry sits in A.ravel() (row-major).
        cols, rows_ = np.nonzero(pattern.T)  # column-major order, as CSC stores it
        self._A_indptr = np.concatenate([[0], np.cumsum(pattern.sum(axis=0))])
        self._A_indices = rows_
        self._flat_index = rows_ * nz + cols
        self._l = np.full(nc, -np.inf)
        self._u = np.full(nc, np.inf)
        pl = self.platform
        frac = self.limit_fraction
        # within the safety limiter's box (the stroke less its conditioned margin, 10 mm on
        # hexapod-24in), or the limiter would act on plans the MPC thinks inside
        self._box = (self.limiter.length_min, self.limiter.length_max)
        self._Lmin, self._Lmax = self._box[0] + self.stroke_margin, self._box[1] - self.stroke_margin
        self._Vmax = frac * pl.leg_speed_max
        self._Amax = frac * pl.leg_accel_max
        # 1 % for the first step's tolerance (below), 1 % for J where the exact Jacobian belongs;
        # at least the rows' own limit, or braking at it twice in a row would need widening
        # (limit_fraction above 0.98)
        self._A_limiter = max(0.98 * self.limiter.accel_max, self._Amax)
        # What the first step may miss its rows by (and still be used): WIDEN_TOL, and on the
        # accelerations 1 % of the limit. OSQP's own tolerance is eps_abs + eps_rel times the largest
        # row value, the accelerations' (up to 7.2e-3 m/s^2 at 1e-3): with WIDEN_TOL there too, on
        # random motion up to 6 m/s^2 a fifth of the solves were refused for that.
        self._first_tol = np.concatenate([np.full(self._node1_rows.size, WIDEN_TOL),
                                          np.full(6, max(WIDEN_TOL, 0.01 * self._Amax))])
        # Stopping time of the stopping-distance rows: L + c v bounds the point where a leg
        # braking at Amax stops (v^2 / (2 Amax) <= c |v| / 2 for |v| <= Vmax); the factor 2 makes
        # one sample of braking keep it (see the class Notes).
        self._c_stop = self._Vmax / self._Amax
        canal = min(self.pilot.thresholds[f"canal_{a}"][0] for a in ("roll", "pitch"))
        self._tilt_th = TILT_RATE_FRACTION * canal
        self._taus = taus

    def _build_seat(self):
        if self.seat is None:
            return
        seat = self.seat
        rest = seat.rest_block_forces
        dn = (seat.allocate(1.1, 0.0).block_forces - rest) / 0.1   # (2,) N/g
        dy = (seat.allocate(1.0, 0.05).block_forces - rest) / 0.05  # (2,) N/g lateral
        span = seat.operating_range()
        self._seat_range = (span.min_load_g, span.max_load_g)
        # Pilot body model: load change on (left, right) = -M_b df_z +- transfer f_y [N].
        pp = self.pilot.params
        area_ratio = pp.seat.load_area / (seat.params.tuberosity_area / 2.0)
        self._seat_dn = (-pp.seat.body_mass) / (0.5 * (dn[0] + dn[1]) * area_ratio)  # g per m/s^2 of df_z
        self._seat_dy = pp.seat_lateral_transfer / (0.5 * (dy[0] - dy[1]) * area_ratio)  # g per m/s^2 of df_y
        # The largest lateral force the allocation gives at each load, either way (a block cannot
        # pull; near the largest load the compartments' pressure runs out first): a table of its
        # square, which is about linear where it falls to zero at the largest load (a square root).
        loads = np.linspace(span.min_load_g, span.max_load_g, 1001)
        reach = [seat.allocate(loads, np.full(loads.size, side)).lateral_g ** 2 for side in (-10.0, 10.0)]
        self._seat_alloc = (rest, dn, dy, area_ratio, loads, reach[0], reach[1])

    def _seat_force(self, load: float, lateral: float) -> np.ndarray:
        """Force-equivalent [N] (pressure change x the pilot's load area) of a seat command on (left, right).

        The block forces are linear in the load and the lateral force; the lateral force is first
        scaled to what the allocation gives at that load (:meth:`SustainedForceSeat.allocate`: a
        block cannot push below zero, and above about 3.1 g the compartments' pressure allows less;
        a table over the range, interpolated on its square). 1000x cheaper than the allocation itself, which the
        100-Hz loop cannot afford.
        """
        rest, dn, dy, area_ratio, loads, left_sq, right_sq = self._seat_alloc
        lateral = min(max(lateral, -math.sqrt(float(np.interp(load, loads, left_sq)))),
                      math.sqrt(float(np.interp(load, loads, right_sq))))
        total = rest.sum() + dn.sum() * (load - 1.0)
        left = min(max(rest[0] + dn[0] * (load - 1.0) + dy[0] * lateral, 0.0), total)
        return (np.array([left, total - left]) - rest) * area_ratio

    def _setup_solver(self):
        import osqp

        # Fill the state-dependent rows at neutral, at rest, so that every entry has its place.
        self._J_ref = None
        self.jacobian_updates = 0
        self._q[:] = 0.0  # OSQP's cost scaling looks at q: set up from the same q every time
        Ax = self._update_constraints(np.zeros(self._ns), np.zeros((self.n_blocks, 2)))
        A = sp.csc_matrix((Ax, self._A_indices, self._A_indptr), shape=self._A_dense.shape)
        settings = dict(verbose=False, eps_abs=1e-3, eps_rel=1e-3, max_iter=self.max_iter, polishing=False,
                        warm_starting=True, time_limit=self.time_limit, check_termination=5,
                        adaptive_rho=True, adaptive_rho_interval=25, scaling=10)
        settings.update(self.osqp_settings)
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(self._P, self._q, A, self._l, self._u, **settings)
        except ValueError as exc:  # an unknown setting
            raise InputError(f"osqp_settings: OSQP refused {self.osqp_settings!r}: {exc}") from None
        except TypeError:  # pybind's message is the whole signature
            raise InputError(f"osqp_settings: OSQP refused {self.osqp_settings!r}: a value of the wrong type") from None
        except osqp.OSQPException as exc:
            if exc.args != (2,):  # 2: settings validation; the rest is this filter's QP, not the caller's
                raise
            raise InputError(f"osqp_settings: OSQP refused {self.osqp_settings!r}: a value out of its range "
                             "(OSQP printed which)") from None
        self._settings = settings

    # ------------------------------------------------------------------ state

    def reset(self) -> None:
        """Back to rest at neutral: platform model, pilot states, plan, counters; the safety limiter
        keeps the platform's state (a reset mid-motion brakes back to neutral, never jumps)."""
        self._s = np.zeros(self._ns)
        # The platform model starts where the limiter says the platform is (at neutral at rest
        # unless the reset came mid-motion: then the plan brakes from there, not from neutral).
        self._s[:6], self._s[6:12] = self.limiter.motion_state()
        self._xv = np.zeros(self._npil)
        self._started = False
        self._u_prev = np.zeros(6)
        self._plan = None          # (nb, 6) accelerations of the last good solve
        self._plan_age = 0         # samples since that solve
        self._plan_clean = False   # that plan met its constraints; the limiter has not acted since
        self._k = 0
        self._J_ref = None
        self.jacobian_updates = 0
        self.limiter.reset_counts()  # it keeps the platform's state: a reset mid-motion brakes, never jumps
        self._clock.reset()
        self.stats = MPCStats()
        self.invalid_samples = 0
        self.last_desired_pose = None
        self._m_sustained = None
        # The vehicle pilot's state on the vertical load's sustained part, and that part a sample before.
        self._xz = None
        self._ms_z_prev = 0.0
        self._mv_prev = np.zeros(6)
        self._ad_past = np.zeros((2 * self._ad_lag + 1, 6))  # the last transients (a ring)
        # Windowed means of the transient's products x_k x_(k-iL), i = 0 .. 2, and of the lagged
        # ones, x_(k-L)^2, x_(k-L) x_(k-2L), x_(k-2L)^2, per input.
        self._ad_sums = np.zeros((6, 6))
        self._ad_decays = np.full(6, self.reference_decay)
        self._ad_frequencies = np.zeros(6)
        self._split_gain = 0.0 if self.reference_split is None else 1.0 - math.exp(-self.reference_split * self.dt)
        # A fresh solver (its step size rho adapts during a run): the same samples after a reset
        # give the same commands.
        self._setup_solver()

    def set_preview(self, motion: HeadMotion | None) -> None:
        """Give the filter the known future (``preview=True``): the vehicle motion of the whole run.

        :meth:`run` calls this itself; call it before stepping a recorded motion by hand. The
        sample ``k`` of ``motion`` is the one given to the ``k``-th :meth:`step` after
        :meth:`reset`; past its end the last sample is held. The samples that :meth:`step` takes as
        no motion (:func:`~cueing.washout.classical.vehicle_sample`) are rest here too: the preview
        of five refused 1e4-m/s^2 samples swayed the platform 0.3 m.
        """
        if motion is None:
            self._preview_f = None
            return
        motion = plausible_motion(checked_motion(motion, self.dt))
        if not self.preview:
            raise InputError("motion: this filter was made with preview=False and would ignore it; make it with "
                             "preview=True")
        m = np.column_stack([motion.specific_force + np.array([0.0, 0.0, _G]), motion.angular_velocity])
        pad = int(max(self._node_samples[-1], self._cost_samples[-1])) + 1
        m = np.vstack([m, np.repeat(m[-1:], pad, axis=0)])
        # The vehicle pilot state over the whole run: the same recursion as step() runs.
        n = m.shape[0]
        Y = np.empty((n, self._ny))
        x = -self._Ap_inv_Bp @ m[0]
        Ad, Bd, Cp, Dp = self._Ad_p, self._Bd_p, self._Cp, self._Dp
        means = _interval_means(m)
        BM = means @ Bd.T
        for k in range(n):
            x = Ad @ x + BM[k] if k else x
            Y[k] = Cp @ x + Dp @ m[k]
        self._preview_m = m
        # Running sums of the interval means: the seat is given each block's mean vehicle input.
        self._preview_sums = np.vstack([np.zeros((1, 6)), np.cumsum(means, axis=0)])
        if self._drop_sustained_z:  # the otolith_z reference of the rest of the vertical load
            gain = self._split_gain
            vz = np.empty(n)
            vz[0] = m[0, 2]
            for k in range(1, n):
                vz[k] = vz[k - 1] + gain * (m[k, 2] - vz[k - 1])
            xz = -self._Ap_inv_Bp[:, 2] * vz[0]
            bz, cz, dz = Bd[:, 2], Cp[self._z_pos], Dp[self._z_pos, 2]
            for k in range(n):
                xz = Ad @ xz + bz * (0.5 * (vz[k - 1] + vz[k])) if k else xz
                Y[k, self._z_pos] -= cz @ xz + dz * vz[k]
        self._preview_y = Y
        self._preview_f = True

    # ------------------------------------------------------------------ real time

    def _felt(self, q, qd, u) -> np.ndarray:
        """Exact felt motion input of the pilot (f - f_rest, body rates) at pose q, rates qd, accel u."""
        phi, theta, psi = q[3], q[4], q[5]
        dphi, dtheta, dpsi = qd[3], qd[4], qd[5]
        sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
        sp_, cp_ = math.sin(psi), math.cos(psi)
        w = np.array([dphi - dpsi * st, dtheta * cf + dpsi * sf * ct, -dtheta * sf + dpsi * cf * ct])
        alpha = np.array([u[3], u[4] * cf, u[5] * cf * ct])  # leading terms (see the class Notes)
        R = np.array([[cp_ * ct, cp_ * st * sf - sp_ * cf, cp_ * st * cf + sp_ * sf],
                      [sp_ * ct, sp_ * st * sf + cp_ * cf, sp_ * st * cf - cp_ * sf],
                      [-st, ct * sf, ct * cf]])
        a = np.array([u[0], u[1], u[2] - _G])
        r = self.head_position
        f = R.T @ a + _cross(alpha, r) + _cross(w, _cross(w, r))
        f[2] += _G
        return np.concatenate([f, w])

    def step(self, t: float, specific_force, angular_velocity, angular_acceleration=None) -> WashoutCommand:
        """One sample of the real-time loop (same protocol as :meth:`ClassicalWashout.step`).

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
            The pilot model takes the rates (the canals in rate form).

        Raises
        ------
        InputError
            ``t`` not a finite number, or the calls come at twice the filter's rate or faster
            (:class:`~cueing.washout.step_clock.StepClock`); before the filter has taken the sample.
        """
        started = time.perf_counter()  # the QP's budget (time_limit) runs from here
        t = validation.finite(t, "t", "s")
        self._clock.check(t)
        sample = vehicle_sample(specific_force, angular_velocity)
        valid = sample is not None
        if valid:
            mv = np.array(sample)
            mv[2] += _G    # the deviation from rest
        else:
            self.invalid_samples += 1
            self.stats.invalid_input += 1
            mv = np.zeros(6)
        k = self._k
        self._k += 1
        # Vehicle pilot state after this sample, driven over the interval since the last sample
        # by the mean of its two ends (see the class Notes, **Timing**).
        if not self._started:
            self._xv = -self._Ap_inv_Bp @ mv
            self._started = True
            mv_mean = mv
        else:
            mv_mean = 0.5 * (mv + self._mv_prev)
            self._xv = self._Ad_p @ self._xv + self._Bd_p @ mv_mean
        s = self._s
        q0, qd0 = s[0:6], s[6:12]
        # The exact-minus-linear felt motion at the current state, held over the horizon.
        d = self._felt(q0, qd0, np.zeros(6)) - self._Ms @ s
        # Vehicle's rate over the horizon (tilt band) and the linear term of the cost.
        qvec = self._q
        nu = self._nu
        qvec[:nu] = self._Qs @ s + self._Qu @ self._u_prev + self._Qd @ d
        if self.preview and self._preview_f is not None:
            last = self._preview_y.shape[0] - 1
            yref = self._preview_y[np.minimum(k + self._cost_samples - 1, last)].ravel()
            rates = self._preview_m[np.minimum(k + self._node_samples - 1, last), 3:5]  # (nb, 2)
            if self._nsig:  # the seat makes up the known future load
                start = np.minimum(k + self._block_starts, last)
                end = np.minimum(k + self._node_samples, last + 1)
                sums = self._preview_sums
                blocks_m = (sums[end] - sums[start]) / (end - start)[:, None]
        else:  # the sustained part (with reference_split) held, the transient decaying
            ms = None
            if self.reference_split is not None:
                if self._m_sustained is None:
                    self._m_sustained = mv.copy()
                else:
                    self._m_sustained += self._split_gain * (mv - self._m_sustained)
                ms = self._m_sustained
                if self._drop_sustained_z:  # the pilot's state on the sustained vertical load, as _xv's
                    if self._xz is None:
                        self._xz = -self._Ap_inv_Bp[:, 2] * ms[2]
                    else:
                        self._xz = self._Ad_p @ self._xz + self._Bd_p[:, 2] * (0.5 * (self._ms_z_prev + ms[2]))
                    self._ms_z_prev = float(ms[2])
            x = mv if ms is None else mv - ms
            if self._adaptive:
                rm_x, rates, blocks_m = self._adaptive_reference(x, k)
            else:
                rm_x, rates, blocks_m = self._Rm @ x, self._Rr[:, None] * x[3:5], self._Rr_block[:, None] * x
            yref = self._Rx @ self._xv
            if ms is not None:
                yref += self._Rm_hold @ ms
                rates += ms[3:5]
                if self._nsig:
                    blocks_m += ms
            yref += rm_x
            if self._drop_sustained_z:  # the sustained vertical load is no platform's to give: not chased
                yref[self._z_rows] -= self._Rx_z @ self._xz + self._Rm_z * ms[2]
        if self._nsig:
            qvec[:nu] += self._Qe @ blocks_m.ravel()
        if self.deadzone_reference:
            yref = self._shape_reference(yref)
        qvec[:nu] += self._Qy @ yref
        u0, solved = self._solve(s, rates, started)
        if not solved:
            u0 = self._fallback(s)
        # Apply the first sample: double integration.
        dt = self.dt
        q1 = q0 + dt * qd0 + (0.5 * dt * dt) * u0
        qd1 = qd0 + dt * u0
        self._requested = q1
        safe = self.limiter.step(q1)
        limited = bool(self.limiter.last_limited)
        if limited or self.limiter.last_invalid:
            self._plan_clean = False
            qd1 = (safe - q0) / dt
            q1 = np.array(safe, dtype=float)
            u0 = 2.0 * (q1 - q0 - dt * qd0) / (dt * dt)
        # Simulator pilot state, driven by the exact felt motion of what was applied.
        m_sim = self._felt(q1, qd1, u0)
        load, lateral = self._seat_command(mv_mean, m_sim)
        if self._nsig:  # the seat as commanded (its range and blocks included), not as predicted
            xs = self._Ad_s @ s[12:] + self._Bd_s @ np.concatenate([m_sim, self._seat_force(load, lateral)])
        else:
            xs = self._Ad_p @ s[12:] + self._Bd_p @ m_sim
        self._s = np.concatenate([q1, qd1, xs])
        self._u_prev = u0
        self._mv_prev = mv
        self.stats.steps += 1
        return WashoutCommand(t=t, pose=np.array(safe, dtype=float), seat_load_g=load,
                              seat_lateral_g=lateral, limited=limited, valid_input=valid)

    def _adaptive_reference(self, x: np.ndarray, k: int):
        """The causal reference's transient part from each input's fitted continuation
        (:meth:`_predicted_transient`): the vehicle pilot's response to it at the cost points, the
        roll and pitch rates at the nodes (tilt band, (nb, 2)) and the inputs at the block starts
        (seat, (n_blocks, 6))."""
        xp = self._predicted_transient(x, k)
        return self._ad_conv @ xp.ravel(), xp[self._node_samples - 1, 3:5], xp[self._block_starts]

    def _predicted_transient(self, x: np.ndarray, k: int) -> np.ndarray:
        """The causal reference's transient over the horizon, each input's continuation fitted online.

        ``x`` is the vehicle input's transient (6) at sample ``k``. Each input is regressed on its
        own past at the lag ``L`` (:data:`ADAPTIVE_LAG`), over an exponential window
        (:data:`ADAPTIVE_WINDOW`):

        - first order, ``x_k = rho x_(k-L)``: the decay time ``-L dt / ln rho``, shrunk towards
          the fixed ``reference_decay``'s ``rho`` by a prior (:data:`ADAPTIVE_PRIOR`);
        - second order, ``x_k = a1 x_(k-L) + a2 x_(k-2L)``, with no prior but trusted only on a
          transient of at least :data:`ADAPTIVE_OSCILLATION_RMS` thresholds rms whose lagged
          samples are not nearly collinear. Where its roots ``r exp(+-i theta)`` are complex with
          ``theta`` above :data:`ADAPTIVE_MIN_FREQUENCY` ``L dt``, the input oscillates: it is
          continued as ``r^(t / L dt) (A cos + B sin)(theta t / L dt)`` through its current sample
          and the one ``L`` before, ``r`` at most 1 (a growing oscillation is held at its
          amplitude) and ``B`` clipped so that the amplitude is at most twice that of a sinusoid
          of the window's rms, or ``|A|`` if that is more.

        Elsewhere it decays as the first-order fit says. Returns the predicted transient, ``(N,
        6)`` at the samples ``k .. k + N - 1`` (the current one first); :attr:`reference_decays`
        and :attr:`reference_frequencies` report the fit.
        """
        L, n_past = self._ad_lag, self._ad_past.shape[0]
        past = self._ad_past
        past[k % n_past] = x
        x1, x2 = past[(k - L) % n_past], past[(k - 2 * L) % n_past]
        g = self._ad_gain
        S = self._ad_sums
        # The inputs are within 50 g and 50 rad/s (step rejects the rest), so no product overflows.
        S += g * (np.stack([x * x, x * x1, x * x2, x1 * x1, x1 * x2, x2 * x2]) - S)
        s01, s02, s11, s12, s22 = S[1:]
        rho_p = self._ad_rho_prior
        # First order; the shortest decay: rho 1e-3 at the lag (0.029 s at 0.2 s), or the prior's.
        P1 = self._ad_prior
        rho = np.clip((s01 + rho_p * P1) / (s11 + P1), min(1e-3, rho_p), 1.0 - 1e-9)
        decays = L * self.dt / -np.log(rho)
        # Second order (the normal equations in closed form), trusted only on a transient of
        # enough rms and lagged samples far enough from collinear to resolve the lowest frequency.
        det = s11 * s22 - s12 * s12
        fit = (s11 > self._ad_osc_square) & (det > self._ad_min_det * s11 * s22)
        with np.errstate(divide="ignore", invalid="ignore"):
            a1 = np.where(fit, (s01 * s22 - s12 * s02) / det, 0.0)
            a2 = np.where(fit, (s11 * s02 - s12 * s01) / det, 0.0)
        disc = a1 * a1 + 4.0 * a2
        theta = np.arctan2(np.sqrt(np.maximum(-disc, 0.0)), a1)
        osc = fit & (disc < 0.0) & (theta > self._ad_min_phase)
        xp = x * np.exp(-self._ad_times / decays)
        if osc.any():
            r = np.clip(np.sqrt(np.maximum(-a2[osc], 0.0)), 1e-300, 1.0)
            th, A, A1 = theta[osc], x[osc], x1[osc]
            B = (A * np.cos(th) - r * A1) / np.sin(th)
            cap = 2.0 * np.sqrt(2.0 * S[0, osc])  # twice a sinusoid's of the window's rms
            lim = np.sqrt(np.maximum(cap * cap - A * A, 0.0))
            B = np.clip(B, -lim, lim)
            # r^n (A cos + B sin)(n theta) at n lags: the real part of (A - iB) (r e^(i theta))^n.
            log_z = np.log(r) + 1j * th
            xp[:, osc] = ((A - 1j * B) * np.exp(self._ad_lags * log_z)).real
            with np.errstate(divide="ignore"):  # r = 1: undamped, an infinite decay time
                decays[osc] = np.where(r < 1.0, L * self.dt / -log_z.real, math.inf)
        self._ad_decays = decays
        self._ad_frequencies = np.where(osc, theta / (L * self.dt), 0.0)
        return xp

    @property
    def reference_decays(self) -> np.ndarray:
        """The causal reference's current decay time per input [s], (f_x, f_y, f_z, p, q, r): with
        ``adaptive_reference`` (causal, finite ``reference_decay``) the fitted ones (an oscillating
        input's: its envelope's; inf undamped), else ``reference_decay`` for each."""
        return np.array(self._ad_decays if self._adaptive else np.full(6, self.reference_decay))

    @property
    def reference_frequencies(self) -> np.ndarray:
        """The angular frequency [rad/s] at which the causal reference continues each input's
        transient, (f_x, f_y, f_z, p, q, r): 0 where it decays without oscillating (always without
        ``adaptive_reference``)."""
        return np.array(self._ad_frequencies if self._adaptive else np.zeros(6))

    def _shape_reference(self, y: np.ndarray) -> np.ndarray:
        """The vehicle's linear perception as a target for the simulator's, through the dead zone.

        Above its threshold a channel is reproduced as is (the dead zones then pass the same cue);
        below half of it the target is no cue at all (the vehicle's cue is not perceived, so
        reproducing it only spends the envelope); in between a linear ramp keeps it continuous.
        """
        th = self._th_ref
        a = np.abs(y)
        gain = np.clip(2.0 * a / th - 1.0, 0.0, 1.0)
        return y * gain

    def _update_constraints(self, s, rates):
        """Fill the leg rows of A and the bounds l, u for state ``s``; returns A's CSC data.

        Bounds a braking plan (:meth:`_braking_plan`) would violate are widened just enough to
        admit it, so the QP always has a solution: in normal operation the braking plan is inside
        every bound and nothing changes; after a disturbance (the limiter acted, the linearised
        legs were off) the plan may use as much of a limit as braking needs, and no more. The
        first node's rows are widened without the legs' outward curvature (see the class Notes,
        **Always feasible**); the braking plan's own widening is kept in ``_braking_bounds`` for
        a re-solve when they differ (None when they do not).
        """
        q0 = s[0:6]
        L0, J_now = self.platform.lengths_and_jacobian(q0)
        A = self._A_dense
        r = self._rows
        nu, nb = self._nu, self.n_blocks
        J = self._J_ref
        refresh = J is None or float(np.abs(J_now - J).max()) > self.jacobian_tol
        if refresh:
            J = self._J_ref = J_now
            JGq = np.einsum("ab,jbk->jak", J, self._Gq).reshape(6 * nb, nu)
            JGv = np.einsum("ab,jbk->jak", J, self._Gv).reshape(6 * nb, nu)
            A[r["stroke"]] = JGq[:6]
            A[r["stopping"]] = JGq + self._c_stop * JGv
            A[r["speed"]] = JGv
            acc = A[r["accel"]]
            for j in range(nb):
                acc[6 * j:6 * j + 6, 6 * j:6 * j + 6] = J
            self.jacobian_updates += 1
        c = self._c_stop
        free_q = (self._Pq @ s - q0) @ J.T  # (nb, 6): leg change of the free motion
        free_v = (self._Pv @ s) @ J.T
        # The first node's exactly, at the free motion's pose there: linearised at the current
        # pose, the legs' curvature errs the same way every step on a curved path, and a plan at
        # its bounds crept past them (the limiter acted on 93 samples of a 0.6-g surge then sway).
        q1 = self._Pq[0] @ s
        L1, J1 = self.platform.lengths_and_jacobian(q1)
        exact_q = L1 - L0
        exact_v = J1 @ (self._Pv[0] @ s)
        push_q, push_v = exact_q - free_q[0], exact_v - free_v[0]  # the curvature: exact less linear
        free_q[0], free_v[0] = exact_q, exact_v
        free_r = self._Pv[:, 3:5, :] @ s    # (nb, 2)
        lo, hi = self._l, self._u
        hi[r["stroke"]] = self._Lmax - L0 - free_q[0]
        lo[r["stroke"]] = self._Lmin - L0 - free_q[0]
        hi[r["stopping"]] = (self._Lmax - L0 - free_q - c * free_v).ravel()
        lo[r["stopping"]] = (self._Lmin - L0 - free_q - c * free_v).ravel()
        hi[r["speed"]] = (self._Vmax - free_v).ravel()
        lo[r["speed"]] = (-self._Vmax - free_v).ravel()
        hi[r["accel"]] = self._Amax
        lo[r["accel"]] = -self._Amax
        # Block 0 (one sample) also within (0.98 of) the limiter's leg acceleration, the second
        # difference of the exact legs: (L(q1) - L0 - dt v) / dt^2 = D + J(q1) u0 / 2 (v the limiter's
        # leg velocity, D the free motion's). The rows alone left the legs' curvature under fast
        # rotations out, which took it past the limiter's by up to 0.1 m/s^2 on hexapod-24in. (The
        # row has J, within jacobian_tol, where J(q1) belongs: 1 % of the limit is left for that.)
        dt = self.dt
        D = (free_q[0] - dt * self.limiter.leg_velocity) / (dt * dt)
        a0 = r["accel"].start
        hi[a0:a0 + 6] = np.minimum(self._Amax, 2.0 * (self._A_limiter - D))
        lo[a0:a0 + 6] = np.maximum(-self._Amax, 2.0 * (-self._A_limiter - D))
        th = self._tilt_th
        hi[r["tilt"]] = (np.maximum(rates, 0.0) + th - free_r).ravel()
        lo[r["tilt"]] = (np.minimum(rates, 0.0) - th - free_r).ravel()
        if self.terminal_rest:
            term = -(self._Pv[-1] @ s)
            lo[r["terminal"]] = term
            hi[r["terminal"]] = term
        # Widen what the braking plan needs.
        Ub = self._braking_plan(J, s[6:12]).ravel()
        val = A @ Ub
        tol = 1e-9
        excess = np.maximum(lo - val, val - hi)
        rows1 = self._node1_rows
        near = excess[rows1].max() > -tol  # the widening reaches node 1's leg rows (after disturbances)
        if near:
            lo1, hi1 = lo[rows1], hi[rows1]  # (copies) before the widening
        np.minimum(lo, val - tol, out=lo)
        np.maximum(hi, val + tol, out=hi)
        self._braking_bounds = None
        if near:
            # There the legs' curvature (exact minus linear), where outward, is not admitted.
            push = np.concatenate([push_q, push_q + c * push_v, push_v])
            need_lo = val[rows1] - np.minimum(push, 0.0)
            need_hi = val[rows1] - np.maximum(push, 0.0)
            lo_s, hi_s = np.minimum(lo1, need_lo - tol), np.maximum(hi1, need_hi + tol)
            if not (np.array_equal(lo_s, lo[rows1]) and np.array_equal(hi_s, hi[rows1])):
                # the braking plan's own widening, for a re-solve if the stricter one fails
                self._braking_bounds = (lo.copy(), hi.copy(), excess.copy())
                lo[rows1], hi[rows1] = lo_s, hi_s
                excess[rows1] = np.maximum(lo1 - need_lo, need_hi - hi1)
        self._excess = excess
        self._widened = bool(excess.max() > WIDEN_TOL)
        self._braking_U = Ub
        return A.ravel()[self._flat_index] if refresh else None

    def _braking_plan(self, J, qd) -> np.ndarray:
        """(nb, 6) block accelerations that bring the pose rates uniformly to rest.

        ``q'(t) = q'_0 max(0, 1 - t / T)`` with ``T = max_i |J q'_0|_i / A``: every leg decelerates
        at most at ``A`` (``J`` held at the current pose, as in the QP), and, the direction of
        ``q'`` kept, every rate shrinks towards zero, so the rates stay inside any band that
        contains zero and the current rates (the tilt band), and ``L + c v`` of every leg does not
        increase (``c = V / A``, ``|v| <= V``): a state that meets the stopping rows keeps
        meeting them while braking. Per block, the largest share of ``q'_0`` the rate limit allows.
        """
        U = np.zeros((self.n_blocks, 6))
        T = float(np.abs(J @ qd).max()) / self._Amax
        if T == 0.0:
            return U
        left = 1.0
        for j, tau in enumerate(self._taus):
            share = min(left, tau / T)
            U[j] = qd * (-share / tau)
            left -= share
            if left <= 0.0:
                break
        return U

    def _solve(self, s, rates, started: float):
        """Solve the QP within what is left of the step's budget (``started``: the step's
        ``time.perf_counter()``); (u0, True) on success, (None, False) on failure.

        With the stricter widening at node 1 (see :meth:`_update_constraints`), if the solve gives
        no usable first step (infeasible, or the iterations ran out on it) and time is left, the
        QP is solved again with the braking plan's own widening, warm-started from the braking
        plan, a feasible point of it. (Half the budget for the first solve was measured and not
        kept: a 0.6-g surge then sway, where legs sit at their rows, fell back on 17-63 samples of
        800 against 9-12.)
        """
        try:
            Ax = self._update_constraints(s, rates)
            stricter = self._braking_bounds is not None
            x, status = self._osqp(started, q=self._q, l=self._l, u=self._u, Ax=Ax)
            if x is None and stricter and status not in (_INTERRUPTED_STATUS, None):
                lo, hi, self._excess = self._braking_bounds
                self._widened = bool(self._excess.max() > WIDEN_TOL)
                self._l[:], self._u[:] = lo, hi
                self._solver.warm_start(x=self._braking_U, y=np.zeros(self._nc))
                self.stats.resolved += 1
                x, status = self._osqp(started, l=self._l, u=self._u)
        except Exception as error:  # the solver is not allowed to take the filter down
            self.stats.last_status = f"error: {error}"
            return None, False
        if x is None:
            return None, False
        self.stats.solved += 1
        plan = x.reshape(self.n_blocks, 6)
        clean = not self._widened
        if not clean:
            self.stats.soft_violations += 1
        self._plan = plan.copy()
        self._plan_age = 0
        self._plan_clean = clean
        return plan[0].copy(), True

    def _osqp(self, started: float, Ax=None, **vectors):
        """One OSQP solve with what is left of the step's budget, after updating ``vectors`` (and
        ``Ax``); (x, status) when its first step is usable, else (None, status), status None when
        no time was left to solve."""
        # OSQP counts its update (a refactorisation after a Jacobian refresh) and its iterations
        # against the limit; the step's work so far is taken off first.
        left = self.time_limit - (time.perf_counter() - started)
        if left < MIN_SOLVE_TIME:
            self.stats.last_status = "no time left to solve"
            return None, None
        self._solver.update_settings(time_limit=left)
        if Ax is None:
            self._solver.update(**vectors)
        else:
            self._solver.update(Ax=Ax, **vectors)
        result = self._solver.solve(raise_error=False)
        status = int(result.info.status_val)
        self.stats.iterations += int(result.info.iter)
        self.stats.last_status = str(result.info.status)
        if status == _INTERRUPTED_STATUS:
            # OSQP handles SIGINT while it solves and only stops: the user's Ctrl-C (or a server's
            # stop) was lost. Raised again, the program's own handler has it as soon as we return.
            signal.raise_signal(signal.SIGINT)
            return None, status
        x = result.x
        if status not in _USABLE_STATUS or x is None or not np.all(np.isfinite(x)):
            return None, status
        # What is applied now must meet this sample's rows (a capped solve can call a poor iterate
        # "solved"): stroke, stopping, speed at node 1, acceleration of block 0.
        first, tol = self._first_rows, self._first_tol
        val = self._A_dense[first] @ x
        if np.any(val < self._l[first] - tol) or np.any(val > self._u[first] + tol):
            self.stats.last_status += " (first step outside its bounds)"
            return None, status
        return x, status

    def _fallback(self, s) -> np.ndarray:
        """Pose acceleration when the solve failed: the shifted last plan if still valid, else braking.

        The last good plan continues (its acceleration at the samples elapsed since it was made)
        while it is still feasible at the current state: it met every constraint when it was made
        (no bound widened beyond ``WIDEN_TOL``), the state has followed it since (the limiter has
        not changed a pose), its horizon has not run out, and the exact legs still meet the
        stopping rows (the plan's legs are linearised at the pose it was made from, which drifts
        over a long shifted run), at the state it starts from and at the one its step leads to
        (checked at the first only, the last step of a 1.5-s outage in a 0.6-g sway on
        hexapod-24in took a leg's reach from 2.5 mm inside the limiter's box to 5.0 mm past it, and
        the next 6 samples needed the braking plan's widening), and the limiter would pass its next
        pose unchanged (the same drift can take the exact leg speeds and accelerations past the
        limiter's: 1.2 mm/s over the speed limit after 1.5 s of a 0.6-g sway on hexapod-24in); so
        the rest of it is the feasible plan of that solve, ending at rest inside the stroke.
        Otherwise every leg brakes
        at the acceleration limit (:meth:`braking_acceleration`).
        """
        if self._plan is not None and self._plan_clean and not self._stopping_holds(s):
            self._plan_clean = False  # the plan's linearised legs have drifted from the exact ones
        if self._plan is not None and self._plan_clean:
            self._plan_age += 1
            age = self._plan_age
            if age < self._node_samples[-1]:
                j = int(np.searchsorted(self._node_samples, age, side="right"))
                u = self._plan[j]
                dt = self.dt
                q1 = s[0:6] + dt * s[6:12] + (0.5 * dt * dt) * u
                if self.limiter.admits(q1) and self._stopping_holds(np.concatenate([q1, s[6:12] + dt * u])):
                    self.stats.shifted_plan += 1
                    return u.copy()
        self._plan_clean = False
        self.stats.braking += 1
        return self.braking_acceleration(s[0:6], s[6:12])

    def _stopping_holds(self, s) -> bool:
        """The exact legs at state ``s`` meet the stopping rows (``L + c v`` inside the limiter's box
        less half the plan's margin): braking from here stops inside that box."""
        q, qd = s[0:6], s[6:12]
        legs, J = self.platform.lengths_and_jacobian(q)
        reach = legs + self._c_stop * (J @ qd)
        m = 0.5 * self.stroke_margin
        return bool(np.all(reach <= self._box[1] - m) and np.all(reach >= self._box[0] + m))

    def braking_acceleration(self, q, qd) -> np.ndarray:
        """Pose acceleration of one sample of braking towards rest (the fallback manoeuvre).

        The first sample of :meth:`_braking_plan`: the pose rates shrink uniformly, each leg
        decelerating at most at the plan's acceleration limit ``A``, so the platform stops inside
        the stroke from any state that met the stopping rows, without a tilt rate the rates did
        not already have.
        """
        T = float(np.abs(self.platform.jacobian(q) @ qd).max()) / self._Amax
        if T == 0.0:
            return np.zeros(6)
        return qd * (-min(1.0, self.dt / T) / self.dt)

    def _seat_command(self, mv, m_sim) -> tuple[float, float]:
        if self.seat is None:
            return math.nan, math.nan
        dfz = mv[2] - m_sim[2]
        dfy = mv[1] - m_sim[1]
        load = 1.0 + self._seat_dn * dfz
        load = min(max(load, self._seat_range[0]), self._seat_range[1])
        return load, self._seat_dy * dfy

    # ------------------------------------------------------------------ whole maneuvers

    def run_with_seat(self, motion: HeadMotion) -> tuple[PoseTrajectory, SeatCommand | None]:
        """The platform trajectory and the seat command for a whole maneuver (from rest; resets
        first). Exactly the commands of repeated :meth:`step` calls (with the preview loaded from
        ``motion`` when ``preview=True``) from neutral at rest; what the safety limiter did on
        each sample is in ``limiter.last_run``, as after a classical washout's run. The limiter
        is then back in the state it had before (a platform being stepped is where it was); the
        filter's own state is the run's end, so call :meth:`reset` before stepping again (its
        model then starts where the limiter says the platform is)."""
        checked_motion(motion, self.dt)
        n = len(motion)
        poses = np.empty((n, 6))
        desired = np.empty((n, 6))
        load = np.empty(n)
        lateral = np.empty(n)
        flags = np.zeros((3, n), dtype=bool)  # the limiter's limited, invalid, fallback
        f, w = motion.specific_force, motion.angular_velocity
        limiter = self.limiter
        checked, self._clock.enabled = self._clock.enabled, False  # offline: run is never checked
        try:
            with limiter.from_neutral():
                self.reset()
                if self.preview:
                    self.set_preview(motion)
                for k in range(n):
                    c = self.step(motion.t[k], f[k], w[k])
                    poses[k] = c.pose
                    desired[k] = self._requested
                    load[k], lateral[k] = c.seat_load_g, c.seat_lateral_g
                    flags[:, k] = limiter.last_limited, limiter.last_invalid, limiter.last_fallback
        finally:
            self._clock.enabled = checked
        self.last_desired_pose = desired
        # Stepped, not run, through the limiter: its per-sample record is made here (the OMCT reads
        # which samples of its window it changed).
        limiter.last_run = LimiterRecord(limited=flags[0], invalid=flags[1], fallback=flags[2])
        trajectory = PoseTrajectory(motion.t, poses)
        if self.seat is None:
            return trajectory, None
        return trajectory, SeatCommand(motion.t, load, lateral)

    def run(self, motion: HeadMotion) -> PoseTrajectory:
        """The platform trajectory for a whole maneuver (from rest; resets first)."""
        return self.run_with_seat(motion)[0]
