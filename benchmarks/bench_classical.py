"""Classical washout: ClassicalWashout.step (target p99 <= 50 us) and evaluate on 60 s @ 100 Hz (<= 20 ms)."""

import time

import numpy as np

from timing import Result, durations_s, summary

from cueing import maneuvers
from cueing.evaluation import evaluate
from cueing.washout import ClassicalParams, ClassicalWashout, TiltChannel, TranslationalChannel

#: A set of the kind a tune returns: every per-sample loop on (three stiffening channels, the
#: tilt's acceleration limit) and the tilt about the head.
_STIFF = TranslationalChannel(gain=0.6, hp_omega=0.5, hp_omega_b=0.8, stiffening_excursion=0.04)
TUNED_KIND = ClassicalParams(surge=_STIFF, sway=_STIFF, heave=_STIFF,
                             tilt=TiltChannel(gain=0.75, lp_omega=3.5, acceleration_limit=0.85, pivot=0.6))


def _step_times(washout, motion) -> np.ndarray:
    """Wall-clock time of each ``step`` [s], three passes over ``motion``: shape (3, T)."""
    f, w = motion.specific_force.tolist(), motion.angular_velocity.tolist()
    step_times = []
    for _ in range(3):
        washout.reset()
        for k in range(len(motion)):
            start = time.perf_counter()
            washout.step(motion.t[k], f[k], w[k])
            step_times.append(time.perf_counter() - start)
    return np.array(step_times).reshape(3, len(motion))


def _step_detail(step_times) -> str:
    """The times' summary, and the p99 of each sample's fastest pass: the step's own work without
    the machine's jitter (a p99 there as high as the plain one would be a slow path in the step)."""
    fastest = step_times.min(axis=0)
    return f"{summary(step_times.ravel(), 1e6)}; p99 of each sample's fastest of 3 passes {np.percentile(fastest, 99) * 1e6:.3g}"


def run() -> list[Result]:
    # Stepped as fast as it goes, with no platform: real_time=False (the rate check, 0.7 us a call, is not timed).
    washout = ClassicalWashout(real_time=False)
    motion = maneuvers.load("jsbsim-737-turbulence")  # 60 s at 100 Hz, every channel moving
    step_times = _step_times(washout, motion)
    results = [Result("ClassicalWashout.step, 737 turbulence (p99)", float(np.percentile(step_times, 99) * 1e6),
                      "us", 50.0, _step_detail(step_times))]
    tuned = ClassicalWashout(TUNED_KIND, real_time=False)
    step_times = _step_times(tuned, motion)
    results.append(Result("ClassicalWashout.step, tuned kind (stiffening, pivot, accel. limit; p99)",
                          float(np.percentile(step_times, 99) * 1e6), "us", 50.0, _step_detail(step_times)))
    d = durations_s(lambda: washout.run(motion), repeat=30)
    results.append(Result("ClassicalWashout.run, 60 s @ 100 Hz", float(np.median(d) * 1e3), "ms", None, summary(d, 1e3)))
    d = durations_s(lambda: tuned.run(motion), repeat=30)
    results.append(Result("ClassicalWashout.run, tuned kind, 60 s @ 100 Hz", float(np.median(d) * 1e3), "ms", None,
                          summary(d, 1e3)))
    d = durations_s(lambda: evaluate(washout, motion), repeat=30)
    results.append(Result("evaluate 60 s @ 100 Hz (washout..cost)", float(np.median(d) * 1e3), "ms", 20.0,
                          summary(d, 1e3)))
    vehicle = evaluate(washout, motion).vehicle
    d = durations_s(lambda: evaluate(washout, motion, vehicle=vehicle), repeat=30)
    results.append(Result("evaluate, vehicle perception cached", float(np.median(d) * 1e3), "ms", None,
                          summary(d, 1e3)))
    return results
