"""Score a cueing filter from its logs: the vehicle's motion and what the simulator platform did.

The simulator log (platform pose, or the six leg lengths through forward kinematics) is brought onto
the vehicle log's time base explicitly: the overlap of the two logs is kept, the simulator's pose
is resampled by a cubic spline (C2, so the felt specific force stays continuous) and the report
says what was done. Then the same pipeline as :func:`cueing.evaluation.evaluate` runs: felt motion
at the head, both perceptions, the perception error, the envelope.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from cueing import io, validation
from cueing.cost import CostWeights, PerceptionError
from cueing.errors import InputError
from cueing.evaluation import DEFAULT_HEAD_POSITION, Evaluation, simulator_perception
from cueing.felt_motion import felt_motion
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception import Pilot
from platforms import PoseTrajectory, StewartPlatform, load_platform

#: Fewest simulator samples within the overlap that a log is scored on: a cubic spline through
#: fewer invents the motion (a log in ms once left one sample in, "resampled" onto 500).
MIN_OVERLAP_SAMPLES = 4

#: Motion channels compared for the delay and the gain/phase (felt against vehicle).
MOTION_CHANNELS = ("specific_force_x", "specific_force_y", "specific_force_z",
                   "angular_velocity_x", "angular_velocity_y", "angular_velocity_z")
#: Largest delay searched [s].
MAX_DELAY_S = 2.0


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
        The simulator log's median sample rate.
    gaps : int
        Steps of the simulator log longer than 1.5 times its median step (dropped samples).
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
    """Everything :func:`score_logs` measured."""

    evaluation: Evaluation
    alignment: Alignment
    delay_s: float
    gain_phase: tuple
    platform_name: str
    vehicle_file: str
    simulator_file: str
    simulator_kind: str
    platform_at_rest: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def total_cost(self) -> float:
        return self.evaluation.cost.total

    def envelope_use(self) -> dict:
        """Peak use of each limit over the six legs, in % of the limit."""
        env = self.evaluation.envelope
        return {"stroke_pct": float(100 * np.max(env.stroke_use)), "speed_pct": float(100 * np.max(env.speed_use)),
                "acceleration_pct": float(100 * np.max(env.acceleration_use)), "violations": len(env.violations)}

    def table(self) -> str:
        start = ("the platform at rest at its first logged pose" if self.platform_at_rest
                 else "the steady state of its first logged sample, as the vehicle's")
        lines = [f"vehicle   {self.vehicle_file}", f"simulator {self.simulator_file} ({self.simulator_kind} log)",
                 self.alignment.note, f"simulator's pilot starts from {start}",
                 f"estimated simulator delay: {1e3 * self.delay_s:.0f} ms", "",
                 self.evaluation.cost.table(), ""]
        use = self.envelope_use()
        lines.append(f"envelope on {self.platform_name}: peak stroke {use['stroke_pct']:.0f} %, speed "
                     f"{use['speed_pct']:.0f} %, acceleration {use['acceleration_pct']:.0f} % of the limits, "
                     f"{use['violations']} violation(s)")
        lines.append("")
        lines.append(f"{'channel':<20} {'freq Hz':>8} {'gain':>8} {'phase deg':>10}")
        for g in self.gain_phase:
            lines.append(f"{g.channel:<20} {g.frequency_hz:8.3f} {g.gain:8.3f} {g.phase_deg:10.1f}")
        return "\n".join(lines)

    def to_json_dict(self) -> dict:
        return {
            "vehicle_file": self.vehicle_file, "simulator_file": self.simulator_file,
            "simulator_kind": self.simulator_kind, "platform": self.platform_name,
            "platform_at_rest": self.platform_at_rest,
            "delay_s": self.delay_s, "total_cost": self.total_cost,
            "alignment": vars(self.alignment), "cost": self.evaluation.cost.as_dict(),
            "envelope": self.envelope_use(),
            "gain_phase": [vars(g) for g in self.gain_phase],
        }


def _motion_matrix(motion: HeadMotion) -> np.ndarray:
    dev = motion.specific_force - np.array([0.0, 0.0, -STANDARD_GRAVITY])
    return np.column_stack([dev, motion.angular_velocity])


def estimate_delay(vehicle: HeadMotion, felt: HeadMotion, max_delay_s: float = MAX_DELAY_S) -> float:
    """Delay of the simulator's felt motion behind the vehicle's [s], to one sample.

    The lag that maximises the sum over the six motion channels of their normalised
    cross-correlations (each channel zero-mean, unit variance, so that no unit dominates),
    searched over [-max_delay_s, max_delay_s] (at most a quarter of the record).
    """
    x, y = _motion_matrix(vehicle), _motion_matrix(felt)
    n = x.shape[0]
    max_lag = min(int(round(max_delay_s / vehicle.dt)), n // 4)
    total = np.zeros(2 * max_lag + 1)
    lags = np.arange(-max_lag, max_lag + 1)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    for k in range(6):
        a, b = x[:, k] - x[:, k].mean(), y[:, k] - y[:, k].mean()
        sa, sb = a.std(), b.std()
        if sa < 1e-12 or sb < 1e-12:
            continue
        # Cross-correlation by FFT: c[lag] = sum_t a[t] b[t + lag].
        c = np.fft.irfft(np.conj(np.fft.rfft(a, size)) * np.fft.rfft(b, size), size)
        c = np.concatenate([c[size - max_lag:], c[:max_lag + 1]])
        # Unbiased: each lag averages over the samples that overlap at it, so that the peak of a
        # broad (low-frequency) correlation is not pulled toward zero lag.
        total += c / ((n - np.abs(lags)) * sa * sb)
    return float(lags[int(np.argmax(total))] * vehicle.dt)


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


def align(vehicle: HeadMotion, log: io.PlatformLog, platform: StewartPlatform, vehicle_name: str = "vehicle"):
    """The vehicle motion cropped to the overlap and the simulator pose on its grid.

    Returns ``(vehicle, trajectory, alignment)``.
    """
    t_v = vehicle.t
    start, end = max(t_v[0], log.t[0]), min(t_v[-1], log.t[-1])
    if end - start < 2 * vehicle.dt:
        raise InputError(f"{log.name}: expected a log overlapping {vehicle_name} in time ({t_v[0]:g} to "
                         f"{t_v[-1]:g} s) by two sample times ({2 * vehicle.dt:g} s) or more, got {log.t[0]:g} to "
                         f"{log.t[-1]:g} s")
    eps = 1e-9 * max(1.0, abs(end))
    inside = (log.t >= start - eps) & (log.t <= end + eps)
    if inside.sum() < MIN_OVERLAP_SAMPLES:
        raise InputError(f"{log.name}: expected at least {MIN_OVERLAP_SAMPLES} samples within the overlap with "
                         f"{vehicle_name} ({start:g} to {end:g} s), got {int(inside.sum())}: too few to resample "
                         "(a log in ms, or one cut short?)")
    keep = (t_v >= start - eps) & (t_v <= end + eps)
    t = t_v[keep]
    cropped = HeadMotion(t, vehicle.specific_force[keep], vehicle.angular_velocity[keep],
                         vehicle.angular_acceleration[keep])
    pose_log = log.pose if log.kind == "pose" else _forward_kinematics(platform, log)
    steps = np.diff(log.t)
    median = float(np.median(steps))
    gaps = int(np.sum(steps > 1.5 * median))
    same_grid = inside.sum() == t.size and np.allclose(log.t[inside], t, rtol=0, atol=1e-9)
    if same_grid:
        pose = pose_log[inside]
        note = (f"Simulator log on the vehicle's grid ({t.size} samples, {1 / vehicle.dt:g} Hz, "
                f"{start:g} to {end:g} s): no resampling.")
    else:
        pose = CubicSpline(log.t, pose_log, axis=0)(t)
        note = (f"Resampled the simulator log ({int(inside.sum())} samples at {1 / median:.4g} Hz median, "
                f"{gaps} gap(s) over 1.5 steps) onto the vehicle's {1 / vehicle.dt:g}-Hz grid by cubic spline, "
                f"over the overlap {start:g} to {end:g} s ({t.size} samples).")
    alignment = Alignment(start_s=float(start), end_s=float(end), vehicle_samples=int(t.size),
                          simulator_samples=int(inside.sum()), simulator_rate_hz=1.0 / median, gaps=gaps,
                          resampled=not same_grid, note=note)
    return cropped, PoseTrajectory(t, pose), alignment


def _forward_kinematics(platform: StewartPlatform, log: io.PlatformLog) -> np.ndarray:
    bad = (log.legs < platform.leg_min) | (log.legs > platform.leg_max)
    if bad.any():
        k, leg = np.argwhere(bad)[0]
        raise InputError(f"{log.name}: sample at t = {log.t[k]:g} s: leg{leg + 1}_m = {log.legs[k, leg]:g} m is "
                         f"outside the stroke of {platform.name} ({platform.leg_min:g} to {platform.leg_max:g} m)")
    return platform.forward_kinematics(log.legs)


def score_logs(vehicle_file, simulator_file, platform="hexapod-1.2m", head_position=DEFAULT_HEAD_POSITION,
               pilot: Pilot | None = None, weights: CostWeights | None = None,
               platform_at_rest: bool = False) -> LogScore:
    """Score a simulator run from its logs.

    Parameters
    ----------
    vehicle_file : path
        Motion CSV log of the vehicle at the pilot's head (:func:`cueing.io.read_motion` layout).
    simulator_file : path
        Platform pose log or leg-length log of the simulator (:func:`cueing.io.read_platform_log`).
    platform : str, path or StewartPlatform
    head_position : array_like, shape (3,)
        The pilot's head in the platform frame [m].
    pilot, weights : optional
        The pilot model and the cost weights (defaults as :func:`cueing.evaluation.evaluate`).
    platform_at_rest : bool
        True: the platform was at rest at its first logged pose before the log began (a log from
        the filter's engagement), so the simulator's pilot starts from that rest, as
        :func:`cueing.evaluation.evaluate` starts it
        (:func:`cueing.evaluation.simulator_perception`); the first commands are then scored as
        a change from rest. False (default): both pilots start in the steady state of their first
        logged samples, right for a log that starts in mid-run (a simulator that reproduces the
        vehicle then scores zero) but, for a log from engagement, a first command that already
        moves is taken as felt forever.
    """
    if not isinstance(platform, StewartPlatform):
        platform = load_platform(platform)
    head = validation.signal(head_position, 3, None, "head_position")
    vehicle_full = io.read_motion(vehicle_file)
    log = io.read_platform_log(simulator_file)
    vehicle, trajectory, alignment = align(vehicle_full, log, platform, str(vehicle_file))
    felt = felt_motion(trajectory, head)
    pilot = Pilot() if pilot is None else pilot
    vehicle_perception = pilot.perceive(vehicle)
    # By default both from their first samples, not the simulator from the platform's rest as in
    # evaluate(): a log may start in mid-run, and a simulator that reproduces the vehicle must score zero.
    simulator = simulator_perception(pilot, felt, trajectory) if platform_at_rest else pilot.perceive(felt)
    cost = PerceptionError(pilot, weights)(vehicle_perception, simulator)
    evaluation = Evaluation(cost=cost, envelope=platform.check(trajectory), trajectory=trajectory, felt=felt,
                            vehicle=vehicle_perception, simulator=simulator, seat_pressure=None)
    return LogScore(evaluation=evaluation, alignment=alignment, delay_s=estimate_delay(vehicle, felt),
                    gain_phase=dominant_gain_phase(vehicle, felt), platform_name=platform.name,
                    vehicle_file=str(vehicle_file), simulator_file=str(simulator_file), simulator_kind=log.kind,
                    platform_at_rest=bool(platform_at_rest))


def write_report(score: LogScore, out_dir, platform) -> Path:
    """``report.md`` with the figures (perception, legs) in ``out_dir``; returns the report's path."""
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
            "weighted sum of the mean squares. Delay: the lag maximising the summed normalised "
            "cross-correlation of the six motion channels, felt against vehicle."]
    path = out / "report.md"
    path.write_text("\n".join(text) + "\n", encoding="utf-8")
    return path
