"""The offline optimum: a whole maneuver as one optimal-control problem (CasADi + IPOPT).

Knowing the whole maneuver in advance, the best platform motion is the one that minimises the
perception error over the maneuver while every leg stays inside its stroke, speed and acceleration
limits, starting and ending at neutral at rest. No causal filter (classical, MPC) on the same
platform that also ends at neutral at rest can do better on the same (linear) cost, so the optimum
is the bound the filters are compared with: ``cost(filter) / cost(optimum)``. A filter that ends
elsewhere (still holding a yaw or a tilt when the maneuver stops) can: ``end="rest"`` frees the
last pose (:class:`OptimalProblem`). The thresholded cost that :func:`~cueing.evaluation.evaluate`
reports is at most the linear one (see the end of this docstring), so a filter's can come below
the optimum's where the linear costs are close.

Usage::

    from cueing.washout.optimal import optimal_motion, OptimalMotion
    result = optimal_motion("jsbsim-737-dutch-roll", "hexapod-1.2m")
    result.cost.total, result.status, result.solve_time_s
    evaluate(OptimalMotion("hexapod-1.2m"), "jsbsim-737-dutch-roll")   # scored like any filter

The causal bound of a filter (:func:`optimal_after`): the optimum that moves as the filter did
until the maneuver leaves its trim, keeps the MPC's tilt-rate rule and knows the rest. A causal
filter cannot know what is coming before it comes, so this bound says how much of a filter's
distance to the optimum is the price of not knowing the future, and how much is its own::

    mpc = evaluate(MPCWashout("hexapod-1.2m"), "jsbsim-737-speed-brake")
    optimal_after("jsbsim-737-speed-brake", 2.0, mpc.trajectory, mpc.seat_command, tilt_rate_rule=True)

The problem is described once (:class:`OptimalProblem`: grid, pilot model, platform, weights) and
built once into a solver (a CasADi ``nlpsol`` for IPOPT; Fatrop's own OCP interface, see
:mod:`cueing.washout.fatrop_ocp`) with the vehicle's perception as its parameter, then solved for
any maneuver of that length ("CasADi's Opti to a function", DESIGN.md).

Formulation (see :class:`OptimalProblem` for the equations)
------------------------------------------------------------
- Grid: nodes every ``interval`` (default 0.1 s = 10 maneuver samples); the last interval is
  shorter when the maneuver's length is not a multiple of it.
- Stages (an optimal-control layout, ``x_0, u_0, x_1, u_1, ..., x_N``): the state at a stage's
  first node is the pose q (6), pose rates q' (6, Euler-angle rates), pose accelerations q'' (6)
  and the pilot's discretised linear states (only those that reach a channel with a nonzero
  weight); its controls are the change of q'' over each of its grid intervals (one interval per
  stage by default). The pose acceleration is piecewise *linear* between nodes (piecewise-constant
  jerk), so the pose is a piecewise cubic, integrated exactly; the 100-Hz trajectory handed back is
  that cubic sampled with its analytic velocity and acceleration.
- Solvers: IPOPT with MUMPS (default), or Fatrop (``solver="fatrop"``), whose Riccati recursion
  uses the stage structure; the derivatives can be compiled to machine code (``compile=True``).
- Felt motion: *exact* (CasADi symbolic rotation, the equations of :mod:`cueing.felt_motion`), at
  every maneuver sample (100 Hz) inside every interval. The small-angle linearisation would make
  the problem a QP in the perception, but its error (tilt of 10-15 deg: 1-3 % of the tilt cue, plus
  the rotation-induced terms at the head) would be an error of the bound itself.
- Perception: the pilot's linear model (``Pilot.linear_system()``, Tustin at the maneuver's sample
  time, the discretisation the pilot model itself uses), propagated through each interval exactly
  (its matrices stacked per interval), against the vehicle's linear perception computed once by
  ``Pilot.perceive``. Objective ``sum_c w_c mean_t(((y_sim_c - y_veh_c) / th_c)^2)`` on the LINEAR
  perception, plus a tiny regularisation on the accelerations and the jerk.
- Legs: exact inverse kinematics ``L_i = |o + R(q) p_i - b_i|``, its rate ``J(q) q'`` and its
  acceleration ``J q'' + (dJ/dt) q'`` (CasADi forward derivatives), bounded at every node and
  every interval midpoint, with margins for what happens between them.
- From neutral to neutral: q = q' = q'' = 0 at the first and last node; the pilot starts at rest.
- Seat (default: the seed's sustained-force seat, the filters' default; ``seat=None`` for the
  platform alone): its two block forces are two more controls per interval, inside a convex part
  of its range (:func:`seat_force_region`), through its small-signal lag to the pilot's
  seat-pressure models, exactly as :func:`cueing.evaluation.evaluate` applies a seat command.

The thresholds' dead zones are not smooth, so they are not in the objective. The dead zone is
1-Lipschitz, so the thresholded error of every sample is at most the linear one: the true cost,
measured by :func:`cueing.evaluation.evaluate` (``PerceptionError`` on the thresholded
perceptions), is at most the linear objective, and it is what the ratios use.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import tempfile
import threading
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.signal import cont2discrete

from cueing import validation
from cueing.cost import CostReport, CostWeights, PerceptionError
from cueing.errors import CueingError, InputError, SolverError
from cueing.felt_motion import DEFAULT_HEAD_POSITION, felt_motion, rest_specific_force
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception import CHANNELS, Pilot
from cueing.perception.pilot import REST
from cueing.washout.classical import SeatCommand
from cueing.washout.compiler import c_compiler, compiled_cache_directory
from platforms import EnvelopeReport, PoseTrajectory, StewartPlatform, SustainedForceSeat, load_platform

__all__ = ["OptimalMotion", "OptimalProblem", "OptimalResult", "NotCausalError", "compiled_cache_directory", "optimal_motion",
           "seat_force_region", "SOLVED_STATUSES"]

#: IPOPT return statuses accepted as a solution.
SOLVED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: The solvers' names in messages.
_SOLVER_NAMES = {"ipopt": "IPOPT", "fatrop": "Fatrop"}
#: Fatrop's return codes (its ``IpSolverReturnFlag``, in order), named in a failure's message.
_FATROP_RETURN_FLAGS = {0: "Success", 1: "MaxIterExceeded", 2: "StopAtAcceptablePoint", 3: "LocalInfeasibility",
                        4: "LineSearchFailed", 5: "ErrorInStepComputation", 6: "Unknown"}

_REST = np.array([REST[name] for name in CHANNELS])
#: Grid intervals per Fatrop stage by default. Measured through the OCP interface (build + solve,
#: one thread), stages of 5 / 2 / 1 intervals on the 0.1-s grid: 60-s 737 turbulence 41.0 / 30.7 /
#: 35.7 s, 40-s 737 speed brake 7.6 / 4.5 / 4.1 s, 80-s seed otolith doublet 42.8 / 33.2 / 31.3 s;
#: on the 0.05-s grid, the 737 turbulence with 2 / 4 / 10 intervals: 47.3 / 73.4 / 59.6 s.
_FATROP_STAGE_INTERVALS = 2
#: Most grid intervals per stage with compiled derivatives (gcc's time grows steeply with the stage).
_MAX_COMPILED_STAGE = 2
#: Fatrop through its OCP C interface (:mod:`cueing.washout.fatrop_ocp`) rather than CasADi's
#: ``nlpsol`` (the same iterations, a set-up linear in the stages instead of quadratic).
_FATROP_OCP = True
#: Disk space the compiled stage libraries may take together [bytes] (the stage shapes least
#: recently used go first): the libraries of a stage of 2 intervals on the 0.1-s grid are about 3 MB.
_LIBRARY_CACHE_BYTES = 256 << 20
#: A library no index names is left alone for this long [s]: a parallel build writes its index
#: after compiling its libraries.
_UNINDEXED_LIBRARY_AGE_S = 3600.0
#: The stage functions built in this process, by :meth:`OptimalProblem._digest` of what they are
#: built from (the most recent last): another problem on the same grid (another maneuver, the next
#: solve of a grid refinement) reuses them instead of differentiating the same expressions again.
#: Measured, a 12-s maneuver on the 0.8-s grid: build 17 s, of which 12 s are the symbolic Hessians.
_STAGE_FUNCTIONS: dict[str, dict] = {}
_STAGE_FUNCTIONS_LOCK = threading.Lock()   # a Dask worker may build problems in threads
#: How many stage shapes :data:`_STAGE_FUNCTIONS` keeps.
_STAGE_FUNCTIONS_KEPT = 8
#: Typical input magnitudes [m/s^2, rad/s] used to scale the pilot's states to O(1).
_TYPICAL_INPUT = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
#: The unit of the seat's controls in the NLP [N]: the change of a block's force from its 1-g
#: force (87.5 N by default), so that the controls are O(1) like the accelerations.
_SEAT_FORCE_UNIT = 100.0
#: The seat's block-force region in the NLP keeps this far [N] inside the seat's range: each block
#: at least this (near zero force the seat's stroke and pressures bind before the block's own
#: limit), and their sum this below the largest the compartments allow.
_SEAT_FORCE_MARGIN = 5.0
# seat_force_region's results by (seat type, SeatParams).
_SEAT_REGIONS: dict = {}


class NotCausalError(CueingError, NotImplementedError):
    """The offline optimum needs the whole maneuver: it has no real-time ``step``."""


@dataclass(frozen=True, eq=False)
class OptimalResult:
    """The offline optimum of one maneuver.

    Attributes
    ----------
    trajectory : PoseTrajectory
        The optimal platform motion on the maneuver's time base, with its analytic velocity and
        acceleration (the piecewise cubic of the solution, not a re-fit).
    objective : float
        IPOPT's objective at the solution: ``perception_objective`` + regularisation.
    perception_objective : float
        The linear perception cost ``sum_c w_c mean(((y_sim - y_veh) / th)^2)`` of the solution,
        as the NLP computes it.
    cost : CostReport
        The true cost: ``evaluate()`` of the trajectory (thresholded perceptions), what ratios use.
    envelope : EnvelopeReport
        ``platform.check(trajectory, from_rest=True)``, as :func:`~cueing.evaluation.evaluate`
        checks a run (``ok`` is guaranteed: otherwise SolverError).
    status : str
        IPOPT's return status (one of ``SOLVED_STATUSES``).
    iterations : int
        IPOPT iterations (all attempts).
    solve_time_s : float
        Wall-clock time in IPOPT (all attempts) [s].
    build_time_s : float
        Wall-clock time to build the NLP [s] (0 when a built problem was reused).
    attempts : int
        Solves needed: 1, or more when the 100-Hz check found a violation between the grid's
        constraint points and the margins were widened.
    interval : float
        Grid interval [s].
    n_variables, n_constraints : int
        Size of the NLP.
    evaluation : Evaluation
        The whole ``evaluate()`` result (felt motion, perceptions).
    seat_command : SeatCommand or None
        The command of the seat the optimum drives (``seat``), None without one.
    """

    trajectory: PoseTrajectory
    objective: float
    perception_objective: float
    cost: CostReport
    envelope: EnvelopeReport
    status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    attempts: int
    interval: float
    n_variables: int
    n_constraints: int
    evaluation: object
    seat_command: SeatCommand | None = None


class _Part(NamedTuple):
    """Stages of the NLP that share one set of stage functions (CasADi ``map`` over ``count``)."""

    functions: dict
    X: object        # local variables, one column per stage (MX)
    yref: object     # their reference samples (MX)
    lam: object      # their constraints' multipliers (MX)
    row: int         # first constraint row of the first stage
    col: int         # first variable of the first stage
    row_step: int    # rows from one stage to the next
    col_step: int    # variables from one stage to the next
    count: int

    def rows(self) -> np.ndarray:
        return self.row + self.row_step * np.arange(self.count)

    def cols(self) -> np.ndarray:
        return self.col + self.col_step * np.arange(self.count)


class _Fixed:
    """A washout that replays one trajectory and seat command (to score them with evaluate)."""

    def __init__(self, trajectory, platform, seat=None, seat_command=None):
        self.trajectory = trajectory
        self.platform = platform
        self.seat = seat
        self.seat_command = seat_command

    def run(self, motion):
        return self.trajectory

    def run_with_seat(self, motion):
        return self.trajectory, self.seat_command


def _platform(platform) -> StewartPlatform:
    return platform if isinstance(platform, StewartPlatform) else load_platform(platform, "platform")


def _pilot_and_weights(pilot, cost) -> tuple[Pilot, CostWeights]:
    if cost is None or isinstance(cost, CostWeights):
        weights = CostWeights() if cost is None else cost
    elif isinstance(cost, PerceptionError):
        weights = cost.weights
        pilot = cost.pilot if pilot is None else pilot
    else:
        raise InputError(f"cost: expected CostWeights or PerceptionError, got {type(cost).__name__}")
    pilot = Pilot() if pilot is None else pilot
    if not isinstance(pilot, Pilot):
        raise InputError(f"pilot: expected Pilot, got {type(pilot).__name__}")
    return pilot, weights


def _motion(maneuver) -> HeadMotion:
    if isinstance(maneuver, HeadMotion):
        return maneuver
    if isinstance(maneuver, str):
        from cueing import maneuvers

        return maneuvers.load(maneuver)
    raise InputError(f"maneuver: expected a HeadMotion or a maneuver name, got {type(maneuver).__name__}")


def _head(head_position) -> np.ndarray:
    if head_position is None:
        head_position = DEFAULT_HEAD_POSITION
    return np.array(validation.signal(head_position, 3, None, "head_position"), dtype=float)


def _dm(ca, matrix):
    """A CasADi DM of a SciPy sparse matrix, from its compressed columns (``ca.DM(matrix)`` takes
    0.4 s for the 60-s problem's gradient map)."""
    matrix = matrix.tocsc()
    matrix.sum_duplicates()   # sorted, each entry once: CasADi's check of the compressed columns
    sparsity = ca.Sparsity(matrix.shape[0], matrix.shape[1], matrix.indptr.tolist(), matrix.indices.tolist())
    return ca.DM(sparsity, matrix.data.tolist())


def _cubic(p, v, a0, a1, h, tau):
    """Pose, rate and acceleration at ``tau`` (..., n) into an interval of length ``h``, with the
    acceleration linear from ``a0`` to ``a1`` (works on numpy arrays and CasADi symbols)."""
    jerk = (a1 - a0) / h
    pose = p + v * tau + a0 * (tau**2 / 2) + jerk * (tau**3 / 6)
    rate = v + a0 * tau + jerk * (tau**2 / 2)
    acc = a0 + jerk * tau
    return pose, rate, acc


def _seat_load(seat: SustainedForceSeat, left, right) -> tuple[np.ndarray, np.ndarray]:
    """The load and lateral force [g] that the seat's static allocation turns into these block
    forces [N] (its block-force equations, inverted)."""
    p = seat.params
    load = (left + right) / p.tuberosity_force_1g
    lateral = (left - right) * p.tuberosity_spacing / (2.0 * p.com_height * p.tuberosity_force_1g)
    return load, lateral


def seat_force_region(seat: SustainedForceSeat) -> tuple[float, float]:
    """A region of the seat's two block forces inside its range of operation [N].

    ``(low, high)``: every pair with ``F_left >= low``, ``F_right >= low`` and ``F_left + F_right
    <= high`` is a command :meth:`~platforms.SustainedForceSeat.allocate` takes without clipping
    (checked on a grid of about 2 N, from ``low`` = :data:`_SEAT_FORCE_MARGIN` and the largest sum
    of the range of operation less that margin, narrowed by that margin at the end that clips
    until the check holds). The seat's whole
    range is not convex (near zero force a block's lateral share is limited by the stroke and the
    compartments' pressure, near the largest sum by the compartments' load), so the offline
    optimum keeps to this convex part of it: 10 N / 505 N by default, against 0 N / 550 N at the
    range's corners.

    Parameters
    ----------
    seat : SustainedForceSeat

    Returns
    -------
    (float, float)
        The lowest block force and the highest sum of the two [N].
    """
    try:   # the same seat model: the same region (its search takes 0.3 s of a problem's build)
        key = (type(seat), seat.params)
        hash(key)
    except TypeError:
        key = None
    if key is not None and key in _SEAT_REGIONS:
        return _SEAT_REGIONS[key]
    region = _seat_force_region(seat)
    if key is not None:
        _SEAT_REGIONS[key] = region
    return region


def _seat_force_region(seat: SustainedForceSeat) -> tuple[float, float]:
    """:func:`seat_force_region`, searched."""
    step = _SEAT_FORCE_MARGIN
    low = step
    high = seat.operating_range().max_load_g * seat.params.tuberosity_force_1g - low
    while high > 4 * low:
        total = np.linspace(2 * low, high, 256)[:, None]
        share = np.linspace(-1.0, 1.0, 257)[None, :] * (total - 2 * low)   # F_left - F_right
        total, share = (a.ravel() for a in np.broadcast_arrays(total, share))
        clipped = seat.allocate(*_seat_load(seat, (total + share) / 2, (total - share) / 2)).clipped
        if not clipped.any():
            return float(low), float(high)
        # Clipped at small loads (one block near zero force: the seat pan tilts to its stroke
        # end) raises the lowest force; at large ones, lowers the highest sum.
        if (total[clipped] < 0.5 * (2 * low + high)).any():
            low += step
        else:
            high -= step
    raise InputError("seat: its range of operation leaves no block-force region for the offline optimum")


def _single_threaded_blas(ca) -> None:
    """One thread for CasADi's bundled OpenBLAS (used by MUMPS), when the per-interval derivatives
    run on several threads: otherwise the BLAS threads' busy waiting (seen as system time in
    IPOPT's timing statistics) competes with them for the cores. Process-wide for that library;
    a no-op if it is not there."""
    import ctypes
    import os

    for name in ("libcasadi-tp-openblas.so.0", "libcasadi-tp-openblas.so"):
        path = os.path.join(os.path.dirname(ca.__file__), name)
        if os.path.exists(path):
            try:
                ctypes.CDLL(path).openblas_set_num_threads(1)
            except (OSError, AttributeError):
                pass
            return


class OptimalProblem:
    """The offline optimal-control problem for maneuvers of one length, built once.

    Parameters
    ----------
    n_samples : int
        Samples of the maneuvers to solve (T).
    dt : float
        Their sample time [s].
    platform : StewartPlatform or str
    pilot : Pilot, optional
    weights : CostWeights, optional
    head_position : array_like, shape (3,), optional
        Pilot's head in the platform frame [m]; default ``cueing.evaluation.DEFAULT_HEAD_POSITION``.
    interval : float
        Grid interval [s]; rounded to a whole number of samples (default 0.1 s). The cost is not
        always converged in it (Fatrop, 0.2 / 0.1 / 0.05 s): the c172x Dutch roll 72.1 / 71.3 / 71.0,
        the 737 speed brake 93.8 / 93.1 / 92.9, the 737 turbulence 143.4 / 104.7 / 99.4, the 737 Dutch
        roll 16.97 / 4.69 / 1.54 — the last with accelerations at 6-7 Hz (median power) on 0.05 s:
        the problem has no bandwidth or effort limit beyond the legs', and the perception models
        rate such motion as nearly free.
    stroke_margin : float, optional
        Kept from each end of the stroke at the constraint points [m]. Default
        ``leg_accel_max (interval / 2)^2 / 8 + 0.5 mm``: the most a leg with that acceleration can
        overshoot a chord between constraint points half an interval apart.
    speed_margin, accel_margin : float, optional
        Relative margins on the leg speed and acceleration limits at the constraint points
        (defaults ``0.5 interval`` per second for both: 5 % at 0.1 s; with 2 % on the speed, the
        737 turbulence overshot the speed limit by 0.2 mm/s between constraint points and needed a
        second solve with all margins widened: slower and a higher cost). The 100-Hz check takes
        backward differences, which are averages
        of the continuous speed and acceleration, so only what happens between constraint points
        needs a margin.
    regularisation : (float, float)
        Weights of ``mean(|q''|^2)`` and ``mean(|q'''|^2)`` in the objective (defaults 1e-6, 1e-8):
        only to make the optimum unique where the perception does not care. The first also
        weighs the seat's controls (block-force changes in units of 100 N).
    tol, max_iter, max_cpu_time : float, int, float
        IPOPT's ``tol`` (also its complementarity tolerance; the dual infeasibility tolerance is
        ``10 tol``), ``max_iter`` and ``max_cpu_time`` [s]. The constraints are held to 1e-8
        whatever ``tol`` is (the piecewise cubic must join at the nodes). Default ``tol`` 1e-3:
        on the 60-s 737 turbulence 62 iterations and 42 s against 86 and 59 s at 1e-6, for a cost
        0.2 % higher (104.8 against 104.6): the tail of the interior-point iterations buys little
        of the bound.
    hessian : str
        ``"exact"`` (default): the exact Hessian of the Lagrangian, assembled from each interval's
        symbolic (SX) Hessian; ``"gauss-newton"``: the residuals' J^T J only (PSD, but it ignores
        the felt motion's and the legs' curvature and needs about ten times more iterations).
    threads : int
        Threads for the per-interval derivative evaluations (CasADi ``map``; default 1).
    stage_intervals : int, optional
        Grid intervals per stage (default 1 with IPOPT, 2 with Fatrop): the nodes inside a stage
        are eliminated (computed from its controls), the same problem with fewer, larger stages.
        With ``compile`` at most 2 (gcc takes about 75 s once for a stage of 2 intervals on the
        0.1-s grid, over 10 minutes for 5). Measured, 60-s 737 turbulence on 0.1 s, Fatrop with
        compiled stages of 2 intervals: build 0.95 s + solve 7.9 s with the seat (35 iterations),
        0.9 s + 11.1 s without it (57; this machine's speed swings by up to 40 % within minutes);
        compiled stages of 3 intervals, without the seat, measured with the limit lifted: a
        compile of 293 s, then a solve of 14.5 s (52 iterations).
    solver : {"ipopt", "fatrop"}
        ``"ipopt"`` (default): IPOPT with MUMPS on the whole sparse KKT system. ``"fatrop"``: Fatrop
        (also in the CasADi wheel), an interior-point method of the same family (filter line
        search) whose linear solver is a Riccati recursion over the stages, so its cost grows
        linearly with the maneuver's length; same problem, same tolerance. It is driven through
        its OCP C interface (:mod:`cueing.washout.fatrop_ocp`, compiled once with the system's C
        compiler), whose set-up is linear in the stages: CasADi's ``nlpsol`` interface, the
        fallback where that cannot be compiled, builds the same solver in a time quadratic in the
        stages (9-11 s for the 300 stages of the 60-s maneuver, against 1 s). Measured (build +
        solve, 0.1-s grid, two threads, through ``nlpsol``): 80-s seed otolith doublet 27 s
        against IPOPT's 43 s, 30-s c172x Dutch roll 9.3 s against 7.9 s, 40-s 737 speed brake
        8.9 s against 7.4 s; the 60-s 737 turbulence: ``benchmarks/bench_optimal.py``.
    compile : bool
        Compile the regular stage's values (its share of f and g), gradient, Jacobian and Hessian
        to machine code with the system's C compiler (``$CC``, else ``gcc`` or ``cc``; ``-O1``),
        instead of CasADi's virtual machine: about 4x faster derivatives and 2-5x faster values,
        for a compile of 10-90 s the first time a stage of that shape is built. The libraries are
        kept on disk (:func:`compiled_cache_directory`), named by a hash of their generated source
        and listed in an index named by a hash of what the stage is built from, so a later build
        neither compiles nor generates them again; they keep to 256 MB, the stage shapes least
        recently used out first. Without a compiler: a warning, and the virtual machine.
    tilt_rate_rule : bool
        Hold the platform's roll and pitch rates (Euler rates) at every node and interval midpoint
        within ``[min(0, w_v) - th, max(0, w_v) + th]``, with ``w_v`` the vehicle's roll or pitch
        rate there and ``th`` the pilot's canal threshold: the rule the MPC (at 0.9 th) and the
        tuned classical washout obey (issues 6 and 7: no rotation the vehicle does not make above
        the threshold). Default False: the bound of *any* filter, which may rotate the platform
        as the perception cost sees fit (on the 737 Dutch roll the optimum pitches at up to
        0.5 rad/s, the vehicle not at all). True: the bound of the filters that keep that rule.
    end : {"neutral", "rest"}
        The last node: at neutral at rest (default, the problem from neutral to neutral), or at
        rest anywhere in the envelope (``"rest"``, as :meth:`solve_after` always ends). A filter
        need not end at neutral: one still holding a yaw or a tilt when the maneuver stops can
        cost less than the neutral-ended optimum, which spends part of the maneuver on its way
        back. On a 12-s yaw-rate step of 0.2 rad/s from 1 s (hexapod-1.2m, 0.1-s grid) the MPC ends
        at 0.32 rad of yaw and costs 4.21 (linear 9.58), the optimum ending at neutral 6.98
        (10.03), at rest 5.6 (7.0); on 20 s the neutral-ended one is below the MPC's linear cost
        again. The built-in maneuvers end back at their trim, and the ratio table uses the default.
        As after a filter (:meth:`solve_after`), the last sample's perception is still taken at
        neutral: one sample of the objective.
    seat : SustainedForceSeat or None
        The sustained-force seat the optimum drives as well (default one with the seed's
        parameters, the seat the MPC and the classical washout drive by default); None: the
        platform alone. Its two block forces are two more controls, held over each grid interval, within
        :func:`seat_force_region` (the largest convex part of the seat's range checked), through
        the seat's small-signal lag to the pilot's seat-pressure models, as
        :func:`cueing.evaluation.evaluate` applies a seat command: the bound of the filters that
        drive that seat; without it the MPC with preview came below the optimum on the seed's seat
        doublet. Measured on the 16 built-in maneuvers (0.1-s grid, Fatrop), under the
        seat-pressure model before :attr:`~cueing.perception.SeatPressureParams.tuberosity_share`
        (which made the seat channels 3.1x too sensitive to the body's load): the optimum with the
        seat costs 0.46-0.79x the one without on the seed's lateral and otolith maneuvers, 0.75x
        on the 737 Dutch roll, 0.91-0.93x on the turbulence, 0.98-1.0x elsewhere; the 60-s 737
        turbulence takes 35 iterations with it, 57 without. The solution's
        command is :attr:`OptimalResult.seat_command`. The seat is at rest over the first interval
        and on the last sample, as the pose is at the ends.

    Notes
    -----
    Grid nodes ``t_k = k h``, each with pose q_k, rate v_k, acceleration a_k and the pilot's scaled
    discrete state z_k (x = S z); the control of interval k is the acceleration step
    ``d_k = a_{k+1} - a_k``. In interval k, with tau in [0, h_k):

    .. math::

        q(t_k + tau) = q_k + v_k tau + a_k tau^2/2 + d_k tau^3 / (6 h_k)

    and its derivatives. At each maneuver sample j in the interval the exact felt motion
    u_j = (f - f_rest, omega)(q, q', q'') feeds the Tustin-discretised pilot
    x_{j+1} = A x_j + B u_j, y_j = C x_j + D u_j, whose M steps are stacked into one linear map per
    interval. The decision vector is stage-wise, ``[w_0, d_0 ... d_{G-1}, w_G, ...]`` with
    ``w = (q, v, a, z)`` at each stage's first node (G = ``stage_intervals``; the nodes inside a
    stage follow from its steps), and each stage's first rows close the gap to the next stage:
    ``w_{k+G} - F(w_k, d)`` with F the cubic's end values and z_{k+1} = A^M z_k +
    sum_j A^{M-1-j} B u_j chained over the stage's intervals. The reference y_veh is
    ``Pilot.perceive(vehicle).linear``. Objective:

    .. math::

        J = \\frac1T \\sum_t \\sum_c w_c \\left(\\frac{y_c(t) - y_{veh,c}(t)}{th_c}\\right)^2
            + \\epsilon_a \\overline{|q''|^2} + \\epsilon_j \\overline{|q'''|^2}

    Leg constraints at every node and interval midpoint: ``L`` within ``[leg_min + m, leg_max - m]``,
    ``|J q'|`` and ``|J q'' + (dJ/dt) q'|`` within the (margined) speed and acceleration limits.
    The last sample's perception (neutral at rest: u = 0) is a term of the last node alone, so the
    Lagrangian's Hessian is block diagonal over the stages, as Fatrop requires.
    """

    def __init__(self, n_samples: int, dt: float, platform="hexapod-1.2m", pilot: Pilot | None = None,
                 weights: CostWeights | None = None, head_position=None, interval: float = 0.1,
                 stroke_margin: float | None = None, speed_margin: float | None = None,
                 accel_margin: float | None = None,
                 regularisation=(1e-6, 1e-8), tol: float = 1e-3, max_iter: int = 1000,
                 max_cpu_time: float = 300.0, hessian: str = "exact", threads: int = 1, solver: str = "ipopt",
                 compile: bool = False, stage_intervals: int | None = None, tilt_rate_rule: bool = False,
                 seat: SustainedForceSeat | None = SustainedForceSeat(), end: str = "neutral"):
        start = time.perf_counter()
        self.n_samples = int(n_samples)
        if self.n_samples < 3:
            raise InputError(f"n_samples: expected at least 3 samples, got {n_samples!r}")
        self.dt = validation.sample_time(dt)
        self.platform = _platform(platform)
        self.pilot, self.weights = _pilot_and_weights(pilot, weights)
        self.head_position = _head(head_position)
        validation.positive(interval, "interval")
        self.M = max(1, int(round(interval / self.dt)))
        self.interval = self.M * self.dt
        # The default margins grow with the interval (what a leg may do between constraint points):
        # the relative speed and acceleration margins reach 1 at 2 s, the stroke margin half the
        # stroke sooner (a stroke of a millimetre or less has no room at all: stroke_margin's error).
        widest = math.inf
        if speed_margin is None or accel_margin is None:
            widest = 2.0
        room = self.platform.stroke / 2 - 5e-4
        if stroke_margin is None and room > 0:
            widest = min(widest, 2.0 * math.sqrt(8.0 * room / self.platform.leg_accel_max))
        if self.interval >= widest:
            raise InputError(f"interval: expected less than {widest:.3g} s with the default margins (they grow with "
                             f"the interval until no stroke, speed or acceleration is left), got {interval!r}")
        if self.n_samples < self.M + 2:   # one interval: fixed at both ends, nothing left to choose
            raise InputError(f"n_samples: expected a maneuver of at least two grid intervals ({self.M + 2} samples "
                             f"of {self.dt:g} s with interval {self.interval:g} s), got {self.n_samples}")
        validation.positive(tol, "tol")
        if stroke_margin is None:
            stroke_margin = self.platform.leg_accel_max * (self.interval / 2) ** 2 / 8 + 5e-4
        validation.positive(stroke_margin, "stroke_margin", allow_zero=True)
        speed_margin = 0.5 * self.interval if speed_margin is None else speed_margin
        accel_margin = 0.5 * self.interval if accel_margin is None else accel_margin
        for name, value in (("speed_margin", speed_margin), ("accel_margin", accel_margin)):
            if not (0.0 <= value < 1.0):
                raise InputError(f"{name}: expected a relative margin in [0, 1), got {value!r}")
        self.stroke_margin, self.speed_margin, self.accel_margin = float(stroke_margin), float(speed_margin), float(accel_margin)
        self.regularisation = tuple(float(x) for x in regularisation)
        self.options = dict(tol=float(tol), max_iter=int(max_iter), max_cpu_time=float(max_cpu_time))
        if hessian not in ("gauss-newton", "exact"):
            raise InputError(f"hessian: expected 'gauss-newton' or 'exact', got {hessian!r}")
        self.hessian = hessian
        if solver not in ("ipopt", "fatrop"):
            raise InputError(f"solver: expected 'ipopt' or 'fatrop', got {solver!r}")
        self.solver = solver
        self.compile = bool(compile)
        self.compiled = False
        if stage_intervals is None:
            stage_intervals = _FATROP_STAGE_INTERVALS if solver == "fatrop" else 1
        stage_intervals = validation.whole(stage_intervals, "stage_intervals", 1)
        if compile and stage_intervals > _MAX_COMPILED_STAGE:
            raise InputError(f"stage_intervals: expected at most {_MAX_COMPILED_STAGE} with compile=True (gcc needs "
                             f"over 10 minutes for a stage of 5 intervals), got {stage_intervals!r}")
        self.stage_intervals = stage_intervals
        self.tilt_rate_rule = bool(tilt_rate_rule)
        if end not in ("neutral", "rest"):
            raise InputError(f"end: expected 'neutral' or 'rest', got {end!r}")
        self.end = end
        if seat is not None and not isinstance(seat, SustainedForceSeat):
            raise InputError(f"seat: expected SustainedForceSeat or None, got {type(seat).__name__}")
        self.seat = seat
        self.seat_region = None if seat is None else seat_force_region(seat)
        self._seat_rest = None if seat is None else seat.allocate(1.0, 0.0).block_forces   # 1-g forces [N]
        # Constraint rows per grid interval: the legs (L, L', L'') at its midpoint and first node,
        # then with the rule the roll and pitch rates there, with a seat the sum of its forces.
        self._rows_per_interval = 36 + (4 if self.tilt_rate_rule else 0) + (1 if seat is not None else 0)
        self._rate_bounds = None   # (lo, hi) of the rate rows, (n_intervals, 4), while solving
        self._first_node = None    # the first node's (q, v, a, z) while solving after a filter (solve_after)
        self.threads = max(1, int(threads))
        self.parallelization = "thread" if self.threads > 1 else "serial"
        self._pilot_model()
        self._build()
        self._bounds(self.stroke_margin, self.speed_margin, self.accel_margin)
        self.build_time_s = time.perf_counter() - start

    # ----------------------------------------------------------------- the pilot, discretised
    def _pilot_model(self):
        seat = self.seat is not None
        sys = self.pilot.linear_system(seat_force_inputs=seat)
        A, B, C, D = (np.asarray(x, dtype=float) for x in (sys.A, sys.B, sys.C, sys.D))
        typical = _TYPICAL_INPUT
        if seat:
            # The seat's controls: each block's force change c [_SEAT_FORCE_UNIT N] through the
            # seat's small-signal lag, then as a pressure on the pilot's tuberosity (times its load
            # area): what evaluate() does with a seat command (Tustin of this cascade is the
            # cascade of the Tustin filters it runs, so the perception is the same to round-off).
            tau = float(self.seat.time_constant)
            gain = self.pilot.params.seat.load_area / (self.seat.params.tuberosity_area / 2.0)
            n = A.shape[0]
            A = np.block([[A, gain * B[:, 6:8]], [np.zeros((2, n)), -np.eye(2) / tau]])
            B = np.block([[B[:, :6], np.zeros((n, 2))], [np.zeros((2, 6)), np.eye(2) * _SEAT_FORCE_UNIT / tau]])
            C, D = np.hstack([C, gain * D[:, 6:8]]), np.hstack([D[:, :6], np.zeros((D.shape[0], 2))])
            typical = np.concatenate([typical, [1.0, 1.0]])
        w = self.weights.as_array()
        th = np.array([self.pilot.thresholds[name][0] for name in CHANNELS])
        if (th <= 0).any():
            name = CHANNELS[int(np.argmax(th <= 0))]
            raise InputError(f"pilot: channel {name} has a zero threshold; the error has no unit to be measured in")
        out = np.flatnonzero(w > 0)
        if out.size == 0:
            raise InputError("weights: expected at least one channel with a nonzero weight, got all zero")
        # The states that reach a weighted channel (the pilot is block diagonal: most do).
        keep = np.any(C[out] != 0, axis=0)
        while True:
            more = keep | np.any(A[keep] != 0, axis=0)
            if (more == keep).all():
                break
            keep = more
        A, B, C, D = A[np.ix_(keep, keep)], B[keep], C[np.ix_(out, keep)], D[out]
        # Outputs in weighted threshold units: e = sqrt(w) (y - y_veh) / th.
        scale = np.sqrt(w[out]) / th[out]
        C, D = C * scale[:, None], D * scale[:, None]
        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), self.dt, method="bilinear")
        # State scaling x = S z from the steps of typical inputs, so that z is O(1).
        nx = A.shape[0]
        peak = np.zeros(nx)
        for k in range(typical.size):
            x = np.zeros(nx)
            for _ in range(int(round(10.0 / self.dt))):
                x = Ad @ x + Bd[:, k] * typical[k]
                peak = np.maximum(peak, np.abs(x))
        S = np.where(peak > 0, peak, 1.0)
        self._out, self._scale = out, scale
        self._Ad, self._Bd, self._Cd, self._Dd, self._S = Ad, Bd, Cd, Dd, S
        self.n_pilot_states = nx
        self.n_channels = out.size
        self._n_in = typical.size                  # the pilot's inputs per sample: felt motion (6), seat (2)
        self._nu = 6 + (2 if seat else 0)          # controls per grid interval: acceleration step, seat

    def _interval_maps(self, M: int):
        """Stacked maps of M pilot steps: Y = Phi z + Gam U, z_next = Az z + Bz U (U = [u_0; ...])."""
        Ad, Bd, Cd, Dd, S = self._Ad, self._Bd, self._Cd, self._Dd, self._S
        nx, ny, ni = Ad.shape[0], Cd.shape[0], self._n_in
        powers = [np.eye(nx)]
        for _ in range(M):
            powers.append(Ad @ powers[-1])
        Phi = np.vstack([Cd @ powers[j] * S for j in range(M)])
        Gam = np.zeros((ny * M, ni * M))
        for j in range(M):
            Gam[j * ny:(j + 1) * ny, j * ni:(j + 1) * ni] = Dd
            for i in range(j):
                Gam[j * ny:(j + 1) * ny, i * ni:(i + 1) * ni] = Cd @ powers[j - 1 - i] @ Bd
        Az = powers[M] * S / S[:, None]
        Bz = np.hstack([powers[M - 1 - i] @ Bd for i in range(M)]) / S[:, None]
        return Phi, Gam, Az, Bz

    # ----------------------------------------------------------------- the NLP
    def _symbolic(self, ca):
        """Felt motion and leg functions in CasADi SX."""
        q, qd, qdd = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("qdd", 6)
        phi, theta, psi = q[3], q[4], q[5]
        cr, sr, cp, sp, cy, sy = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta), ca.cos(psi), ca.sin(psi)
        R = ca.vertcat(
            ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            ca.horzcat(-sp, cp * sr, cp * cr))
        dphi, dtheta, dpsi = qd[3], qd[4], qd[5]
        ddphi, ddtheta, ddpsi = qdd[3], qdd[4], qdd[5]
        omega = ca.vertcat(dphi - dpsi * sp, dtheta * cr + dpsi * sr * cp, -dtheta * sr + dpsi * cr * cp)
        alpha = ca.vertcat(
            ddphi - ddpsi * sp - dpsi * dtheta * cp,
            ddtheta * cr - dtheta * dphi * sr + ddpsi * sr * cp + dpsi * (dphi * cr * cp - dtheta * sr * sp),
            -ddtheta * sr - dtheta * dphi * cr + ddpsi * cr * cp - dpsi * (dphi * sr * cp + dtheta * cr * sp))
        r = ca.DM(self.head_position)
        g = ca.DM([0.0, 0.0, STANDARD_GRAVITY])
        f = ca.mtimes(R.T, qdd[:3] - g) + ca.cross(alpha, r) + ca.cross(omega, ca.cross(omega, r))
        u = ca.vertcat(f + ca.DM([0.0, 0.0, STANDARD_GRAVITY]), omega)
        felt = ca.Function("felt", [q, qd, qdd], [u])
        P = self.platform
        o = ca.DM(P.neutral_position) + q[:3]
        legs = []
        for i in range(6):
            leg = o + ca.mtimes(R, ca.DM(P.platform_joints[i])) - ca.DM(P.base_joints[i])
            legs.append(ca.norm_2(leg))
        L = ca.vertcat(*legs)
        Ld = ca.jtimes(L, q, qd)
        Ldd = ca.jtimes(Ld, ca.vertcat(q, qd), ca.vertcat(qd, qdd))
        legf = ca.Function("legs", [q, qd, qdd], [ca.vertcat(L, Ld, Ldd)])
        return felt, legf

    def _stage_function(self, ca, felt, legf, lengths, derivatives=True):
        """Constraints and objective of one stage from its local variables X = [x_k; u_k; x_{k+1}]
        (built by :meth:`_build_stage_function`, or the same functions built before in this
        process: :data:`_STAGE_FUNCTIONS`)."""
        key = self._digest(ca, "stage functions", tuple(int(n) for n in lengths), self.dt, bool(derivatives))
        with _STAGE_FUNCTIONS_LOCK:
            functions = _STAGE_FUNCTIONS.pop(key, None)
        if functions is None:
            functions = self._build_stage_function(ca, felt, legf, lengths, derivatives)
        with _STAGE_FUNCTIONS_LOCK:
            _STAGE_FUNCTIONS[key] = functions   # the most recently used last
            while len(_STAGE_FUNCTIONS) > _STAGE_FUNCTIONS_KEPT:
                del _STAGE_FUNCTIONS[next(iter(_STAGE_FUNCTIONS))]
        return dict(functions)

    def _build_stage_function(self, ca, felt, legf, lengths, derivatives=True):
        """Constraints and objective of one stage from its local variables X = [x_k; u_k; x_{k+1}].

        A stage is ``len(lengths)`` grid intervals of ``lengths[i]`` samples each. ``x = [q, q',
        q'', z]`` is the state at the stage's first node, ``u`` the change of acceleration over
        each of its intervals (the jerk times the interval: scaled like the accelerations, which
        IPOPT's iterations are sensitive to), with a seat followed by the seat's two block-force
        changes held over the interval (in ``_SEAT_FORCE_UNIT``); the nodes inside the stage
        follow from them. ``c`` = the gap-closing rows ``x_{k+1} - F(x_k, u_k)`` (pose, rate,
        acceleration and the pilot's state at the stage's end), then for each interval the legs
        at its midpoint and at its first node (with the rule the roll and pitch rates there, with a
        seat the sum of its block-force changes); ``obj`` = the stage's share
        of the perception cost and of the regularisation. Only ``x_{k+1}`` enters linearly, so the
        Hessian lives in the stage's own ``[x_k, u_k]`` block (what a Riccati-based solver needs).
        ``derivatives=False``: ``value`` only (the derivatives come from compiled libraries).
        """
        nw, nu, n_int = self._nw, self._nu, len(lengths)
        X = ca.SX.sym("X", 2 * nw + nu * n_int)
        p, v, a0, z = X[0:6], X[6:12], X[12:18], X[18:nw]
        x1 = X[nw + nu * n_int:]
        yref = ca.SX.sym("yref", self.n_channels * int(sum(lengths)))
        # 1 / samples and 1 / duration as inputs, not constants: the same code for every maneuver
        # length (a compiled library is reused).
        scales = ca.SX.sym("scales", 2)
        ea, ej = self.regularisation
        Ys, legs, reg = [], [], 0
        for i, M in enumerate(lengths):
            h = M * self.dt
            Phi, Gam, Az, Bz = self._interval_maps(M)
            step = X[nw + nu * i:nw + nu * i + 6]   # the acceleration's change over the interval
            seat = X[nw + nu * i + 6:nw + nu * (i + 1)]   # the seat's block forces (held over it)
            a1 = a0 + step
            U = ca.vertcat(*[ca.vertcat(felt(*_cubic(p, v, a0, a1, h, j * self.dt)), seat) for j in range(M)])
            Ys.append(ca.mtimes(ca.DM(Phi), z) + ca.mtimes(ca.DM(Gam), U))
            mid = _cubic(p, v, a0, a1, h, h / 2)
            legs += [legf(*mid), legf(p, v, a0)]
            if self.tilt_rate_rule:
                legs += [mid[1][3:5], v[3:5]]
            if self.seat is not None:
                legs += [ca.sum1(seat)]
            reg += ea * h * (ca.sumsqr(a0) + ca.sumsqr(a1) + ca.sumsqr(seat)) / 2 + ej * ca.sumsqr(step) / h
            p_next, v_next, _ = _cubic(p, v, a0, a1, h, h)
            p, v, a0, z = p_next, v_next, a1, ca.mtimes(ca.DM(Az), z) + ca.mtimes(ca.DM(Bz), U)
        Y = ca.vertcat(*Ys)
        perception = ca.sumsqr(Y - yref) * scales[0]
        c = ca.vertcat(x1 - ca.vertcat(p, v, a0, z), *legs)
        obj = perception + reg * scales[1]
        return self._functions(ca, X, yref, scales, c, obj, perception, Y, derivatives)

    def _terminal_function(self, ca):
        """The last sample's perception from the last node alone (neutral at rest, zero
        acceleration: u = 0 and y = C x_N), X = x_N."""
        X = ca.SX.sym("X", self._nw)
        yref = ca.SX.sym("yref", self.n_channels)
        scales = ca.SX.sym("scales", 2)
        Y = ca.mtimes(ca.DM(self._Cd * self._S), X[18:])
        perception = ca.sumsqr(Y - yref) * scales[0]
        return self._functions(ca, X, yref, scales, ca.SX(0, 1), perception, perception, Y)

    def _functions(self, ca, X, yref, scales, c, obj, perception, Y, derivatives=True):
        value = ca.Function("interval_value", [X, yref, scales], [c, obj, perception])
        if not derivatives:
            return dict(value=value, n_c=c.numel())
        lam_f, lam = ca.SX.sym("lam_f"), ca.SX.sym("lam", c.numel())
        lagrangian = lam_f * obj + ca.dot(lam, c)
        if self.hessian == "exact":
            H, lagrangian_grad = ca.hessian(lagrangian, X)
        else:  # Gauss-Newton: the perception residuals' J^T J, no constraint curvature (PSD)
            K = ca.jacobian(Y, X)
            H = lam_f * (2.0 * scales[0] * ca.mtimes(K.T, K) + ca.hessian(obj - perception, X)[0])
            lagrangian_grad = ca.gradient(lagrangian, X)
        return dict(
            value=value,
            grad=ca.Function("interval_grad", [X, yref, scales], [ca.gradient(obj, X)]),
            jac=ca.Function("interval_jac", [X, yref, scales], [ca.jacobian(c, X)]),
            # The Lagrangian's gradient with its Hessian: Fatrop asks for both at once, and the
            # Hessian's reverse sweep has the gradient already.
            hess=ca.Function("interval_hess", [X, yref, scales, lam_f, lam], [ca.triu(H), lagrangian_grad]),
            n_c=c.numel())

    def _compiled_stage(self, ca, felt, legf, lengths) -> dict:
        """The stage functions of ``lengths`` (see :meth:`_stage_function`) with grad, jac and hess
        compiled (see ``compile``), and ``value`` compiled as ``value_compiled``. ``value`` itself
        stays symbolic: the solvers' f and g are built from it and CasADi differentiates them (a
        library has no derivatives); the functions that evaluate f and g call the compiled one.

        The libraries are named by a hash of their generated source. An index file, named by a
        hash of what the stage is built from (:meth:`_digest`), lists them, so that a later build
        finds them without generating the symbolic derivatives and their source again (2 s of a
        60-s problem's build). Without a compiler: a warning, and the symbolic functions.
        """
        compiler = c_compiler()
        if compiler is None:
            warnings.warn("optimal_motion: compile=True but no C compiler ($CC, gcc, cc) was found; the "
                          "derivatives run on CasADi's virtual machine", stacklevel=4)
            return self._stage_function(ca, felt, legf, lengths)
        directory = compiled_cache_directory()
        try:
            directory.mkdir(parents=True, exist_ok=True)
            # The built solvers that earlier versions cached here (240 MB for a 60-s maneuver): none
            # is written or read any more.
            for solver in directory.glob("optimal_motion-*.casadi"):
                solver.unlink(missing_ok=True)
        except OSError as error:
            warnings.warn(f"optimal_motion: compile=True but the cache directory {directory} cannot be written "
                          f"({error}); the derivatives run on CasADi's virtual machine", stacklevel=4)
            return self._stage_function(ca, felt, legf, lengths)
        flags = ["-O1", "-fPIC", "-shared"]
        index = directory / f"interval-{self._digest(ca, 'stage', tuple(lengths), self.dt, flags)}.json"
        names = {"value_compiled": "interval_value", "grad": "interval_grad", "jac": "interval_jac",
                 "hess": "interval_hess"}
        try:
            libraries = {key: directory / name for key, name in json.loads(index.read_text()).items()}
            if set(libraries) != set(names) or not all(path.is_file() for path in libraries.values()):
                raise ValueError("incomplete")
        except (OSError, ValueError, AttributeError, TypeError):
            libraries = None
        if libraries is not None:
            out = self._stage_function(ca, felt, legf, lengths, derivatives=False)
            os.utime(index)  # the most recently used: the last to be pruned
        else:
            out = self._stage_function(ca, felt, legf, lengths)
            libraries = self._compile(ca, [out["value" if key == "value_compiled" else key] for key in names],
                                      compiler, flags, directory)
            if libraries is None:
                return out
            libraries = dict(zip(names, libraries))
            partial = index.with_suffix(f".{os.getpid()}.tmp")
            partial.write_text(json.dumps({key: path.name for key, path in libraries.items()}))
            os.replace(partial, index)  # atomic: a parallel build sees the whole file or none
            _prune_libraries(directory, index)
        for key, name in names.items():
            out[key] = ca.external(name, str(libraries[key]))
        self.compiled = True
        return out

    @staticmethod
    def _compile(ca, functions: list, compiler: str, flags: list, directory: Path) -> list[Path] | None:
        """The libraries of ``functions`` in ``directory``, each compiled unless one of the same
        generated source is there; None (and a warning for each that failed) if any compile fails,
        the others kept for the next build.

        The sources are generated here, one after the other (CasADi's code generator), and
        compiled side by side, one compiler per core, the largest first: on the 0.1-s grid the
        Hessian's takes 23 s of the four's 34 s for a stage of one interval, 135 of 154 s for two.
        """
        with tempfile.TemporaryDirectory(dir=directory) as tmp:
            jobs = []   # (name, source, library)
            for function in functions:
                generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
                generator.add(function)
                generator.generate(tmp + os.sep)
                source = Path(tmp, f"{function.name()}.c")
                key = hashlib.sha256(source.read_bytes() + " ".join(flags).encode()
                                     + ca.__version__.encode()).hexdigest()[:24]
                jobs.append((function.name(), source, directory / f"{function.name()}-{key}.so"))

            def build(job) -> str | None:
                """The compiler's complaint if it failed, else None (the library in place)."""
                name, source, library = job
                if library.exists():
                    return None
                built = Path(tmp, library.name)
                run = subprocess.run([compiler, *flags, str(source), "-o", str(built)], capture_output=True, text=True)
                if run.returncode != 0:
                    return run.stderr[-300:]
                os.replace(built, library)  # atomic: a parallel build sees the whole file or none
                return None

            largest_first = sorted(jobs, key=lambda job: job[1].stat().st_size, reverse=True)
            with ThreadPoolExecutor(max_workers=min(len(jobs), os.cpu_count() or 1)) as pool:
                errors = dict(zip((job[0] for job in largest_first), pool.map(build, largest_first)))
        for name, error in errors.items():
            if error is not None:
                warnings.warn(f"optimal_motion: compiling {name} failed ({error}); the derivatives run on CasADi's "
                              "virtual machine", stacklevel=5)
        if any(error is not None for error in errors.values()):
            return None
        return [library for _, _, library in jobs]

    def _build(self):
        import casadi as ca
        import scipy.sparse as sp

        if self.threads > 1:
            _single_threaded_blas(ca)
        ny, nx = self.n_channels, self.n_pilot_states
        nw = self._nw = 18 + nx
        T, M, G = self.n_samples, self.M, self.stage_intervals
        n_int = -(-(T - 1) // M)               # intervals; the last one has M_L <= M samples
        self.M_last = (T - 1) - (n_int - 1) * M
        N = self.N = -(-n_int // G)            # stages of G intervals; the last one has G_L <= G
        self.G_last = n_int - (N - 1) * G
        self.n_intervals = n_int
        nu = self._nu
        stride = self._stride = nw + nu * G    # x_k then u_k, for every stage but the last
        last_lengths = [M] * (self.G_last - 1) + [self.M_last]
        n_x = stride * (N - 1) + nw + nu * self.G_last + nw
        n_c, n_c_last = nw + self._rows_per_interval * G, nw + self._rows_per_interval * self.G_last
        n_g = n_c * (N - 1) + n_c_last
        n_reg = N - 1
        self._last_node = stride * n_reg + nw + nu * self.G_last
        # Each interval's first control (its acceleration step) in the decision vector.
        k = np.arange(n_int)
        self._control_columns = stride * (k // G) + nw + nu * (k % G)
        self._seat_columns = self._control_columns[:, None] + np.arange(6, nu)   # (n_int, 0 or 2)
        # The interval of each maneuver sample (the last sample is the last interval's end).
        self._sample_interval = np.minimum(np.arange(T) // M, n_int - 1)
        self.n_variables, self.n_constraints = n_x, n_g
        felt, legf = self._symbolic(ca)
        x = ca.MX.sym("x", n_x)
        par = ca.MX.sym("yref", ny * T)
        lam_f = ca.MX.sym("lam_f")
        reg_f = None
        if N > 1:
            reg_f = (self._compiled_stage(ca, felt, legf, [M] * G) if self.compile
                     else self._stage_function(ca, felt, legf, [M] * G))
        last_f = self._stage_function(ca, felt, legf, last_lengths)
        end_f = self._terminal_function(ca)
        assert last_f["n_c"] == n_c_last
        lam_g = ca.MX.sym("lam_g", n_g)
        # The local variables of stage k are x_k, u_k, x_{k+1}: contiguous in x.
        parts = []
        if n_reg:
            nX = stride + nw
            index = (stride * np.arange(n_reg)[None, :] + np.arange(nX)[:, None]).ravel(order="F")
            Xr = ca.reshape(x[index.tolist()], nX, n_reg)
            Yr = ca.reshape(par[:ny * M * G * n_reg], ny * M * G, n_reg)
            Lr = ca.reshape(lam_g[:n_c * n_reg], n_c, n_reg)
            parts.append(_Part(reg_f, Xr, Yr, Lr, 0, 0, n_c, stride, n_reg))
        col = stride * n_reg
        parts.append(_Part(last_f, x[col:], par[ny * M * G * n_reg:ny * (T - 1)], lam_g[n_c * n_reg:], n_c * n_reg,
                           col, 0, 0, 1))
        terminal = _Part(end_f, x[self._last_node:], par[ny * (T - 1):], ca.MX(0, 1), n_g, self._last_node, 0, 0, 1)

        def call(fs, name, *args, count):
            fn = fs[name] if count == 1 else fs[name].map(count, self.parallelization, self.threads)
            return fn(*args)

        scales = ca.DM([1.0 / T, 1.0 / ((T - 1) * self.dt)])
        values = [call(part.functions, "value", part.X, part.yref, scales, count=part.count)
                  for part in parts + [terminal]]
        g = ca.vertcat(*[ca.vec(v[0]) for v in values[:-1]])
        f = sum(ca.sum2(v[1]) for v in values)
        # The same from the compiled stages, for the functions the solver evaluates (with the
        # symbolic ones, nlp_f and nlp_g took 12.5 ms each on the 60-s problem).
        if self.compiled:
            values = [call(part.functions, "value_compiled" if "value_compiled" in part.functions else "value",
                           part.X, part.yref, scales, count=part.count) for part in parts + [terminal]]
        g_eval = ca.vertcat(*[ca.vec(v[0]) for v in values[:-1]])
        f_eval = sum(ca.sum2(v[1]) for v in values)
        perception = sum(ca.sum2(v[2]) for v in values)

        def scatter(pieces, rows_of, cols_of, shape):
            """Global sparse matrix from per-stage blocks: (MX nonzeros, Sparsity); ``rows_of`` and
            ``cols_of`` give the offsets of a part's stage blocks."""
            nz, grows, gcols = [], [], []
            for part, (block, sparsity) in pieces:
                r, c = (np.asarray(a) for a in sparsity.get_triplet())
                grows.append((rows_of(part)[:, None] + r[None, :]).ravel())
                gcols.append((cols_of(part)[:, None] + c[None, :]).ravel())
                nz.append(block.nz[:])
            grows, gcols = np.concatenate(grows), np.concatenate(gcols)
            lin = gcols.astype(np.int64) * shape[0] + grows
            unique, inverse = np.unique(lin, return_inverse=True)
            source = ca.vertcat(*nz)
            if unique.size == lin.size:
                order = np.empty_like(inverse)
                order[inverse] = np.arange(lin.size)
                values_ = source[order.tolist()]
            else:   # blocks that overlap add up
                A = sp.csc_matrix((np.ones(lin.size), (inverse, np.arange(lin.size))), shape=(unique.size, lin.size))
                values_ = ca.mtimes(_dm(ca, A), source)
            # Column-major and sorted (np.unique): the compressed columns directly (Sparsity.triplet
            # sorts again: 0.2 s of a 60-s problem's build).
            colind = np.searchsorted(unique // shape[0], np.arange(shape[1] + 1))
            sparsity = ca.Sparsity(shape[0], shape[1], colind.tolist(), (unique % shape[0]).tolist())
            return ca.MX(sparsity, values_)

        zero = lambda part: np.zeros(part.count, dtype=int)
        pieces = lambda name, *extra, with_terminal=True: [
            (part, (call(part.functions, name, part.X, part.yref, scales, *[e(part) for e in extra], count=part.count),
                    part.functions[name].sparsity_out(0))) for part in parts + ([terminal] if with_terminal else [])]
        grad = scatter(pieces("grad"), _Part.cols, zero, (n_x, 1))
        jac = scatter(pieces("jac", with_terminal=False), _Part.rows, _Part.cols, (n_g, n_x))
        # One call of each stage's Hessian function for both of its outputs (two calls would
        # evaluate it twice).
        hess_calls = [(part, call(part.functions, "hess", part.X, part.yref, scales, lam_f, part.lam,
                                  count=part.count)) for part in parts + [terminal]]
        hess = scatter([(part, (out[0], part.functions["hess"].sparsity_out(0))) for part, out in hess_calls],
                       _Part.cols, _Part.cols, (n_x, n_x))
        lagrangian_grad = scatter([(part, (out[1], part.functions["hess"].sparsity_out(1)))
                                   for part, out in hess_calls], _Part.cols, zero, (n_x, 1))
        self._perception = ca.Function("perception", [x, par], [perception])
        functions = {"grad_f": ca.Function("nlp_grad_f", [x, par], [f_eval, grad]),
                     "jac_g": ca.Function("nlp_jac_g", [x, par], [g_eval, jac]),
                     "hess_lag": ca.Function("nlp_hess_l", [x, par, lam_f, lam_g], [hess])}
        evaluations = {"nlp_f": ca.Function("nlp_f", [x, par], [f_eval]),
                       "nlp_g": ca.Function("nlp_g", [x, par], [g_eval])}
        nlp = {"x": x, "p": par, "f": f, "g": g}
        tol = self.options["tol"]
        if self.solver == "fatrop":
            # The stage structure: x_k (nw), u_k (6 per interval, 8 with a seat), the gap-closing
            # rows, then each interval's rows.
            # Its oracle functions (the function cache): f and g, the gradient alone, the Jacobian
            # with g, and the Lagrangian's gradient with its full symmetric Hessian.
            cache = {**evaluations, "nlp_grad_f": ca.Function("nlp_grad_f", [x, par], [grad]),
                     "nlp_jac_g": functions["jac_g"],
                     "nlp_hess_l": ca.Function("nlp_hess_l", [x, par, lam_f, lam_g],
                                               [lagrangian_grad, ca.triu2symm(hess)])}
            opts = {"structure_detection": "manual", "N": N, "nx": [nw] * (N + 1),
                    "nu": [nu * G] * (N - 1) + [nu * self.G_last, 0],
                    "ng": [n_c - nw] * (N - 1) + [n_c_last - nw, 0],
                    "print_time": False, "cache": cache,
                    # The first barrier 0.1, not IPOPT's 1e-2: compiled stages of 2 intervals on
                    # 0.1 s, iterations with 1e-2 / 0.1: 60-s 737 turbulence 80 / 57, c172x
                    # turbulence 164 / 51, 737 roll into turn 1000 (failed) / 415, throttle step
                    # 547 / 408, speed brake 12 / 10, c172x Dutch roll 19 / 15, 737 Dutch roll 39
                    # / 52, otolith doublet 8 / 42 (1e-2 stopped at a cost of 0.764, 0.1 reached
                    # 0.308); costs within 0.5 % elsewhere (c172x turbulence 3.4 % lower).
                    "fatrop": {"print_level": 0, "tol": tol,
                               "max_iter": self.options["max_iter"], "mu_init": 0.1}}
            self._warm_solver = None
            self._solver = self._fatrop_ocp(cache, opts["fatrop"], n_c, n_g) if _FATROP_OCP else None
            if self._solver is None:
                self._solver = ca.nlpsol("optimal_motion", "fatrop", nlp, opts)
        else:
            opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                    "ipopt.linear_solver": "mumps", "ipopt.tol": tol,
                    "ipopt.acceptable_tol": max(1e-4, 100 * tol),
                    "ipopt.compl_inf_tol": tol, "ipopt.dual_inf_tol": 10 * tol,
                    "ipopt.constr_viol_tol": 1e-8, "ipopt.acceptable_constr_viol_tol": 1e-6,
                    "ipopt.max_iter": self.options["max_iter"], "ipopt.max_cpu_time": self.options["max_cpu_time"],
                    # Monotone barrier from mu = 1e-2 (the start, neutral at rest, is feasible and
                    # near the bounds only where the maneuver drives the legs): 86 iterations on the
                    # 60-s 737 turbulence against 94 with the adaptive strategy, 35 against 50 on 15 s.
                    "ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-2,
                    # The constraints' first multipliers 0, not IPOPT's least-squares estimate (a
                    # factorisation of its own: 1 s of the 60-s 737 turbulence, the same 20
                    # iterations; the same iterations and costs on 7 other maneuvers).
                    "ipopt.constr_mult_init_max": 0.0, **functions, "cache": evaluations}
            self._solver = ca.nlpsol("optimal_motion", "ipopt", nlp, opts)
            # The retry after a 100-Hz violation starts from the previous solution and its multipliers
            # (the margins only move a little): an interior-point warm start with a small barrier.
            warm = dict(opts)
            warm.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-5,
                         "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_slack_bound_push": 1e-6,
                         "ipopt.warm_start_mult_bound_push": 1e-6})
            self._warm_solver = ca.nlpsol("optimal_motion_warm", "ipopt", nlp, warm)

    def _fatrop_ocp(self, functions: dict, options: dict, n_c: int, n_g: int):
        """Fatrop through its OCP C interface (:class:`~cueing.washout.fatrop_ocp.FatropOCP`, set up
        in a time linear in the stages), or None where it cannot be compiled."""
        from cueing.washout.fatrop_ocp import FatropOCP

        N, nw, stride = self.N, self._nw, self._stride
        starts = [k * stride for k in range(N)] + [self._last_node]
        x_columns = [(a, a + nw) for a in starts]
        u_columns = [(a + nw, b) for a, b in zip(starts[:-1], starts[1:])] + [(starts[-1] + nw,) * 2]
        row_starts = [k * n_c for k in range(N)] + [n_g]
        gap_rows = [(a, a + nw) for a in row_starts[:-1]]
        other_rows = [(a + nw, b) for a, b in zip(row_starts[:-1], row_starts[1:])] + [(n_g, n_g)]
        try:
            return FatropOCP(functions, x_columns, u_columns, gap_rows, other_rows, options, c_compiler(),
                             compiled_cache_directory())
        except SolverError as error:
            warnings.warn(f"optimal_motion: {error}; using CasADi's Fatrop interface", stacklevel=4)
            return None

    # ----------------------------------------------------------------- the compiled stages on disk
    def _digest(self, ca, *extra) -> str:
        """A hash of what the problem's functions are built from: this module's source, CasADi's
        version, the pilot's discretised model and weights (with a seat's lag), the platform's
        joints, the head position, the regularisation, the Hessian, the tilt-rate rule, the seat's
        force region, and ``extra``."""
        digest = hashlib.sha256(Path(__file__).read_bytes())
        digest.update(ca.__version__.encode())
        P = self.platform
        for array in (self._Ad, self._Bd, self._Cd, self._Dd, self._S, P.neutral_position, P.platform_joints,
                      P.base_joints, self.head_position, [STANDARD_GRAVITY]):
            digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
        digest.update(repr((self.regularisation, self.hessian, self.tilt_rate_rule, self.seat_region, extra)).encode())
        return digest.hexdigest()[:24]

    def _bounds(self, stroke_margin, speed_margin, accel_margin):
        P, nw = self.platform, self._nw
        lbx = np.full(self.n_variables, -np.inf)
        ubx = np.full(self.n_variables, np.inf)
        # Neutral at rest at both ends (and the pilot at rest at the start); after a filter (or
        # with end="rest"), from its state, and at rest at the end but not at neutral (a filter
        # need not end there: it may hold a tilt); the last node has no rows, the margins cover it
        # as between nodes.
        lbx[:nw] = ubx[:nw] = 0.0 if self._first_node is None else self._first_node
        at_neutral = self._first_node is None and self.end == "neutral"
        end = self._last_node + (0 if at_neutral else 6)
        lbx[end:self._last_node + 18] = ubx[end:self._last_node + 18] = 0.0
        lo = np.concatenate([np.full(6, P.leg_min + stroke_margin), np.full(6, -P.leg_speed_max * (1 - speed_margin)),
                             np.full(6, -P.leg_accel_max * (1 - accel_margin))])
        hi = np.concatenate([np.full(6, P.leg_max - stroke_margin), -lo[6:]])
        if lo[0] >= hi[0]:
            raise InputError(f"stroke_margin: expected less than half the stroke, got {stroke_margin!r} m")
        # Each interval's rows (legs at its midpoint and node, then the rates), each stage's gap rows first.
        n_int = self.n_intervals
        lo_rows, hi_rows = np.tile(lo, (n_int, 2)), np.tile(hi, (n_int, 2))
        if self.tilt_rate_rule:
            rate_lo, rate_hi = self._rate_bounds or (np.full((n_int, 4), -np.inf), np.full((n_int, 4), np.inf))
            lo_rows, hi_rows = np.hstack([lo_rows, rate_lo]), np.hstack([hi_rows, rate_hi])
        if self.seat is not None:
            # Each block's force change from its 1-g force, and their sum, within the region.
            low, high = self.seat_region
            rest, columns = self._seat_rest, self._seat_columns
            lbx[columns] = (low - rest) / _SEAT_FORCE_UNIT
            ubx[columns] = (high - low - rest[::-1]) / _SEAT_FORCE_UNIT
            # At rest over the first interval, as the seat is before the record.
            if self._first_node is None:
                lbx[columns[0]] = ubx[columns[0]] = 0.0
            lo_rows = np.hstack([lo_rows, np.full((n_int, 1), -np.inf)])
            hi_rows = np.hstack([hi_rows, np.full((n_int, 1), (high - rest.sum()) / _SEAT_FORCE_UNIT)])
        if self._first_node is not None:
            # The first node is the filter's state: its rows (legs, and rates with the rule) are
            # what the filter did, not a choice; the midpoint's rows after it hold as everywhere.
            lo_rows[0, 18:36] = -np.inf
            hi_rows[0, 18:36] = np.inf
            if self.tilt_rate_rule:
                lo_rows[0, 38:40], hi_rows[0, 38:40] = -np.inf, np.inf
        self._lbx, self._ubx = lbx, ubx
        starts = self.stage_intervals * np.arange(self.N)
        gap = np.zeros(nw)
        self._lbg = np.concatenate([np.concatenate([gap, lo_rows[k:k + self.stage_intervals].ravel()]) for k in starts])
        self._ubg = np.concatenate([np.concatenate([gap, hi_rows[k:k + self.stage_intervals].ravel()]) for k in starts])

    def _tilt_rate_bounds(self, motion: HeadMotion) -> tuple[np.ndarray, np.ndarray]:
        """Bounds (n_intervals, 4) of the roll and pitch rates at each interval's midpoint and first
        node: the vehicle's rate there widened to include zero, plus or minus the canal threshold."""
        k = np.arange(self.n_intervals)
        h = np.where(k < self.n_intervals - 1, self.M, self.M_last) * self.dt
        node = motion.t[0] + k * self.M * self.dt
        times = np.stack([node + h / 2, node], axis=1)                         # (n_int, 2)
        th = np.array([self.pilot.thresholds[name][0] for name in ("canal_roll", "canal_pitch")])
        w = np.stack([np.interp(times, motion.t, motion.angular_velocity[:, axis]) for axis in (0, 1)], axis=2)
        lo = (np.minimum(0.0, w) - th).reshape(self.n_intervals, 4)           # (mid roll, mid pitch, node roll, node pitch)
        hi = (np.maximum(0.0, w) + th).reshape(self.n_intervals, 4)
        return lo, hi

    # ----------------------------------------------------------------- solving
    def reference(self, motion: HeadMotion):
        """The vehicle's perception and its weighted linear channels, shape (ny, T)."""
        vehicle = self.pilot.perceive(motion)
        y = (vehicle.linear - _REST)[:, self._out] * self._scale
        return vehicle, y.T

    def _check_motion(self, motion: HeadMotion):
        if not isinstance(motion, HeadMotion):
            raise InputError(f"motion: expected HeadMotion, got {type(motion).__name__}")
        if len(motion) != self.n_samples:
            raise InputError(f"motion: expected {self.n_samples} samples (the problem's), got {len(motion)}")
        if abs(motion.dt - self.dt) > 1e-9 * self.dt:
            raise InputError(f"motion: expected dt = {self.dt} s (the problem's), got {motion.dt} s")

    def nodes(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, rate and acceleration (n_intervals + 1, 6) at every grid node of a solution vector:
        the stages' first nodes as stored, the nodes inside a stage integrated from its acceleration steps."""
        w = np.asarray(w, dtype=float).ravel()
        G, M, dt = self.stage_intervals, self.M, self.dt
        P, V, A = (np.empty((self.n_intervals + 1, 6)) for _ in range(3))
        k = 0
        for stage in range(self.N):
            start = self._stride * stage
            p, v, a = w[start:start + 6], w[start + 6:start + 12], w[start + 12:start + 18]
            for i in range(G if stage < self.N - 1 else self.G_last):
                P[k], V[k], A[k] = p, v, a
                h = (M if k < self.n_intervals - 1 else self.M_last) * dt
                a1 = a + w[self._control_columns[k]:self._control_columns[k] + 6]
                p, v, _ = _cubic(p, v, a, a1, h, h)
                a = a1
                k += 1
        end = self._last_node
        P[k], V[k], A[k] = w[end:end + 6], w[end + 6:end + 12], w[end + 12:end + 18]
        return P, V, A

    def trajectory(self, w: np.ndarray, t: np.ndarray) -> PoseTrajectory:
        """The 100-Hz trajectory of a solution vector: the piecewise cubic, sampled exactly."""
        P, V, A = self.nodes(w)
        T, n_int = self.n_samples, self.n_intervals
        k = self._sample_interval
        tau = (np.arange(T) - k * self.M)[:, None] * self.dt
        h = np.where(k < n_int - 1, self.M, self.M_last)[:, None] * self.dt
        pose, rate, acc = _cubic(P[k], V[k], A[k], A[k + 1], h, tau)
        pose[-1], rate[-1], acc[-1] = P[-1], V[-1], A[-1]
        return PoseTrajectory(t, pose, rate, acc)

    def seat_command(self, w: np.ndarray, t: np.ndarray) -> SeatCommand | None:
        """The seat command of a solution vector on the maneuver's time base (None without a seat):
        each interval's block forces as the load and lateral force that
        :meth:`~platforms.SustainedForceSeat.allocate` turns into them, at rest on the last sample."""
        if self.seat is None:
            return None
        w = np.asarray(w, dtype=float).ravel()
        forces = self._seat_rest + _SEAT_FORCE_UNIT * w[self._seat_columns]   # (n_int, 2) [N]
        held = forces[self._sample_interval]
        load, lateral = _seat_load(self.seat, held[:, 0], held[:, 1])
        load[-1], lateral[-1] = 1.0, 0.0
        return SeatCommand(t=np.asarray(t, dtype=float), load_g=load, lateral_g=lateral)

    def initial_guess(self, trajectory: PoseTrajectory, seat_command: SeatCommand | None = None) -> np.ndarray:
        """A decision vector from a platform trajectory on the problem's time base (a start point).

        The pose, rate and acceleration at the stages' first nodes and the acceleration steps
        between nodes are the trajectory's samples there; the pilot's states are its linear model
        driven by the trajectory's exact felt motion and the seat's forces. A trajectory that is
        not a piecewise cubic on the grid leaves small gaps, which the solver closes.

        With a seat, each interval's block forces are those of ``seat_command`` (as allocated,
        averaged over the interval, within the problem's bounds), or the 1-g forces without one.
        """
        if not isinstance(trajectory, PoseTrajectory):
            raise InputError(f"initial: expected a PoseTrajectory, got {type(trajectory).__name__}")
        if len(trajectory.t) != self.n_samples or abs(trajectory.dt - self.dt) > 1e-9 * self.dt:
            raise InputError(f"initial: expected {self.n_samples} samples at dt = {self.dt} s (the problem's), "
                             f"got {len(trajectory.t)} at {trajectory.dt} s")
        seat = self._seat_guess(seat_command)                     # (n_intervals, 0 or 2)
        held = seat[self._sample_interval]
        held[-1] = 0.0                                            # the last sample at rest
        z = self._pilot_states(trajectory, held)
        node = np.minimum(np.arange(self.n_intervals + 1) * self.M, self.n_samples - 1)
        A = trajectory.acceleration[node]
        w = np.zeros(self.n_variables)
        nw, G = self._nw, self.stage_intervals
        for stage in range(self.N + 1):
            k = min(stage * G, self.n_intervals)
            start = self._stride * stage if stage < self.N else self._last_node
            n = node[k]
            w[start:start + nw] = np.concatenate([trajectory.pose[n], trajectory.velocity[n], A[k], z[n]])
        steps = np.diff(A, axis=0)
        w[self._control_columns[:, None] + np.arange(6)] = steps
        w[self._seat_columns] = seat
        return w

    def _pilot_states(self, trajectory: PoseTrajectory, seat_inputs: np.ndarray,
                      rates_from_acceleration: bool = False) -> np.ndarray:
        """The pilot model's state at every sample of ``trajectory`` (x_n after n inputs), in the
        NLP's scaling, driven by its exact felt motion and the seat's controls per sample (T, 0 or
        2; block-force changes in units of 100 N). It starts, as
        :func:`cueing.evaluation.simulator_perception` does, in the steady state of the platform at
        rest at the first pose, the seat idle (a filter's first command may already move).

        ``rates_from_acceleration``: the angular velocity the canals and the neck of
        :meth:`Pilot.perceive` see, which take the angular acceleration through Tustin, from a steady past of none: the
        felt angular acceleration integrated by the trapezoidal rule, after a steady rate of
        ``omega_0 - alpha_0 dt / 2``. For a filter's trajectory, whose rates and accelerations
        need not agree that way (the MPC's are Euler steps per sample, and its first sample
        already accelerates: with the rates as they are, the cost after its motion was 0.3 % off)."""
        felt = felt_motion(trajectory, self.head_position)
        omega, past = felt.angular_velocity, felt.angular_velocity[0]
        if rates_from_acceleration:
            alpha = felt.angular_acceleration
            omega = omega[0] + np.vstack([np.zeros((1, 3)), np.cumsum((alpha[1:] + alpha[:-1]) * (self.dt / 2), axis=0)])
            past = omega[0] - alpha[0] * (self.dt / 2)
        u = np.hstack([felt.specific_force + np.array([0.0, 0.0, STANDARD_GRAVITY]), omega, seat_inputs])
        rest = rest_specific_force(trajectory.pose[0]) + np.array([0.0, 0.0, STANDARD_GRAVITY])
        steady = np.concatenate([rest, past, np.zeros(seat_inputs.shape[1])])
        x = np.zeros((len(u), self.n_pilot_states))
        x[0] = np.linalg.solve(np.eye(self.n_pilot_states) - self._Ad, self._Bd @ steady)
        for n in range(1, len(u)):
            x[n] = self._Ad @ x[n - 1] + self._Bd @ u[n - 1]
        return x / self._S

    def _seat_guess(self, seat_command: SeatCommand | None) -> np.ndarray:
        """Each interval's seat controls (n_intervals, 2; (n_intervals, 0) without a seat) from a
        seat command: its allocated block forces' change, averaged over the interval, in bounds."""
        if seat_command is not None and not isinstance(seat_command, SeatCommand):
            raise InputError(f"initial_seat: expected a SeatCommand, got {type(seat_command).__name__}")
        if self.seat is None or seat_command is None:
            return np.zeros(self._seat_columns.shape)
        if np.shape(seat_command.load_g) != (self.n_samples,):
            raise InputError(f"initial_seat: expected {self.n_samples} samples (the problem's), "
                             f"got {np.shape(seat_command.load_g)}")
        change = self._seat_controls(seat_command)
        # The intervals' samples (the last sample is the last node's, at rest).
        k = self._sample_interval[:-1]
        mean = np.stack([np.bincount(k, change[:-1, j], self.n_intervals) for j in range(2)], axis=1)
        mean /= np.bincount(k, minlength=self.n_intervals)[:, None]
        return np.clip(mean, self._lbx[self._seat_columns], self._ubx[self._seat_columns])

    def _seat_controls(self, seat_command: SeatCommand) -> np.ndarray:
        """The seat's controls at every sample of a seat command (T, 2): its allocated block
        forces' change from their 1-g forces, in units of 100 N."""
        forces = self.seat.allocate(seat_command.load_g, seat_command.lateral_g).block_forces
        return (forces - self._seat_rest) / _SEAT_FORCE_UNIT

    def solve(self, motion: HeadMotion, max_attempts: int = 3, initial: PoseTrajectory | None = None,
              initial_seat: SeatCommand | None = None) -> OptimalResult:
        """The optimum for ``motion`` (a HeadMotion of ``n_samples`` samples at ``dt``).

        Parameters
        ----------
        motion : HeadMotion
        max_attempts : int
            Solves with widening margins before giving up on a 100-Hz envelope violation.
        initial : PoseTrajectory, optional
            Start point (see :meth:`initial_guess`), e.g. a filter's trajectory: the solver then
            looks for a local optimum near it (the problem is not convex; from neutral at rest,
            the default, it may end in another). Starting from a filter that keeps the problem's
            constraints makes the optimum's cost at most that filter's, up to the solver's tolerance.
        initial_seat : SeatCommand, optional
            With ``initial``, the seat command of the start point (e.g. the filter's), for a
            problem with a seat.

        Raises
        ------
        SolverError
            IPOPT did not succeed (the message names its status), or the solution still violates
            the 100-Hz envelope check after ``max_attempts`` solves with widening margins.
        """
        self._check_motion(motion)
        if initial is None and initial_seat is not None:
            raise InputError("initial_seat: expected it only with initial (the start point's trajectory)")
        x0 = np.zeros(self.n_variables) if initial is None else self.initial_guess(initial, initial_seat)
        return self._solve(motion, x0, max_attempts)

    def solve_after(self, motion: HeadMotion, trajectory: PoseTrajectory, seat_command: SeatCommand | None = None,
                    max_attempts: int = 3) -> OptimalResult:
        """The optimum that moves as a filter did until the onset and knows the whole maneuver from then on.

        The problem is that of the last ``n_samples`` samples of ``motion``: the onset is sample
        ``k = len(motion) - n_samples``. Its first node is the filter's state there: the pose,
        rate and acceleration of ``trajectory[k]`` and the pilot's models driven by the filter's
        felt motion and seat force until then; its reference is the vehicle's perception of the
        whole maneuver from sample ``k`` on. What the filter did before the onset is what any
        causal filter with its structure does on the input so far, whatever follows; so with
        ``tilt_rate_rule`` this is the filter's causal bound, if it keeps the rule: with its motion
        before the onset, no filter that keeps the rule does better after it (up to the grid and
        the solver's local optimum). A bound, not a cost a causal filter can reach. It ends at rest
        but not at neutral, as a filter may (holding a tilt); the last sample's perception is still
        taken at neutral, one sample of the objective, and the seat is at rest on it.

        Parameters
        ----------
        motion : HeadMotion
            The whole maneuver (``k + n_samples`` samples at ``dt``).
        trajectory : PoseTrajectory
            The filter's motion over the whole maneuver (the part from the onset on is the start
            point of the solver).
        seat_command : SeatCommand, optional
            The filter's seat command, for a problem with a seat (default: the seat at rest, 1 g).

        Returns
        -------
        OptimalResult
            Over the whole maneuver: ``trajectory`` and ``seat_command`` the filter's until the
            onset and the optimum's after it, ``cost`` and ``envelope`` of the two joined
            (:func:`cueing.evaluation.evaluate`); ``objective`` and ``perception_objective`` those
            of the problem from the onset on.

        Raises
        ------
        InputError
            ``motion``, ``trajectory`` or ``seat_command`` of the wrong type, length or sample time.
        SolverError
            As :meth:`solve`.
        """
        if not isinstance(motion, HeadMotion):
            raise InputError(f"motion: expected HeadMotion, got {type(motion).__name__}")
        k = len(motion) - self.n_samples
        if k < 1:
            raise InputError(f"motion: expected more than the problem's {self.n_samples} samples (the onset is "
                             f"its length less them), got {len(motion)}")
        if not isinstance(trajectory, PoseTrajectory):
            raise InputError(f"trajectory: expected a PoseTrajectory, got {type(trajectory).__name__}")
        if len(trajectory.t) != len(motion) or abs(trajectory.dt - self.dt) > 1e-9 * self.dt:
            raise InputError(f"trajectory: expected {len(motion)} samples at dt = {self.dt} s (the motion's), "
                             f"got {len(trajectory.t)} at {trajectory.dt} s")
        if seat_command is not None and not isinstance(seat_command, SeatCommand):
            raise InputError(f"seat_command: expected a SeatCommand, got {type(seat_command).__name__}")
        if seat_command is not None and np.shape(seat_command.load_g) != (len(motion),):
            raise InputError(f"seat_command: expected {len(motion)} samples (the motion's), "
                             f"got {np.shape(seat_command.load_g)}")
        if self.seat is not None and seat_command is None:
            seat_command = SeatCommand(t=trajectory.t, load_g=np.ones(len(motion)), lateral_g=np.zeros(len(motion)))
        seat_inputs = np.zeros((len(motion), 0)) if self.seat is None else self._seat_controls(seat_command)
        before = self.platform.check(PoseTrajectory(trajectory.t[:k + 1], trajectory.pose[:k + 1],
                                                    trajectory.velocity[:k + 1], trajectory.acceleration[:k + 1]),
                                     from_rest=True)  # the problem starts at neutral at rest
        if not before.ok:
            raise InputError(f"trajectory: expected a motion inside the platform's envelope before the onset, "
                             f"got {before.violations[0]}")
        z = self._pilot_states(trajectory, seat_inputs, rates_from_acceleration=True)
        first_node = np.concatenate([trajectory.pose[k], trajectory.velocity[k], trajectory.acceleration[k], z[k]])
        # The filter's own motion after the onset is the solver's start point.
        segment = PoseTrajectory(trajectory.t[k:], trajectory.pose[k:], trajectory.velocity[k:],
                                 trajectory.acceleration[k:])
        seat_after = None if self.seat is None else SeatCommand(seat_command.t[k:], seat_command.load_g[k:],
                                                                 seat_command.lateral_g[k:])
        x0 = self.initial_guess(segment, seat_after)
        x0[:self._nw] = first_node
        return self._solve(motion, x0, max_attempts, (k, trajectory, seat_command, first_node))

    def _solve(self, motion: HeadMotion, x0: np.ndarray, max_attempts: int, prefix=None) -> OptimalResult:
        """Solve from ``x0``, widening the margins until the 100-Hz check passes; ``prefix``
        ``(k, trajectory, seat_command, first_node)``: the problem is the part of ``motion`` from
        sample k on, after a filter's motion (:meth:`solve_after`)."""
        from cueing.evaluation import evaluate

        vehicle, yref = self.reference(motion)
        k = 0 if prefix is None else prefix[0]
        part = motion if prefix is None else HeadMotion(motion.t[k:], motion.specific_force[k:],
                                                         motion.angular_velocity[k:], motion.angular_acceleration[k:])
        self._check_motion(part)
        p = yref[:, k:].ravel(order="F")

        def joined(w):
            """The trajectory and seat command of a solution over the whole maneuver."""
            trajectory, seat_command = self.trajectory(w, part.t), self.seat_command(w, part.t)
            if prefix is None:
                return trajectory, seat_command
            _, before, seat_before, _ = prefix
            trajectory = PoseTrajectory(motion.t, *(np.concatenate([getattr(before, name)[:k], getattr(trajectory, name)])
                                                    for name in ("pose", "velocity", "acceleration")))
            if seat_command is not None:
                seat_command = SeatCommand(motion.t, np.concatenate([seat_before.load_g[:k], seat_command.load_g]),
                                           np.concatenate([seat_before.lateral_g[:k], seat_command.lateral_g]))
            return trajectory, seat_command

        iterations, solve_time = 0, 0.0
        margins = (self.stroke_margin, self.speed_margin, self.accel_margin)
        previous = None
        if self.tilt_rate_rule:
            self._rate_bounds = self._tilt_rate_bounds(part)
        self._first_node = None if prefix is None else prefix[3]
        try:
            for attempt in range(1, max_attempts + 1):
                self._bounds(*margins)
                bounds = dict(p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
                tries = [(self._solver, dict(x0=x0))]
                if previous is not None and self._warm_solver is not None:  # warm first; cold if it fails
                    tries.insert(0, (self._warm_solver, dict(x0=previous["x"], lam_x0=previous["lam_x"],
                                                             lam_g0=previous["lam_g"])))
                for solver, start_point in tries:
                    start = time.perf_counter()
                    sol = solver(**start_point, **bounds)
                    solve_time += time.perf_counter() - start
                    stats = solver.stats()
                    status = str(stats.get("return_status", "unknown"))
                    if self.solver == "fatrop" and stats.get("success"):
                        status = "Solve_Succeeded"
                    elif self.solver == "fatrop" and isinstance(stats.get("return_status"), int):
                        code = stats["return_status"]   # its OCP interface's bare return code
                        status = f"{code} ({_FATROP_RETURN_FLAGS.get(code, 'unknown')})"
                    iterations += int(stats.get("iter_count", 0))
                    if status in SOLVED_STATUSES:
                        break
                if status not in SOLVED_STATUSES:
                    raise SolverError(f"optimal_motion: {_SOLVER_NAMES[self.solver]} did not solve the problem: status {status} "
                                      f"after {stats.get('iter_count', '?')} iterations")
                w = np.asarray(sol["x"]).ravel()
                trajectory, seat_command = joined(w)
                envelope = self.platform.check(trajectory, from_rest=True)  # as evaluate() checks it
                if envelope.ok:
                    break
                x0, previous = w, sol
                margins = (2 * margins[0] + 1e-3, min(2 * margins[1] + 0.01, 0.5), min(2 * margins[2] + 0.01, 0.5))
            else:
                raise SolverError(f"optimal_motion: the solution violates the platform envelope between the "
                                  f"grid's constraint points after {max_attempts} attempts with widened margins: "
                                  f"{envelope.violations[0]}")
        finally:
            self._rate_bounds = self._first_node = None
            self._bounds(self.stroke_margin, self.speed_margin, self.accel_margin)
        objective = float(sol["f"])
        perception = float(self._perception(w, p))
        evaluation = evaluate(_Fixed(trajectory, self.platform, self.seat, seat_command), motion, self.platform,
                              self.pilot, self.weights, self.head_position, vehicle=vehicle)
        return OptimalResult(trajectory=trajectory, objective=objective, perception_objective=perception,
                             cost=evaluation.cost, envelope=evaluation.envelope, status=status,
                             iterations=iterations, solve_time_s=solve_time, build_time_s=0.0,
                             attempts=attempt, interval=self.interval, n_variables=self.n_variables,
                             n_constraints=self.n_constraints, evaluation=evaluation, seat_command=seat_command)


def _prune_libraries(directory: Path, keep: Path) -> None:
    """Keep the compiled stage libraries in ``directory`` within :data:`_LIBRARY_CACHE_BYTES`.

    The indexes (``interval-*.json``) count from the most recently used, each with the libraries
    it names; an index beyond the budget is removed (never ``keep``, the one just written), and
    then every library that no remaining index names, once it is older than
    :data:`_UNINDEXED_LIBRARY_AGE_S`.
    """
    named, kept = set(), 0
    indexes = [(path.stat().st_mtime, path) for path in directory.glob("interval-*.json")]
    for _, index in sorted(indexes, key=lambda entry: entry[0], reverse=True):
        try:
            names = set(json.loads(index.read_text()).values())
            size = sum((directory / name).stat().st_size for name in names - named if (directory / name).is_file())
        except (OSError, ValueError, AttributeError, TypeError):  # unreadable: a miss anyway
            names, size = set(), 0
        if index != keep and (not names or kept + size > _LIBRARY_CACHE_BYTES):
            index.unlink(missing_ok=True)
            continue
        named |= names
        kept += size
    now = time.time()
    for library in directory.glob("interval_*.so"):
        try:
            if library.name not in named and now - library.stat().st_mtime > _UNINDEXED_LIBRARY_AGE_S:
                library.unlink()
        except OSError:  # removed by a parallel prune
            pass


def optimal_motion(maneuver, platform="hexapod-1.2m", pilot: Pilot | None = None, cost=None, *,
                   head_position=None, interval: float = 0.1, initial: PoseTrajectory | None = None,
                   initial_seat: SeatCommand | None = None, **options) -> OptimalResult:
    """The offline optimal platform motion for a whole maneuver (the bound for causal filters).

    Parameters
    ----------
    maneuver : HeadMotion or str
        The vehicle motion at the pilot's head, or a built-in maneuver name.
    platform : StewartPlatform or str
        Default ``"hexapod-1.2m"``.
    pilot : Pilot, optional
        Default ``Pilot()`` (or the pilot of ``cost`` when it is a PerceptionError).
    cost : CostWeights or PerceptionError, optional
        The perception cost's weights (default all 1).
    head_position : array_like, shape (3,), optional
        Pilot's head in the platform frame [m]; default as in :func:`cueing.evaluation.evaluate`.
    interval : float
        Grid interval [s] (default 0.1 s: 10 samples at 100 Hz).
    initial : PoseTrajectory, optional
        Start point of the solver, e.g. a filter's trajectory (:meth:`OptimalProblem.solve`);
        default neutral at rest.
    initial_seat : SeatCommand, optional
        The start point's seat command (with ``initial``), e.g. the filter's.
    **options
        Passed to :class:`OptimalProblem` (margins, regularisation, ``tol``, ``max_iter``,
        ``max_cpu_time``, ``hessian``, ``threads``, ``solver``, ``compile``, ``tilt_rate_rule``,
        ``seat``: the seed's seat by default, None for the platform alone; ``end``: "rest" for an
        optimum that need not end at neutral).

    Returns
    -------
    OptimalResult
        ``trajectory``, ``objective``, ``cost`` (the evaluate() cost), ``status``, ``iterations``,
        ``solve_time_s``, ``build_time_s``.

    Raises
    ------
    SolverError
        IPOPT failed (status named) or the envelope check failed after widening the margins.
    """
    motion = _motion(maneuver)
    pilot, weights = _pilot_and_weights(pilot, cost)
    problem = OptimalProblem(len(motion), motion.dt, platform, pilot, weights, head_position, interval, **options)
    result = problem.solve(motion, initial=initial, initial_seat=initial_seat)
    return _with_build_time(result, problem.build_time_s)


def optimal_after(maneuver, onset: float, trajectory: PoseTrajectory | None = None,
                  seat_command: SeatCommand | None = None, platform="hexapod-1.2m", pilot: Pilot | None = None,
                  cost=None, *, head_position=None, interval: float = 0.1, **options) -> OptimalResult:
    """The optimum that moves as a filter did until ``onset`` and knows the whole maneuver from then on.

    With ``tilt_rate_rule=True`` and ``onset`` the time the maneuver leaves its trim (the built-in
    flights' :attr:`~cueing.maneuvers.flights.Flight.onset_s`), the causal bound of that filter:
    a causal filter knows nothing of what is coming before it comes, and what it did until then
    is fixed by the input so far; with that motion before the onset, no filter that keeps the MPC's
    tilt-rate rule does better after it (:meth:`OptimalProblem.solve_after`). Measured on the
    737 speed brake (0.1-s grid, onset 2 s, ``benchmarks/bench_causal_bound.py``): the optimum
    92.9, with the rule 100.5, the causal bound after the MPC's motion 209.7 (its linear cost
    229.5) — the causal MPC (no time budget) 240.4 (249.8). (Before the MPC's changes of late
    December 2026: 185.5 (194.1) and 228.0 (236.3).)

    Like the optimum, it minimises the linear perception error: a filter's thresholded cost can
    come below the bound's; its linear cost cannot, up to the grid and the solver's local optimum.
    Unlike the optimum it need not end at neutral, only at rest, as a filter may.

    Parameters
    ----------
    maneuver : HeadMotion or str
        The vehicle motion at the pilot's head, or a built-in maneuver name.
    onset : float
        When the optimum takes over [s after the first sample]: a sample time, from the second
        sample on, two grid intervals and a sample before the end at the latest (one interval
        from the filter's state to rest would fix every control).
    trajectory : PoseTrajectory, optional
        The filter's motion over the whole maneuver (default: neutral at rest, a filter that does
        not answer the trim).
    seat_command : SeatCommand, optional
        The filter's seat command (default: the seat at rest).
    platform, pilot, cost, head_position, interval, **options
        As :func:`optimal_motion`.

    Returns
    -------
    OptimalResult
        Over the whole maneuver: the filter's motion and seat until the onset, the optimum's after.

    Raises
    ------
    InputError
        ``onset`` not on a sample inside the maneuver, or a trajectory or seat command that does
        not match it.
    SolverError
        As :func:`optimal_motion`.
    """
    motion = _motion(maneuver)
    validation.positive(onset, "onset")
    k = int(round(onset / motion.dt))
    if abs(k * motion.dt - onset) > 1e-6 * motion.dt:
        raise InputError(f"onset: expected a sample time (a multiple of dt = {motion.dt} s), got {onset!r}")
    last = len(motion) - (max(1, int(round(validation.positive(interval, "interval") / motion.dt))) + 2)
    if not 1 <= k <= last:
        raise InputError(f"onset: expected a time inside the maneuver's {motion.duration:g} s, two grid intervals "
                         f"and a sample before its end at the latest ({last * motion.dt:g} s), got {onset!r}")
    if trajectory is None:
        zeros = np.zeros((len(motion), 6))
        trajectory = PoseTrajectory(motion.t, zeros, zeros, zeros)
    pilot, weights = _pilot_and_weights(pilot, cost)
    problem = OptimalProblem(len(motion) - k, motion.dt, platform, pilot, weights, head_position, interval, **options)
    result = problem.solve_after(motion, trajectory, seat_command)
    return _with_build_time(result, problem.build_time_s)


def _with_build_time(result: OptimalResult, build_time: float) -> OptimalResult:
    import dataclasses

    return dataclasses.replace(result, build_time_s=build_time)


class OptimalMotion:
    """The offline optimum behind the washout protocol, so that ``evaluate()`` scores it like a filter.

    ``run(motion)`` solves the whole maneuver (built problems are reused for maneuvers of the same
    length; the last result is cached per motion object). There is no ``step``: the optimum needs
    the whole maneuver in advance.

    Parameters
    ----------
    platform : StewartPlatform or str
    pilot : Pilot, optional
        The pilot model the optimum is optimal for (default ``Pilot()``). ``evaluate()`` takes the
        platform and the head from its washout, but scores with its own ``pilot`` argument
        (default ``Pilot()``): give it this pilot too, or the optimum of one model is scored by
        another (a trial's Reid-Nahon optimum of the seed's lateral force: 0.2465 under its own
        pilot, 0.280 under the default).
    cost : CostWeights or PerceptionError, optional
        Likewise: ``evaluate()``'s ``weights`` are its own.
    head_position : array_like, optional
    interval : float
    seat : SustainedForceSeat or None
        The sustained-force seat the optimum drives too (see :class:`OptimalProblem`; default one
        with the seed's parameters); None: the platform alone.
    **options
        Passed to :class:`OptimalProblem`.
    """

    def __init__(self, platform="hexapod-1.2m", pilot: Pilot | None = None, cost=None, *, head_position=None,
                 interval: float = 0.1, seat: SustainedForceSeat | None = SustainedForceSeat(), **options):
        if seat is not None and not isinstance(seat, SustainedForceSeat):
            raise InputError(f"seat: expected SustainedForceSeat or None, got {type(seat).__name__}")
        self.seat = seat
        self.platform = _platform(platform)
        self.pilot, self.weights = _pilot_and_weights(pilot, cost)
        self.head_position = _head(head_position)
        self.interval = interval
        self.options = options
        self._problems: dict = {}
        self.last_result: OptimalResult | None = None
        self._last_motion = None

    def reset(self) -> None:
        """Nothing to reset (kept for the washout protocol)."""

    def step(self, *args, **kwargs):
        raise NotCausalError("OptimalMotion.step: the offline optimum is not causal; it needs the whole "
                             "maneuver in advance: use run(motion)")

    def solve(self, motion) -> OptimalResult:
        """The :class:`OptimalResult` of ``motion``."""
        motion = _motion(motion)
        if self._last_motion is motion and self.last_result is not None:
            return self.last_result
        key = (len(motion), round(motion.dt, 12))
        problem = self._problems.get(key)
        build = 0.0
        if problem is None:
            problem = OptimalProblem(len(motion), motion.dt, self.platform, self.pilot, self.weights,
                                     self.head_position, self.interval, seat=self.seat, **self.options)
            self._problems[key] = problem
            build = problem.build_time_s
        result = _with_build_time(problem.solve(motion), build)
        self.last_result, self._last_motion = result, motion
        return result

    def run(self, motion: HeadMotion) -> PoseTrajectory:
        """The optimal trajectory for the whole maneuver."""
        return self.solve(motion).trajectory

    def run_with_seat(self, motion: HeadMotion):
        """The optimal trajectory and seat command (None without a seat) for the whole maneuver."""
        result = self.solve(motion)
        return result.trajectory, result.seat_command
