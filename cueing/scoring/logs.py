"""Score a cueing filter from its logs: the vehicle's motion and what the simulator platform did.

The simulator log (platform pose, or the six leg lengths through forward kinematics) is brought onto
the vehicle log's time base explicitly: the overlap of the two logs is kept, the simulator's pose
is resampled by a cubic spline (C2, so the felt specific force stays continuous; never extrapolated)
and the report says what was done. A log too coarse for that (a median step over
:data:`MAX_STEP_RATIO` vehicle steps), with a gap (a step over :data:`MAX_GAP_STEPS` of its own) or
with too few samples of either log in the overlap is refused: the spline would invent the motion.
A sustained-force seat's command log (:func:`cueing.io.read_seat_log`), when given, is brought onto
the same grid and its pressure change scored; without it the seat is scored as idle, and the report
says so. Then the same pipeline as :func:`cueing.evaluation.evaluate` runs: felt motion at the head,
both perceptions, the perception error, the envelope.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from cueing import io, validation
from cueing.cost import CostWeights, PerceptionError
from cueing.errors import InputError
from cueing.evaluation import DEFAULT_HEAD_POSITION, Evaluation, seat_pressure_change, simulator_perception
from cueing.felt_motion import felt_motion
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception import Pilot
from cueing.washout.classical import SeatCommand
from platforms import PoseTrajectory, StewartPlatform, SustainedForceSeat, load_platform

#: Fewest samples of each log within the overlap that a log is scored on: a cubic spline through
#: fewer simulator samples invents the motion (a log in ms once left one sample in, "resampled" onto
#: 500), and fewer vehicle samples are no record to score.
MIN_OVERLAP_SAMPLES = 4
#: Time stamps of two logs this fraction of the vehicle's step apart or closer are one instant: far
#: above the round-off of any clock the motion log's uniform check accepts (about 1e-6 of a step),
#: far below a sample. (1e-9 of the clock's reading was 0.03 s at 3e7 s, three samples.)
TIME_MATCH_RTOL = 1e-3
#: Largest median step of the simulator (or seat) log scored by default, in vehicle steps: between
#: coarser samples the spline invents the motion (a 1-Hz log of a run scored 182.3, the run 152.3).
MAX_STEP_RATIO = 2.0
#: Longest step of the simulator log bridged by default, in its median steps (four samples dropped in
#: a row). The spline's acceleration is linear between its samples: across 5 steps at 100 Hz that
#: misses a 2-Hz motion's by about 5 %; a 6-s stall was filled with invented motion.
MAX_GAP_STEPS = 5
#: The report's seat line without a seat log.
SEAT_IDLE = "none logged, scored as idle"

#: Motion channels compared for the delay and the gain/phase (felt against vehicle).
MOTION_CHANNELS = ("specific_force_x", "specific_force_y", "specific_force_z",
                   "angular_velocity_x", "angular_velocity_y", "angular_velocity_z")
#: Largest delay searched [s].
MAX_DELAY_S = 2.0
#: Smallest motion of a channel (its standard deviation over the log, in both logs) that takes part
#: in the delay estimate [m/s^2 x3, rad/s x3]: a hundredth of the perception thresholds (0.005 g,
#: 2 deg/s; literature.md). Below it a channel is a flight model's numerical noise (3e-8 m/s^2 on
#: the 737's untouched axes), which correlates anyhow.
DELAY_CHANNEL_FLOOR = (5e-4, 5e-4, 5e-4, 3.5e-4, 3.5e-4, 3.5e-4)
#: Weakest correlation at the best lag (the mean over the moving channels of the correlation
#: coefficients, -1 to 1, see :func:`estimate_delay`) reported as a delay; below it the estimate is n/a.
MIN_DELAY_CORRELATION = 0.25
#: Samples left out at each end of the logs for the delay estimate (see :func:`estimate_delay`).
DELAY_EDGE = 4


@dataclass(frozen=True)
class DelayEstimate:
    """The simulator's delay behind the vehicle, as :func:`estimate_delay` found it.

    ``delay_s`` [s] is None when there is no estimate to trust, and ``note`` says why;
    ``correlation`` is the mean correlation coefficient at the best lag, -1 to 1 (None with no moving channel).
    """

    delay_s: float | None
    correlation: float | None
    note: str

    def text(self) -> str:
        if self.delay_s is None:
            return f"n/a ({self.note})"
        return f"{1e3 * self.delay_s:.0f} ms (correlation {self.correlation:.2f})"


@dataclass(frozen=True)
class Alignment:
    """How the simulator log was brought onto the vehicle's time base.

    Attributes
    ----------
    start_s, end_s : float
        The overlap of the two logs that is scored [s].
    vehicle_samples, simulator_samples : int
        Samples of each log inside the overlap.
    simulator_rate_hz : float
        The simulator log's median sample rate over the overlap [Hz].
    gaps : int
        Steps of the simulator log over the overlap longer than 1.5 times its median step (dropped samples).
    longest_gap_s : float
        The simulator log's longest step over the overlap [s].
    rate_ratio : float
        The simulator log's median rate over the vehicle's. Above 1 the simulator was sampled at the
        vehicle's times (decimated by that factor: its motion above the vehicle's Nyquist frequency is
        not scored); below 1 interpolated between its samples.
    vehicle_coverage : float
        Share of the vehicle log's samples within the overlap, 0 to 1 (the rest is not scored).
    resampled : bool
        Whether the simulator's samples differ from the vehicle's grid (then a cubic spline was used).
    note : str
        One sentence saying the above, for the report.
    """

    start_s: float
    end_s: float
    vehicle_samples: int
    simulator_samples: int
    simulator_rate_hz: float
    gaps: int
    longest_gap_s: float
    rate_ratio: float
    vehicle_coverage: float
    resampled: bool
    note: str


@dataclass(frozen=True)
class GainPhase:
    """Simulator against vehicle on one motion channel at one of the vehicle's dominant frequencies."""

    channel: str
    frequency_hz: float
    gain: float
    phase_deg: float


@dataclass(frozen=True, eq=False)
class LogScore:
    """Everything :func:`score_logs` measured (``seat_file``: the seat log scored, None without one or
    for a :class:`SeatCommand` given; ``seat_note``: what was scored for the seat, for the report)."""

    evaluation: Evaluation
    alignment: Alignment
    delay: DelayEstimate
    gain_phase: tuple
    platform_name: str
    vehicle_file: str
    simulator_file: str
    simulator_kind: str
    platform_at_rest: bool = False
    extra: dict = field(default_factory=dict)
    seat_file: str | None = None
    seat_note: str = SEAT_IDLE

    @property
    def total_cost(self) -> float:
        return self.evaluation.cost.total

    @property
    def delay_s(self) -> float | None:
        """The estimated delay [s], None when there is none to trust (see :attr:`delay`)."""
        return self.delay.delay_s

    def envelope_use(self) -> dict:
        """Peak use of each limit over the six legs, in % of the limit."""
        env = self.evaluation.envelope
        return {"stroke_pct": float(100 * np.max(env.stroke_use)), "speed_pct": float(100 * np.max(env.speed_use)),
                "acceleration_pct": float(100 * np.max(env.acceleration_use)), "violations": len(env.violations)}

    def table(self) -> str:
        start = ("the platform at rest at its first logged pose" if self.platform_at_rest
                 else "the steady state of its first logged sample, as the vehicle's")
        lines = [f"vehicle   {self.vehicle_file}", f"simulator {self.simulator_file} ({self.simulator_kind} log)",
                 self.alignment.note, f"seat: {self.seat_note}", f"simulator's pilot starts from {start}",
                 f"estimated simulator delay: {self.delay.text()}", "",
                 *self._cost_table(), ""]
        use = self.envelope_use()
        lines.append(f"envelope on {self.platform_name}: peak stroke {use['stroke_pct']:.0f} %, speed "
                     f"{use['speed_pct']:.0f} %, acceleration {use['acceleration_pct']:.0f} % of the limits, "
                     f"{use['violations']} violation(s)")
        lines.append("")
        lines.append(f"{'channel':<20} {'freq Hz':>8} {'gain':>8} {'phase deg':>10}")
        for g in self.gain_phase:
            lines.append(f"{g.channel:<20} {g.frequency_hz:8.3f} {g.gain:8.3f} {g.phase_deg:10.1f}")
        return "\n".join(lines)

    def _cost_table(self) -> list[str]:
        """The cost table (:meth:`~cueing.cost.CostReport.table`) under a line that gives its units."""
        return ["perceived error per channel in units of its perception threshold (rms, peak); false %, missing %: of "
                "the time; of total: weight x mean square, adding up to the total",
                *self.evaluation.cost.table().splitlines()]

    def to_json_dict(self) -> dict:
        return {
            "vehicle_file": self.vehicle_file, "simulator_file": self.simulator_file,
            "simulator_kind": self.simulator_kind, "platform": self.platform_name,
            "platform_at_rest": self.platform_at_rest, "seat_file": self.seat_file, "seat": self.seat_note,
            "delay_s": self.delay_s, "delay_correlation": self.delay.correlation, "delay_note": self.delay.note,
            "total_cost": self.total_cost,
            "alignment": vars(self.alignment), "cost": self.evaluation.cost.as_dict(),
            "envelope": self.envelope_use(),
            "gain_phase": [vars(g) for g in self.gain_phase],
        }


def _motion_matrix(motion: HeadMotion) -> np.ndarray:
    dev = motion.specific_force - np.array([0.0, 0.0, -STANDARD_GRAVITY])
    return np.column_stack([dev, motion.angular_velocity])


def estimate_delay(vehicle: HeadMotion, felt: HeadMotion, max_delay_s: float = MAX_DELAY_S) -> DelayEstimate:
    """Delay of the simulator's felt motion behind the vehicle's, to one sample.

    The lag in [-max_delay_s, max_delay_s] (at most a quarter of the record) that maximises the mean
    over the moving channels (:data:`DELAY_CHANNEL_FLOOR`) of their correlation coefficients (Pearson's,
    over the samples that overlap at the lag: 1 for an exact copy delayed by the lag, and never above),
    those of the first and of the second differences averaged. Differences, not the signals: a
    washout is a high-pass filter, which leads its input at low frequencies, and the signals'
    correlation read that lead as a negative delay (scoring ``cueing run``'s own logs gave -420 ms
    on the 737 Dutch roll and -1.35 s on its roll into a turn, for no delay at all); at the high
    frequencies that differences weigh, a washout passes its input nearly unchanged and a transport
    delay shows as it is. Both orders: each alone failed on some built-in maneuvers (the first on the
    seed's canal stimuli, the second on its otolith doublet). No estimate (``delay_s`` None) when no
    channel moves in both logs, when the correlation at the best lag is below
    :data:`MIN_DELAY_CORRELATION` (the simulator's motion is not a delayed washout of the
    vehicle's, or not enough of it), or when the best lag is the search's edge.

    Measured, the default classical washout's motion on the 16 built-in maneuvers delayed by 0, 50,
    100 and 250 ms: 13 maneuvers estimated exactly at every delay (correlation 0.35-0.69), 3 n/a
    (737 speed brake, 737 throttle step, F-16 pull-up: 0.06-0.19). Before the coefficients were
    taken over each lag's overlap (25 December 2026, the same 13 exact): the causal MPC's motion is
    no delayed high-pass of the vehicle's, 4 estimated (within 2 samples), 12 n/a (0.05-0.23).
    One-period pulses at 0.1 and 1 Hz, sampled at 100 or 200 Hz, delayed by 0-500 ms: all exact.
    """
    # Without the first and last DELAY_EDGE samples: a felt motion derived from a pose log has the
    # gradient's one-sided differences there, steps in its differences that correlate at lag 0.
    x, y = _motion_matrix(vehicle)[DELAY_EDGE:-DELAY_EDGE], _motion_matrix(felt)[DELAY_EDGE:-DELAY_EDGE]
    n = x.shape[0]
    max_lag = min(int(round(max_delay_s / vehicle.dt)), (n - 2) // 4)
    if max_lag < 1:
        return DelayEstimate(None, None, "the logs are too short for a delay")
    lags = np.arange(-max_lag, max_lag + 1)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    moving = [k for k in range(6) if min(x[:, k].std(), y[:, k].std()) >= DELAY_CHANNEL_FLOOR[k]]
    if not moving:
        return DelayEstimate(None, None, "no channel moves in both logs")
    total = np.zeros(lags.size)
    for order in (1, 2):
        dx, dy = np.diff(x, n=order, axis=0), np.diff(y, n=order, axis=0)
        m = dx.shape[0]
        # The samples that overlap at each lag: a[a0:a1] against b[b0:b1], overlap[lag] of them.
        a0, b0 = np.maximum(0, -lags), np.maximum(0, lags)
        a1, b1 = m - b0, m - a0
        overlap = m - np.abs(lags)
        for k in moving:
            a, b = dx[:, k] - dx[:, k].mean(), dy[:, k] - dy[:, k].mean()
            if a.std() == 0.0 or b.std() == 0.0:  # a ramp: no difference varies
                continue
            # Cross-correlation by FFT: c[lag] = sum_t a[t] b[t + lag].
            c = np.fft.irfft(np.conj(np.fft.rfft(a, size)) * np.fft.rfft(b, size), size)
            c = np.concatenate([c[size - max_lag:], c[:max_lag + 1]])
            # Pearson's coefficient over each lag's overlap, with the overlap's own means and norms: 1 for an
            # exact (delayed) copy, less at every other lag, never above 1. Dividing c by the overlap's length and
            # the whole record's norms did not: a shift of one sample drops a quiet sample at the ends, which
            # raised the mean product of a slow motion more than the shift lowered it, so an exact copy read
            # -1 sample, a delay 1 sample more, and correlations reached 1.04.
            pa, pa2 = np.concatenate([[0.0], np.cumsum(a)]), np.concatenate([[0.0], np.cumsum(a * a)])
            pb, pb2 = np.concatenate([[0.0], np.cumsum(b)]), np.concatenate([[0.0], np.cumsum(b * b)])
            sum_a, sum_b = pa[a1] - pa[a0], pb[b1] - pb[b0]
            var_a = pa2[a1] - pa2[a0] - sum_a ** 2 / overlap
            var_b = pb2[b1] - pb2[b0] - sum_b ** 2 / overlap
            # An overlap where the channel hardly varies (its motion all in the samples left out) counts as no
            # correlation, not as the ratio of two roundings.
            floor = 1e-12 * m * np.array([a.var(), b.var()])
            ok = (var_a > floor[0]) & (var_b > floor[1])
            r = np.zeros(lags.size)
            r[ok] = (c[ok] - sum_a[ok] * sum_b[ok] / overlap[ok]) / np.sqrt(var_a[ok] * var_b[ok])
            total += np.clip(r, -1.0, 1.0)
    total /= 2 * len(moving)
    best = int(np.argmax(total))
    delay, correlation = float(lags[best] * vehicle.dt), float(total[best])
    if correlation < MIN_DELAY_CORRELATION:
        return DelayEstimate(None, correlation, f"the logs' motions correlate too weakly for a delay: {correlation:.2f} "
                                                f"at best, {MIN_DELAY_CORRELATION:g} needed")
    if best in (0, lags.size - 1):
        return DelayEstimate(None, correlation, f"the best lag is the search's edge, {delay:+.2f} s")
    return DelayEstimate(delay, correlation, "")


def dominant_gain_phase(vehicle: HeadMotion, felt: HeadMotion, peaks: int = 3) -> tuple:
    """Per motion channel, the simulator's gain and phase against the vehicle at the vehicle's
    ``peaks`` strongest frequencies (Hann-windowed spectra of the detrended records, ratio of the
    simulator's to the vehicle's Fourier coefficient; phase > 0 when the simulator leads)."""
    x, y = _motion_matrix(vehicle), _motion_matrix(felt)
    n = x.shape[0]
    window = np.hanning(n)
    freqs = np.fft.rfftfreq(n, vehicle.dt)
    out = []
    for k, name in enumerate(MOTION_CHANNELS):
        a = x[:, k] - np.linspace(x[0, k], x[-1, k], n)
        b = y[:, k] - np.linspace(y[0, k], y[-1, k], n)
        fa, fb = np.fft.rfft(a * window), np.fft.rfft(b * window)
        power = np.abs(fa)
        power[0] = 0.0
        if power.max() < 1e-9 * max(1.0, np.abs(x[:, k]).max()) * n:
            continue  # the vehicle does not move on this channel
        chosen = []
        for i in np.argsort(power)[::-1]:
            if len(chosen) == peaks or power[i] < 0.05 * power.max():
                break
            if all(abs(i - j) > 2 for j in chosen):
                chosen.append(int(i))
        for i in sorted(chosen):
            h = fb[i] / fa[i]
            out.append(GainPhase(name, float(freqs[i]), float(abs(h)), float(np.degrees(np.angle(h)))))
    return tuple(out)


def _time(x: float) -> str:
    """A time stamp for a message [s], to the sample on a clock of years (``:g`` made 3e7 + 5 s "3e+07")."""
    return f"{x:.12g}"


def align(vehicle: HeadMotion, log: io.PlatformLog, platform: StewartPlatform, vehicle_name: str = "vehicle",
          max_step_ratio: float = MAX_STEP_RATIO, max_gap_s: float | None = None):
    """The vehicle motion cropped to the overlap and the simulator pose on its grid.

    Parameters
    ----------
    vehicle : HeadMotion
    log : io.PlatformLog
    platform : StewartPlatform
        For the forward kinematics of a leg-length log.
    vehicle_name : str
        The vehicle log's name in messages.
    max_step_ratio : float
        Largest median step of the simulator log over the overlap, in vehicle steps.
    max_gap_s : float, optional
        Longest step of the simulator log over the overlap [s]; default :data:`MAX_GAP_STEPS` of its median step.

    Returns
    -------
    (HeadMotion, PoseTrajectory, Alignment)
        ``(vehicle, trajectory, alignment)``.

    Raises
    ------
    InputError
        The logs overlap by less than two vehicle steps, the overlap holds fewer than
        :data:`MIN_OVERLAP_SAMPLES` of either log's samples, or the simulator log is too coarse or has a gap.
    """
    t_v = vehicle.t
    start, end = max(t_v[0], log.t[0]), min(t_v[-1], log.t[-1])
    if end - start < 2 * vehicle.dt:
        raise InputError(f"{log.name}: expected a log overlapping {vehicle_name} in time ({_time(t_v[0])} to "
                         f"{_time(t_v[-1])} s) by two sample times ({2 * vehicle.dt:g} s) or more, got "
                         f"{_time(log.t[0])} to {_time(log.t[-1])} s")
    eps = TIME_MATCH_RTOL * vehicle.dt
    inside = (log.t >= start - eps) & (log.t <= end + eps)
    overlap = f"({_time(start)} to {_time(end)} s)"
    if inside.sum() < MIN_OVERLAP_SAMPLES:
        raise InputError(f"{log.name}: expected at least {MIN_OVERLAP_SAMPLES} samples within the overlap with "
                         f"{vehicle_name} {overlap}, got {int(inside.sum())}: too few to resample "
                         "(a log in ms, or one cut short?)")
    keep = (t_v >= start - eps) & (t_v <= end + eps)
    t = t_v[keep]
    if t.size < MIN_OVERLAP_SAMPLES:
        raise InputError(f"{vehicle_name}: expected at least {MIN_OVERLAP_SAMPLES} vehicle samples within the overlap "
                         f"with {log.name} {overlap}, got {t.size}: too few to score (a log in ms, or one cut short?)")
    # The simulator's steps over the overlap, with its samples either side (the spline's knots there).
    lo = max(int(np.searchsorted(log.t, start - eps, side="right")) - 1, 0)
    hi = min(int(np.searchsorted(log.t, end + eps, side="left")), log.t.size - 1)
    steps = np.diff(log.t[lo:hi + 1])
    median = float(np.median(steps))
    if median > max_step_ratio * vehicle.dt + eps:
        raise InputError(f"{log.name}: expected a simulator log sampled about as often as {vehicle_name}, a median "
                         f"step at most {max_step_ratio:g} x the vehicle's ({max_step_ratio * vehicle.dt:g} s), got a "
                         f"median step of {median:.6g} s: a spline would invent the motion between its samples "
                         "(max_step_ratio=, cueing score's --max-step-ratio, to score it all the same)")
    k = int(np.argmax(steps))
    longest = float(steps[k])
    limit = MAX_GAP_STEPS * median if max_gap_s is None else max_gap_s
    if longest > limit + eps:
        allowed = f"{MAX_GAP_STEPS} of its steps" if max_gap_s is None else "max_gap_s"
        raise InputError(f"{log.name}: expected no gap in the simulator log longer than {allowed} ({limit:.6g} s), "
                         f"got {longest:.6g} s from t = {_time(log.t[lo + k])} to {_time(log.t[lo + k + 1])} s: a "
                         "spline would fill it with invented motion (score the logs on either side of it, or pass "
                         "max_gap_s=, cueing score's --max-gap, to bridge it)")
    cropped = HeadMotion(t, vehicle.specific_force[keep], vehicle.angular_velocity[keep],
                         vehicle.angular_acceleration[keep])
    pose_log = log.pose if log.kind == "pose" else _forward_kinematics(platform, log)
    gaps = int(np.sum(steps > 1.5 * median))
    ratio = vehicle.dt / median
    coverage = t.size / t_v.size
    pose, resampled = _onto(t, eps, log.t, pose_log)
    span = f"{_time(start)} to {_time(end)} s, {100 * coverage:.4g} % of the vehicle log"
    if not resampled:
        note = (f"Simulator log on the vehicle's grid ({t.size} samples, {1 / vehicle.dt:g} Hz, {span}): "
                "no resampling.")
    else:
        if ratio >= 1.01:
            how = (f"decimated {ratio:.4g}x: sampled at the vehicle's times, so its motion above the vehicle's "
                   f"Nyquist frequency ({0.5 / vehicle.dt:g} Hz) is not scored")
        elif ratio <= 0.99:
            how = f"interpolated {1 / ratio:.4g}x"
        else:
            how = "interpolated at about the vehicle's rate"
        note = (f"Resampled the simulator log ({int(inside.sum())} samples at {1 / median:.4g} Hz median, "
                f"{gaps} gap(s) over 1.5 steps, longest gap {longest:.4g} s) onto the vehicle's "
                f"{1 / vehicle.dt:g}-Hz grid by cubic spline ({how}), over the overlap {span} "
                f"({t.size} samples).")
    alignment = Alignment(start_s=float(start), end_s=float(end), vehicle_samples=int(t.size),
                          simulator_samples=int(inside.sum()), simulator_rate_hz=1.0 / median, gaps=gaps,
                          longest_gap_s=longest, rate_ratio=float(ratio), vehicle_coverage=float(coverage),
                          resampled=resampled, note=note)
    return cropped, PoseTrajectory(t, pose), alignment


def _onto(t: np.ndarray, eps: float, t_log: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, bool]:
    """``values`` (logged at ``t_log``) at the times ``t``, which lie in ``t_log``'s span to ``eps`` [s], and
    whether they were resampled: the logged samples themselves when they are at ``t``, else a cubic
    spline through them (C2, so the felt specific force stays continuous), never extrapolated."""
    inside = (t_log >= t[0] - eps) & (t_log <= t[-1] + eps)
    if inside.sum() == t.size and np.allclose(t_log[inside], t, rtol=0, atol=eps):
        return values[inside], False
    # A time up to eps outside the log is the same instant as its end (the two clocks' round-off).
    grid = np.clip(t, t_log[0], t_log[-1])
    if np.abs(grid - t).max() > eps:
        raise RuntimeError(f"resampling: expected times within the log's {_time(t_log[0])} to {_time(t_log[-1])} s, "
                           f"got {_time(t[0])} to {_time(t[-1])} s (a cropping bug: the spline would extrapolate)")
    return CubicSpline(t_log, values, axis=0, extrapolate=False)(grid), True


def _seat_onto(seat, t: np.ndarray, eps: float, dt: float, max_step_ratio: float):
    """The seat command (a log's path or a SeatCommand) on the vehicle's cropped grid ``t`` [s], with its
    name and how it got there, for the report."""
    given = isinstance(seat, SeatCommand)
    if given:
        name = "seat"
        t_seat, _ = validation.time_base(seat.t, "seat.t")
        load = validation.signal(seat.load_g, t_seat.size, None, "seat.load_g")
        lateral = validation.signal(seat.lateral_g, t_seat.size, None, "seat.lateral_g")
    else:
        name = str(seat)
        logged = io.read_seat_log(seat)
        t_seat, load, lateral = logged.t, logged.load_g, logged.lateral_g
    if t_seat[0] > t[0] + eps or t_seat[-1] < t[-1] - eps:
        raise InputError(f"{name}: expected a seat log covering the scored span of the other logs, {_time(t[0])} to "
                         f"{_time(t[-1])} s, got {_time(t_seat[0])} to {_time(t_seat[-1])} s")
    step = float(t_seat[1] - t_seat[0])
    if step > max_step_ratio * dt + eps:
        raise InputError(f"{name}: expected a seat log sampled about as often as the vehicle's, a step at most "
                         f"{max_step_ratio:g} x the vehicle's ({max_step_ratio * dt:g} s), got {step:.6g} s: a spline "
                         "would invent the command between its samples (max_step_ratio=, cueing score's --max-step-ratio, "
                         "to score it all the same)")
    values, resampled = _onto(t, eps, t_seat, np.column_stack([load, lateral]))
    how = (f"resampled from {1 / step:.4g} Hz onto the vehicle's {1 / dt:g}-Hz grid by cubic spline" if resampled
           else "on the vehicle's grid")
    note = f"a SeatCommand given ({how})" if given else f"{name} (seat command log, {how})"
    return SeatCommand(t, values[:, 0], values[:, 1]), note


def _seat_pressure(seat_model: SustainedForceSeat, command: SeatCommand, from_rest: bool) -> np.ndarray:
    """The seat's pressure change on the (left, right) tuberosity [Pa], (T, 2), from rest (as
    :func:`cueing.evaluation.evaluate`) or settled at the first command."""
    t, load, lateral = command.t, command.load_g, command.lateral_g
    if from_rest:
        return seat_pressure_change(seat_model, t, load, lateral)
    # From mid-run every pilot model starts in its first sample's steady state, so the seat holds its
    # first command before the log: its lag, linear, runs first over that command held until settled
    # to 1e-12 (Tustin's pole is at most exp(-min(dt/tau, 4 tau/dt)) in size). Only its time's step matters.
    dt, tau = float(t[1] - t[0]), seat_model.time_constant
    n = math.ceil(28.0 * max(tau / dt, dt / (4.0 * tau))) + 1
    held = [np.concatenate([np.full(n, x[0]), x]) for x in (load, lateral)]
    return seat_pressure_change(seat_model, dt * np.arange(n + t.size), *held)[n:]


def _forward_kinematics(platform: StewartPlatform, log: io.PlatformLog) -> np.ndarray:
    bad = (log.legs < platform.leg_min) | (log.legs > platform.leg_max)
    if bad.any():
        k, leg = np.argwhere(bad)[0]
        raise InputError(f"{log.name}: sample at t = {log.t[k]:g} s: leg{leg + 1}_m = {log.legs[k, leg]:g} m is "
                         f"outside the stroke of {platform.name} ({platform.leg_min:g} to {platform.leg_max:g} m)")
    return platform.forward_kinematics(log.legs)


def score_logs(vehicle_file, simulator_file, platform="hexapod-1.2m", head_position=DEFAULT_HEAD_POSITION,
               pilot: Pilot | None = None, weights: CostWeights | None = None,
               platform_at_rest: bool = False, seat=None, seat_model: SustainedForceSeat | None = None,
               max_step_ratio: float = MAX_STEP_RATIO, max_gap_s: float | None = None) -> LogScore:
    """Score a simulator run from its logs.

    Parameters
    ----------
    vehicle_file : path
        Motion CSV log of the vehicle at the pilot's head (:func:`cueing.io.read_motion` layout).
    simulator_file : path
        Platform pose log or leg-length log of the simulator (:func:`cueing.io.read_platform_log`).
        Its median step over the overlap is at most ``max_step_ratio`` vehicle steps and none of its steps
        longer than ``max_gap_s``; finer, it is sampled at the vehicle's times (the report says by how much).
    platform : str, path or StewartPlatform
    head_position : array_like, shape (3,)
        The pilot's head in the platform frame [m].
    pilot, weights : optional
        The pilot model and the cost weights (defaults as :func:`cueing.evaluation.evaluate`).
    platform_at_rest : bool
        True: the platform was at rest at its first logged pose before the log began (a log from
        the filter's engagement), so the simulator's pilot starts from that rest, as
        :func:`cueing.evaluation.evaluate` starts it
        (:func:`cueing.evaluation.simulator_perception`), and the seat from idle; the first commands are
        then scored as a change from rest. False (default): both pilots start in the steady state of
        their first logged samples (and the seat settled at its first command), right for a log that
        starts in mid-run (a simulator that reproduces the vehicle then scores zero) but, for a log
        from engagement, a first command that already moves is taken as felt forever.
    seat : path or SeatCommand, optional
        The sustained-force seat's command (:func:`cueing.io.read_seat_log` layout; load and lateral
        force [g]), covering the overlap of the other two logs: its pressure change
        (:func:`cueing.evaluation.seat_pressure_change`) enters the seat channels as in
        :func:`cueing.evaluation.evaluate`. None (default): the seat is scored as idle, and the report says so.
    seat_model : SustainedForceSeat, optional
        The seat that ran the command; default ``SustainedForceSeat()``, the seed's, as the washouts'.
    max_step_ratio : float
        Largest median step of the simulator and seat logs, in vehicle steps (default
        :data:`MAX_STEP_RATIO`): between coarser samples the spline invents the motion.
    max_gap_s : float, optional
        Longest step of the simulator log over the overlap [s] (default :data:`MAX_GAP_STEPS` of its
        median step): a longer gap is filled by the spline with invented motion.

    Raises
    ------
    InputError
        A file is malformed, the logs hardly overlap, a log is too coarse or has a gap, or an argument is
        not what is documented: the message names the file or the argument.
    """
    if not isinstance(platform, StewartPlatform):
        platform = load_platform(platform)
    head = validation.signal(head_position, 3, None, "head_position")
    if seat_model is None:
        seat_model = SustainedForceSeat()
    elif not isinstance(seat_model, SustainedForceSeat):
        raise InputError(f"seat_model: expected a SustainedForceSeat or None, got {type(seat_model).__name__}")
    if not (seat is None or isinstance(seat, (SeatCommand, str, os.PathLike))):
        raise InputError(f"seat: expected a seat log's path, a SeatCommand or None, got {type(seat).__name__}")
    max_step_ratio = validation.positive(max_step_ratio, "max_step_ratio")
    if max_gap_s is not None:
        max_gap_s = validation.positive(max_gap_s, "max_gap_s")
    vehicle_full = io.read_motion(vehicle_file)
    log = io.read_platform_log(simulator_file)
    vehicle, trajectory, alignment = align(vehicle_full, log, platform, str(vehicle_file), max_step_ratio, max_gap_s)
    seat_command, seat_pressure, seat_note = None, None, SEAT_IDLE
    if seat is not None:
        seat_command, seat_note = _seat_onto(seat, vehicle.t, TIME_MATCH_RTOL * vehicle_full.dt, vehicle_full.dt,
                                             max_step_ratio)
        seat_pressure = _seat_pressure(seat_model, seat_command, platform_at_rest)
    felt = felt_motion(trajectory, head)
    pilot = Pilot() if pilot is None else pilot
    vehicle_perception = pilot.perceive(vehicle)
    # By default both from their first samples, not the simulator from the platform's rest as in
    # evaluate(): a log may start in mid-run, and a simulator that reproduces the vehicle must score zero.
    simulator = (simulator_perception(pilot, felt, trajectory, seat_pressure=seat_pressure) if platform_at_rest
                 else pilot.perceive(felt, seat_pressure=seat_pressure))
    cost = PerceptionError(pilot, weights)(vehicle_perception, simulator)
    evaluation = Evaluation(cost=cost, envelope=platform.check(trajectory), trajectory=trajectory, felt=felt,
                            vehicle=vehicle_perception, simulator=simulator, seat_pressure=seat_pressure,
                            seat_command=seat_command)
    return LogScore(evaluation=evaluation, alignment=alignment, delay=estimate_delay(vehicle, felt),
                    gain_phase=dominant_gain_phase(vehicle, felt), platform_name=platform.name,
                    vehicle_file=str(vehicle_file), simulator_file=str(simulator_file), simulator_kind=log.kind,
                    platform_at_rest=bool(platform_at_rest),
                    seat_file=None if seat is None or isinstance(seat, SeatCommand) else str(seat),
                    seat_note=seat_note)


#: The files :func:`write_report` writes in its directory.
REPORT_FILES = ("report.md", "perception.png", "legs.png")


def write_report(score: LogScore, out_dir, platform) -> Path:
    """``report.md`` with the figures (perception, legs) in ``out_dir`` (:data:`REPORT_FILES`);
    returns the report's path."""
    from cueing import plots

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not isinstance(platform, StewartPlatform):
        platform = load_platform(platform)
    plots.perception_figure(score.evaluation, out / "perception.png", "Perception, vehicle vs simulator (from logs)")
    plots.legs_figure(score.evaluation, platform, out / "legs.png")
    text = ["# Cueing score from logs", "", "```", score.table(), "```", "",
            "![perception per channel](perception.png)", "", "![legs against their stroke](legs.png)", "",
            "Errors are in units of each channel's perception threshold (Gum 1973 models); the total is the "
            "weighted sum of the mean squares. Delay: the lag maximising the mean correlation coefficient "
            "of the moving motion channels' differences, felt against vehicle."]
    path = out / "report.md"
    path.write_text(plots.printable("\n".join(text) + "\n"), encoding="utf-8")
    return path
