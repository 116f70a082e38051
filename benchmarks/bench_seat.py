"""Speed and accuracy of the pneumatic sustained-force seat (platforms/seat.py)."""

from __future__ import annotations

import numpy as np

from timing import Result, durations_s, summary


def run() -> list[Result]:
    from platforms.seat import SustainedForceSeat

    seat = SustainedForceSeat()
    t = np.arange(6000) * 0.01                       # 60 s at 100 Hz
    load = 1.0 + 1.5 * (np.sin(0.5 * t) > 0) + 0.3 * np.sin(5 * t)
    lateral = 0.1 * np.sin(t)
    out = []

    d = durations_s(lambda: seat.simulate(t, load, lateral), repeat=10, warmup=2)
    out.append(Result("SustainedForceSeat.simulate 60 s @ 100 Hz", float(np.median(d) * 1e3), "ms",
                      target=1000.0, detail=summary(d, 1e3)))

    d = durations_s(lambda: seat.allocate(load, lateral), repeat=50)
    out.append(Result("SustainedForceSeat.allocate 6000 samples", float(np.median(d) * 1e3), "ms",
                      detail=summary(d, 1e3)))

    # integration error of the default 10 ms sub-step against a 0.1 ms reference
    fine = seat.simulate(t[:2000], load[:2000], lateral[:2000], max_step=1e-4)
    coarse = seat.simulate(t[:2000], load[:2000], lateral[:2000])
    err = np.abs(coarse.tuberosity_pressure - fine.tuberosity_pressure)
    out.append(Result("simulate tuberosity-pressure error vs 0.1 ms steps (max)", float(err.max()), "Pa",
                      detail=f"rms {np.sqrt(np.mean(err ** 2)):.3g} Pa; 1 g = {seat.params.tuberosity_pressure_1g:.0f} Pa"))

    # small-step time constant, nonlinear vs linear
    ts = np.arange(0.0, 1.2, 1e-3)
    r = seat.simulate(ts, np.where(ts >= 0.1, 1.02, 1.0))
    y = r.tuberosity_pressure
    f = (y - y[100]) / (y[-1] - y[100])
    tau = float(np.interp(1 - np.exp(-1), f[100:], ts[100:]) - ts[100])
    out.append(Result("small-step (1 -> 1.02 g) 63 % time / linear tau", tau / seat.time_constant, "ratio",
                      detail=f"nonlinear {tau * 1e3:.2f} ms, linear {seat.time_constant * 1e3:.2f} ms"))
    return out
