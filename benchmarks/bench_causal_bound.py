"""The causal MPC against its causal bound on the nine JSBSim flights: the optimum that moves as
the MPC did until the flight leaves its trim, keeps the MPC's tilt-rate rule, and knows the whole
flight from then on.

The offline optimum (the issue-7 yardstick) knows the whole maneuver: it moves before a step comes
and may tilt faster than the canal threshold. A causal filter knows nothing of what is coming
before the flight leaves its trim (:attr:`cueing.maneuvers.flights.Flight.onset_s`), and what it
did until then was its answer to the trim alone. The MPC's *causal bound*
(:func:`cueing.washout.optimal.optimal_after` with the MPC's motion and seat command and
``tilt_rate_rule=True``) is the best any filter that keeps the rule can do after the onset with
the MPC's motion before it, up to the grid and the solver's local optimum: a lower bound, not a
cost a causal filter can reach (it still knows the whole future from the onset on).

Like the offline optimum it minimises the *linear* perception error (no dead zones; every
motion's thresholded cost is at most its linear one), so it bounds the linear cost, and a filter's
thresholded cost could come below the bound's (the linear costs are in the detail). Unlike the
optimum it ends at rest but not at neutral, as a filter may: on the 737 throttle step the MPC ends
tilted 11 deg into the still sustained acceleration, and a bound held to neutral at the end was
596.5 against the MPC's 464.4.

Each row: MPC (causal, no time budget) / its causal bound, with the free optimum, the MPC / optimum
ratio of the issue's target (1.3) and bound / optimum in the detail. All on the 0.1-s grid, with the
seed's seat, by Fatrop with compiled stages (IPOPT where Fatrop fails). About 5 minutes on two cores.
"""

import time
from multiprocessing import Pool

import numpy as np
from timing import Result

from cueing import maneuvers
from cueing.errors import CueingError
from cueing.evaluation import evaluate
from cueing.maneuvers import flights
from cueing.washout.mpc import MPCWashout
from cueing.washout.optimal import optimal_after, optimal_motion

PLATFORM = "hexapod-1.2m"
INTERVAL = 0.1


def _solved(solve, *args, **options):
    """``solve(*args, **options)`` by Fatrop (compiled stages), or by IPOPT where Fatrop fails."""
    failures = []
    for solver in ("fatrop", "ipopt"):
        try:
            return solve(*args, platform=PLATFORM, interval=INTERVAL, solver=solver, compile=solver == "fatrop",
                         **options), failures
        except CueingError as error:
            failures.append(f"{solver}: {str(error)[:100]}")
    return None, failures


def _linear(evaluation) -> float:
    """The linear perception cost of an evaluation (no dead zones): what the optimum minimises and
    bounds; the thresholded cost of every motion is at most it."""
    th = np.array([evaluation.vehicle.thresholds[c][0] for c in evaluation.vehicle.names])
    error = (evaluation.simulator.linear - evaluation.vehicle.linear) / th
    return float(np.mean(error ** 2, axis=0).sum())


def _one(flight: flights.Flight) -> dict:
    motion = maneuvers.load(flight.name)
    start = time.perf_counter()
    free, failures = _solved(optimal_motion, motion)
    mpc = evaluate(MPCWashout(platform=PLATFORM, time_limit=1.0), motion)
    bound, more = _solved(optimal_after, motion, flight.onset_s, mpc.trajectory, mpc.seat_command,
                          tilt_rate_rule=True)
    k = int(round(flight.onset_s / motion.dt))
    return {"name": flight.name, "onset_s": flight.onset_s, "mpc": mpc.cost.total, "mpc_linear": _linear(mpc),
            "optimum": None if free is None else free.cost.total,
            "bound": None if bound is None else bound.cost.total,
            "bound_linear": None if bound is None else _linear(bound.evaluation),
            "mpc_end_deg": float(np.degrees(np.abs(mpc.trajectory.pose[-1, 3:5]).max())),
            "solver": None if bound is None else f"{bound.iterations} it", "failures": failures + more,
            "mpc_before_onset_m": float(np.abs(mpc.trajectory.pose[:k, :3]).max()),
            "mpc_before_onset_deg": float(np.degrees(np.abs(mpc.trajectory.pose[:k, 3:]).max())),
            "seconds": time.perf_counter() - start}


def run() -> list[Result]:
    with Pool(2) as pool:
        rows = pool.map(_one, flights.FLIGHTS, chunksize=1)
    results = []
    for row in rows:
        if row["bound"] is None or row["optimum"] is None:
            results.append(Result(f"{row['name']}: causal bound FAILED", float("nan"), "", None,
                                  "; ".join(row["failures"])))
            continue
        detail = (f"causal bound {row['bound']:.4g} (onset {row['onset_s']:g} s, {row['solver']}), optimum "
                  f"{row['optimum']:.4g}, MPC {row['mpc']:.4g} = {row['mpc'] / row['optimum']:.3g}x the optimum "
                  f"(target 1.3), bound / optimum {row['bound'] / row['optimum']:.3g}; linear costs MPC "
                  f"{row['mpc_linear']:.4g}, bound {row['bound_linear']:.4g} = {row['mpc_linear'] / row['bound_linear']:.3g}x; "
                  f"the MPC before the onset up to {1000 * row['mpc_before_onset_m']:.0f} mm and "
                  f"{row['mpc_before_onset_deg']:.2f} deg, tilted {row['mpc_end_deg']:.1f} deg at the end; "
                  f"{row['seconds']:.0f} s" + (f"; {'; '.join(row['failures'])}" if row["failures"] else ""))
        results.append(Result(f"{row['name']}: MPC / causal bound", row["mpc"] / row["bound"], "x", None, detail))
    return results
