"""``tune(...)``: the washout tuned for a platform and a set of maneuvers, with the evidence."""

from __future__ import annotations

import hashlib
import math
import os
import time
import warnings
from pathlib import Path

import numpy as np

from cueing import toml_io, validation
from cueing.cost import CostWeights
from cueing.errors import InputError
from cueing.evaluation import DEFAULT_HEAD_POSITION
from cueing.motion import HeadMotion
from cueing.perception import Pilot
from cueing.tuning import backends
from cueing.tuning.objective import (DEFAULT_MARGIN, MPC_MARGIN, Context, envelope_use, evaluation,
                                     limited_samples, make_washout, score_params)
from cueing.tuning.result import TuneResult, summarise
from cueing.tuning.search import Progress, Search, interrupted, read_checkpoint
from cueing.tuning.space import (CATALOGUE, CLASSICAL, MPC, ParameterSpace, family_named, family_of, fixable, get,
                                 with_values)
from platforms import StewartPlatform, SustainedForceSeat, load_platform

#: Maneuvers ``cueing tune`` fits to by default: every built-in maneuver but the held-out ones.
DEFAULT_TUNING = (
    "jsbsim-c172x-dutch-roll", "jsbsim-c172x-roll-into-turn", "jsbsim-c172x-turbulence",
    "jsbsim-737-speed-brake", "jsbsim-737-throttle-step", "jsbsim-f16-pull-up",
    "seed-canal-doublet", "seed-canal-impulse", "seed-common-lateral-force", "seed-lateral-aircraft",
    "seed-otolith-doublet", "seed-otolith-impulse", "seed-seat-doublet",
)
#: Held out by default: one of each kind whose sibling on another aircraft is in the tuning set
#: (Dutch roll, turn entry, turbulence: the 737 versions of the Cessna's).
DEFAULT_HELD_OUT = ("jsbsim-737-dutch-roll", "jsbsim-737-roll-into-turn", "jsbsim-737-turbulence")

#: Default budget (candidate evaluations, each over every tuning maneuver) and population: sized so
#: that the default ``cueing tune`` finishes within 120 s on two (shared) cores, measured by
#: ``benchmarks/bench_tuning.py`` and ``time``. The budget was 720 until 22 December 2026, when the
#: tune took 101-115 s (the whole command 106-115 s; about 10 s of it fixed: the flights, the
#: reference, the attribution, the report). The washout's per-sample loops compiled
#: (:mod:`cueing.washout.loops`) and the felt motion written out took a feasible candidate from
#: 225 to 142 ms on one core (an infeasible one costs less, only its requests being computed) and
#: the tune at 720 to 74-88 s. Measured then (tuning / held-out mean cuts, seeds 0/1/2):
#:
#: ======  ================================================  ==========================================
#: budget  cuts                                              time (tune; whole command)
#: ======  ================================================  ==========================================
#: 720     20.8 / 10.3 %, 21.4 / 6.7 %, 20.4 / 10.3 %        74-88 s; 80-94 s
#: 840     20.6 / 11.5 %, 21.6 / 7.1 %, 20.5 / 11.9 %        79-89 s; 84-95 s
#: 900     20.9 / 12.1 %, 22.1 / 9.4 %, 20.8 / 11.5 %        96-109 s; 100-115 s (a fresh clone's 115 s)
#: ======  ================================================  ==========================================
#:
#: 840 keeps a fifth of the 120 s in hand for the machine's slow spells (10-30 % on this one).
#: On 24 December 2026 this machine ran 35 % slower than then (a candidate 193 ms against 142 on
#: the same code) and the default tune took 104-126 s; with one BLAS thread per pool worker
#: (:func:`~cueing.tuning.objective._init_worker`) and the lean envelope check it took 84-90 s.
#: The table's population was 20. A population below the 39 dimensions is small for DE, but at
#: this budget more generations beat a wider population (measured at 720: objective 0.855 against
#: 0.850 with 32). Measured at 840 (22 December 2026), tuning / held-out mean cuts, seeds 0/1/2/3:
#:
#: ==========  =========================================================  =============
#: population  cuts                                                       means
#: ==========  =========================================================  =============
#: 20          20.6 / 11.5 %, 21.6 / 7.1 %, 20.5 / 11.9 %, 19.3 / 12.5 %  20.5 / 10.8 %
#: 14          21.8 / 12.0 %, 22.5 / 7.6 %, 21.5 / 14.5 %, 22.2 / 8.8 %   22.0 / 10.7 %
#: 10          21.9 / 13.8 %, 22.5 / 6.0 %, 22.7 / 14.1 %, 21.8 / -2.1 %  22.2 / 8.0 %
#: ==========  =========================================================  =============
#:
#: The times above were measured with 20; with 14 the tune alone took 80-98 s over those seeds,
#: and ``cueing tune`` 86 s by ``time`` on a fresh clone. 14 is better on the tuning maneuvers on
#: every seed and as good held out; 10 gains no more and once loses the held-out maneuvers.
#: (CMA-ES from the start parameters, step 0.1 of the unit cube, population 10, seeds 0/1/2:
#: 23.1 / 11.5, 22.3 / 12.9, 22.3 / 7.9 %; step 0.2 or 0.3 worse.)
DEFAULT_BUDGET = 840
DEFAULT_POPSIZE = 14
#: Share of the budget spent on the local polish (measured, seed 0, before the polish's combined
#: moves: objective 0.812 at 0.25, 0.853 at 0.5, 0.864 at 0.75: the DE's generations matter more).
DEFAULT_POLISH = 0.25

#: What the default tune searches: every parameter with default bounds (39: gain, input limit,
#: high-pass break frequencies and damping of the six channels, the translational channels'
#: stiffening excursions; the tilt channel's gain, low-pass, rate and acceleration limits and
#: pivot); only ``tilt.angle_limit`` stays. Measured on the default maneuvers (at the budget of
#: 720 evaluations of the time, "three times the budget" 2160): freeing the input limits and first-order break frequencies is what lets the heave
#: channel give full-gain small cues while the F-16's 3.6 g is clipped at the input (a 15-parameter
#: set of gains and break frequencies only reached 0.87 with twice the budget). The tilt
#: acceleration limit (December 2026): free, the default tune's held-out mean cut is +2.3 % (seeds
#: 1, 2: +5.0 %, -2.0 %) against -6.0 % (-5.5 %, -1.5 %) with none, the tuning cut 16.1 % against
#: 16.5 %; with three times the budget the search takes it to its upper bound on seed 0 (held-out
#: -5.4 %): the tuning set's sustained lateral steps prefer the fastest tilt, the 737 flights a
#: smooth one. The tilt pivot (22 December 2026) resolves that: tilting about the head, the fast
#: tilt's rate switches are no longer felt as force. Free, the tuning / held-out mean cuts are
#: 17.1 / 7.9 % (seeds 1, 2: 18.4 / 4.6 %, 17.5 / 2.8 %) against 16.1 / 2.3 % (17.3 / 5.0 %,
#: 16.3 / -2.0 %) without it, and three times the budget now helps both: 18.9 / 10.7 % on seed 0
#: (pivot 0.99, acceleration limit 1.76 rad/s^2) against 17.3 / -5.4 %. The stiffening
#: excursions (22 December 2026) give 18.8 / 10.2 % (20.4 / 8.0 %, 19.2 / 9.6 %), and three times
#: the budget 23.3 / 9.4 %; the polish's combined moves then 20.8 / 10.3 % (21.4 / 6.7 %,
#: 20.4 / 10.3 %) at 720 evaluations and 23.7 / 6.3 % at three times it: a longer search fits
#: the tuning maneuvers better and the held-out ones again worse, through the roll channel (put
#: back to its start values: held-out 6.3 -> 10.0 %). The roll channel held at its start values
#: throughout (``--fix roll.*``, seed 0): 17.5 / 13.4 %. It stays free by default: choosing the free
#: set by the held-out maneuvers would make them tuning maneuvers in all but name.
#: The rotational channels' stiffening excursions are searched only when asked for (``--free
#: all`` or by name). Measured (22 December 2026), the default tune with them free as well (42
#: dimensions, seeds 0/1/2): tuning / held-out mean cuts 22.3 / 2.7 %, 21.9 / 10.6 %, 19.7 / 12.1 %
#: (means 21.3 / 8.5 %) against 20.8 / 10.3 %, 21.4 / 6.7 %, 20.4 / 10.3 % (20.9 / 9.1 %) without:
#: the 737 turbulence gains (17 % on two seeds, against 9 %), the 737 Dutch roll swings (-14 to
#: +20 %), and at 720 evaluations the search is no better on the whole.
ROTATIONAL_STIFFENING = tuple(f"{r}.stiffening_excursion" for r in ("roll", "pitch", "yaw"))
DEFAULT_FREE = tuple(n for n, entry in CATALOGUE.items() if entry[2] is not None and n not in ROTATIONAL_STIFFENING)

#: The MPC's defaults: an MPC candidate costs about 200 times a classical one (an OSQP solve per
#: sample; 30-40 s over the default tuning maneuvers on one core), so the budget is small: the seven
#: washout weights of :data:`cueing.tuning.space.MPC_CATALOGUE` (log scale), a population of 8.
#: Measured: the default ``tune(filter="mpc")`` took 858 s on two cores (tuning mean cut 1.7 %
#: against the default weights, held-out 1.0 %); on 22 December 2026 1131 s (3.2 %, 0.9 %).
MPC_DEFAULT_BUDGET = 40
MPC_DEFAULT_POPSIZE = 8

#: (budget, population, envelope margin) a tune of each filter uses unless told otherwise.
_DEFAULTS = {CLASSICAL.name: (DEFAULT_BUDGET, DEFAULT_POPSIZE, DEFAULT_MARGIN),
             MPC.name: (MPC_DEFAULT_BUDGET, MPC_DEFAULT_POPSIZE, MPC_MARGIN)}


def _mapping(value, name: str) -> dict:
    """``value`` (None: empty) as a dict of ``{parameter name: ...}``, else InputError."""
    if value is None:
        return {}
    try:  # what dict() takes, pairs as well
        return dict(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a dict {{parameter name: ...}} or None, got {type(value).__name__}") from None


def resolve_free(start, free=None, bounds: dict | None = None, fixed: dict | None = None,
                 tilt_rate_max: float = math.radians(2.0)) -> dict:
    """The ``fixed=`` of the :class:`ParameterSpace` for a tune searching ``free``.

    ``free`` is None (:data:`DEFAULT_FREE` for the classical washout, every parameter with
    default bounds for the MPC, less the ``fixed`` names), ``"all"`` (every parameter with default
    bounds) or a list of names; names given ``bounds`` are free too; every other
    parameter is held at its ``start`` value (the tilt rate limit at most ``tilt_rate_max``), and
    ``fixed`` overrides values.
    """
    from cueing.tuning.space import get

    family = family_of(start)
    CATALOGUE, NAMES = family.catalogue, family.names
    bounds, fixed = _mapping(bounds, "bounds"), _mapping(fixed, "fixed")
    explicit = free is not None
    if free is None:  # the default set, less what is fixed
        default = DEFAULT_FREE if family is CLASSICAL else NAMES
        free = tuple(n for n in default if CATALOGUE[n][2] is not None and n not in fixed)
    elif isinstance(free, str) and free == "all":
        free = tuple(n for n, entry in CATALOGUE.items() if entry[2] is not None)
    elif isinstance(free, str):
        free = (free,)
    try:
        free = tuple(free)
    except TypeError:
        raise InputError(f"free: expected a parameter name, a list of names or 'all', got {free!r}") from None
    for n in free:
        if not isinstance(n, str) or n not in CATALOGUE:
            raise InputError(f"free: unknown parameter {n!r} of the {family.name} washout; expected one of "
                             f"{', '.join(NAMES)}")
    for n in free:
        if CATALOGUE[n][2] is None and n not in bounds:
            raise InputError(f"free: {n} has no default bounds; give it bounds (bounds={{{n!r}: (lower, upper)}}, "
                             f"--bound {n}=LO:HI)")
    clash = sorted(set(free) & set(fixed)) if explicit else []
    if clash:
        raise InputError(f"fixed: {clash[0]} is also asked to be free; give it either a value or leave it free")
    searched = set(free) | set(bounds)
    held = {n: get(start, n) for n, entry in CATALOGUE.items() if entry[2] is not None and n not in searched}
    if "tilt.rate_limit" in held:
        held["tilt.rate_limit"] = min(held["tilt.rate_limit"], tilt_rate_max)
    held.update(fixed)
    return held


def _load(items, what: str):
    """(names, motions) from names, CSV paths, HeadMotion objects or a {name: HeadMotion} mapping."""
    from cueing import maneuvers

    if items is None:
        return [], []
    if isinstance(items, (str, os.PathLike, HeadMotion)):
        items = [items]
    if isinstance(items, dict):
        items = list(items.items())
    names, motions = [], []
    for k, item in enumerate(items):
        if isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], HeadMotion):
            name, motion = str(item[0]), item[1]
        elif isinstance(item, HeadMotion):
            name, motion = f"{what}-{k}", item
        elif isinstance(item, (str, os.PathLike)):
            name = os.fspath(item)
            try:
                motion = maneuvers.load(item)
            except InputError as error:
                raise InputError(f"{what}: {error}") from None
        else:
            raise InputError(f"{what}: expected maneuver names, motion CSV paths or HeadMotion objects, "
                             f"got {type(item).__name__}")
        if name in names:
            raise InputError(f"{what}: {name} is given twice")
        validation.command_sample_time(motion.dt, f"{what}: {name}")  # the filters step at it
        names.append(name)
        motions.append(motion)
    return names, motions


def _motion_hash(motion: HeadMotion) -> str:
    h = hashlib.sha256()
    for a in (motion.t, motion.specific_force, motion.angular_velocity):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _evaluate_all(ctx: Context, params) -> dict:
    """Per maneuver: the full evaluation summary (cost per channel, envelope use before the limiter)."""
    out = {}
    for name, motion, vehicle in zip(ctx.names, ctx.motions, ctx.vehicles):
        washout = make_washout(params, ctx.platform, motion.dt, ctx.seat, ctx.pilot, ctx.head_position)
        trajectory, seat_command = washout.run_with_seat(motion)
        use, kind, report = envelope_use(ctx.platform, motion.t, washout.last_desired_pose)
        desired = {"stroke": float(np.max(report.stroke_use)), "speed": float(np.max(report.speed_use)),
                   "acceleration": float(np.max(report.acceleration_use)), "ok": bool(report.ok),
                   "violations": len(report.violations),
                   "first_violation": str(report.violations[0]) if report.violations else None}
        limited = limited_samples(washout)
        out[name] = summarise(evaluation(ctx, washout, motion, trajectory, seat_command, vehicle), desired, limited)
    return out


def _attribution(ctx: Context, start, tuned, space: ParameterSpace) -> dict:
    """What each channel's tuning does: every maneuver's cost with that channel's free parameters
    put back to their start values and the rest as tuned; a start value the tune refuses is put
    back clipped into the tune's bounds instead.

    ``{channel: {"parameters": [names], "values": {name: value put back}, "clipped": {name: [start
    value, value put back]}, "costs": {maneuver: total}, "outside_envelope": [maneuvers whose request
    leaves the margin or needs the limiter]}}``, over the classical washout's channels (surge ...
    yaw, tilt). The clip keeps every set scored one the tune allows (:func:`fixable`): the built-in
    tilt rate limit (3 deg/s) is above the pilot's canal threshold the tune holds it below, and a
    gain measured with it could not be had with ``--fix``. (An unlimited ``inf`` start may be fixed:
    kept.) A channel whose reversal raises the held-out cut is one where the tune trades the
    held-out maneuvers for the tuning ones. Empty for the MPC: a weight's reversal costs an MPC run
    per maneuver, minutes on the default maneuvers.
    """
    if family_of(tuned) is not CLASSICAL:
        return {}
    bounds = dict(zip(space.free, zip(space.lower.tolist(), space.upper.tolist())))
    channels: dict = {}
    for name in space.free:
        channels.setdefault(name.split(".")[0], []).append(name)
    out = {}
    for channel, names in channels.items():
        values, clipped = {}, {}
        for n in names:
            values[n] = value = get(start, n)
            if not fixable(n, value, space.tilt_rate_max):
                lo, hi = bounds[n]
                values[n] = min(max(value, lo), hi)
                clipped[n] = [value, values[n]]
        record = score_params(ctx, with_values(tuned, values), need_costs=True)
        outside = [m for m, use, limited in zip(ctx.names, record.use, record.limited)
                   if use > 1.0 - ctx.margin or limited]
        out[channel] = {"parameters": names, "values": values, "clipped": clipped,
                        "costs": dict(zip(ctx.names, map(float, record.costs))), "outside_envelope": outside}
    return out


def _settings(params) -> dict:
    """``toml_io.to_dict(params)`` without the fields left at None (derived ones, such as a threshold
    from the model's gain): ``toml_io.from_dict`` gives them back as the defaults they were."""
    def strip(d):
        return {k: strip(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}
    return strip(toml_io.to_dict(params))


def _unreachable(ctx: Context) -> dict:
    """{maneuver: reason} for the maneuvers even the most conservative parameter set cannot keep inside.

    None for the MPC: its constraints keep every request inside, whatever its weights (a request
    the limiter had to change still makes a candidate infeasible).
    """
    if ctx.space.family is MPC:
        return {}
    params = ctx.space.params(ctx.space.conservative())
    out = {}
    for name, motion in zip(ctx.names, ctx.motions):
        washout = make_washout(params, ctx.platform, motion.dt, ctx.seat, head_position=ctx.head_position)
        washout.run_with_seat(motion)
        use, kind, report = envelope_use(ctx.platform, motion.t, washout.last_desired_pose)
        if use > 1.0 - ctx.margin:
            worst = max(report.violations, key=lambda v: v.size / v.limit, default=None)
            detail = f"; worst: {worst}" if worst is not None else ""
            out[name] = (f"even the most conservative parameters inside the bounds (gains and limits at their "
                         f"lower bounds, high-pass break frequencies and dampings at their upper bounds, the "
                         f"slowest tilt) ask {100 * use:.0f} % of the legs' {kind} limit, above the "
                         f"{100 * (1 - ctx.margin):.0f} % allowed{detail}")
    return out


def tune(maneuvers=None, held_out=None, platform="hexapod-1.2m", *, filter: str | None = None, start=None,
         free=None, bounds: dict | None = None, fixed: dict | None = None, budget: int | None = None,
         popsize: int | None = None, seed: int | None = 0, workers: int | None = None, scheduler=None,
         checkpoint=None, resume: bool = False, envelope: bool = True, margin: float | None = None,
         pilot: Pilot | None = None, weights: CostWeights | None = None, head_position=DEFAULT_HEAD_POSITION,
         seat: SustainedForceSeat | None = SustainedForceSeat(), drop_infeasible: bool = False,
         polish: float = DEFAULT_POLISH, progress=True, time_limit: float | None = None) -> TuneResult:
    """Tune a washout: least perception error, no envelope violation, tilt below threshold.

    The classical washout's parameters by default; with ``filter="mpc"`` (or an MPCWeights
    ``start``) the MPC washout's weights (causal, no wall-clock budget per solve), scored by the
    same objective and constraints.

    Parameters
    ----------
    maneuvers : list, optional
        Tuning maneuvers: built-in names, motion CSV paths, ``HeadMotion`` objects or
        ``(name, HeadMotion)`` pairs (or a ``{name: HeadMotion}`` dict). Default
        :data:`DEFAULT_TUNING`, and then ``held_out`` defaults to :data:`DEFAULT_HELD_OUT`.
    held_out : list, optional
        Maneuvers scored before and after but not tuned on (generalisation).
    platform : StewartPlatform or str
    filter : {"classical", "mpc"}, optional
        The washout to tune (default: the family of ``start``, else ``"classical"``).
    start : ClassicalParams or MPCWeights, optional
        The parameters to start from and compare against (default ``ClassicalParams()`` or
        ``MPCWeights()``).
    free : list of str or "all", optional
        The parameters to search (default :data:`DEFAULT_FREE`); "all": every parameter with
        default bounds (see :mod:`cueing.tuning.space`). The others stay at their ``start`` values.
    bounds : dict, optional
        ``{name: (lower, upper)}`` overriding default bounds; a bounded name is searched.
    fixed : dict, optional
        ``{name: value}``: held at that value.
    budget : int, optional
        Candidate evaluations in all, DE and polish; each scores every tuning maneuver (default
        :data:`DEFAULT_BUDGET`, :data:`MPC_DEFAULT_BUDGET` for the MPC).
    popsize : int, optional
        DE population (default :data:`DEFAULT_POPSIZE` or :data:`MPC_DEFAULT_POPSIZE`, at most
        ``budget / 4``, at least 5).
    seed : int or None
        Seed of the search: the same seed, options and maneuvers give the same result on any
        backend. None draws one (recorded in the result).
    workers : int, optional
        Local processes (default: every core; 1 = serial in this process).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``"tcp://host:8786"``) or client: score on that cluster instead.
    checkpoint : path, optional
        JSON file written after every generation; with ``resume=True`` the run continues from it.
    envelope : bool
        False drops the envelope constraint (a perception-only tune: for comparison only).
    margin : float, optional
        Share of each leg limit (stroke, speed, acceleration) kept free, before the limiter
        (default :data:`~cueing.tuning.objective.DEFAULT_MARGIN`, for the MPC
        :data:`~cueing.tuning.objective.MPC_MARGIN`: it keeps its own).
    pilot, weights, head_position, seat
        As for :func:`cueing.evaluation.evaluate` and :class:`~cueing.washout.ClassicalWashout`.
    drop_infeasible : bool
        A tuning maneuver that no parameter set within the bounds keeps inside the envelope is an
        InputError naming it and the limit (default), or with True dropped with a warning (and
        then reported as held-out).
    polish : float
        Share of the budget for the local polish.
    progress : bool or callable
        One line per generation on stderr (True), nothing (False), or
        ``progress(phase=, step=, evaluations=, best=, feasible=)``.
    time_limit : float, optional
        Seconds after which the search stops at the end of a generation (machine-dependent).

    Returns
    -------
    TuneResult

    Raises
    ------
    InputError
        Bad bounds or names, an unreachable maneuver, a corrupt or mismatched checkpoint.
    TuningInterrupted
        Ctrl-C; the checkpoint holds the last complete generation, or the finished search if the
        interrupt came while its result was evaluated (``resume=True`` then only evaluates it).
    """
    t_start = time.perf_counter()
    if filter is None:
        family = CLASSICAL if start is None else family_of(start)
    else:
        family = family_named(filter)
    start = family.params_type() if start is None else start
    if not isinstance(start, family.params_type):
        raise InputError(f"start: expected {family.params_type.__name__} for filter {family.name!r}, got "
                         f"{type(start).__name__}")
    default_budget, default_popsize, default_margin = _DEFAULTS[family.name]
    budget = default_budget if budget is None else budget
    margin = default_margin if margin is None else margin
    pilot = Pilot() if pilot is None else pilot
    if not isinstance(pilot, Pilot):
        raise InputError(f"pilot: expected Pilot, got {type(pilot).__name__}")
    weights = CostWeights() if weights is None else weights
    head_position = validation.signal(head_position, 3, None, "head_position")
    if not isinstance(platform, StewartPlatform):
        platform = load_platform(platform)
    tilt_rate_max = min(min(pilot.thresholds[f"canal_{a}"]) for a in ("roll", "pitch"))
    fixed = resolve_free(start, free, bounds, fixed, tilt_rate_max)
    space = ParameterSpace(bounds=bounds, fixed=fixed, start=start, tilt_rate_max=tilt_rate_max)
    if not (isinstance(budget, (int, np.integer)) and not isinstance(budget, bool) and budget >= 10):
        raise InputError(f"budget: expected a whole number of evaluations >= 10, got {budget!r}")
    polish = validation.finite(polish, "polish", "-")
    if not 0.0 <= polish < 1.0:
        raise InputError(f"polish: expected a share of the budget in [0, 1), got {polish!r}")
    margin = validation.finite(margin, "margin", "-")
    if not 0.0 <= margin < 1.0:
        raise InputError(f"margin: expected a fraction in [0, 1), got {margin!r}")
    if time_limit is not None:  # 0 and -1 stopped after the first population, nan was ignored
        time_limit = validation.positive(time_limit, "time_limit")
    if popsize is None:
        popsize = default_popsize
    popsize = int(min(popsize, max(5, budget // 4)))
    if popsize < 5:
        raise InputError(f"popsize: expected at least 5 members, got {popsize}")
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % (2**31))
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed: expected a non-negative whole number, got {seed!r}")
    if scheduler is None:
        backends.worker_count(workers)  # before the maneuvers' first scores, not after

    default_split = maneuvers is None
    names, motions = _load(DEFAULT_TUNING if default_split else maneuvers, "maneuvers")
    if not names:
        raise InputError("maneuvers: expected at least one tuning maneuver, got none")
    h_names, h_motions = _load(DEFAULT_HELD_OUT if default_split and held_out is None else held_out, "held_out")
    both = sorted(set(names) & set(h_names))
    if both:
        raise InputError(f"held_out: {both[0]} is also a tuning maneuver; a held-out maneuver must not be tuned on")

    common = dict(space=space, platform=platform, pilot_params=pilot.params, weights=weights,
                  head_position=tuple(float(v) for v in head_position), seat=seat, margin=float(margin),
                  envelope=bool(envelope))
    ctx = Context(names=names, motions=motions, **common)
    dropped = {}
    if envelope:
        unreachable = _unreachable(ctx)
        if unreachable and not drop_infeasible:
            lines = "; ".join(f"{n}: {why}" for n, why in unreachable.items())
            raise InputError(f"maneuvers: no parameter set within the bounds keeps {', '.join(unreachable)} inside "
                             f"the envelope of {platform.name} ({lines}). Widen the bounds, fix fewer parameters, "
                             "or drop the maneuver (drop_infeasible / --drop-infeasible)")
        for n, why in unreachable.items():
            warnings.warn(f"dropping {n} from the tuning maneuvers: {why}", stacklevel=2)
            k = names.index(n)
            h_names.append(names.pop(k))
            h_motions.append(motions.pop(k))
            dropped[n] = why
        if not names:
            raise InputError("maneuvers: every tuning maneuver was dropped as unreachable; nothing to tune on")
        ctx = Context(names=names, motions=motions, **common)

    # The normalisation: each maneuver's cost with the start parameters.
    reference = score_params(ctx, start, need_costs=True)
    ctx.reference = np.asarray(reference.costs, dtype=float)

    options = {"space": space.as_dict(), "maneuvers": [[n, _motion_hash(m)] for n, m in zip(names, motions)],
               "platform": [platform.name, platform.leg_min, platform.leg_max, platform.leg_speed_max,
                            platform.leg_accel_max, platform.neutral_legs.tolist()],
               "pilot": toml_io.to_dict(pilot.params), "weights": toml_io.to_dict(weights),
               "head": list(common["head_position"]), "seat": None if seat is None else toml_io.to_dict(seat.params),
               "margin": float(margin), "envelope": bool(envelope), "popsize": popsize, "seed": int(seed)}
    resume_state = None
    if resume:
        if checkpoint is None:
            raise InputError("resume: needs a checkpoint file to resume from")
        from cueing.tuning.search import fingerprint

        resume_state = read_checkpoint(Path(checkpoint), fingerprint(options), options)

    backend = backends.make_backend(ctx, workers, scheduler)
    try:
        search = Search(space, backend, budget, popsize, seed, polish,
                        seeds=[space.x0(), space.conservative()], checkpoint=checkpoint, options=options,
                        progress=Progress(budget, progress), time_limit=time_limit)
        best = search.run(resume_state)
    finally:
        backend.close()

    tuned = space.params(best.x)
    all_ctx = Context(names=names + h_names, motions=motions + h_motions, **common)
    try:  # seconds more, after a search of minutes that is finished and saved
        before = _evaluate_all(all_ctx, start)
        after = _evaluate_all(all_ctx, tuned)
        attribution = _attribution(all_ctx, start, tuned, space)
    except KeyboardInterrupt:
        where = (f"the finished search is in the checkpoint {checkpoint}; {{resume}} to evaluate its result "
                 "without searching again" if checkpoint is not None
                 else "no checkpoint was asked for, so the search is lost")
        raise interrupted(f"interrupted after the search, while evaluating its result; {where}", checkpoint,
                          search.generation, search.evaluations) from None
    objective_before = float(np.mean([before[n]["total"] / ctx.reference[k] if ctx.reference[k] > 0 else 1.0
                                      for k, n in enumerate(names)]))
    objective_after = float(np.mean([after[n]["total"] / ctx.reference[k] if ctx.reference[k] > 0 else 1.0
                                     for k, n in enumerate(names)]))
    session_s = time.perf_counter() - t_start
    backend_name = backend.name + ("" if backend.name == "serial" else f" ({backend.workers} workers)")
    return TuneResult(
        params=tuned, start=start, tuning=names, held_out=h_names, before=before, after=after,
        objective_before=objective_before, objective_after=objective_after, evaluations=search.evaluations,
        generations=search.generation, history=search.history, space=space.as_dict(), feasible=best.feasible,
        seed=int(seed),
        filter=family.name,
        options={"platform": platform.name, "budget": int(budget), "popsize": popsize, "polish": float(polish),
                 "margin": float(margin), "envelope": bool(envelope), "backend": backend_name,
                 "dropped": dropped, "at_bounds": space.at_bounds(best.x),
                 "tilt_rate_max_deg_s": math.degrees(space.tilt_rate_max),
                 # what the report's time histories are scored with, as the tune scored them
                 "head_position": [float(v) for v in common["head_position"]],
                 "pilot": _settings(pilot.params), "weights": _settings(weights),
                 "seat": None if seat is None else _settings(seat.params),
                 "resumed_from_generation": None if resume_state is None else int(resume_state["generation"]),
                 "time_limit": time_limit, "sessions": search.sessions,
                 # the sessions before a resume: their search, as their checkpoints recorded (None: not recorded)
                 "earlier_sessions_s": None if search.earlier_s is None else round(search.earlier_s, 3),
                 "elapsed_this_session_s": round(session_s, 3)},
        elapsed_s=round(session_s + (search.earlier_s or 0.0), 3), status=search.stopped or "finished",
        attribution=attribution)

