"""Generation time of each built-in JSBSim maneuver (load, trim and fly; no cache)."""

from __future__ import annotations

import time

from timing import Result

from cueing.maneuvers import flights


def run() -> list[Result]:
    results = []
    for flight in flights.FLIGHTS:
        start = time.perf_counter()
        record = flights.fly(flight)
        elapsed = time.perf_counter() - start
        results.append(Result(f"fly {flight.name} ({flight.duration_s:g} s @ 100 Hz)", elapsed * 1e3, "ms",
                              detail=f"peak load {record.load_factor.max():.2f} g"))
    return results
