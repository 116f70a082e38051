"""Offline optimum: solve time of a 60-s JSBSim maneuver in 6 DOF (target <= 20 s), and the ratio
cost(filter) / cost(optimum) per maneuver for the default classical, the tuned classical (the
default ``tune()``), the MPC (causal) and the MPC with preview: the table of
:func:`cueing.tuning.optimum.ratio_table`, the same as ``cueing tune --optimum`` writes.

The 60-s solve uses the default grid (0.1 s), the default seat (the seed's sustained-force seat,
driven by the optimum too) and two threads for the per-interval derivatives, with
each solver configuration of :class:`~cueing.washout.optimal.OptimalProblem`: IPOPT (the default),
IPOPT with compiled derivatives (the compile, once per problem shape and machine, reported apart:
the library is cached on disk), Fatrop (stages of 2 intervals), and Fatrop with compiled stages
of 2 intervals (a compile of about 75 s once), through its OCP C interface (the default) and through
CasADi's ``nlpsol`` (the fallback, whose set-up is quadratic in the stages); and the last without
the seat (``seat=None``, the problem before the seat was added). The figure against the
target is build + solve for a maneuver of a length never solved before.
The table starts on a 0.2-s grid (``BENCH_OPTIMAL_INTERVAL``) and halves it while that lowers the
optimum's cost by more than 5 % or a filter is below it, down to 0.05 s (a coarser grid only makes
the optimum's cost higher, a looser bound, by up to 11x on the 737 Dutch roll); every cost is the
evaluate() cost (thresholded perception) of a trajectory that passed the platform check. The
optimum's figures are cached in ``benchmarks/results/optimum-cache.json`` (delete it to re-solve).
Targets (issue 7): MPC at most 1.3 x the optimum on the JSBSim maneuvers. How much of the MPC's
distance to the optimum is the price of not knowing the future: ``bench_causal_bound.py``.
"""

import os
import time
from pathlib import Path

from timing import Result

from cueing import maneuvers
from cueing.tuning import tune
from cueing.tuning.optimum import FILTERS, ratio_table
from cueing.washout import optimal
from cueing.washout.optimal import OptimalProblem, optimal_motion
from platforms import load_platform

CACHE = Path(__file__).resolve().parent / "results" / "optimum-cache.json"


def run() -> list[Result]:
    platform = load_platform("hexapod-1.2m")
    results = []
    motion = maneuvers.load("jsbsim-737-turbulence")  # 60 s at 100 Hz, every channel moving
    fatrop_compiled = {"solver": "fatrop", "stage_intervals": 2, "compile": True}
    configurations = {"IPOPT": {}, "IPOPT, compiled derivatives": {"compile": True},
                      "Fatrop (stages of 2 intervals, the default)": {"solver": "fatrop"},
                      "Fatrop, compiled stages of 2 intervals": fatrop_compiled,
                      "Fatrop, compiled stages of 2 intervals, through CasADi's nlpsol": fatrop_compiled | {"nlpsol": True},
                      "Fatrop, compiled stages of 2 intervals, the platform alone (no seat)": fatrop_compiled | {"seat": None}}
    for label, options in configurations.items():
        options = dict(options)
        optimal._FATROP_OCP = not options.pop("nlpsol", False)
        compile_s = 0.0
        if options.get("compile"):  # the first build compiles (or finds the cached library): apart
            start = time.perf_counter()
            OptimalProblem(len(motion), motion.dt, platform, threads=2, **options)
            compile_s = time.perf_counter() - start
        start = time.perf_counter()
        try:
            r = optimal_motion(motion, platform, threads=2, **options)  # the derivatives on both cores
        finally:
            optimal._FATROP_OCP = True
        total = time.perf_counter() - start
        results.append(Result(f"optimal_motion 60 s 6 DOF (737 turbulence, 0.1-s grid), {label}", total, "s", 20.0,
                              f"build {r.build_time_s:.2f} s, solve {r.solve_time_s:.2f} s, {r.iterations} it, "
                              f"cost {r.cost.total:.4g}, {r.attempts} attempt(s), {r.n_variables} var, "
                              f"{r.n_constraints} con, {r.status}"
                              + (f"; first build with the compile {compile_s:.1f} s" if compile_s else "")))

    tuned = tune(progress=False)
    names = list(tuned.tuning) + list(tuned.held_out)
    interval = float(os.environ.get("BENCH_OPTIMAL_INTERVAL", "0.2"))
    table = ratio_table([(n, maneuvers.load(n)) for n in names], platform, tuned.start, tuned.params,
                        interval=interval, cache=CACHE, progress=True)
    for name, entry in table.items():
        opt = entry["optimum"]
        if "cost" not in opt:
            results.append(Result(f"{name}: optimum FAILED", float("nan"), "", None, opt["error"][:120]))
            continue
        grids = " / ".join(f"{c:.4g} on {g:g} s" for g, c in opt.get("grids", []))
        detail = (f"optimum {opt['cost']:.4g} ({grids}; linear {opt['linear_objective']:.4g}, {opt.get('solver', 'ipopt')}, {opt['iterations']} it, "
                  f"{opt['solve_s']:.0f} s{', cached' if opt['from_cache'] else ''}); "
                  + ", ".join(f"{f} {entry[f]['cost']:.4g} = {entry[f]['ratio']:.3g}x"
                              + ("" if entry[f]["envelope_ok"] else " ENVELOPE") for f in FILTERS if f in entry))
        target = 1.3 if name.startswith("jsbsim-") else None
        results.append(Result(f"{name}: MPC / optimum", entry["mpc"]["ratio"], "x", target, detail))
    return results
