"""What one candidate parameter set costs: the envelope check before the limiter, then the perception error.

A candidate is scored over every tuning maneuver in two passes:

1. **Envelope.** The washout runs on each maneuver and the pose it asks for *before* the safety
   limiter (``ClassicalWashout.last_desired_pose``) is checked against the platform. The violation
   of maneuver i is ``max(0, use_i - (1 - margin))`` with ``use_i`` the largest of the legs' stroke,
   speed and acceleration use (1 = at a limit); the candidate's violation is their sum. A filter
   the limiter has to hold in is therefore infeasible, whatever it costs.
2. **Perception.** Only a feasible candidate (violation 0) is scored: the same runs go through
   the steps of :func:`cueing.evaluation.evaluate` (:func:`perception_cost`; no second washout
   run, no second envelope check) with each maneuver's vehicle perception computed once per
   worker. The report's figures come from ``evaluate`` itself.
   The objective is the **mean over the tuning maneuvers of cost_i / cost_i(start)**, each
   maneuver's total perception error normalised by that of the start parameters: maneuvers differ
   by four orders of magnitude in raw cost (the F-16's sustained 3.6 g costs ~3e5, a canal doublet
   ~20), and a raw sum would tune for one maneuver only. Raw totals are kept for the report.

The comparison of two candidates is feasibility first (Deb 2000; Lampinen 2002 for DE): a
feasible candidate beats every infeasible one, two feasible ones compare by objective, two
infeasible ones by violation. :func:`rank_key` is that order; no penalty weight can let a
violating candidate win.

The data a worker needs (motions, pilot and platform, start costs) is a :class:`Context`, shipped
once per worker (a process pool's initializer, or a Dask ``scatter(broadcast=True)``); each task
carries only a parameter vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cueing.cost import CostWeights, PerceptionError
from cueing.evaluation import DEFAULT_HEAD_POSITION, evaluate, seat_pressure_change, simulator_perception
from cueing.felt_motion import felt_motion
from cueing.perception import Pilot, PilotParams
from cueing.tuning.space import ParameterSpace
from cueing.washout import ClassicalWashout
from cueing.washout.limiter import conditioned_margin
from cueing.washout.mpc import MPCWashout, MPCWeights
from platforms import PoseTrajectory, StewartPlatform, SustainedForceSeat

#: Default envelope margin: a tuned classical filter may use at most 98 % of any leg limit before
#: the limiter.
DEFAULT_MARGIN = 0.02
#: Default margin for the MPC: none beyond its own (it plans 2 mm from the stroke ends, 90 % of the
#: leg speed and acceleration; its rows keep its requests inside, so only a request the limiter
#: had to change, or one past a limit, is infeasible).
MPC_MARGIN = 0.0
#: OSQP's time budget per MPC sample while tuning [s]: far above any solve, so a candidate's score
#: is its formulation's, the same on a loaded machine (the real-time budget is a benchmark's).
MPC_TUNING_TIME_LIMIT = 1.0


def make_washout(params, platform: StewartPlatform, dt: float, seat, pilot: Pilot | None = None,
                 head_position=DEFAULT_HEAD_POSITION):
    """The washout filter of a parameter set: :class:`ClassicalWashout` for ClassicalParams,
    :class:`MPCWashout` (causal, :data:`MPC_TUNING_TIME_LIMIT`) for MPCWeights."""
    if isinstance(params, MPCWeights):
        return MPCWashout(platform, pilot, dt, weights=params, seat=seat, head_position=head_position,
                          time_limit=MPC_TUNING_TIME_LIMIT)
    return ClassicalWashout(params, platform, dt, seat, head_position=head_position)


def limited_samples(washout) -> int:
    """Samples the safety limiter changed in the washout's last ``run`` (whole-run or per-step limiter)."""
    record = washout.limiter.last_run
    if record is not None:
        return int(np.count_nonzero(record.limited))
    return int(washout.limiter.limited_count)


@dataclass
class Context:
    """Everything needed to score a candidate, picklable (the pilot travels as its parameters).

    Parameters
    ----------
    space : ParameterSpace
    names : list of str
        Tuning maneuver names (built-in names or file paths), in order.
    motions : list of HeadMotion
    platform : StewartPlatform
    pilot_params : PilotParams
    weights : CostWeights
    head_position : tuple
    seat : SustainedForceSeat or None
    margin : float
        Envelope margin (fraction of each limit kept free).
    envelope : bool
        False: a perception-only tune, for comparison: no envelope constraint, and the cost is
        that of the pose the filter asks for (a boundless platform, no limiter), the textbook
        tuning problem whose optimum has no washout (literature.md section 3).
    reference : ndarray or None
        Each maneuver's total cost at the start parameters (the normalisation); None until known.
    """

    space: ParameterSpace
    names: list
    motions: list
    platform: StewartPlatform
    pilot_params: PilotParams
    weights: CostWeights = field(default_factory=CostWeights)
    head_position: tuple = DEFAULT_HEAD_POSITION
    seat: SustainedForceSeat | None = field(default_factory=SustainedForceSeat)
    margin: float = DEFAULT_MARGIN
    envelope: bool = True
    reference: np.ndarray | None = None

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_pilot", None)
        state.pop("_vehicles", None)
        state.pop("_cost", None)
        return state

    # Built lazily and kept per process: the pilot (not picklable: control's StateSpace) and
    # each maneuver's vehicle perception (only the washout changes from candidate to candidate).
    @property
    def pilot(self) -> Pilot:
        if "_pilot" not in self.__dict__:
            self.__dict__["_pilot"] = Pilot(self.pilot_params)
        return self.__dict__["_pilot"]

    @property
    def cost_function(self) -> PerceptionError:
        if "_cost" not in self.__dict__:
            self.__dict__["_cost"] = PerceptionError(self.pilot, self.weights)
        return self.__dict__["_cost"]

    @property
    def vehicles(self) -> list:
        if "_vehicles" not in self.__dict__:
            self.__dict__["_vehicles"] = [self.pilot.perceive(m) for m in self.motions]
        return self.__dict__["_vehicles"]


@dataclass
class Record:
    """The score of one candidate.

    Attributes
    ----------
    x : list of float
        The free parameter values.
    violation : float
        Sum over maneuvers of the envelope use beyond ``1 - margin`` (0 = feasible).
    objective : float
        Mean normalised perception error (``inf`` when infeasible: not computed).
    costs : list of float or None
        Raw total perception error per maneuver (None when not computed).
    use : list of float
        Largest envelope use per maneuver, before the limiter.
    worst : list of str
        Per maneuver, the limit nearest to (or furthest beyond) its bound: "stroke", "speed", "acceleration".
    limited : list of int or None
        Per maneuver, how many samples the safety limiter changed (None: not run, for a candidate
        whose requests leave the envelope).
    """

    x: list
    violation: float
    objective: float
    costs: list | None
    use: list
    worst: list
    limited: list

    @property
    def feasible(self) -> bool:
        return self.violation == 0.0

    def as_dict(self) -> dict:
        return dict(vars(self))

    @classmethod
    def from_dict(cls, d) -> "Record":
        return cls(**d)


def rank_key(violation: float, objective: float) -> tuple:
    """Feasibility first: (0, objective) for a feasible candidate, (1, violation) otherwise."""
    return (0, objective) if violation == 0.0 else (1, violation)


class _Replay:
    """A washout that hands back runs already made: lets :func:`evaluate` score pass 1's runs."""

    def __init__(self, washout, trajectory, seat_command):
        self.platform, self.seat = washout.platform, washout.seat
        self._out = (trajectory, seat_command)

    def run_with_seat(self, motion):
        return self._out

    def run(self, motion):
        return self._out[0]


def envelope_use(platform: StewartPlatform, t, pose) -> tuple[float, str, object]:
    """(largest use, its kind, the report) of a pose array on time base ``t``.

    The poses are checked from neutral at rest (``from_rest`` of
    :meth:`~platforms.StewartPlatform.check`): the safety limiter and the platform start there, so
    a first pose away from neutral, or moving, is a jump in speed and acceleration that the check
    must see (a maneuver starting mid-roll asked 0.3 rad/s at once, passed the check alone and was
    held inside by the limiter). The stroke is the limiter's, less its conditioned margin
    (:func:`~cueing.washout.limiter.conditioned_margin`, 10 mm on hexapod-24in).
    """
    platform, trajectory = _in_the_limiters_box(platform, t, pose)
    report = platform.check(trajectory, from_rest=True)
    return (*_largest(report.peak_use()), report)


def peak_use(platform: StewartPlatform, t, pose) -> tuple[float, str]:
    """(largest use, its kind) of :func:`envelope_use`, the same doubles, without its report
    (:meth:`~platforms.StewartPlatform.peak_use`: a candidate's check, a third faster)."""
    platform, trajectory = _in_the_limiters_box(platform, t, pose)
    return _largest(platform.peak_use(trajectory, from_rest=True))


def _largest(uses: dict) -> tuple[float, str]:
    """(use, kind) of the largest of ``uses`` (kind -> use)."""
    kind = max(uses, key=uses.get)
    return uses[kind], kind


def _in_the_limiters_box(platform: StewartPlatform, t, pose) -> tuple[StewartPlatform, PoseTrajectory]:
    """The platform with the safety limiter's box as its stroke, and the poses as a trajectory
    (see :func:`envelope_use`)."""
    inward = conditioned_margin(platform)
    if inward > 0.0:  # the safety limiter's box: a request beyond it is one the limiter changes
        platform = platform.with_limits(leg_min=platform.leg_min + inward, leg_max=platform.leg_max - inward)
    return platform, PoseTrajectory(t, pose)


def _washouts(ctx: Context, params) -> dict:
    """One washout per sample time (a maneuver CSV may have its own)."""
    out = {}
    for m in ctx.motions:
        key = round(m.dt, 12)
        if key not in out:
            out[key] = make_washout(params, ctx.platform, m.dt, ctx.seat, ctx.pilot, ctx.head_position)
    return out


def score(ctx: Context, x, need_costs: bool = False) -> Record:
    """Score the free-parameter vector ``x`` on every maneuver of ``ctx``.

    ``need_costs`` computes the perception error even for an infeasible candidate (the report's
    "before" figures of a start that violates the envelope).
    """
    return score_params(ctx, ctx.space.params(x), need_costs, x)


def score_params(ctx: Context, params, need_costs: bool = False, x=None) -> Record:
    """:func:`score` for a whole parameter set (``x`` is recorded as given, default its free values)."""
    if x is None:
        x = ctx.space.vector(params)
    washouts = _washouts(ctx, params)
    runs, use, worst, limited = [], [], [], []
    violation = 0.0
    # A classical washout's requests are checked first, and the limiter and the seat run only when
    # all are inside (or the costs are asked for anyway): on a candidate whose requests leave the
    # envelope, the limiter acting on them took about half its time, for a record that needs only
    # the envelope use. Such a record's ``limited`` entries are None (not run).
    requests = None
    if all(hasattr(w, "request") for w in washouts.values()):
        requests = [washouts[round(m.dt, 12)].request(m) for m in ctx.motions]
        for motion, request in zip(ctx.motions, requests):
            u, kind = peak_use(ctx.platform, motion.t, request.poses)
            use.append(u)
            worst.append(kind)
        violation = sum(max(0.0, u - (1.0 - ctx.margin)) for u in use) if ctx.envelope else 0.0
        if violation > 0.0 and not need_costs:
            return Record(x=[float(v) for v in np.asarray(x)], violation=float(violation), objective=math.inf,
                          costs=None, use=use, worst=worst, limited=[None] * len(use))
    for k, motion in enumerate(ctx.motions):
        washout = washouts[round(motion.dt, 12)]
        if requests is not None:
            trajectory, seat_command = washout.limit_with_seat(motion, requests[k])
        else:
            trajectory, seat_command = washout.run_with_seat(motion)
            u, kind = peak_use(ctx.platform, motion.t, washout.last_desired_pose)
            use.append(u)
            worst.append(kind)
            if ctx.envelope:
                violation += max(0.0, u - (1.0 - ctx.margin))
        if not ctx.envelope:  # perception only: the pilot feels what the filter asks, on a boundless platform
            trajectory = PoseTrajectory(motion.t, washout.last_desired_pose)
        runs.append((washout, trajectory, seat_command))
        limited.append(limited_samples(washout))
    # A limiter that acted although the request looked inside (it should not) makes it infeasible too.
    if ctx.envelope and violation == 0.0 and any(limited):
        violation = 1e-6 * sum(limited)
    costs = None
    objective = math.inf
    if violation == 0.0 or need_costs:
        costs = [perception_cost(ctx, washout, motion, trajectory, seat_command, vehicle)
                 for (washout, trajectory, seat_command), motion, vehicle in zip(runs, ctx.motions, ctx.vehicles)]
        if violation == 0.0:
            objective = normalised(ctx, costs)
    return Record(x=[float(v) for v in np.asarray(x)], violation=float(violation), objective=objective,
                  costs=costs, use=use, worst=worst, limited=limited)


def perception_cost(ctx: Context, washout, motion, trajectory, seat_command, vehicle) -> float:
    """Total perception error of one run: :func:`cueing.evaluation.evaluate` less its envelope check.

    The same steps as ``evaluate`` (felt motion at the head, the seat's pressure, the pilot, the
    cost), without the second ``platform.check`` that pass 1 has already made on the same poses
    (about a tenth of a candidate's time). ``tests/test_tuning.py`` checks that both agree.
    """
    felt = felt_motion(trajectory, np.asarray(ctx.head_position, dtype=float))
    extra = None
    if seat_command is not None and washout.seat is not None:
        extra = seat_pressure_change(washout.seat, motion.t, seat_command.load_g, seat_command.lateral_g)
    simulator = simulator_perception(ctx.pilot, felt, trajectory, seat_pressure=extra)
    return float(ctx.cost_function(vehicle, simulator).total)


def evaluation(ctx: Context, washout, motion, trajectory, seat_command, vehicle):
    """The full :func:`cueing.evaluation.evaluate` of a run already made."""
    return evaluate(_Replay(washout, trajectory, seat_command), motion, ctx.platform, ctx.pilot, ctx.weights,
                    ctx.head_position, vehicle=vehicle)


def normalised(ctx: Context, costs) -> float:
    """Mean over maneuvers of cost / reference cost (reference 1 where it is not known or zero)."""
    costs = np.asarray(costs, dtype=float)
    ref = np.ones_like(costs) if ctx.reference is None else np.asarray(ctx.reference, dtype=float)
    ref = np.where(ref > 0, ref, 1.0)
    return float(np.mean(costs / ref))


# ---------------------------------------------------------------------- per-worker entry points
_WORKER_CONTEXT: Context | None = None


def _init_worker(ctx: Context, parent_pid: int) -> None:
    """Process-pool initializer: keep the context, ignore Ctrl-C (the parent handles it) and end
    with the parent (:func:`~cueing.tuning.workers.start_worker`), one BLAS thread.

    The pool has a worker per core already. NumPy's and SciPy's OpenBLAS start a thread per core
    each, and the leg kinematics' matrix product (a few thousand rows of 4 by 6) gains nothing from
    them; their threads busy-wait after each call, on the cores the other workers need. Measured on
    two cores (24 December 2026), the default ``cueing tune``: 217 s of CPU and 112-113 s of tune
    with them, 168-179 s and 91-97 s with one thread, the same result.
    """
    from threadpoolctl import threadpool_limits

    from cueing.tuning.workers import start_worker

    global _WORKER_CONTEXT
    start_worker(parent_pid)
    threadpool_limits(limits=1, user_api="blas")
    _WORKER_CONTEXT = ctx
    ctx.vehicles  # noqa: B018 - perceive each maneuver once, now


def _score_in_worker(x) -> dict:
    return score(_WORKER_CONTEXT, x).as_dict()


def _score_with(x, ctx: Context) -> dict:
    """Dask task: ``ctx`` is the scattered context, resolved to the worker's own copy."""
    return score(ctx, x).as_dict()
