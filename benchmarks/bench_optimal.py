"""Offline optimum: solve time of a 60-s JSBSim maneuver in 6 DOF (target <= 20 s) and the cost
ratio cost(filter) / cost(optimum) per maneuver for the default classical washout and the MPC.

The 60-s solve uses the default grid (0.1 s) and two threads for the per-interval derivatives.
The ratio table uses a 0.2-s grid to keep the run to a few minutes: a coarser grid only makes the optimum's cost higher (a looser bound), and every
cost here is the evaluate() cost (thresholded perception) of a trajectory that passed the
platform check. BENCH_OPTIMAL_INTERVAL overrides the table's grid.
"""

import os
import time

from timing import Result

from cueing import maneuvers
from cueing.evaluation import evaluate
from cueing.washout import ClassicalWashout
from cueing.washout.optimal import optimal_motion
from platforms import load_platform

SEED = ["seed-common-lateral-force", "seed-lateral-aircraft", "seed-seat-doublet"]


def _mpc(platform):
    try:
        from cueing.washout.mpc import MPCWashout
    except ImportError:
        return None
    return MPCWashout(platform)


def run() -> list[Result]:
    platform = load_platform("hexapod-1.2m")
    results = []
    motion = maneuvers.load("jsbsim-737-turbulence")  # 60 s at 100 Hz, every channel moving
    start = time.perf_counter()
    r = optimal_motion(motion, platform, threads=2)  # the per-interval derivatives on both cores
    total = time.perf_counter() - start
    results.append(Result("optimal_motion 60 s 6 DOF (737 turbulence, 0.1-s grid)", total, "s", 20.0,
                          f"build {r.build_time_s:.2f} s, IPOPT {r.solve_time_s:.2f} s, {r.iterations} it, "
                          f"{r.attempts} attempt(s), {r.n_variables} var, {r.n_constraints} con, {r.status}"))
    interval = float(os.environ.get("BENCH_OPTIMAL_INTERVAL", "0.2"))
    mpc = _mpc(platform)
    names = [n for n in maneuvers.names() if n.startswith("jsbsim-")] + SEED
    for name in names:
        motion = maneuvers.load(name)
        start = time.perf_counter()
        try:
            opt = optimal_motion(motion, platform, interval=interval)
        except Exception as exc:  # a benchmark reports, it does not stop
            results.append(Result(f"{name}: optimum FAILED", float("nan"), "", None, str(exc)[:120]))
            continue
        elapsed = time.perf_counter() - start
        classical = evaluate(ClassicalWashout(platform=platform), motion, platform, vehicle=opt.evaluation.vehicle)
        detail = (f"optimum {opt.cost.total:.4g} (linear {opt.perception_objective:.4g}), classical "
                  f"{classical.cost.total:.4g}")
        if mpc is not None:
            m = evaluate(mpc, motion, platform, vehicle=opt.evaluation.vehicle)
            detail += f", MPC {m.cost.total:.4g} (ratio {m.cost.total / opt.cost.total:.3g}, env ok {m.envelope.ok})"
        detail += f"; solve {elapsed:.1f} s, {opt.iterations} it"
        ratio = classical.cost.total / opt.cost.total if opt.cost.total > 0 else float("inf")
        results.append(Result(f"{name}: classical / optimum", ratio, "x", None, detail))
    return results
