"""Speed of the safety limiter (cueing.washout.limiter.SafetyLimiter.step) on hexapod-1.2m at 100 Hz.

Targets (issue 4): ``step()`` well under 30 us when transparent and under about 100 us when
limiting (medians). Each call is timed on its own along a sequence, so the p99 shows the slow
samples (more Newton steps in the forward kinematics, or the interpreter's own hiccups).

Cases: transparent (a smooth trajectory at a third of the excursions: no sample limited);
limiting (random jumps of up to 0.5 m / 0.6 rad every sample: every sample limited, forward
kinematics on every sample); holding (a request far outside, after the legs reached their stroke
ends: limited, the forward kinematics converges at once).

``run()`` on whole 6000-sample (60 s) trajectories, from reset: the smooth one (transparent: one
vectorised pass, no step(); target 3 ms, as the whole evaluation pipeline has 20 ms),
the same with a 3-cm surge step at 30 s (a clipping burst of a dozen samples, stepped), and, for
reference, the plain step() loop on the smooth one that run() used to be.
"""

from __future__ import annotations

import time

import numpy as np
import timing

from cueing.washout.limiter import SafetyLimiter
from platforms.loading import load_platform

DT = 0.01
T = 6000


def _per_call_us(limiter: SafetyLimiter, poses: np.ndarray) -> tuple[np.ndarray, int]:
    """Duration [us] of each step() along ``poses`` (after a reset and a short warm-up)."""
    limiter.reset()
    for row in poses[:50]:
        limiter.step(row)
    limiter.reset()
    out = np.empty(len(poses))
    clock = time.perf_counter
    step = limiter.step
    for k, row in enumerate(poses):
        start = clock()
        step(row)
        out[k] = clock() - start
    return out * 1e6, limiter.limited_count


def _result(name: str, d_us: np.ndarray, limited: int, target: float | None) -> timing.Result:
    return timing.Result(name, float(np.median(d_us)), "us", target=target,
                         detail=f"{timing.summary(d_us, 1.0)} us; {limited} samples limited")


def run() -> list[timing.Result]:
    platform = load_platform("hexapod-1.2m")
    limiter = SafetyLimiter(platform, DT)
    ex = platform.excursion_limits()
    amplitude = np.minimum(-ex.negative, ex.positive) / 6
    t = DT * np.arange(1, T + 1)
    freq = np.array([0.11, 0.17, 0.23, 0.13, 0.19, 0.07])
    smooth = amplitude * (1 - np.cos(2 * np.pi * np.outer(t, freq)))
    rng = np.random.default_rng(0)
    jumps = rng.uniform(-1, 1, (T, 6)) * np.array([0.5, 0.5, 0.5, 0.6, 0.6, 0.6])
    far = np.tile([2.0, 0.0, 0.0, 0.0, 0.0, 0.0], (T, 1))

    results = []
    d, n = _per_call_us(limiter, smooth)
    results.append(_result("SafetyLimiter.step transparent", d, n, target=30.0))
    d, n = _per_call_us(limiter, jumps)
    results.append(_result("SafetyLimiter.step limiting (random jumps)", d, n, target=100.0))
    d, n = _per_call_us(limiter, far)
    results.append(_result("SafetyLimiter.step limiting (held at stroke ends)", d[200:], n - 200, target=100.0))

    def whole(poses):
        def call():
            limiter.reset()
            limiter.run(poses)
        return call

    def loop():
        limiter.reset()
        for row in smooth:
            limiter.step(row)

    burst = smooth.copy()
    burst[T // 2:, 0] += 0.03
    for label, poses in (("transparent", smooth), ("with a clipping burst", burst)):
        d = timing.durations_s(whole(poses), repeat=50, warmup=3)
        results.append(timing.Result(f"SafetyLimiter.run {T} samples {label}", float(np.median(d) * 1e3), "ms",
                                     target=3.0, detail=f"{timing.summary(d, 1e3)} ms; "
                                                        f"{limiter.limited_count} samples limited"))
    d = timing.durations_s(loop, repeat=5, warmup=1)
    results.append(timing.Result(f"SafetyLimiter.step loop {T} samples transparent (reference)",
                                 float(np.median(d) * 1e3), "ms", detail=timing.summary(d, 1e3) + " ms"))
    return results
