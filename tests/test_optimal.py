"""The offline optimum (cueing.washout.optimal): feasible, from neutral to neutral, the bound."""

import numpy as np
import pytest

from cueing import maneuvers
from cueing.errors import CueingError, SolverError
from cueing.evaluation import DEFAULT_HEAD_POSITION, evaluate, seat_pressure_change, simulator_perception
from cueing.felt_motion import felt_motion
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception import CHANNELS, Pilot
from cueing.washout import ClassicalWashout
from cueing.washout.optimal import NotCausalError, OptimalMotion, optimal_motion, seat_force_region
from platforms import SustainedForceSeat, load_platform

PLATFORM = load_platform("hexapod-1.2m")


def _head(name, seconds):
    m = maneuvers.load(name)
    n = int(round(seconds / m.dt)) + 1
    return HeadMotion(m.t[:n], m.specific_force[:n], m.angular_velocity[:n])


# Short maneuvers: lateral (seed, 8 s: drives the legs to their stroke), sustained surge (737
# throttle step, first 10 s), a JSBSim Dutch roll (first 10 s).
CASES = {
    "lateral": lambda: maneuvers.load("seed-common-lateral-force"),
    "sustained": lambda: _head("jsbsim-737-throttle-step", 10.0),
    "jsbsim": lambda: _head("jsbsim-c172x-dutch-roll", 10.0),
}
_RESULTS = {}


def _solve(case):
    if case not in _RESULTS:
        motion = CASES[case]()
        _RESULTS[case] = (motion, optimal_motion(motion, PLATFORM))
    return _RESULTS[case]


@pytest.mark.parametrize("case", sorted(CASES))
def test_feasible_from_neutral_to_neutral(case):
    motion, result = _solve(case)
    assert result.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    traj = result.trajectory
    np.testing.assert_allclose(traj.t, motion.t)
    report = PLATFORM.check(traj)
    assert report.ok, report.summary()
    for k in (0, -1):
        np.testing.assert_allclose(traj.pose[k], 0.0, atol=1e-9)
        np.testing.assert_allclose(traj.velocity[k], 0.0, atol=1e-9)
        np.testing.assert_allclose(traj.acceleration[k], 0.0, atol=1e-9)
    # It moves: a trajectory that stays at neutral would also pass the checks above.
    assert np.abs(traj.pose).max() > 1e-3


def test_leg_constraints_active_and_respected():
    motion, result = _solve("lateral")
    L = PLATFORM.leg_lengths(result.trajectory.pose)
    assert L.min() >= PLATFORM.leg_min and L.max() <= PLATFORM.leg_max
    report = PLATFORM.check(result.trajectory)
    # Active: some leg uses nearly all of its travel from neutral (the stroke limit binds).
    assert report.stroke_use.max() > 0.95, report.summary()
    assert np.all(report.speed_use <= 1.0) and np.all(report.acceleration_use <= 1.0)


@pytest.mark.parametrize("case", sorted(CASES))
def test_at_or_below_the_classical_washout(case):
    motion, result = _solve(case)
    classical = evaluate(ClassicalWashout(platform=PLATFORM), motion, PLATFORM)
    assert result.cost.total <= classical.cost.total


def test_scored_by_evaluate_like_a_filter():
    motion = _head("jsbsim-c172x-dutch-roll", 4.0)
    washout = OptimalMotion(PLATFORM)
    scored = evaluate(washout, motion, PLATFORM)
    assert scored.envelope.ok
    assert scored.cost.total == pytest.approx(washout.last_result.cost.total, rel=1e-9)
    assert scored.cost.total <= evaluate(ClassicalWashout(platform=PLATFORM), motion, PLATFORM).cost.total


def test_objective_matches_numeric_linear_perception_cost():
    motion, result = _solve("jsbsim")
    pilot = Pilot()
    felt = felt_motion(result.trajectory, DEFAULT_HEAD_POSITION)
    # The seat the optimum drives (the default one), as evaluate() applies its command.
    seat = SustainedForceSeat()
    extra = seat_pressure_change(seat, motion.t, result.seat_command.load_g, result.seat_command.lateral_g)
    sim = simulator_perception(pilot, felt, result.trajectory, seat_pressure=extra).linear
    veh = pilot.perceive(motion).linear
    th = np.array([pilot.thresholds[c][0] for c in CHANNELS])
    numeric = float(np.sum(np.mean(((sim - veh) / th) ** 2, axis=0)))
    assert result.perception_objective == pytest.approx(numeric, rel=1e-6)
    assert result.objective >= result.perception_objective
    # The thresholded cost is at most the linear one (the dead zone is 1-Lipschitz).
    assert result.cost.total <= numeric * (1 + 1e-9)


def test_no_motion_gives_neutral_and_zero_cost():
    t = np.arange(301) * 0.01
    still = HeadMotion(t, np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1)), np.zeros((t.size, 3)))
    result = optimal_motion(still, PLATFORM)
    # Neutral to a micrometre (IPOPT stops at tol = 1e-3; the interior point leaves ~1e-9 m).
    np.testing.assert_allclose(result.trajectory.pose, 0.0, atol=1e-6)
    assert result.cost.total == pytest.approx(0.0, abs=1e-12)
    # The seat at its 1-g forces to 0.01 N (the interior point leaves 3 mN after its 3 iterations).
    tuberosity_force_1g = 175.0
    np.testing.assert_allclose(result.seat_command.load_g, 1.0, atol=0.01 / tuberosity_force_1g)
    np.testing.assert_allclose(result.seat_command.lateral_g, 0.0, atol=0.01 / tuberosity_force_1g)
    assert result.objective == pytest.approx(0.0, abs=1e-7)


def test_forced_ipopt_failure_raises_solver_error():
    motion = _head("jsbsim-c172x-dutch-roll", 3.0)
    with pytest.raises(SolverError, match="Maximum_Iterations_Exceeded"):
        optimal_motion(motion, PLATFORM, max_iter=1)


def test_step_is_not_causal():
    washout = OptimalMotion(PLATFORM)
    with pytest.raises(NotCausalError, match="not causal"):
        washout.step(0.0, [0.0, 0.0, -STANDARD_GRAVITY], [0.0, 0.0, 0.0])
    assert isinstance(NotCausalError("x"), CueingError)


def test_retry_with_widened_margins_is_warm_started_and_feasible():
    # No margins: the solution overshoots between the constraint points, so a retry (warm-started
    # from the first solution and its multipliers) must widen them and end inside the envelope.
    # A tight tol presses the solution onto the bounds (at the default 1e-3 it may stop short).
    motion = maneuvers.load("seed-lateral-aircraft")  # its first solve overshoots (measured: 2 attempts)
    result = optimal_motion(motion, PLATFORM, stroke_margin=0.0, speed_margin=0.0, accel_margin=0.0, tol=1e-6)
    assert result.attempts >= 2
    assert PLATFORM.check(result.trajectory).ok
    classical = evaluate(ClassicalWashout(platform=PLATFORM), motion, PLATFORM)
    assert result.cost.total <= classical.cost.total


def test_stage_functions_are_reused_for_the_same_model_only():
    # A problem on a grid already built in this process takes its stage functions from there
    # (another length, the same stages); another model (here, the weights) builds its own, and
    # each solves as a fresh build does.
    from cueing.cost import CostWeights
    from cueing.washout import optimal

    motion = _head("jsbsim-c172x-dutch-roll", 2.0)
    heavy = CostWeights(otolith_y=4.0)
    optimal._STAGE_FUNCTIONS.clear()
    fresh = {w: optimal_motion(motion, PLATFORM, cost=w, interval=0.2).objective for w in (None, heavy)}
    optimal._STAGE_FUNCTIONS.clear()
    optimal.OptimalProblem(len(motion) + 40, motion.dt, PLATFORM, interval=0.2)
    built = dict(optimal._STAGE_FUNCTIONS)
    assert len(built) == 1   # one stage shape: 0.2 s divides both lengths, the last stage is a regular one
    reused = optimal_motion(motion, PLATFORM, interval=0.2)
    assert optimal._STAGE_FUNCTIONS.keys() == built.keys()
    assert all(optimal._STAGE_FUNCTIONS[k] is built[k] for k in built)
    other = optimal_motion(motion, PLATFORM, cost=heavy, interval=0.2)
    assert len(optimal._STAGE_FUNCTIONS) == 2
    assert reused.objective == pytest.approx(fresh[None], rel=1e-9)
    assert other.objective == pytest.approx(fresh[heavy], rel=1e-9)
    assert other.objective > 1.01 * reused.objective


# -- the solvers and the compiled derivatives: the same optimum ---------------------------------

@pytest.mark.slow
def test_fatrop_stages_and_compiled_derivatives_find_the_ipopt_optimum(tmp_path, monkeypatch):
    import os

    from cueing.washout.optimal import OptimalProblem, compiled_cache_directory

    monkeypatch.setenv("CUEING_CACHE_DIR", str(tmp_path))
    assert compiled_cache_directory() == tmp_path
    old_solver = tmp_path / "optimal_motion-0123456789abcdef01234567.casadi"  # an earlier version's cache
    old_solver.write_bytes(b"\0" * 100)
    # 2 samples per interval and 2 s: small libraries to compile and a quick solve. Compiled on
    # stages of one interval only (the compiled stage of 2, the default, took 40 of this test's
    # 60 s; stages of several intervals are checked uncompiled, the compiling is the same code).
    motion = _head("jsbsim-c172x-dutch-roll", 2.0)
    kw = dict(interval=0.02)
    reference = optimal_motion(motion, PLATFORM, **kw)
    others = {"ipopt, stages of 3 intervals": dict(stage_intervals=3),
              "fatrop": dict(solver="fatrop", stage_intervals=1),
              "fatrop, stages of 4 intervals": dict(solver="fatrop", stage_intervals=4),
              "fatrop, compiled": dict(solver="fatrop", compile=True, stage_intervals=1)}
    for label, options in others.items():
        result = optimal_motion(motion, PLATFORM, **kw, **options)
        assert result.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"), label
        assert result.envelope.ok, label
        # The same problem: the same optimum, to the solvers' tolerance (tol 1e-3 on the KKT error).
        assert result.objective == pytest.approx(reference.objective, rel=3e-3), label
        np.testing.assert_allclose(result.trajectory.pose[-1], 0.0, atol=1e-9)
    libraries = sorted(tmp_path.glob("interval_*.so"))
    assert not old_solver.exists()
    assert len(list(tmp_path.glob("fatrop_ocp-*.so"))) == 1   # Fatrop's OCP interface, compiled once
    # One library per function (the values and the derivatives) of the stage shape, and an index.
    assert [p.name.split("-")[0] for p in libraries] == [f"interval_{name}" for name in ("grad", "hess", "jac", "value")]
    assert len(list(tmp_path.glob("interval-*.json"))) == 1
    stamps = [os.stat(p).st_mtime_ns for p in libraries]
    # Built again (another maneuver length, the same interval): the compiled libraries are reused.
    problem = OptimalProblem(len(motion) - 37, motion.dt, PLATFORM, solver="fatrop", compile=True, stage_intervals=1,
                             **kw)
    assert problem.compiled and sorted(tmp_path.glob("interval_*.so")) == libraries
    assert [os.stat(p).st_mtime_ns for p in libraries] == stamps
    # Libraries the indexes name are gone: they are compiled again (the same source, the same
    # names), and the solve is the same.
    for library in libraries:
        if library.name.startswith("interval_value"):
            library.unlink()
    OptimalProblem(len(motion), motion.dt, PLATFORM, solver="fatrop", compile=True, stage_intervals=1, **kw)
    again = optimal_motion(motion, PLATFORM, **kw, **others["fatrop, compiled"])
    assert sorted(tmp_path.glob("interval_*.so")) == libraries
    assert again.objective == pytest.approx(reference.objective, rel=3e-3)


def test_fatrop_through_its_ocp_interface_takes_the_iterations_of_casadis_nlpsol(tmp_path, monkeypatch):
    import cueing.washout.fatrop_ocp as fatrop_ocp
    import cueing.washout.optimal as optimal

    monkeypatch.setenv("CUEING_CACHE_DIR", str(tmp_path))
    motion = _head("jsbsim-c172x-dutch-roll", 3.0)
    kw = dict(interval=0.05, solver="fatrop", stage_intervals=2)

    def solve(ocp: bool):
        monkeypatch.setattr(optimal, "_FATROP_OCP", ocp)
        problem = optimal.OptimalProblem(len(motion), motion.dt, PLATFORM, **kw)
        assert isinstance(problem._solver, fatrop_ocp.FatropOCP) == ocp
        return problem.solve(motion)

    direct, through_casadi = solve(True), solve(False)
    # The same problem handed over the same way: the same iterates, to rounding.
    assert direct.iterations == through_casadi.iterations
    assert direct.objective == pytest.approx(through_casadi.objective, rel=1e-9)
    np.testing.assert_allclose(direct.trajectory.pose, through_casadi.trajectory.pose, atol=1e-9)
    assert direct.envelope.ok and direct.status == "Solve_Succeeded"
    # Where the interface cannot be compiled: a warning, and CasADi's nlpsol, the same optimum.
    monkeypatch.setattr(optimal, "_FATROP_OCP", True)
    monkeypatch.setattr(fatrop_ocp, "_library", lambda compiler, directory: None)
    with pytest.warns(UserWarning, match="using CasADi's Fatrop interface"):
        problem = optimal.OptimalProblem(len(motion), motion.dt, PLATFORM, **kw)
    assert not isinstance(problem._solver, fatrop_ocp.FatropOCP)
    assert problem.solve(motion).objective == pytest.approx(through_casadi.objective, rel=1e-12)


def test_compile_without_a_compiler_warns_and_uses_the_virtual_machine(monkeypatch, tmp_path):
    import cueing.washout.compiler as compiler
    import cueing.washout.optimal as optimal

    monkeypatch.setenv("CUEING_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(compiler.shutil, "which", lambda name: None)
    with pytest.warns(UserWarning, match="no C compiler"):
        problem = optimal.OptimalProblem(101, 0.01, PLATFORM, interval=0.05, compile=True)
    assert not problem.compiled and not list(tmp_path.glob("*.so"))


def test_a_compiler_that_fails_warns_and_keeps_the_virtual_machine(monkeypatch, tmp_path):
    import shutil
    import stat

    import cueing.washout.optimal as optimal

    if shutil.which("gcc") is None:
        pytest.skip("no gcc here")
    # A compiler that builds every library but the Hessian's (say, out of memory on the largest).
    fake = tmp_path / "fake-cc"
    fake.write_text('#!/bin/sh\ncase "$*" in *interval_hess*) echo "cc1: out of memory" >&2; exit 1;; esac\n'
                    f'exec {shutil.which("gcc")} "$@"\n')
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    cache = tmp_path / "cache"
    monkeypatch.setenv("CUEING_CACHE_DIR", str(cache))
    monkeypatch.setenv("CC", str(fake))
    with pytest.warns(UserWarning, match="compiling interval_hess failed .*cc1: out of memory"):
        problem = optimal.OptimalProblem(21, 0.01, PLATFORM, interval=0.02, compile=True)
    assert not problem.compiled
    # The libraries that did build are kept for the next build; no index names an incomplete set.
    assert sorted(p.name.split("-")[0] for p in cache.glob("interval_*.so")) == ["interval_grad", "interval_jac",
                                                                                  "interval_value"]
    assert not list(cache.glob("interval-*.json"))


@pytest.mark.parametrize("kwargs, match", [
    (dict(solver="snopt"), "solver: expected 'ipopt' or 'fatrop'"),
    (dict(stage_intervals=0), "stage_intervals: expected a whole number >= 1"),
    (dict(stage_intervals=3, compile=True), "stage_intervals: expected at most 2 with compile=True"),
    (dict(seat="seed"), "seat: expected SustainedForceSeat or None, got str"),
    (dict(end="home"), "end: expected 'neutral' or 'rest', got 'home'"),
    # A user's trial: interval=2 named speed_margin, an option never passed; 1.5 failed on
    # stroke_margin after a 16-s build; tol=0 was IPOPT's own error, its option help on stdout.
    (dict(interval=2.0), r"interval: expected less than 0\.873 s with the default margins"),
    (dict(interval=1.5), r"interval: expected less than 0\.873 s"),
    (dict(tol=0.0), "tol: expected a finite value > 0, got 0"),
])
def test_bad_solver_options_are_input_errors(kwargs, match):
    from cueing.errors import InputError
    from cueing.washout.optimal import OptimalProblem

    with pytest.raises(InputError, match=match):
        OptimalProblem(401, 0.01, PLATFORM, **kwargs)


def test_a_fatrop_failure_names_its_return_flag():
    # A trial's max_iter=0 read "Fatrop did not solve the problem: status 1", a code with no name.
    from cueing.errors import SolverError

    with pytest.raises(SolverError, match=r"Fatrop did not solve the problem: status 1 \(MaxIterExceeded\)"):
        optimal_motion(_head("seed-otolith-impulse", 2.0), PLATFORM, solver="fatrop", max_iter=0)


def test_a_maneuver_within_one_grid_interval_is_refused():
    # 3-11 samples solved to a platform that never moves, with CasADi's "NLP is overconstrained".
    from cueing.errors import InputError
    from cueing.washout.optimal import OptimalProblem

    with pytest.raises(InputError, match=r"n_samples: expected a maneuver of at least two grid intervals \(12 "
                                         r"samples of 0\.01 s with interval 0\.1 s\), got 11"):
        OptimalProblem(11, 0.01, PLATFORM)


def test_an_optimum_free_to_end_at_rest_bounds_a_filter_that_ends_away_from_neutral():
    # A user's trial: on a 12-s yaw-rate step the MPC ends holding 0.32 rad of yaw, and its linear
    # cost (the optimum's objective) came below the optimum's, which must end at neutral.
    from cueing import signals
    from cueing.washout.mpc import MPCWashout

    t = np.arange(0.0, 12.0, 0.01)
    force = np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1))
    rate = np.zeros((t.size, 3))
    rate[:, 2] = signals.step(t, 0.2, 1.0)
    motion = HeadMotion(t, force, rate)
    mpc = evaluate(MPCWashout(PLATFORM, real_time=False, time_limit=1.0), motion, PLATFORM)
    th = np.array([Pilot().thresholds[name][0] for name in CHANNELS])
    mpc_linear = float((((mpc.simulator.linear - mpc.vehicle.linear) / th) ** 2).mean(axis=0).sum())
    assert abs(mpc.trajectory.pose[-1, 5]) > 0.3
    neutral = optimal_motion(motion, PLATFORM)
    rest = optimal_motion(motion, PLATFORM, end="rest")
    assert neutral.perception_objective > mpc_linear            # 10.03 against 9.58: no bound
    assert rest.perception_objective < 0.8 * mpc_linear         # 6.99: the bound again
    assert rest.perception_objective < neutral.perception_objective
    np.testing.assert_array_equal(neutral.trajectory.pose[-1], 0.0)
    assert abs(rest.trajectory.pose[-1, 5]) > 0.2                # it ends yawed ...
    for end in (neutral, rest):                                  # ... at rest, inside the envelope
        np.testing.assert_array_equal(end.trajectory.velocity[-1], 0.0)
        np.testing.assert_array_equal(end.trajectory.acceleration[-1], 0.0)
        assert end.envelope.ok and PLATFORM.check(end.trajectory, from_rest=True).ok


# -- the optimum driving a sustained-force seat -----------------------------------------------------

def test_seat_force_region_is_inside_the_seats_range_and_close_to_its_corners():
    seat = SustainedForceSeat()
    low, high = seat_force_region(seat)
    p = seat.params
    largest = seat.operating_range().max_load_g * p.tuberosity_force_1g   # 550 N: the compartments' whole load
    # Near the corners: 10 N / 505 N (a block near zero force tilts the pan to its stroke end;
    # near the largest sum the compartments' share of the load runs out)
    assert 0.0 < low <= 10.0 and largest - 50.0 <= high < largest
    rng = np.random.default_rng(3)
    left, right = rng.uniform(low, high - low, (2, 40000))
    keep = left + right <= high
    left, right = left[keep], right[keep]
    load = (left + right) / p.tuberosity_force_1g
    lateral = (left - right) * p.tuberosity_spacing / (2 * p.com_height * p.tuberosity_force_1g)
    allocation = seat.allocate(load, lateral)
    assert not allocation.clipped.any()
    # The load and lateral force are the ones that give these block forces (the seat's equations).
    np.testing.assert_allclose(allocation.block_forces, np.column_stack([left, right]), rtol=1e-12)


def test_seat_force_region_follows_the_seats_parameters_not_a_cached_seat():
    # The region is kept per seat model (its search takes 0.3 s of a build): a heavier pilot's
    # seat, asked after the default one, has its own, larger region.
    import dataclasses
    default = seat_force_region(SustainedForceSeat())
    params = SustainedForceSeat().params
    heavier = SustainedForceSeat(dataclasses.replace(params, body_seat_weight=1.5 * params.body_seat_weight,
                                                     tuberosity_force_1g=1.5 * params.tuberosity_force_1g))
    region = seat_force_region(heavier)
    assert region[1] > default[1] + 50.0   # 599.5 N against 505 N
    assert seat_force_region(SustainedForceSeat()) == default


def test_optimum_with_a_seat_drives_it_in_range_and_scores_as_evaluate_does():
    # The seed's seat doublet (Fig. 37, 50 N per tuberosity) with lobes of 2 s instead of 4: on
    # the seed's 14-s maneuver the seatless optimum takes 331 Fatrop iterations and 80 s on the
    # 0.2-s grid (the problems with the seat, 5 s), here 10 s.
    from cueing import signals
    from cueing.perception import SeatPressureParams
    from cueing.seed_report import SEAT_DOUBLET_FORCE

    t = np.arange(701) * 0.01
    f = np.zeros((t.size, 3))
    f[:, 2] = -STANDARD_GRAVITY - signals.doublet(t, SEAT_DOUBLET_FORCE, 1.0, 4.0) / SeatPressureParams().body_mass
    motion = HeadMotion(t, f, np.zeros((t.size, 3)))
    seat = SustainedForceSeat()
    alone = optimal_motion(motion, PLATFORM, solver="fatrop", seat=None, interval=0.2)
    washout = OptimalMotion(PLATFORM, seat=seat, solver="fatrop", interval=0.2)
    scored = evaluate(washout, motion, PLATFORM)
    result = washout.last_result
    assert alone.seat_command is None and result.seat_command is not None
    assert scored.cost.total == pytest.approx(result.cost.total, rel=1e-12)
    assert scored.envelope.ok and scored.seat_pressure is not None
    command = result.seat_command
    assert not seat.allocate(command.load_g, command.lateral_g).clipped.any()
    # At rest over the first interval (0.2 s) and on the last sample.
    np.testing.assert_array_equal(command.load_g[:20], 1.0)
    assert command.load_g[-1] == 1.0 and not command.lateral_g[[0, -1]].any()
    # It carries the doublet: +-50 N on the half body's 28 kg is +-0.18 g, and a seat g feels as
    # a vehicle g does.
    doublet_g = 50.0 / (28.0 * STANDARD_GRAVITY)
    assert 1.0 + 0.8 * doublet_g < command.load_g.max() < 1.0 + 1.5 * doublet_g
    # The NLP's linear perception is evaluate()'s chain (the seat's lag, the pressure on the
    # contact area, the pilot's seat-pressure models) to round-off.
    pilot = Pilot()
    felt = felt_motion(result.trajectory, DEFAULT_HEAD_POSITION)
    extra = seat_pressure_change(seat, motion.t, command.load_g, command.lateral_g)
    th = np.array([pilot.thresholds[c][0] for c in CHANNELS])
    sim = simulator_perception(pilot, felt, result.trajectory, seat_pressure=extra).linear
    numeric = np.mean(((sim - pilot.perceive(motion).linear) / th) ** 2, axis=0)
    assert result.perception_objective == pytest.approx(numeric.sum(), rel=1e-6)
    # The seat takes over its channels: 6.86 for both without it, 0.92 with it (measured).
    seat_cost = lambda r: r.cost.channels["seat_left"].contribution + r.cost.channels["seat_right"].contribution
    assert seat_cost(result) < 0.2 * seat_cost(alone)
    # The problem with a seat holds the one without (the seat idle at 1 g), so from the seatless
    # optimum it can only go down. Both are local (on the seed's 14-s doublet the cold solves
    # reach 2714 with the seat and 2664 without: the seatless one found a tilt that lightens the
    # load), the otolith's error dominating both.
    warm = optimal_motion(motion, PLATFORM, solver="fatrop", seat=seat, interval=0.2, initial=alone.trajectory)
    assert warm.perception_objective < alone.perception_objective  # measured: 1682.7 against 1695.8
    assert seat_cost(warm) < 0.2 * seat_cost(alone) and warm.cost.total < alone.cost.total


# -- the tilt-rate rule and a start point -----------------------------------------------------------

def test_tilt_rate_rule_holds_the_roll_and_pitch_rates_at_the_grid_nodes():
    # The rule of the MPC and the tuned classical: no roll or pitch rate beyond the vehicle's
    # (widened to include zero) by more than the canal threshold. Checked at the grid nodes
    # (samples k M) against the maneuver itself, not against the bounds the problem built.
    motion, free = _solve("jsbsim")
    ruled = optimal_motion(motion, PLATFORM, tilt_rate_rule=True)
    th = np.array([Pilot().thresholds[name][0] for name in ("canal_roll", "canal_pitch")])
    w = motion.angular_velocity[:, :2]

    def excess(result):
        rates = result.trajectory.velocity[:, 3:5]
        return np.maximum(rates - (np.maximum(0.0, w) + th), (np.minimum(0.0, w) - th) - rates)

    nodes = np.arange(0, len(motion), int(round(ruled.interval / motion.dt)))
    assert excess(free).max() > 0.05          # without the rule the optimum rotates faster (rad/s)
    assert excess(ruled)[nodes].max() <= 1e-6
    assert ruled.envelope.ok
    # A constraint more: the objective cannot go down (to the solver's tolerance).
    assert ruled.objective >= free.objective * (1 - 3e-3)


def _surge_pulse(trim=0.6):
    """A trimmed surge specific force (trim, m/s^2) until 2 s, then 1.2 m/s^2 more for 2 s (0.4-s
    ramps), then the trim again until 9 s: the trim is what a 737 at low speed flies in (0.6)."""
    t = np.arange(0.0, 9.0 + 1e-9, 0.01)
    fx = trim + 1.2 * (np.clip((t - 2.0) / 0.4, 0.0, 1.0) - np.clip((t - 4.0) / 0.4, 0.0, 1.0))
    return HeadMotion(t, np.column_stack([fx, 0 * t, -STANDARD_GRAVITY + 0 * t]), np.zeros((t.size, 3)))


@pytest.mark.slow
def test_after_a_filters_motion_until_the_onset_the_optimum_is_its_causal_bound():
    # The MPC tilts to the trim before the pulse comes; until then that is all any causal filter
    # like it can do. The optimum after the MPC's motion, with the MPC's tilt-rate rule, is its bound.
    from cueing.washout.mpc import MPCWashout
    from cueing.washout.optimal import optimal_after

    motion = _surge_pulse()
    k = 200   # the onset, 2 s
    mpc = evaluate(MPCWashout(platform=PLATFORM, time_limit=1.0), motion)
    assert np.abs(mpc.trajectory.pose[:k, 4]).max() > np.radians(2.0)   # it answers the trim (rad)
    knowing = optimal_motion(motion, PLATFORM, tilt_rate_rule=True)
    bound = optimal_after(motion, 2.0, mpc.trajectory, mpc.seat_command, PLATFORM, tilt_rate_rule=True)
    resting = optimal_after(motion, 2.0, platform=PLATFORM, tilt_rate_rule=True)
    # Until the onset, and at it, the filter's motion and seat command exactly (neutral at rest by default).
    for name in ("pose", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(bound.trajectory, name)[:k + 1], getattr(mpc.trajectory, name)[:k + 1])
        assert np.abs(getattr(resting.trajectory, name)[:k + 1]).max() == 0.0
    np.testing.assert_array_equal(bound.seat_command.load_g[:k], mpc.seat_command.load_g[:k])
    np.testing.assert_array_equal(resting.seat_command.load_g[:k], 1.0)
    assert bound.envelope.ok and resting.envelope.ok
    # At rest at the end, not at neutral: it keeps part of the tilt the trim asks for (3.5 deg), as the MPC does.
    for result in (bound, resting):
        assert np.degrees(result.trajectory.pose[-1, 4]) > 1.0
        assert np.abs(result.trajectory.velocity[-1]).max() < 1e-9 and np.abs(result.trajectory.acceleration[-1]).max() < 1e-9
    # The NLP starts from the pilot's state after the MPC's motion and seat: its linear perception
    # objective is that of the joined motion from the onset on, as evaluate()'s chain gives it.
    pilot, seat = Pilot(), SustainedForceSeat()
    felt = felt_motion(bound.trajectory, DEFAULT_HEAD_POSITION)
    extra = seat_pressure_change(seat, motion.t, bound.seat_command.load_g, bound.seat_command.lateral_g)
    th = np.array([pilot.thresholds[c][0] for c in CHANNELS])
    error = (simulator_perception(pilot, felt, bound.trajectory, seat_pressure=extra).linear
             - pilot.perceive(motion).linear) / th
    # (To 6e-6 measured: the NLP takes the rate the MPC reports at the onset, evaluate() its integrated
    # angular acceleration.)
    assert bound.perception_objective == pytest.approx(np.mean(error[k:] ** 2, axis=0).sum(), rel=2e-4)
    # The bound of the filter: at or below it, above the optimum that sees the pulse coming.
    assert knowing.cost.total < bound.cost.total <= mpc.cost.total
    # It is the filter's: at rest until the onset the tilt to the trim is still to be made, and
    # that optimum costs more than the MPC itself.
    assert resting.cost.total > mpc.cost.total


@pytest.mark.parametrize("kwargs, match", [
    (dict(onset=0.0), "onset: expected"),
    (dict(onset=2.005), r"onset: expected a sample time \(a multiple of dt = 0.01 s\)"),
    (dict(onset=8.99), "onset: expected a time inside the maneuver's 9 s"),
    # One interval from the filter's state to rest fixes every control: refused as n_samples, an
    # argument never passed (the review).
    (dict(onset=8.95), r"onset: expected a time inside the maneuver's 9 s, two grid intervals and a sample before "
                       r"its end at the latest \(8\.89 s\), got 8\.95"),
    (dict(onset=2.0, trajectory="mpc"), "trajectory: expected a PoseTrajectory, got str"),
    (dict(onset=2.0, seat_command=np.ones(901)), "seat_command: expected a SeatCommand, got ndarray"),
])
def test_bad_arguments_of_the_optimum_after_a_filter_are_input_errors(kwargs, match):
    from cueing.errors import InputError
    from cueing.washout.optimal import optimal_after

    with pytest.raises(InputError, match=match):
        optimal_after(_surge_pulse(), platform=PLATFORM, **kwargs)


def test_a_filter_outside_the_envelope_before_the_onset_is_an_input_error():
    from cueing.errors import InputError
    from cueing.washout.optimal import optimal_after
    from platforms import PoseTrajectory

    motion = _surge_pulse()
    pose = np.zeros((len(motion), 6))
    pose[:, 0] = 1.0   # a metre forward: past every leg's stroke
    away = PoseTrajectory(motion.t, pose, np.zeros_like(pose), np.zeros_like(pose))
    with pytest.raises(InputError, match="trajectory: expected a motion inside the platform's envelope before the onset"):
        optimal_after(motion, 2.0, away, platform=PLATFORM)


def test_initial_guess_of_a_solution_is_that_solution():
    from cueing.washout.optimal import OptimalProblem

    motion = _head("jsbsim-c172x-dutch-roll", 3.0)
    for stages in (1, 3):
        problem = OptimalProblem(len(motion), motion.dt, PLATFORM, stage_intervals=stages)
        result = problem.solve(motion)
        w = problem.initial_guess(result.trajectory, result.seat_command)
        _, yref = problem.reference(motion)
        # Nodes, acceleration steps, the seat's forces and the pilot's states rebuilt from the
        # 100-Hz trajectory and seat command give the solution's own perception objective.
        assert float(problem._perception(w, yref.ravel(order="F"))) == pytest.approx(result.perception_objective,
                                                                                     rel=1e-9)
        # Without the seat command: the seat at its 1-g forces, another objective.
        w_rest = problem.initial_guess(result.trajectory)
        assert float(problem._perception(w_rest, yref.ravel(order="F"))) != pytest.approx(result.perception_objective,
                                                                                          rel=1e-3)
        again = problem.solve(motion, initial=result.trajectory, initial_seat=result.seat_command)
        assert again.objective == pytest.approx(result.objective, rel=3e-3)


def test_initial_guess_of_the_wrong_length_is_an_input_error():
    from cueing.errors import InputError
    from cueing.washout.optimal import OptimalProblem

    motion = _head("jsbsim-c172x-dutch-roll", 2.0)
    problem = OptimalProblem(len(motion), motion.dt, PLATFORM)
    other = evaluate(ClassicalWashout(platform=PLATFORM), _head("jsbsim-c172x-dutch-roll", 1.0), PLATFORM).trajectory
    with pytest.raises(InputError, match="initial: expected 201 samples"):
        problem.solve(motion, initial=other)
    with pytest.raises(InputError, match="initial: expected a PoseTrajectory"):
        problem.solve(motion, initial=np.zeros((201, 6)))
    mine = problem.solve(motion)
    with pytest.raises(InputError, match="initial_seat: expected a SeatCommand, got ndarray"):
        problem.solve(motion, initial=mine.trajectory, initial_seat=np.ones(201))
    with pytest.raises(InputError, match="initial_seat: expected it only with initial"):
        problem.solve(motion, initial_seat=mine.seat_command)


def test_compiled_libraries_keep_to_their_budget_least_recently_used_out_first(tmp_path, monkeypatch):
    import json
    import os
    import time

    import cueing.washout.optimal as optimal

    now = time.time()

    def stage(name, libraries, age_s):
        for library, size in libraries.items():
            path = tmp_path / library
            if not path.exists():
                path.write_bytes(b"\0" * size)
                os.utime(path, (now - 7200, now - 7200))
        index = tmp_path / f"interval-{name}.json"
        index.write_text(json.dumps({f"f{i}": library for i, library in enumerate(libraries)}))
        os.utime(index, (now - age_s, now - age_s))
        return index

    old = stage("old", {"interval_hess-a.so": 100, "interval_jac-a.so": 50}, 300)
    shared = stage("shared", {"interval_hess-b.so": 100, "interval_jac-a.so": 50}, 200)
    recent = stage("recent", {"interval_hess-c.so": 100}, 100)
    corrupt = tmp_path / "interval-corrupt.json"
    corrupt.write_text("{not json")
    young = tmp_path / "interval_value-d.so"  # compiled by a parallel build whose index is not written yet
    young.write_bytes(b"\0" * 10)
    new = stage("new", {"interval_hess-e.so": 100}, 0)
    libraries = lambda: sorted(p.name[len("interval_"):-len(".so")] for p in tmp_path.glob("*.so"))
    # From the most recently used: new 100, recent 100, shared 150, old 100 (its jac is counted
    # with shared): 450 bytes, all within 460 (counted twice, the jac would make 500). The
    # unreadable index goes.
    monkeypatch.setattr(optimal, "_LIBRARY_CACHE_BYTES", 460)
    optimal._prune_libraries(tmp_path, new)
    assert old.exists() and not corrupt.exists() and len(libraries()) == 6
    # Within 400 the least recently used goes, with the library that only it names.
    monkeypatch.setattr(optimal, "_LIBRARY_CACHE_BYTES", 400)
    optimal._prune_libraries(tmp_path, new)
    assert not old.exists() and shared.exists() and recent.exists()
    assert libraries() == ["hess-b", "hess-c", "hess-e", "jac-a", "value-d"]
    # The index just written stays whatever the budget; a library no index names stays while young.
    monkeypatch.setattr(optimal, "_LIBRARY_CACHE_BYTES", 1)
    optimal._prune_libraries(tmp_path, new)
    assert [p.name for p in tmp_path.glob("interval-*.json")] == ["interval-new.json"]
    assert libraries() == ["hess-e", "value-d"]


def test_an_error_inside_a_fatrop_callback_is_raised_after_the_solve(tmp_path, monkeypatch):
    import cueing.washout.fatrop_ocp as fatrop_ocp
    import cueing.washout.optimal as optimal

    monkeypatch.setenv("CUEING_CACHE_DIR", str(tmp_path))
    motion = _head("jsbsim-c172x-dutch-roll", 2.0)
    problem = optimal.OptimalProblem(len(motion), motion.dt, PLATFORM, interval=0.05, solver="fatrop")
    assert isinstance(problem._solver, fatrop_ocp.FatropOCP)

    class Broken:
        sparsity = problem._solver._hess.sparsity

        def __call__(self):
            raise RuntimeError("the Hessian cannot be evaluated")

    problem._solver._hess = Broken()
    # Kept while Fatrop runs (ctypes would only print it), raised once it returns.
    with pytest.raises(RuntimeError, match="the Hessian cannot be evaluated"):
        problem.solve(motion)


def test_fatrop_without_a_writable_cache_directory_falls_back_to_nlpsol(tmp_path, monkeypatch):
    import cueing.washout.fatrop_ocp as fatrop_ocp
    import cueing.washout.optimal as optimal

    blocked = tmp_path / "a-file"
    blocked.write_text("not a directory")
    monkeypatch.setenv("CUEING_CACHE_DIR", str(blocked / "cache"))
    motion = _head("jsbsim-c172x-dutch-roll", 2.0)
    with pytest.warns(UserWarning, match="using CasADi's Fatrop interface"):
        problem = optimal.OptimalProblem(len(motion), motion.dt, PLATFORM, interval=0.05, solver="fatrop")
    assert not isinstance(problem._solver, fatrop_ocp.FatropOCP)
    assert problem.solve(motion).status == "Solve_Succeeded"
    # Compiled stages likewise: a warning, and CasADi's virtual machine.
    with pytest.warns(UserWarning) as records:
        compiled = optimal.OptimalProblem(len(motion), motion.dt, PLATFORM, interval=0.05, solver="fatrop",
                                          compile=True)
    messages = [str(r.message) for r in records]
    assert any("virtual machine" in m for m in messages) and any("using CasADi's Fatrop" in m for m in messages)
    assert not compiled.compiled
