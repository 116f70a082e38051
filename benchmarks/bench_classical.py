"""Classical washout: ClassicalWashout.step (target p99 <= 50 us) and evaluate on 60 s @ 100 Hz (<= 20 ms)."""

import time

import numpy as np

from timing import Result, durations_s, summary

from cueing import maneuvers
from cueing.evaluation import evaluate
from cueing.washout import ClassicalWashout


def run() -> list[Result]:
    washout = ClassicalWashout()
    motion = maneuvers.load("jsbsim-737-turbulence")  # 60 s at 100 Hz, every channel moving
    f, w = motion.specific_force.tolist(), motion.angular_velocity.tolist()
    step_times = []
    for _ in range(3):
        washout.reset()
        for k in range(len(motion)):
            start = time.perf_counter()
            washout.step(motion.t[k], f[k], w[k])
            step_times.append(time.perf_counter() - start)
    step_times = np.array(step_times)
    results = [Result("ClassicalWashout.step, 737 turbulence (p99)", float(np.percentile(step_times, 99) * 1e6),
                      "us", 50.0, summary(step_times, 1e6))]
    d = durations_s(lambda: washout.run(motion), repeat=30)
    results.append(Result("ClassicalWashout.run, 60 s @ 100 Hz", float(np.median(d) * 1e3), "ms", None, summary(d, 1e3)))
    d = durations_s(lambda: evaluate(washout, motion), repeat=30)
    results.append(Result("evaluate 60 s @ 100 Hz (washout..cost)", float(np.median(d) * 1e3), "ms", 20.0,
                          summary(d, 1e3)))
    vehicle = evaluate(washout, motion).vehicle
    d = durations_s(lambda: evaluate(washout, motion, vehicle=vehicle), repeat=30)
    results.append(Result("evaluate, vehicle perception cached", float(np.median(d) * 1e3), "ms", None,
                          summary(d, 1e3)))
    return results
