"""MPC washout: step time at dt = 0.01 s, horizon 2 s (target median <= 2 ms, p99 <= 5 ms) and its
cost on the built-in JSBSim maneuvers against the default classical (and the optimum, if present).

Wall-clock step times on a shared 2-core machine include the other processes' preemptions; the
thread CPU time of each step (``time.thread_time``) is printed beside them to separate the two.
The ratios to the offline optimum (target <= 1.3) are computed with ``BENCH_MPC_OPTIMUM=1``.
"""

import os
import time

import numpy as np

from timing import Result, summary

from cueing import maneuvers
from cueing.evaluation import evaluate
from cueing.washout import ClassicalWashout
from cueing.washout.mpc import MPCWashout


def _step_times(washout, motion):
    f, w = motion.specific_force.tolist(), motion.angular_velocity.tolist()
    wall, cpu = [], []
    washout.reset()
    if washout.preview:
        washout.set_preview(motion)
    for k in range(len(motion)):
        c0, w0 = time.thread_time(), time.perf_counter()
        washout.step(motion.t[k], f[k], w[k])
        wall.append(time.perf_counter() - w0)
        cpu.append(time.thread_time() - c0)
    return np.array(wall), np.array(cpu)


def run() -> list[Result]:
    results = []
    washout = MPCWashout(horizon=2.0, dt=0.01, real_time=False)  # stepped as fast as it goes: no platform
    motion = maneuvers.load("jsbsim-737-turbulence")  # 60 s, every channel moving
    wall, cpu = _step_times(washout, motion)
    s = washout.stats
    detail = (f"{summary(wall, 1e3)}; cpu {summary(cpu, 1e3)}; QP {washout.n_blocks} blocks x 6 = {washout._nz} "
              f"vars, {washout._nc} rows; solved {s.solved}/{s.steps}, fallbacks {s.fallbacks}, "
              f"limiter {washout.limiter.limited_count}")
    results.append(Result("MPCWashout.step 2 s horizon, 737 turbulence (median)", float(np.median(wall) * 1e3),
                          "ms", 2.0, detail))
    results.append(Result("MPCWashout.step (p99)", float(np.percentile(wall, 99) * 1e3), "ms", 5.0,
                          f"cpu p99 {np.percentile(cpu, 99) * 1e3:.3g} ms"))
    results.append(Result("MPCWashout.step real-time factor, worst sample", float(washout.dt / wall.max()), "x", None,
                          f"target >= 2 (p99: {washout.dt / np.percentile(wall, 99):.3g}x)"))
    # With preview (look-ahead studies; its default horizon is longer), no target of its own.
    washout = MPCWashout(dt=0.01, preview=True, real_time=False)
    wall, cpu = _step_times(washout, motion)
    s = washout.stats
    results.append(Result(f"MPCWashout.step with preview, {washout.horizon:g} s horizon, 737 turbulence (median)",
                          float(np.median(wall) * 1e3), "ms", None,
                          f"{summary(wall, 1e3)}; cpu {summary(cpu, 1e3)}; {washout.n_blocks} blocks; p99 "
                          f"{np.percentile(wall, 99) * 1e3:.3g} ms; solved {s.solved}/{s.steps}, fallbacks "
                          f"{s.fallbacks}"))

    OptimalMotion = None
    if os.environ.get("BENCH_MPC_OPTIMUM"):  # minutes of IPOPT per maneuver: opt in
        try:
            from cueing.washout.optimal import OptimalMotion
        except ImportError:  # the optimum is written in parallel
            pass
    classical = ClassicalWashout()
    for name in (n for n in maneuvers.names() if n.startswith("jsbsim-")):
        motion = maneuvers.load(name)
        base = evaluate(classical, motion)
        for preview in (False, True):
            mpc = MPCWashout(preview=preview)
            result = evaluate(mpc, motion, vehicle=base.vehicle)
            ratio = result.cost.total / base.cost.total
            label = "preview" if preview else "causal"
            results.append(Result(f"MPC {label} / classical cost, {name}", ratio, "x", 1.0,
                                  f"mpc {result.cost.total:.4g}, classical {base.cost.total:.4g}, envelope "
                                  f"{'ok' if result.envelope.ok else 'VIOLATED'}, limiter "
                                  f"{mpc.limiter.limited_count}, fallbacks {mpc.stats.fallbacks}, "
                                  f"soft {mpc.stats.soft_violations}"))
        if OptimalMotion is not None:
            try:
                best = evaluate(OptimalMotion(), motion, vehicle=base.vehicle)
            except Exception as error:  # report, do not stop the table
                results.append(Result(f"optimum, {name}", float("nan"), "", None, f"failed: {error}"))
                continue
            mpc = MPCWashout(preview=True)
            result = evaluate(mpc, motion, vehicle=base.vehicle)
            results.append(Result(f"MPC preview / optimum (both with the seat), {name}", result.cost.total / best.cost.total,
                                  "x", 1.3, f"mpc {result.cost.total:.4g}, optimum {best.cost.total:.4g}"))
    return results
