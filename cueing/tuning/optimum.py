"""Every filter against the offline optimum: ``cost(filter) / cost(optimum)`` per maneuver.

The offline optimum (:func:`cueing.washout.optimal.optimal_motion`) knows the whole maneuver and is
the best any filter can do on the platform, so the ratio says how much of what a filter loses is
the filter's and how much is the platform's: a ratio near 1 means no filter can do much better
there; a large ratio is headroom. Filters compared (each scored by :func:`cueing.evaluation.evaluate`
on the same vehicle perception as the optimum):

- ``default classical``: the classical washout with the parameters a tune started from (the
  defaults after an MPC tune);
- ``tuned classical``: with the tuned parameters (after a classical tune);
- ``mpc``: :class:`~cueing.washout.mpc.MPCWashout` with its defaults (or the weights an MPC tune
  started from; causal: the vehicle predicted over the horizon from the current sample), but no
  wall-clock budget per solve (:data:`MPC_TIME_LIMIT`);
- ``tuned mpc``: with the tuned weights (after an MPC tune);
- ``mpc preview``: the MPC of the ``mpc`` column with the known future of the maneuver over its horizon.

The optimum is solved with Fatrop, or IPOPT where Fatrop fails (:data:`SOLVERS`). Caveats, stated
in the table: the optimum is solved on a coarse grid (``interval``, default 0.2 s), then on half
the interval while that lowers its cost by more than :data:`GRID_TOLERANCE` or a filter still costs
less, down to :data:`FINEST_INTERVAL` (its trajectory checked at every sample on every grid). A
coarse grid can be a much looser bound, by how much depends on the maneuver: measured (Fatrop), the
c172x Dutch roll 72.1 / 71.3 / 71.0 and the 737 speed brake 93.8 / 93.1 / 92.9 on 0.2 / 0.1 / 0.05-s grids,
but the 737 turbulence 143.4 / 104.7 and the c172x turbulence 326.5 / 215.9 on 0.2 / 0.1 s, and the
737 Dutch roll 16.97 / 4.69 / 1.54. What a finer grid buys is mostly high-frequency motion the
perception models rate as nearly free: on the 737 Dutch roll on 0.05 s the optimum's surge, pitch
and yaw accelerations have their median power at 6-7 Hz (rms 0.74 m/s^2, 0.71 and 0.66 rad/s^2;
the MPC's 0.09 m/s^2, 0.03 and 0.11 rad/s^2), inside every leg limit. It is the bound of the stated
problem (no bandwidth or effort limit beyond the legs'), not of a motion a pilot would accept;
a ratio to it says as much about the models' blind spot above a few hertz as about the filter. The
optimum minimises the linear perception error while the table scores the thresholded one, and it
is a local solution; a ratio still below 1 is flagged, not hidden. The optimum drives the same
sustained-force seat as the filters (the seed's, their default; :class:`~cueing.washout.optimal.OptimalProblem`'s
``seat``).

The optimum's figures are cached in a JSON file keyed by the maneuver's data, the platform, the
seat, the pilot model, the code of the scoring rule and of the optimum (:data:`SCORING_MODULES`)
and the grid, written after every maneuver, so an interrupted or repeated
``cueing tune --optimum`` does not solve again what it has solved.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np

from cueing.errors import CueingError
from cueing.tuning.workers import start_worker

#: Grid of the optimum in the ratio table [s], the first of the refinement (coarser than the
#: solver's default 0.1 s: about 4x faster, and a coarser grid only loosens the bound).
DEFAULT_INTERVAL = 0.2
#: The refinement halves the grid while that lowers the optimum's cost by more than this share (or
#: a filter still costs less than it), down to :data:`FINEST_INTERVAL`.
GRID_TOLERANCE = 0.05
#: Finest grid of the refinement [s] (5 samples at 100 Hz).
FINEST_INTERVAL = 0.05

#: OSQP time budget per MPC sample in the table [s]: far above any solve, so the figures are those
#: of the MPC's formulation, the same on a loaded machine (OSQP's limit is wall-clock); the
#: real-time budget is measured by ``benchmarks/bench_mpc.py``.
MPC_TIME_LIMIT = 1.0

FILTERS = ("default classical", "tuned classical", "mpc", "tuned mpc", "mpc preview")

#: Solvers tried for the optimum, in order: Fatrop first (its Riccati recursion is several times
#: faster on the long sustained maneuvers: the 737 roll into turn on the 0.2-s grid in 56 s and
#: 177 iterations against IPOPT's 279 s and 685), IPOPT if it fails. The same problem and tolerance.
SOLVERS = ("fatrop", "ipopt")


def _platform_key(platform) -> str:
    return "|".join(str(v) for v in (platform.name, platform.leg_min, platform.leg_max, platform.leg_speed_max,
                                      platform.leg_accel_max))


#: The modules whose code the cached optimum's figures come from: the problem and its solvers, the
#: scoring rule (the cost, the evaluation, the felt motion, every sensor model) and the platform's
#: and seat's models. Their source is part of the cache key, so figures computed by other code (a
#: changed scoring rule, say) are not read; an edit that changes no number costs one more solve.
SCORING_MODULES = ("cueing.washout.optimal", "cueing.washout.fatrop_ocp", "cueing.cost", "cueing.evaluation",
                   "cueing.felt_motion", "cueing.perception", "platforms.stewart", "platforms.seat")


def _module_sources(names) -> list:
    """The source files of the modules ``names``, every ``.py`` file of a package (sorted)."""
    import importlib.util

    files = []
    for name in names:
        spec = importlib.util.find_spec(name)
        origin = Path(spec.origin)
        files += sorted(origin.parent.glob("*.py")) if spec.submodule_search_locations else [origin]
    return files


def _model_key() -> str:
    """A short hash of what the table's costs depend on besides the maneuver, the platform and the
    grid: the pilot's parameters, the cost's weights and the seat's parameters (all defaults here)
    and the code of :data:`SCORING_MODULES`, so a cache written under another sensor model or
    scoring rule is not read."""
    from cueing.cost import CostWeights
    from cueing.perception import PilotParams
    from platforms import SustainedForceSeat

    text = "|".join(repr(x) for x in (PilotParams(), CostWeights(), SustainedForceSeat().params))
    h = hashlib.sha256(text.encode())
    for path in _module_sources(SCORING_MODULES):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def _one(task) -> dict:
    """Solve one maneuver's optimum (or take it from the cache) and score the filters on it."""
    from cueing.evaluation import evaluate
    from cueing.perception import Pilot
    from cueing.washout import ClassicalParams, ClassicalWashout
    from cueing.washout.mpc import MPCWashout, MPCWeights

    name, motion, platform, (kind, start), tuned, interval, cached, refine = task
    entry = {"maneuver": name}
    vehicle = Pilot().perceive(motion)
    entry["optimum"] = _solve(motion, platform, interval, vehicle, cached)
    entry["solves"] = [entry["optimum"]]
    if "cost" not in entry["optimum"]:
        return entry
    classical = ClassicalParams.from_dict(start) if kind == "classical" else ClassicalParams()
    weights = MPCWeights.from_dict(start) if kind == "mpc" else MPCWeights()
    washouts = {"default classical": ClassicalWashout(classical, platform, motion.dt),
                "mpc": MPCWashout(platform, dt=motion.dt, weights=weights, time_limit=MPC_TIME_LIMIT),
                "mpc preview": MPCWashout(platform, dt=motion.dt, weights=weights, preview=True,
                                          time_limit=MPC_TIME_LIMIT)}
    if tuned is not None and kind == "classical":
        washouts["tuned classical"] = ClassicalWashout(ClassicalParams.from_dict(tuned), platform, motion.dt)
    elif tuned is not None:
        washouts["tuned mpc"] = MPCWashout(platform, dt=motion.dt, weights=MPCWeights.from_dict(tuned),
                                           time_limit=MPC_TIME_LIMIT)
    starts = {}  # the filters' motions inside the envelope: start points for the optimum
    for label in FILTERS:
        if label not in washouts:
            continue
        ev = evaluate(washouts[label], motion, platform, vehicle=vehicle)
        entry[label] = {"cost": float(ev.cost.total), "envelope_ok": bool(ev.envelope.ok)}
        if ev.envelope.ok:
            starts[label] = (ev.trajectory, ev.seat_command)
    _ratios(entry)
    if refine is not None:
        _refine(entry, motion, platform, vehicle, interval, refine, starts)
        _ratios(entry)
    return entry


def _refine(entry: dict, motion, platform, vehicle, interval: float, cached: dict, starts: dict | None = None) -> None:
    """Halve the optimum's grid while that lowers its cost by more than GRID_TOLERANCE or a filter
    still costs less than it (a grid too coarse to follow the maneuver, or a local optimum), down
    to FINEST_INTERVAL; keep the lowest cost. If a filter still costs less, solve once more on the
    grid of the lowest cost from that filter's motion and seat command (``starts``, label ->
    (trajectory, seat command)): on a grid fine enough for that motion, a local optimum near it
    costs at most about what the filter does (the seed's seat doublet on 0.1 s, measured: IPOPT
    from the MPC with preview's motion 2568, the MPC 2621, Fatrop from rest 2676); on a grid too
    coarse for it, the solver finds what it finds from rest. ``entry["optimum"]`` becomes the lowest-cost solve, with ``coarse`` (the
    first solve), ``grids`` ([grid, cost] of every solve from rest) and, after a solve from a
    filter, ``warm_start`` ([filter, grid, cost]); ``entry["solves"]`` lists them all (for the
    cache)."""
    first = best = entry["optimum"]
    lowest = min(entry[f]["cost"] for f in FILTERS if f in entry)
    previous = first["cost"]
    for grid in _finer_grids(interval):
        finer = _solve(motion, platform, grid, vehicle, cached.get(grid))
        if "cost" not in finer:
            break
        entry["solves"].append(finer)
        if finer["cost"] < best["cost"]:
            best = finer
        if finer["cost"] >= previous * (1 - GRID_TOLERANCE) and lowest >= best["cost"]:
            break
        previous = finer["cost"]
    below = [f for f in FILTERS if f in entry and f in (starts or {}) and entry[f]["cost"] < best["cost"]]
    if below:
        label = min(below, key=lambda f: entry[f]["cost"])
        suffix = f"{best['grid_s']}|from {_start_digest(*starts[label])}"
        warm = _solve(motion, platform, best["grid_s"], vehicle, cached.get(suffix), start=starts[label])
        if "cost" in warm:
            warm.update(start=label, cache_suffix=suffix)
            entry["solves"].append(warm)
            if warm["cost"] < best["cost"]:
                best = warm
    best = dict(best, grids=[[s["grid_s"], s["cost"]] for s in entry["solves"] if "start" not in s])
    best.update({"warm_start": [s["start"], s["grid_s"], s["cost"]] for s in entry["solves"] if "start" in s})
    if best["grid_s"] != first["grid_s"]:
        best["coarse"] = first
    entry["optimum"] = best


def _finer_grids(interval: float) -> list[float]:
    """The grids of the refinement after ``interval``: halved down to FINEST_INTERVAL [s]."""
    grids = [interval / 2]
    while grids[-1] >= FINEST_INTERVAL * (1 - 1e-9):
        grids.append(grids[-1] / 2)
    return grids[:-1]


def _ratios(entry: dict) -> None:
    opt = entry["optimum"]["cost"]
    for f in FILTERS:
        if f in entry:
            entry[f]["ratio"] = entry[f]["cost"] / opt if opt > 0 else float("inf")


def _start_digest(trajectory, seat_command) -> str:
    """A short hash of a start point (a filter's motion and seat command), for the cache key."""
    digest = hashlib.sha256(np.ascontiguousarray(trajectory.pose).tobytes())
    if seat_command is not None:
        digest.update(np.ascontiguousarray([seat_command.load_g, seat_command.lateral_g]).tobytes())
    return digest.hexdigest()[:16]


def _solve(motion, platform, interval, vehicle, cached, start=None) -> dict:
    """The optimum's figures on one grid (from the cache when there), from neutral at rest or from
    ``start`` (a trajectory and seat command)."""
    from cueing.evaluation import evaluate
    from cueing.washout.optimal import OptimalMotion, optimal_motion

    if cached is not None and "cost" in cached:
        return dict(cached, from_cache=True, grid_s=interval)
    started = time.perf_counter()
    failures = []
    for solver in SOLVERS:
        try:
            if start is None:
                optimal = OptimalMotion(platform, interval=interval, solver=solver)
                best = evaluate(optimal, motion, platform, vehicle=vehicle)
                result = optimal.last_result
            else:
                result = optimal_motion(motion, platform, interval=interval, solver=solver, initial=start[0],
                                        initial_seat=start[1])
                best = result.evaluation
        except CueingError as error:
            failures.append(f"{solver}: {type(error).__name__}: {str(error)[:200]}")
            continue
        return {"cost": float(best.cost.total), "linear_objective": float(result.perception_objective),
                "status": result.status, "iterations": int(result.iterations), "solver": solver,
                "solve_s": round(time.perf_counter() - started, 2), "interval_s": result.interval,
                "grid_s": interval, "from_cache": False, "failed_first": failures or None}
    return {"error": "; ".join(failures), "interval_s": interval}


def ratio_table(maneuvers, platform, start, tuned=None, *, interval: float = DEFAULT_INTERVAL, cache=None,
                workers: int | None = None, progress=True, refine: bool = True) -> dict:
    """``{maneuver: {"optimum": {...}, filter: {"cost", "ratio", "envelope_ok"}}}`` for each maneuver.

    Parameters
    ----------
    maneuvers : list of (str, HeadMotion)
    platform : StewartPlatform
    start, tuned : ClassicalParams or MPCWeights
        The parameters a tune started from and the tuned ones (``tuned`` may be None), both of
        one filter: the classical washout's or the MPC's weights.
    interval : float
        The optimum's grid [s].
    cache : path, optional
        JSON file of the optimum's figures, read and updated.
    workers : int, optional
        Processes, one maneuver each (default: every core, at most the maneuvers).
    progress : bool
        One line per finished maneuver on stderr.
    refine : bool
        Solve again on half the interval while that lowers the optimum's cost by more than
        :data:`GRID_TOLERANCE` or a filter costs less than it (the grid too coarse for the
        maneuver: the 737 Dutch roll's optimum is 16.97 on 0.2 s, 1.54 on 0.05 s), down to
        :data:`FINEST_INTERVAL`; keep the lowest cost (``optimum["coarse"]`` keeps the first solve,
        ``optimum["grids"]`` every grid and cost).

    Notes
    -----
    The solves dominate: from a few seconds (seed maneuvers) to minutes (a sustained turn on the
    0.2-s grid) per maneuver; with the refinement 19.7 minutes for the 16 built-in maneuvers on
    two cores (measured with Fatrop through its OCP interface and the seat; the seed's seat
    doublet alone 8.4 minutes, by IPOPT on the 0.05-s grid where Fatrop failed, the c172x roll
    into turn 5.5 minutes, 884 iterations).
    """
    from cueing.tuning.driver import _motion_hash

    cache_path = Path(cache) if cache is not None else None
    stored = {}
    if cache_path is not None and cache_path.exists():
        try:
            stored = json.loads(cache_path.read_text())
        except (OSError, ValueError):
            stored = {}  # an unreadable cache is only a slower run
    hashes = {name: _motion_hash(m) for name, m in maneuvers}

    model = _model_key()

    def key(name, grid):
        # "seat": the optimum drives the seed's seat (the filters' default); entries without it
        # (before the optimum had a seat) or under another pilot model are not read.
        return f"{hashes[name]}|{_platform_key(platform)}|{model}|seat|{grid}"

    from cueing.tuning.space import family_of

    kind = family_of(start).name
    if tuned is not None and family_of(tuned).name != kind:
        raise CueingError(f"tuned: expected parameters of the {kind} washout, as start, got {type(tuned).__name__}")
    start_d = (kind, start.to_dict())
    tuned_d = None if tuned is None else tuned.to_dict()
    def warm_starts(name):
        """The cached solves of ``name`` from a filter's start point, by their key's suffix."""
        prefix = key(name, "")
        return {k[len(prefix):]: v for k, v in stored.items() if k.startswith(prefix) and "|from " in k}

    tasks = [(name, m, platform, start_d, tuned_d, interval, stored.get(key(name, interval)),
              {g: stored.get(key(name, g)) for g in _finer_grids(interval)} | warm_starts(name) if refine else None)
             for name, m in maneuvers]
    workers = max(1, min(len(tasks), workers or os.cpu_count() or 1))
    out = {}
    t0 = time.perf_counter()

    def done(entry):
        out[entry["maneuver"]] = entry
        opt = entry["optimum"]
        for solved in entry.pop("solves", [opt]):
            if "cost" in solved and not solved.get("from_cache"):
                stored[key(entry["maneuver"], solved.get("cache_suffix", solved["grid_s"]))] = {
                    k: v for k, v in solved.items() if k not in ("from_cache", "coarse", "grid_s", "grids")}
        if cache_path is not None:  # after every maneuver: an interruption loses no solve
            cache_path.parent.mkdir(parents=True, exist_ok=True)
            tmp = cache_path.with_name(cache_path.name + ".tmp")
            tmp.write_text(json.dumps(stored, indent=1))
            tmp.replace(cache_path)
        if progress:
            ratios = ", ".join(f"{f} {_ratio(entry[f]['ratio'])}" for f in FILTERS if f in entry)
            what = f"optimum {opt['cost']:.4g}: {ratios}" if "cost" in opt else opt["error"]
            print(f"optimum [{len(out)}/{len(tasks)}] {entry['maneuver']}: {what}  "
                  f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    if workers == 1:
        for task in tasks:
            done(_one(task))
    else:
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        # (start_worker: Ctrl-C reaches only this process, which keeps what is solved and stops)
        pool = multiprocessing.get_context(method).Pool(workers, initializer=start_worker, initargs=(os.getpid(),))
        try:
            for entry in pool.imap_unordered(_one, tasks):
                done(entry)
            pool.close()
        except BaseException:  # Ctrl-C or a failure: stop the running solves now (what is done is cached)
            pool.terminate()
            raise
        finally:
            pool.join()
    return {name: out[name] for name, _ in maneuvers}


def mean_cuts(table: dict, sets: dict) -> dict:
    """``{set: {label: mean cut [-]}}``: each filter's and the optimum's mean over a set's
    maneuvers of ``1 - cost / cost(default classical)``, the tune's figure of merit, so the
    headroom above a tuned filter reads in the same units (``sets``: maneuver -> set name).
    Maneuvers whose optimum failed are left out; a set or label with none is absent."""
    out = {}
    for name, entry in table.items():
        default = entry.get("default classical", {}).get("cost")
        if name not in sets or "cost" not in entry["optimum"] or not default:
            continue
        costs = {label: entry[label]["cost"] for label in FILTERS if label in entry and label != "default classical"}
        costs["optimum"] = entry["optimum"]["cost"]
        for label, cost in costs.items():
            out.setdefault(sets[name], {}).setdefault(label, []).append(1.0 - cost / default)
    return {group: {label: sum(cuts) / len(cuts) for label, cuts in labels.items()}
            for group, labels in out.items()}


def _cuts_lines(table: dict, sets: dict) -> list[str]:
    """The mean cuts of :func:`mean_cuts` as lines, one per set."""
    lines = []
    for group, cuts in mean_cuts(table, sets).items():
        figures = ", ".join(f"{_TITLES.get(label, label)} {100 * cut:.1f} %" for label, cut in cuts.items())
        lines.append(f"{group}: {figures}")
    return lines


def _ratio_cell(entry: dict, label: str) -> str:
    e = entry.get(label)
    if e is None:
        return "-"
    flag = "" if e["envelope_ok"] else " (envelope!)"
    below = " (<1)" if e["ratio"] < 1.0 else ""
    return f"{_ratio(e['ratio'])}{below}{flag}"


def _ratio(ratio: float) -> str:
    """A ratio to the optimum, with three decimals below 10 (1.0047 printed as "1", as ``.3g`` has
    it, read as an exact match)."""
    return f"{ratio:.3f}" if ratio < 10 else f"{ratio:.3g}"


def markdown(table: dict, sets: dict | None = None) -> list[str]:
    """The report's section: one row per maneuver, ratios cost(filter) / cost(optimum)."""
    from cueing.washout.mpc import CAUSAL_HORIZON, PREVIEW_HORIZON

    sets = sets or {}
    columns = _columns(table)
    grids = [e["optimum"].get("coarse", e["optimum"]).get("grid_s", DEFAULT_INTERVAL) for e in table.values()]
    lines = ["## Against the offline optimum", "",
             "cost(filter) / cost(optimum) per maneuver: 1 = as good as any filter can be on this platform. "
             "The optimum knows the whole maneuver, is solved on a "
             f"{max(grids, default=DEFAULT_INTERVAL):.2g}-s "
             f"grid, then on half the interval while that lowers its cost by more than {100 * GRID_TOLERANCE:.0f} % "
             f"or a filter still costs less, down to {FINEST_INTERVAL:g} s (a coarse grid can be a much looser "
             "bound: the 737 Dutch roll's optimum is 16.97 on 0.2 s, 1.54 on 0.05 s), drives the same "
             "sustained-force seat as the filters, and is a local solution: a ratio still below 1 is "
             "marked (<1). The MPC is causal (it predicts the vehicle over its "
             f"{CAUSAL_HORIZON:g}-s horizon from the current sample); 'MPC preview' sees the maneuver's "
             f"next {PREVIEW_HORIZON:g} s.", "",
             "| maneuver | set | optimum cost | " + " | ".join(_TITLES[f] for f in columns) + " |",
             "|---|---|---|" + "---|" * len(columns)]
    for name, entry in table.items():
        opt = entry["optimum"]
        if "cost" not in opt:
            lines.append(f"| {name} | {sets.get(name, '')} | failed: {opt['error'][:80]} |" + " |" * len(columns))
            continue
        grid = (f" ({opt['interval_s']:.2g}-s grid; {opt['coarse']['cost']:.4g} on {opt['coarse']['interval_s']:.2g} s)"
                if "coarse" in opt else "")
        if "start" in opt:
            grid += f" (solved from the {_TITLES[opt['start']]}'s motion)"
        lines.append(f"| {name} | {sets.get(name, '')} | {opt['cost']:.4g}{grid} | "
                     + " | ".join(_ratio_cell(entry, f) for f in columns) + " |")
    cuts = _cuts_lines(table, sets)
    if cuts:
        lines += ["", "Mean cut against the default classical (1 - cost / cost(default classical), the tune's "
                  "figure), so that the headroom reads in the tune's units:", ""] + [f"- {c}" for c in cuts]
    return lines + [""]


_TITLES = {"default classical": "default classical", "tuned classical": "tuned classical", "mpc": "MPC",
           "tuned mpc": "tuned MPC", "mpc preview": "MPC preview"}


def _columns(table: dict) -> list:
    """The filters any row has, in :data:`FILTERS` order."""
    return [f for f in FILTERS if any(f in entry for entry in table.values())] or list(FILTERS[:1])


def text(table: dict, sets: dict | None = None) -> str:
    """Fixed-width version for the terminal (with ``sets``, maneuver -> set name: the mean cuts too)."""
    columns = _columns(table)
    lines = [f"{'maneuver':<30} {'optimum':>10} " + " ".join(f"{f:>17}" for f in columns),
             "-" * (42 + 18 * len(columns))]
    for name, entry in table.items():
        opt = entry["optimum"]
        if "cost" not in opt:
            lines.append(f"{name[:30]:<30} failed: {opt['error'][:70]}")
            continue
        lines.append(f"{name[:30]:<30} {opt['cost']:10.4g} " + " ".join(f"{_ratio_cell(entry, f):>17}" for f in columns))
    cuts = _cuts_lines(table, sets or {})
    if cuts:
        lines += ["", "mean cut against the default classical:"] + [f"  {c}" for c in cuts]
    return "\n".join(lines)
