"""OMCT: the full Objective Motion Cueing Test (10 tests x 12 frequencies) of ClassicalWashout() on
hexapod-1.2m (target <= 10 s), and what it costs per run."""

import numpy as np

from timing import Result, durations_s, summary

from cueing.scoring.omct import OMCT_FREQUENCIES, measurement_window, run_omct
from cueing.washout import ClassicalWashout


def run() -> list[Result]:
    washout = ClassicalWashout()  # hexapod-1.2m, 100 Hz
    d = durations_s(lambda: run_omct(washout), repeat=5, warmup=1)
    result = run_omct(washout)
    samples = sum(sum(measurement_window(float(w), washout.dt)[:2]) for w in OMCT_FREQUENCIES)
    touched = sum(int(result.touched_limit[t].sum()) for t in result.tests)
    at_1 = ", ".join(f"{t} {result.gain[t][5]:.2f}/{result.phase_deg[t][5]:+.0f}" for t in result.tests[:6])
    return [
        Result("run_omct(ClassicalWashout()), 10 tests x 12 freq", float(np.median(d)), "s", 10.0,
               summary(d, 1.0)
               + f"; 6 runs of {samples * washout.dt:.0f} s simulated, {touched} points touched a limit"),
        Result("  per simulated second (6 input DOFs)", float(np.median(d) / (6 * samples * washout.dt) * 1e3), "ms",
               None, f"gain/phase at 1 rad/s: {at_1}"),
    ]
