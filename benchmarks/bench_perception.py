"""Speed of the perception core: Pilot.perceive on 60 s at 100 Hz, all channels (target 5 ms median)."""

import numpy as np

from timing import Result, durations_s, summary

from cueing import STANDARD_GRAVITY, HeadMotion, Pilot


def run() -> list[Result]:
    rng = np.random.default_rng(0)
    t = np.arange(6000) * 0.01
    f = 0.3 * rng.standard_normal((t.size, 3)).cumsum(axis=0) * 0.1
    f[:, 2] -= STANDARD_GRAVITY
    w = 0.01 * rng.standard_normal((t.size, 3)).cumsum(axis=0) * 0.1
    motion = HeadMotion(t, f, w)
    results = []
    for preset in ("gum1973", "reid-nahon"):
        pilot = Pilot(preset)
        d = durations_s(lambda: pilot.perceive(motion), repeat=200)
        results.append(Result(f"Pilot({preset!r}).perceive 60 s @ 100 Hz, 9 channels", float(np.median(d) * 1e3),
                              "ms", 5.0, summary(d, 1e3)))
    pilot = Pilot()
    d = durations_s(lambda: Pilot().linear_system(), repeat=20, warmup=1)
    results.append(Result("Pilot.linear_system() build (27 states)", float(np.median(d) * 1e3), "ms", None,
                          summary(d, 1e3)))
    return results
