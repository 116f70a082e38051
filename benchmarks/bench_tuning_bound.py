"""What the classical structure can reach at all: every default maneuver tuned on its own.

Issue 6 asks one tuned parameter set to cut the perception error by 30 % on the tuning maneuvers
and 20 % on the held-out ones (mean over maneuvers of cost / cost at the defaults). This benchmark
tunes the classical washout separately for each maneuver of the default split (``BENCH_BOUND_BUDGET``
evaluations each, default 600, seed 0, same bounds and envelope constraint as ``cueing tune``): the
mean of those per-maneuver cuts bounds what any single set can reach with this structure and
search, so it separates "the search is short" from "the structure cannot". About 2 minutes on two
cores (one maneuver per process).

Measured 23 December 2026 (population 14), mean cuts tuning / held-out: 29.9 / 29.6 % at 600
evaluations each (1 min 22 s), 30.9 / 35.1 % at 2400 (5 min 39 s). Alone, the c172x roll into turn
and the F-16 pull-up gain 1 % (the tuned classical is within 5 % of their offline optimum: their
cost is the sustained load no platform holds), the canal impulse 2-3 %, the seat doublet 5 %. So
issue 6's 30 % on the tuning set is at the mean of each maneuver's own best, which one shared set
cannot reach.
"""

import concurrent.futures
import os

import numpy as np

from timing import Result

from cueing.tuning import tune
from cueing.tuning.driver import DEFAULT_HELD_OUT, DEFAULT_TUNING


def _alone(task):
    name, budget = task
    r = tune([name], held_out=[], budget=budget, workers=1, progress=False)
    return name, r.objective_after, r.feasible


def run() -> list[Result]:
    budget = int(os.environ.get("BENCH_BOUND_BUDGET", "600"))
    names = list(DEFAULT_TUNING) + list(DEFAULT_HELD_OUT)
    with concurrent.futures.ProcessPoolExecutor(os.cpu_count() or 1) as pool:
        alone = {n: (ratio, ok) for n, ratio, ok in pool.map(_alone, [(n, budget) for n in names])}
    rows = []
    for label, subset, target in (("tuning", DEFAULT_TUNING, 0.70), ("held-out", DEFAULT_HELD_OUT, 0.80)):
        ratios = [alone[n][0] for n in subset]
        per = ", ".join(f"{n} {100 * (1 - alone[n][0]):.0f} %" for n in subset)
        rows.append(Result(f"{label}: each maneuver tuned alone, cost after / before (mean)", float(np.mean(ratios)),
                           "", target, f"{budget} evaluations each, all feasible {all(alone[n][1] for n in subset)}; "
                           f"cuts: {per}"))
    return rows
