"""Speed of the Stewart platform kinematics (platforms.stewart) on hexapod-1.2m.

Targets (issue 3): ``leg_lengths`` for 6000 poses <= 1 ms, forward kinematics along a 6000-sample
trajectory <= 50 ms (medians).

``leg_lengths`` is timed twice: first in a fresh process, then after forward kinematics has run.
The two agree now; they differed (1.1 vs 0.65 ms) while ``leg_lengths`` allocated ~2 MB of
temporaries per call, which glibc handed back to the OS and page-faulted in again on every call
until the process had freed a larger chunk. Keep an eye on both when changing the code.
"""

from __future__ import annotations

import numpy as np
import timing

from platforms.loading import load_platform
from platforms.trajectory import PoseTrajectory

T = 6000
DT = 0.01


def _trajectory(platform) -> np.ndarray:
    """A 60-s, 100-Hz pose trajectory using a fifth of every single-DOF excursion (all six DOF)."""
    ex = platform.excursion_limits()
    amplitude = 0.2 * np.minimum(-ex.negative, ex.positive)
    t = DT * np.arange(T)
    w = 2 * np.pi * np.array([0.11, 0.17, 0.23, 0.13, 0.19, 0.07])
    return amplitude * np.sin(np.outer(t, w) + np.arange(6))


def run() -> list[timing.Result]:
    platform = load_platform("hexapod-1.2m")
    rng = np.random.default_rng(0)
    poses = rng.uniform(-1, 1, (T, 6)) * np.array([0.06, 0.06, 0.05, 0.06, 0.06, 0.08])
    results = []

    d = timing.durations_s(lambda: platform.leg_lengths(poses), repeat=300)
    results.append(timing.Result(f"leg_lengths {T} poses (fresh process)", float(np.median(d) * 1e3), "ms",
                                 target=1.0, detail=timing.summary(d, 1e3)))

    pose = _trajectory(platform)
    lengths = platform.leg_lengths(pose)
    fk = platform.forward_kinematics(lengths)
    err = float(np.abs(fk - pose).max())
    d = timing.durations_s(lambda: platform.forward_kinematics(lengths), repeat=30)
    results.append(timing.Result(f"forward_kinematics {T}-sample trajectory", float(np.median(d) * 1e3), "ms",
                                 target=50.0, detail=f"{timing.summary(d, 1e3)}; max |FK(IK(q)) - q| = {err:.1e}"))

    d = timing.durations_s(lambda: platform.leg_lengths(poses), repeat=300)
    results.append(timing.Result(f"leg_lengths {T} poses (steady state)", float(np.median(d) * 1e3), "ms",
                                 target=1.0, detail=timing.summary(d, 1e3)))

    d = timing.durations_s(lambda: platform.jacobian(poses), repeat=100)
    results.append(timing.Result(f"jacobian {T} poses", float(np.median(d) * 1e3), "ms",
                                 detail=timing.summary(d, 1e3)))

    traj = PoseTrajectory(DT * np.arange(T), pose)
    d = timing.durations_s(lambda: platform.check(traj), repeat=50)
    results.append(timing.Result(f"check {T}-sample trajectory", float(np.median(d) * 1e3), "ms",
                                 detail=timing.summary(d, 1e3)))

    d = timing.durations_s(platform.excursion_limits, repeat=10, warmup=1)
    results.append(timing.Result("excursion_limits", float(np.median(d) * 1e3), "ms",
                                 detail=timing.summary(d, 1e3)))
    return results
