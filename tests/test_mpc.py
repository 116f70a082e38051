"""MPC washout: envelope, protocol, preview, fallback, weights, and its cost against the classical
and the offline optimum."""

import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cueing import STANDARD_GRAVITY, HeadMotion, InputError, maneuvers
from cueing.evaluation import evaluate
from cueing.perception import CHANNELS
from cueing.washout import ClassicalWashout
from cueing.washout.mpc import CAUSAL_BLOCKS, CAUSAL_HORIZON, PREVIEW_BLOCKS, PREVIEW_HORIZON, MPCWashout, MPCWeights
from platforms import PoseTrajectory, load_platform

G = STANDARD_GRAVITY
PLATFORM = load_platform("hexapod-1.2m")
DT = 0.01


def _motion(t, fx=0.0, fy=0.0, dfz=0.0, wx=0.0, wy=0.0, wz=0.0):
    n = t.size
    f = np.column_stack([np.broadcast_to(fx, n), np.broadcast_to(fy, n), -G + np.broadcast_to(dfz, n)])
    w = np.column_stack([np.broadcast_to(wx, n), np.broadcast_to(wy, n), np.broadcast_to(wz, n)])
    return HeadMotion(t, f.astype(float), w.astype(float))


def _head(motion, seconds):
    n = int(round(seconds / motion.dt)) + 1
    return HeadMotion(motion.t[:n], motion.specific_force[:n], motion.angular_velocity[:n],
                      motion.angular_acceleration[:n])


@pytest.fixture(scope="module")
def mpc():
    return MPCWashout(platform=PLATFORM)


@pytest.fixture(scope="module")
def mpc_preview():
    return MPCWashout(platform=PLATFORM, preview=True)


#: A time budget no solve reaches: OSQP's time limit is wall-clock, so a loaded machine could
#: otherwise cut one solve and not the other in a comparison of two runs.
NO_BUDGET = 1.0


@pytest.fixture(scope="module", params=("hexapod-1.2m", "hexapod-24in"))
def unbudgeted(request):
    """The MPC with no time budget on each platform (a solve cut by a loaded machine brakes)."""
    return MPCWashout(platform=load_platform(request.param), time_limit=NO_BUDGET)


def _smooth_noise(rng, n, scale, width):
    """Random signal low-passed by a moving average of ``width`` samples (an adversary's choice)."""
    x = rng.standard_normal(n + width) * scale
    return np.convolve(x, np.ones(width) / math.sqrt(width), mode="valid")[:n]


# -- the envelope -------------------------------------------------------------------------------

@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(0.5, 6.0), width=st.integers(1, 80),
       rotation=st.floats(0.0, 1.0))
def test_envelope_never_violated_on_random_motion(unbudgeted, seed, scale, width, rotation):
    rng = np.random.default_rng(seed)
    t = np.arange(0, 5.0, DT)
    f = np.column_stack([_smooth_noise(rng, t.size, scale, width) for _ in range(3)])
    w = np.column_stack([_smooth_noise(rng, t.size, rotation, width) for _ in range(3)])
    motion = HeadMotion(t, f + np.array([0, 0, -G]), w)
    trajectory = unbudgeted.run(motion)
    assert unbudgeted.platform.check(trajectory).ok
    # The MPC's own constraints hold its plan inside (in December 2026, on 150 random draws of
    # these and 96 of their extremes on both platforms): the limiter never acts.
    assert unbudgeted.limiter.limited_count == 0


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(axis=st.integers(0, 5), amplitude=st.floats(2.0, 30.0), period=st.floats(0.05, 3.0),
       kind=st.sampled_from(["step", "square", "impulse"]))
def test_envelope_never_violated_on_adversarial_motion(unbudgeted, axis, amplitude, period, kind):
    """Steps, square waves at the worst frequencies and impulses, far beyond the envelope."""
    t = np.arange(0, 6.0, DT)
    if kind == "step":
        x = np.where(t > 0.5, 1.0, 0.0)
    elif kind == "square":
        x = np.sign(np.sin(2 * np.pi * t / period))
    else:
        x = np.where((t > 1.0) & (t < 1.0 + period / 10), 1.0, 0.0)
    signal = amplitude * x if axis < 3 else amplitude * 0.1 * x  # rad/s for the rotations
    kwargs = {["fx", "fy", "dfz", "wx", "wy", "wz"][axis]: signal}
    trajectory = unbudgeted.run(_motion(t, **kwargs))
    report = unbudgeted.platform.check(trajectory)
    assert report.ok, report.summary()
    assert unbudgeted.limiter.limited_count == 0


@pytest.mark.parametrize("axis", ["fx", "dfz", "wz"])
def test_without_the_terminal_rest_the_stopping_rows_still_hold_the_stroke(axis):
    # terminal_rest=False drops q'_N = 0, a washout, not a safety row: a sustained step far beyond
    # the envelope still ends inside, without the limiter.
    t = np.arange(0, 6.0, DT)
    step = np.where(t > 0.5, 1.0, 0.0) * (0.5 if axis == "wz" else 8.0)
    mpc = MPCWashout(platform=PLATFORM, terminal_rest=False, time_limit=NO_BUDGET)
    trajectory = mpc.run(_motion(t, **{axis: step}))
    assert PLATFORM.check(trajectory).ok
    assert mpc.limiter.limited_count == 0
    assert np.isinf(mpc._l[mpc._rows["terminal"]]).all() and np.isinf(mpc._u[mpc._rows["terminal"]]).all()


def test_limiter_stays_inactive_on_a_recorded_flight(mpc):
    motion = _head(maneuvers.load("jsbsim-737-roll-into-turn"), 15.0)
    trajectory = mpc.run(motion)
    assert PLATFORM.check(trajectory).ok
    assert mpc.limiter.limited_count == 0
    assert np.array_equal(trajectory.pose, mpc.last_desired_pose)


def test_a_run_records_what_the_limiter_did_on_each_sample():
    # The MPC steps its limiter, so limiter.last_run stayed None and the OMCT (which reads the
    # samples of its window from it) never saw the limiter act on the MPC. A limiter kept well
    # inside the stroke the MPC plans for acts on a surge step; the record is the steps' flags.
    from cueing.washout.limiter import SafetyLimiter

    mpc = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    mpc.limiter = SafetyLimiter(PLATFORM, DT, margin=0.9 * float(np.min(PLATFORM.neutral_legs) - PLATFORM.leg_min))
    t = np.arange(0, 4.0, DT)
    motion = _motion(t, fx=np.where(t > 0.5, 4.0, 0.0))
    mpc.run(motion)
    record = mpc.limiter.last_run
    mpc.reset()
    limited = [mpc.step(t[k], motion.specific_force[k], motion.angular_velocity[k]).limited for k in range(t.size)]
    assert record.limited.shape == (t.size,) and record.limited.tolist() == limited
    assert 0 < np.count_nonzero(record.limited) == mpc.limiter.limited_count
    assert not record.invalid.any() and not record.fallback.any()


def test_a_ctrl_c_during_a_solve_reaches_the_program():
    # OSQP takes SIGINT while it solves and only stops that solve: `cueing run --filter mpc` went
    # on to the end (2 of 3 Ctrl-Cs lost in a trial), and so could a server's stop. Solves made
    # long (tight tolerances, about 30 ms a step) so that the signal lands in one.
    import os
    import signal
    import threading
    import time

    import osqp

    from cueing.washout.mpc import _INTERRUPTED_STATUS

    assert _INTERRUPTED_STATUS == osqp.SolverStatus.OSQP_SIGINT
    mpc = MPCWashout(platform=PLATFORM, time_limit=10.0,
                     osqp_settings={"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000, "check_termination": 1000})
    motion = _head(maneuvers.load("jsbsim-737-turbulence"), 3.0)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # as at a terminal
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            mpc.run(motion)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.perf_counter() - start < 2.0  # at the interrupt, not after the 300 steps (about 9 s)


# -- the protocol -------------------------------------------------------------------------------

def test_step_equals_run():
    mpc = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    t = np.arange(0, 3.0, DT)
    motion = _motion(t, fx=np.where(t > 0.5, 2.0, 0.0), wz=0.1 * np.sin(2 * t), fy=0.5 * np.sin(3 * t))
    run = mpc.run(motion).pose
    mpc.reset()
    stepped = np.array([mpc.step(t[k], motion.specific_force[k], motion.angular_velocity[k]).pose
                        for k in range(t.size)])
    assert np.array_equal(run, stepped)


def test_step_equals_run_with_preview():
    mpc_preview = MPCWashout(platform=PLATFORM, preview=True, time_limit=NO_BUDGET)
    t = np.arange(0, 3.0, DT)
    motion = _motion(t, fy=np.where(t > 1.0, 1.5, 0.0))
    run = mpc_preview.run(motion).pose
    mpc_preview.reset()
    mpc_preview.set_preview(motion)
    stepped = np.array([mpc_preview.step(t[k], motion.specific_force[k], motion.angular_velocity[k]).pose
                        for k in range(t.size)])
    assert np.array_equal(run, stepped)


def test_nan_input_is_no_motion():
    a = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    b = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    rest_f, rest_w = (0.0, 0.0, -G), (0.0, 0.0, 0.0)
    for k in range(50):
        f = (1.0, 0.5, -G) if k < 20 else rest_f
        ca = a.step(k * DT, f, rest_w)
        cb = b.step(k * DT, f, rest_w)
    for k in range(50, 120):
        bad, bad_w = [((math.nan, 0.0, -G), rest_w), ((0.0, math.inf, -G), rest_w), (None, rest_w),
                      ("garbage", rest_w), ((1e300, 0.0, -G), rest_w), (rest_f, (0.0, -51.0, 0.0))][k % 6]
        ca = a.step(k * DT, bad, bad_w)
        cb = b.step(k * DT, rest_f, rest_w)
        assert not ca.valid_input and cb.valid_input
        assert np.array_equal(ca.pose, cb.pose)
        assert np.all(np.isfinite(ca.pose))
    assert a.invalid_samples == 70 and a.stats.invalid_input == 70


def test_a_bad_time_is_an_error_before_the_sample_is_taken():
    tried = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    twin = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    for m in (tried, twin):
        m.step(0.0, (2.0, 0.0, -G), (0.0, 0.1, 0.0))
    for bad_t in (None, "0.01", math.inf):
        with pytest.raises(InputError, match=r"t: expected a finite number \[s\]"):
            tried.step(bad_t, (5.0, 0.0, -G), (0.0, 0.0, 0.0))
    a, b = tried.step(DT, (2.0, 0.0, -G), (0.0, 0.1, 0.0)), twin.step(DT, (2.0, 0.0, -G), (0.0, 0.1, 0.0))
    assert np.array_equal(a.pose, b.pose)


def test_preview_moves_before_the_step_and_causal_does_not(mpc, mpc_preview):
    t = np.arange(0, 4.0, DT)
    motion = _motion(t, fx=np.where(t >= 2.0, 2.0, 0.0))
    before = t < 2.0 - 1e-9
    causal = mpc.run(motion).pose
    preview = mpc_preview.run(motion).pose
    assert np.all(causal[before] == 0.0)
    # With the step in view, the platform prepares (backs off or starts the tilt) beforehand.
    assert np.abs(preview[before]).max() > 1e-3
    assert PLATFORM.check(mpc_preview.run(motion)).ok


def test_preview_needs_a_motion():
    m = MPCWashout(platform=PLATFORM, preview=True)
    with pytest.raises(InputError):
        m.set_preview("not a motion")
    t = np.arange(0, 1.0, 0.05)
    with pytest.raises(InputError, match=r"motion: expected dt = 0\.01 s \(the filter's\), got 0\.05"):
        m.set_preview(_motion(t, fy=np.ones_like(t)))
    with pytest.raises(InputError, match="motion: this filter was made with preview=False"):
        MPCWashout(platform=PLATFORM).set_preview(_motion(np.arange(0, 1.0, DT)))


def test_the_preview_takes_a_refused_sample_as_rest_as_step_does():
    # Five samples of 1e4 m/s^2 were refused by step (counted invalid) but previewed as they were:
    # the platform swayed 0.3 m and rolled 0.07 rad, for a vehicle otherwise at rest.
    t = np.arange(0, 4.0, DT)
    motion = _motion(t)
    f = motion.specific_force.copy()
    f[150:155, 1] = 1e4
    glitched = HeadMotion(t, f, motion.angular_velocity)
    m = MPCWashout(platform=PLATFORM, preview=True, time_limit=NO_BUDGET)
    pose = m.run(glitched).pose
    assert m.invalid_samples == 5
    np.testing.assert_allclose(pose, MPCWashout(platform=PLATFORM, preview=True, time_limit=NO_BUDGET).run(motion).pose,
                               atol=1e-9)


# -- the fallback -------------------------------------------------------------------------------

def test_forced_solver_failure_brakes_safely():
    """max_iter = 1: OSQP never solves; every sample brakes, inside the envelope. (No time budget:
    on a loaded machine the default 3 ms ran out before a solve, 'no time left to solve'.)"""
    m = MPCWashout(platform=PLATFORM, osqp_settings={"max_iter": 1}, time_limit=NO_BUDGET)
    t = np.arange(0, 3.0, DT)
    trajectory = m.run(_motion(t, fx=3.0 * np.sin(2 * t), wy=0.3))
    # At rest the first solves end at once (zero is optimal); after that none solves.
    assert m.stats.solved <= 5 and m.stats.fallbacks == t.size - m.stats.solved
    assert m.stats.last_status == "maximum iterations reached"
    assert PLATFORM.check(trajectory).ok
    assert PLATFORM.check(type(trajectory)(t, m.last_desired_pose)).ok


@pytest.mark.parametrize("row, by, used", [("accel", 0.005, True), ("accel", 0.02, False), ("stroke", 0.5, True),
                                          ("stroke", 2.0, False)])
def test_the_first_step_may_miss_its_acceleration_rows_by_osqps_tolerance_not_more(monkeypatch, row, by, used):
    # OSQP stops at eps_abs + eps_rel times the largest row value, the accelerations' (7.2e-3 m/s^2
    # at the default 1e-3): a first step refused for missing its acceleration rows by more than
    # 1e-3 made a fifth of the samples of a random motion (6 m/s^2, fast rotations) fall back.
    # Now 1 % of the limit (by = share of it) is allowed there, and not more; on the stroke rows
    # still WIDEN_TOL (by = share of that).
    import osqp

    from cueing.washout.mpc import WIDEN_TOL

    m = MPCWashout(platform=PLATFORM, seat=None, time_limit=NO_BUDGET)
    solve = osqp.OSQP.solve
    a0, s0 = m._rows["accel"].start, m._rows["stroke"].start  # leg 0's rows of the first step

    def past_the_bound(self, *args, **kwargs):
        result = solve(self, *args, **kwargs)
        if row == "accel":  # leg 0's block-0 acceleration moved past its bound
            direction = np.linalg.solve(m._J_ref, np.eye(6)[0])  # moves leg 0 alone, in the rows' J
            result.x[:6] += direction * (m._u[a0] - m._A_dense[a0] @ result.x + by * m._Amax)
        else:  # the stroke bound of leg 0 moved inside the solution (the check reads the bounds)
            m._u[s0] = m._A_dense[s0] @ result.x - by * WIDEN_TOL
        return result

    t = np.arange(0, 0.5, DT)
    motion = _motion(t, fx=2.0 * np.sin(3 * t))
    m.reset()
    for k in range(20):
        m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
    monkeypatch.setattr(osqp.OSQP, "solve", past_the_bound)
    m.step(t[20], motion.specific_force[20], motion.angular_velocity[20])
    assert (m.stats.fallbacks == 0) == used
    assert m.stats.last_status == ("solved" if used else "solved (first step outside its bounds)")


def test_the_qp_budget_runs_from_the_start_of_the_step(monkeypatch):
    """OSQP gets what is left of ``time_limit`` once the step has built its QP; none left: no solve."""
    import time

    import osqp

    given, built = [], []
    update_settings = osqp.OSQP.update_settings

    def record(self, **settings):  # the budget handed to OSQP right after a step built its QP
        if built and set(settings) == {"time_limit"}:  # (not the solver's setup at a reset)
            given.append(settings["time_limit"])
        built.clear()
        return update_settings(self, **settings)

    monkeypatch.setattr(osqp.OSQP, "update_settings", record)
    # 20 ms, not the default 3: on a loaded machine the sleep below and the step's own work can
    # take the whole 3 ms (this test failed once at a load average of 6)
    budget = 20e-3
    m = MPCWashout(platform=PLATFORM, time_limit=budget)
    build = m._update_constraints

    def slow_build(*args):  # the step's own work before the solve takes at least 1.5 ms
        time.sleep(1.5e-3)
        built.append(True)
        return build(*args)

    monkeypatch.setattr(m, "_update_constraints", slow_build)
    t = np.arange(0, 0.5, DT)
    m.run(_motion(t, fx=3.0 * np.sin(2 * t)))
    # Every solve got at most what the step had not used (none if less than MIN_SOLVE_TIME).
    assert 0 < len(given) <= t.size and all(0 < v <= budget - 1.5e-3 for v in given)
    assert m.stats.solved > 0

    # A budget below MIN_SOLVE_TIME never reaches OSQP: every sample falls back, inside the envelope.
    from cueing.washout.mpc import MIN_SOLVE_TIME

    m = MPCWashout(platform=PLATFORM, time_limit=0.5 * MIN_SOLVE_TIME)
    t = np.arange(0, 3.0, DT)
    trajectory = m.run(_motion(t, fx=3.0 * np.sin(2 * t), wy=0.3))
    assert m.stats.solved == 0 and m.stats.fallbacks == t.size
    assert m.stats.last_status == "no time left to solve"
    assert PLATFORM.check(trajectory).ok


def test_solver_failing_mid_motion_uses_the_shifted_plan_then_brakes(monkeypatch):
    import osqp

    m = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    t = np.arange(0, 6.0, DT)
    motion = _motion(t, fx=np.where(t > 0.2, 3.0, 0.0), fy=2.0 * np.sin(1.5 * t))
    solve = osqp.OSQP.solve
    calls = {"n": 0}

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        if 100 <= calls["n"] < 400:  # 3 s of failures while the platform is moving
            raise RuntimeError("solver stub: forced failure")
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(osqp.OSQP, "solve", flaky)
    trajectory = m.run(motion)
    assert m.stats.shifted_plan > 0 and m.stats.braking > 0
    assert m.stats.fallbacks >= 300  # the 300 failures, and any capped solve whose first step was off
    assert m.stats.last_status == "solved"
    assert PLATFORM.check(trajectory).ok
    assert np.all(np.isfinite(trajectory.pose))
    # Braking: by the end of the failures the platform has stopped.
    v = np.diff(trajectory.pose, axis=0) / DT
    assert np.abs(v[390:398]).max() < 1e-6


def test_a_sustained_surge_then_sway_stays_inside_its_own_leg_rows():
    # 0.6 g of surge for 3.5 s, then 0.6 g of sway: the plan sits at its stroke rows for seconds.
    # With the first node's legs linearised at the current pose their curvature erred the same
    # way every step, the plan crept past its rows and the limiter acted on 93 samples (210 with
    # the rows inside the limiter's box); the first node's legs are now exact at its pose.
    m = MPCWashout(platform=PLATFORM, seat=None, time_limit=NO_BUDGET)
    t = np.arange(0, 8.0, DT)
    motion = _motion(t, fx=np.where((t >= 0.5) & (t < 4.0), 0.6 * G, 0.0), fy=np.where(t >= 4.0, -0.6 * G, 0.0))
    trajectory = m.run(motion)
    assert m.stats.solved == t.size
    assert m.limiter.limited_count == 0
    assert PLATFORM.check(PoseTrajectory(t, m.last_desired_pose)).ok
    # The premise: the plan uses the stroke (a leg within 3 mm of the stroke's end).
    legs = PLATFORM.leg_lengths(trajectory.pose)
    assert min(PLATFORM.leg_max - legs.max(), legs.min() - PLATFORM.leg_min) < 3e-3


def _surge_then_sway(t):
    return _motion(t, fx=np.where((t >= 0.5) & (t < 4.0), 0.6 * G, 0.0), fy=np.where(t >= 4.0, -0.6 * G, 0.0))


def _failing_solves(monkeypatch, first, count):
    """OSQP raises on its calls ``first`` .. ``first + count - 1`` (counted from 0)."""
    import osqp

    solve = osqp.OSQP.solve
    calls = {"n": 0}

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        if first <= calls["n"] - 1 < first + count:
            raise RuntimeError("solver stub: forced failure")
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(osqp.OSQP, "solve", flaky)


@pytest.mark.parametrize("name", ("hexapod-1.2m", "hexapod-24in"))
def test_after_a_solver_outage_the_mpc_hands_back_inside_its_own_rows(monkeypatch, name):
    # The solver fails for 1.5 s from sample 250 of a 0.6-g surge then sway: the shifted plan
    # runs, then the solves take over with legs at their rows and other legs moving fast. The
    # widening to the braking plan admitted the legs' curvature at the first node (a leg at rest
    # is pushed out by the others' motion), so legs crept past their rows to the limiter's box,
    # and the limiter acted on 243 samples (hexapod-1.2m) and 296 (hexapod-24in).
    platform = load_platform(name)
    m = MPCWashout(platform=platform, seat=None, time_limit=NO_BUDGET)
    t = np.arange(0, 8.0, DT)
    _failing_solves(monkeypatch, 250, 150)
    trajectory = m.run(_surge_then_sway(t))
    assert m.stats.shifted_plan > 100  # the premise: the outage was bridged by the last plan
    assert m.limiter.limited_count == 0
    assert m.stats.soft_violations == 0
    assert platform.check(trajectory).ok and platform.check(PoseTrajectory(t, m.last_desired_pose)).ok


def test_under_fast_rotations_the_first_sample_keeps_the_limiters_leg_acceleration():
    # Random motion on hexapod-24in: the legs' curvature (0.5 rad/s and more) added up to 0.1 m/s^2
    # to the acceleration the linear rows allowed (0.9 of the limit), and the limiter acted on 2
    # samples; block 0 now keeps the exact legs' second difference within the limiter's.
    seed, scale, width, rotation = 186886089, 4.18, 54, 0.52
    platform = load_platform("hexapod-24in")
    rng = np.random.default_rng(seed)
    t = np.arange(0, 5.0, DT)
    f = np.column_stack([_smooth_noise(rng, t.size, scale, width) for _ in range(3)])
    w = np.column_stack([_smooth_noise(rng, t.size, rotation, width) for _ in range(3)])
    m = MPCWashout(platform=platform, time_limit=NO_BUDGET)
    trajectory = m.run(HeadMotion(t, f + np.array([0, 0, -G]), w))
    assert m.limiter.limited_count == 0
    assert platform.check(trajectory).ok
    # The premise: the legs are driven near their acceleration limit.
    assert platform.check(trajectory).acceleration_use.max() > 0.9


@pytest.mark.parametrize("scale, settings, stricter", [(1.5, {}, "OSQP_PRIMAL_INFEASIBLE"),
                                                      (1.3, {"max_iter": 200}, "OSQP_MAX_ITER_REACHED")])
def test_a_state_past_its_limits_is_solved_again_with_the_braking_plans_widening(scale, settings, stricter):
    # Leg rates 1.3-1.5 times what the plan made them, mid-sway on hexapod-24in: the stricter
    # widening (the legs' curvature at the first node not admitted) cannot be met, the braking
    # plan's own can, so the sample is solved again, not braked: whether OSQP calls the stricter
    # one infeasible or runs out of iterations on it (that braked before).
    import osqp

    platform = load_platform("hexapod-24in")
    m = MPCWashout(platform=platform, seat=None, time_limit=NO_BUDGET, osqp_settings=settings)
    t = np.arange(0, 8.0, DT)
    motion = _surge_then_sway(t)
    m.reset()
    for k in range(450):
        m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
    assert m.stats.resolved == 0
    fallbacks = m.stats.fallbacks
    statuses = []
    solve = m._osqp

    def recorded(*args, **kwargs):
        x, status = solve(*args, **kwargs)
        statuses.append(status)
        return x, status

    m._osqp = recorded
    m._s[6:12] *= scale
    m.step(t[450], motion.specific_force[450], motion.angular_velocity[450])
    assert statuses == [osqp.SolverStatus[stricter], osqp.SolverStatus.OSQP_SOLVED]
    assert m.stats.resolved == 1 and m.stats.fallbacks == fallbacks


def test_the_shifted_plan_is_kept_only_while_braking_stops_inside_the_limiters_box(monkeypatch):
    # On hexapod-24in the limiter's box is 10 mm inside the stroke (conditioned_margin). The check
    # that keeps the shifted plan after a solver failure compared the legs' stopping reach with
    # the stroke: it kept a plan whose reach was 7.1 mm past the box (a surge then a sway of 0.6 g,
    # the solver failing for 1.5 s from 4.2 s; the limiter then acted on 90 samples, with the
    # first node's legs linearised as they were then). The check was also of the state the step
    # starts from only: with the tilt band at 0.99 of the threshold a shifted step ended 0.4 mm past
    # the box here (in the outage above, a leg's reach went from 2.5 mm inside it to 5.0 mm past).
    platform = load_platform("hexapod-24in")
    m = MPCWashout(platform=platform, seat=None, time_limit=NO_BUDGET)
    t = np.arange(0, 8.0, DT)
    motion = _motion(t, fx=np.where((t >= 0.5) & (t < 4.0), 0.6 * G, 0.0), fy=np.where(t >= 4.0, -0.6 * G, 0.0))
    _failing_solves(monkeypatch, 419, 150)
    box = (m.limiter.length_min, m.limiter.length_max)

    def past_the_box(s):
        """How far past the box the exact stopping reach of state ``s`` is [m]."""
        reach = platform.leg_lengths(s[:6]) + m._c_stop * (platform.jacobian(s[:6]) @ s[6:12])
        return max(reach.max() - box[1], box[0] - reach.min())

    worst = -np.inf   # where the shifted plan was used, before and after its step
    m.reset()
    for k in range(t.size):
        s, shifted = m._s.copy(), m.stats.shifted_plan
        m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
        if m.stats.shifted_plan > shifted:   # the exact reach, computed here, not by the filter's check
            worst = max(worst, past_the_box(s), past_the_box(m._s))
    assert m.stats.shifted_plan > 0 and m.stats.braking > 0
    assert worst < 0.0
    assert m.limiter.limited_count == 0


# -- the weights --------------------------------------------------------------------------------

def test_weights_round_trip_through_toml(tmp_path):
    weights = MPCWeights(otolith_x=2.5, position=123.0, smoothness=0.0, neck=0.0)
    path = weights.to_toml(tmp_path / "mpc.toml")
    assert MPCWeights.from_toml(path) == weights
    assert MPCWeights.from_dict(weights.to_dict()) == weights
    (tmp_path / "bad.toml").write_text("positon = 1.0\n")
    with pytest.raises(InputError, match="positon"):
        MPCWeights.from_toml(tmp_path / "bad.toml")
    with pytest.raises(InputError):
        MPCWeights(position=-1.0)
    # A neck weight of 1e100 made OSQP refuse the problem at its set-up, a traceback.
    (tmp_path / "huge.toml").write_text("neck = 1e100\n")
    with pytest.raises(InputError, match=r"neck: expected at most 1e\+06 \(the weights are relative\), got 1e\+100"):
        MPCWeights.from_toml(tmp_path / "huge.toml")
    assert MPCWeights(neck=1e6).neck == 1e6
    # No perceived channel weighted: the MPC's set-up refused it, without the file's name.
    (tmp_path / "zero.toml").write_text("".join(f"{name} = 0.0\n" for name in CHANNELS))
    with pytest.raises(InputError, match=re.escape(str(tmp_path / "zero.toml")) + r": canal_roll \.\. seat_right: "
                       r"expected a nonzero weight on at least one perceived channel"):
        MPCWeights.from_toml(tmp_path / "zero.toml")


@pytest.mark.parametrize("options, message", [({"n_blocks": 12.5}, "n_blocks: expected a whole number >= 2"),
                                              ({"n_blocks": "12"}, "n_blocks: expected a whole number >= 2"),
                                              ({"n_blocks": True}, "n_blocks: expected a whole number >= 2"),
                                              ({"n_blocks": 1}, "n_blocks: expected a whole number >= 2"),
                                              ({"n_blocks": 300}, r"n_blocks: expected 2 \.\. 200"),
                                              ({"max_iter": 0}, "max_iter: expected a whole number >= 1"),
                                              ({"max_iter": 4.0}, "max_iter: expected a whole number >= 1"),
                                              ({"horizon": -2.0}, "horizon: expected a finite value > 0"),
                                              # "n_blocks: expected 2 .. 0 ..., got 12" for a horizon under a sample
                                              ({"horizon": 0.005}, r"horizon: expected 2 to 60000 samples of dt = 0\.01 s, "
                                                                   r"got 0\.005 s \(0 samples\)"),
                                              ({"horizon": 1e6}, r"horizon: expected 2 to 60000 samples"),  # 40 GB
                                              ({"horizon": 0.05}, r"n_blocks: expected 2 \.\. 5 \(the horizon in "
                                                                  r"samples; or a longer horizon\), got 12"),
                                              ({"limit_fraction": "0.5"}, "limit_fraction: expected a"),  # TypeError
                                              ({"limit_fraction": None}, "limit_fraction: expected a"),
                                              ({"limit_fraction": 1.5}, r"limit_fraction: expected in \(0, 1\]")])
def test_bad_sizes_are_named(options, message):
    with pytest.raises(InputError, match=message):
        MPCWashout(platform=PLATFORM, **options)


@pytest.mark.parametrize("settings, message", [
    (5, "osqp_settings: expected a dict of OSQP settings or None, got int"),
    ({"max_itre": 1}, r"osqp_settings: OSQP refused \{'max_itre': 1\}: .*max_itre"),
    ({"eps_abs": "x"}, r"osqp_settings: OSQP refused \{'eps_abs': 'x'\}: a value of the wrong type$"),
    ({"rho": -1.0}, r"osqp_settings: OSQP refused \{'rho': -1.0\}: a value out of its range"),
])
def test_bad_osqp_settings_are_named(settings, message):
    # Once dict()'s TypeError, or OSQP's ValueError, TypeError (its whole signature) or OSQPException.
    with pytest.raises(InputError, match=message):
        MPCWashout(platform=PLATFORM, osqp_settings=settings).run(_motion(np.arange(50) * DT))


def test_default_channel_weights_are_the_cost_weights():
    from cueing.cost import CostWeights

    assert np.array_equal(MPCWeights().channel_weights(), CostWeights().as_array())


def test_weights_change_the_motion():
    t = np.arange(0, 3.0, DT)
    motion = _motion(t, dfz=np.where(t > 0.2, 1.0, 0.0))  # heave: no tilt to trade against
    loose = MPCWashout(platform=PLATFORM, weights=MPCWeights(position=1.0)).run(motion).pose
    tight = MPCWashout(platform=PLATFORM, weights=MPCWeights(position=1e6)).run(motion).pose
    assert np.abs(tight[:, 2]).max() < 0.5 * np.abs(loose[:, 2]).max()


@pytest.mark.parametrize("cost_interval", [None, 0.05, DT])
def test_the_prediction_at_the_cost_points_is_the_model_stepped_sample_by_sample(cost_interval):
    # The condensed prediction (state at each cost point affine in the start state, the blocks'
    # accelerations and the held disturbance) against the continuous model advanced one sample
    # at a time with each block's acceleration: the same states at the same sample times.
    import scipy.linalg

    m = MPCWashout(platform=PLATFORM, seat=None, cost_interval=cost_interval)
    rng = np.random.default_rng(4)
    s0 = rng.standard_normal(m._ns) * 0.1
    U = rng.standard_normal(m._nu) * 0.5
    d = rng.standard_normal(6) * 0.2
    ns, n_in = m._ns, m._Bc.shape[1]  # inputs: the acceleration u, the disturbance d
    M = np.zeros((ns + n_in, ns + n_in))
    M[:ns, :ns], M[:ns, ns:] = m._Ac, m._Bc
    E = scipy.linalg.expm(M * DT)
    block_of = np.repeat(np.arange(m.n_blocks), m.blocks)
    s, states = s0.copy(), []
    for k in range(int(m.blocks.sum())):
        s = E[:ns, :ns] @ s + E[:ns, ns:] @ np.concatenate([U[6 * block_of[k]:6 * block_of[k] + 6], d])
        states.append(s)
    samples = m._cost_samples
    if cost_interval is None:
        assert np.array_equal(samples, np.cumsum(m.blocks))  # the block ends only
    else:
        assert np.diff(np.concatenate([[0], samples])).max() <= round(cost_interval / DT)
        assert set(np.cumsum(m.blocks)) <= set(samples)       # every block end among them
    predicted = (np.einsum("pij,j->pi", m._PhiC, s0) + np.einsum("pij,j->pi", m._GamC, U)
                 + np.einsum("pij,j->pi", m._PsiC, d))
    assert np.allclose(predicted, np.array(states)[samples - 1], rtol=1e-9, atol=1e-9)


# -- the causal reference -----------------------------------------------------------------------

def _ou(rng, n, tau, rms):
    """A first-order autoregressive (Ornstein-Uhlenbeck) signal: decay time ``tau`` [s], rms ``rms``."""
    a = math.exp(-DT / tau)
    e = rng.standard_normal(n) * rms * math.sqrt(1.0 - a * a)
    x = np.zeros(n)
    for k in range(1, n):
        x[k] = a * x[k - 1] + e[k]
    return x


def _recording_predictions(m):
    """Wrap ``m._predicted_transient`` so that each sample's input and prediction are kept."""
    record = []
    predict = m._predicted_transient

    def recorded(x, k):
        xp = predict(x, k)
        record.append((x.copy(), xp.copy()))
        return xp

    m._predicted_transient = recorded
    return record


def test_the_adaptive_reference_finds_each_inputs_decay():
    # f_z decorrelates in 0.05 s (a gust), f_y in 0.4 s, the others are still. An OU input's
    # expected future is x0 exp(-t / tau), whose integral is tau x0: the prediction's memory,
    # int xp(t) dt / x0, should be near each input's own decay (less its part below the 0.5-rad/s
    # split, which shortens f_y's a little). A still input keeps the prior, the fixed 0.5 s,
    # exactly, and no oscillation. (The gust's second-order fit reads noise as an oscillation at
    # about 8 rad/s half the time; its continuation dies as fast: memory measured 0.085 s.)
    rng = np.random.default_rng(1)
    t = np.arange(0, 20.0, DT)
    motion = _motion(t, fy=_ou(rng, t.size, 0.4, 2.0), dfz=_ou(rng, t.size, 0.05, 2.0))
    m = MPCWashout(platform=PLATFORM, seat=None, time_limit=NO_BUDGET)
    m.reset()
    record = _recording_predictions(m)
    decays, frequencies = [], []
    for k in range(t.size):
        m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
        decays.append(m.reference_decays)
        frequencies.append(m.reference_frequencies)
    still = [0, 3, 4, 5]
    assert np.allclose(np.array(decays)[:, still], m.reference_decay, rtol=1e-9)
    assert not np.array(frequencies)[:, still].any()
    memory = np.median([(xp[:, 1:3] * x[1:3]).sum(axis=0) * DT / (x[1:3] ** 2) for x, xp in record[500:]], axis=0)
    assert memory[1] < 0.1
    assert 0.2 < memory[0] < 0.45 and memory[0] > 3 * memory[1]
    off = MPCWashout(platform=PLATFORM, seat=None, adaptive_reference=False)
    assert np.array_equal(off.reference_decays, np.full(6, 0.5))
    assert np.array_equal(off.reference_frequencies, np.zeros(6))


def test_the_adaptive_reference_continues_an_oscillation():
    # A sway at 2 rad/s and a roll rate at 1.2 rad/s, both lightly damped (a Dutch roll's shape),
    # heave still. After 6 s the fit has each one's frequency, and its continuation of the
    # transient over the 2-s horizon follows the transient's own future (the input less its part
    # below the 0.5-rad/s split, the split run on the known future), where decaying it would not.
    # A pitch rate oscillating at 0.4 thresholds rms is below what the fit trusts: it decays. A
    # surge at 0.45 rad/s (a phugoid's pace) is below the lowest frequency taken as an oscillation:
    # it mostly decays (measured: 6 % of the samples read at 0.75-0.84 rad/s, 34 % at 0.51-0.6
    # without that bound).
    t = np.arange(0, 12.0, DT)
    fy = 1.0 * np.exp(-0.05 * t) * np.sin(2.0 * t)
    wx = 0.25 * np.exp(-0.05 * t) * np.sin(1.2 * t + 0.5)
    motion = _motion(t, fx=0.5 * np.sin(0.45 * t), fy=fy, wx=wx, wy=0.02 * np.sin(1.5 * t))
    m = MPCWashout(platform=PLATFORM, seat=None, time_limit=NO_BUDGET)
    m.reset()
    record = _recording_predictions(m)
    frequencies = []
    for k in range(t.size):
        m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
        frequencies.append(m.reference_frequencies)
    frequencies = np.array(frequencies)
    assert np.allclose(np.median(frequencies[600:], axis=0)[[1, 3]], [2.0, 1.2], rtol=0.05)
    assert not frequencies[:, [2, 4, 5]].any()
    assert np.mean(frequencies[:, 0] > 0) < 0.15
    # The split's own transient over the run.
    gain = 1.0 - math.exp(-m.reference_split * DT)
    inputs = np.column_stack([fy, wx])
    sustained = np.empty_like(inputs)
    sustained[0] = inputs[0]
    for k in range(1, t.size):
        sustained[k] = sustained[k - 1] + gain * (inputs[k] - sustained[k - 1])
    transient = inputs - sustained
    # Errors over the horizon in the truth's rms, at samples from 6 s on: measured median 0.016
    # (sway) and 0.024 (roll) continued, 0.91 and 0.92 decayed at the fixed 0.5 s.
    n = record[0][1].shape[0]
    continued, decayed = [], []
    for k in range(600, t.size - n, 10):
        truth = transient[k:k + n]
        scale = np.sqrt(np.mean(truth ** 2, axis=0))
        xp = record[k][1][:, [1, 3]]
        held = record[k][0][[1, 3]] * np.exp(-np.arange(n)[:, None] * DT / m.reference_decay)
        continued.append(np.sqrt(np.mean((xp - truth) ** 2, axis=0)) / scale)
        decayed.append(np.sqrt(np.mean((held - truth) ** 2, axis=0)) / scale)
    continued, decayed = np.array(continued), np.array(decayed)
    assert np.all(np.median(continued, axis=0) < 0.1)
    assert np.all(np.median(decayed, axis=0) > 0.8)
    assert np.all(continued < decayed)


def test_a_growing_oscillation_is_held_and_a_jump_is_not_amplified():
    # A sway growing as exp(0.1 t) at 2 rad/s, then a 3 m/s^2 jump at 8 s. Where the fit finds the
    # oscillation its continuation is held at its amplitude (r at most 1: an infinite decay time,
    # measured on 95 % of those samples after 4 s, never a negative one), and never exceeds twice
    # a sinusoid's of the window's rms or the current sample, the jump's included.
    t = np.arange(0, 10.0, DT)
    motion = _motion(t, fy=np.exp(0.1 * t) * np.sin(2.0 * t) + np.where(t >= 8.0, 3.0, 0.0))
    m = MPCWashout(platform=PLATFORM, seat=None, time_limit=NO_BUDGET)
    m.reset()
    record = _recording_predictions(m)
    decays, frequencies, squares = [], [], []
    for k in range(t.size):
        m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
        decays.append(m.reference_decays[1])
        frequencies.append(m.reference_frequencies[1])
        squares.append(m._ad_sums[0, 1])  # the window's mean square of the sway's transient
    decays, oscillating = np.array(decays), np.array(frequencies) > 0
    assert np.all(decays > 0)
    assert np.mean(np.isinf(decays[400:][oscillating[400:]])) > 0.8
    for (x, xp), square, osc in zip(record, squares, oscillating):
        if osc:
            assert np.abs(xp[:, 1]).max() <= max(abs(x[1]), 2.0 * math.sqrt(2.0 * square)) * (1 + 1e-9)


def test_the_fitted_oscillation_pays_on_a_dutch_roll_shaped_motion(monkeypatch):
    # The sway and roll of test_the_adaptive_reference_continues_an_oscillation over 20 s, the MPC
    # with its fitted oscillations against the same MPC with decays only (no frequency counts as an
    # oscillation): measured 35.5 against 199.2 (176.8 with the fixed decay).
    import cueing.washout.mpc as mpc_module

    t = np.arange(0, 20.0, DT)
    motion = _motion(t, fy=1.0 * np.exp(-0.05 * t) * np.sin(2.0 * t),
                     wx=0.25 * np.exp(-0.05 * t) * np.sin(1.2 * t + 0.5))
    with_oscillation = evaluate(MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET), motion)
    monkeypatch.setattr(mpc_module, "ADAPTIVE_MIN_FREQUENCY", math.inf)
    decays_only = evaluate(MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET), motion)
    assert with_oscillation.envelope.ok and decays_only.envelope.ok
    assert with_oscillation.cost.total < 0.5 * decays_only.cost.total


def test_a_steps_onset_does_not_read_as_noise():
    # A 1.5 m/s^2 lateral step has no past at its onset: for the first 0.2 s the sample a lag
    # before is zero. The fit regresses on that lagged sample, so with no lagged data it keeps the
    # prior's decay, the fixed 0.5 s (measured: 0.5 at the least); afterwards the step's transient
    # decays smoothly and reads as slow, not as an oscillation. (Normalising by the current sample's
    # square instead, as until December 23, 2026, read the onset as 0.30 s, and as 0.03 s, nearly
    # white noise, with a prior of 0.5 thresholds.)
    t = np.arange(0, 4.0, DT)
    motion = _motion(t, fy=np.where(t >= 2.0, 1.5, 0.0))
    m = MPCWashout(platform=PLATFORM, seat=None, time_limit=NO_BUDGET)
    m.reset()
    decays, frequencies = [], []
    for k in range(t.size):
        m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
        decays.append(m.reference_decays[1])
        frequencies.append(m.reference_frequencies[1])
    after = np.array(decays)[t >= 2.0]
    assert after.min() > 0.45
    assert after[-1] > m.reference_decay
    assert not np.any(frequencies)


def test_the_adaptive_reference_is_the_exact_response_at_each_inputs_decay():
    # Each input at a decay of its own: the fit's windowed means set to those of a first-order
    # process with that decay (a large variance, so the priors do not count), then one sample.
    # The prediction decays at each input's rate (no oscillation), the tilt band and the seat take
    # it at the nodes and the block starts, and the reference's response to it at the cost points
    # is, to 1e-9, the vehicle pilot's recursion (as the running state is advanced) and, to 2 %,
    # the matrix exponential of the pilot with each input decaying (as the fixed reference is built).
    import scipy.linalg

    m = MPCWashout(platform=PLATFORM, seat=None)
    m.reset()
    target = np.array([0.05, 0.154, 0.5, 1.1, 0.3, 3.7])  # [s]; 0.5 is the prior
    rho = np.exp(-m._ad_lag * DT / target)
    var = 1e6 * m._ad_prior
    m._ad_sums[:] = var * np.stack([np.ones(6), rho, rho ** 2, np.ones(6), rho, np.ones(6)])
    x = np.array([0.3, -0.2, 0.5, 0.04, -0.03, 0.02])
    k = 5 * m._ad_lag
    m._ad_past[(k - m._ad_lag) % m._ad_past.shape[0]] = x * np.exp(m._ad_lag * DT / target)
    record = _recording_predictions(m)
    response, rates, blocks = m._adaptive_reference(x, k)
    xp = record[0][1]
    assert not m.reference_frequencies.any()
    assert np.allclose(m.reference_decays, target, rtol=0.02)
    tau = m.reference_decays
    times = np.arange(xp.shape[0]) * DT
    assert np.allclose(xp, x * np.exp(-times[:, None] / tau), rtol=1e-12, atol=0)
    assert np.allclose(rates, x[3:5] * np.exp(-(m._node_samples[:, None] - 1) * DT / tau[3:5]), rtol=1e-12)
    assert np.allclose(blocks, x * np.exp(-m._block_starts[:, None] * DT / tau), rtol=1e-12)
    # The pilot's recursion over the predicted transient, from rest (the running state is Rx's).
    state = np.zeros(m._npil)
    y = [m._Cp @ state + m._Dp @ xp[0]]
    for j in range(1, xp.shape[0]):
        state = m._Ad_p @ state + m._Bd_p @ (0.5 * (xp[j - 1] + xp[j]))
        y.append(m._Cp @ state + m._Dp @ xp[j])
    recursion = np.concatenate([y[n - 1] for n in m._cost_samples])
    assert np.allclose(response, recursion, rtol=1e-9, atol=1e-12 * np.abs(recursion).max())
    npil = m._npil
    exact = np.zeros_like(response)
    for c in range(6):
        A = np.zeros((npil + 1, npil + 1))
        A[:npil, :npil], A[:npil, npil], A[npil, npil] = m._Ap, m._Bp[:, c], -1.0 / tau[c]
        exact += x[c] * np.concatenate([m._Cp @ scipy.linalg.expm(A * (n - 1) * DT)[:npil, npil]
                                        + math.exp(-(n - 1) * DT / tau[c]) * m._Dp[:, c] for n in m._cost_samples])
    assert np.linalg.norm(response - exact) < 0.02 * np.linalg.norm(exact)


@pytest.mark.parametrize("sample", [1e100, 1e160, 60.0 * G])
def test_a_huge_sample_does_not_break_the_fit(sample):
    # A finite but absurd sample (m/s^2) would swamp the fit's mean squares (1e160 overflows them,
    # 1e100 their products) and the pilot's state (a 1e300 one left the QP "non convex" for good):
    # beyond 50 g it is no motion, so the fit and the commands go on as if the sample were rest.
    t = np.arange(0, 1.0, DT)
    motion = _motion(t, fy=0.5 * np.sin(3.0 * t))
    f = motion.specific_force.copy()
    f[40, 1] = sample
    rest = f.copy()
    rest[40] = (0.0, 0.0, -G)
    glitched = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    clean = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    for k in range(t.size):
        a = glitched.step(t[k], f[k], motion.angular_velocity[k])
        b = clean.step(t[k], rest[k], motion.angular_velocity[k])
        assert a.valid_input == (k != 40) and np.array_equal(a.pose, b.pose)
        assert np.array_equal(glitched.reference_decays, clean.reference_decays)
    assert glitched.invalid_samples == 1 and glitched.stats.fallbacks == 0


def test_the_adaptive_reference_stops_chasing_gusts_and_keeps_a_step():
    # A gusty heave (decay 0.05 s, 1.5 m/s^2 rms) predicted to persist 0.5 s is chased; the
    # fitted decay lets it go (measured 262 against 367). A step of the same size is sustained:
    # the prior keeps its onset from reading as noise (1633 against 1641).
    rng = np.random.default_rng(2)
    t = np.arange(0, 20.0, DT)
    cost = {}
    for name, dfz in (("gust", _ou(rng, t.size, 0.05, 1.5)), ("step", np.where(t > 2.0, 1.5, 0.0))):
        motion = _motion(t, dfz=dfz)
        for adaptive in (True, False):
            m = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET, adaptive_reference=adaptive)
            result = evaluate(m, motion)
            assert result.envelope.ok
            cost[name, adaptive] = result.cost.total
    assert cost["gust", True] < 0.85 * cost["gust", False]
    assert cost["step", True] < 1.01 * cost["step", False]


# -- cost ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("preview", [False, True])
def test_cost_below_the_default_classical_on_a_sustained_maneuver(preview):
    motion = _head(maneuvers.load("jsbsim-737-throttle-step"), 20.0)
    classical = evaluate(ClassicalWashout(platform=PLATFORM), motion)
    mpc = MPCWashout(platform=PLATFORM, preview=preview, time_limit=NO_BUDGET)
    result = evaluate(mpc, motion, vehicle=classical.vehicle)
    assert result.envelope.ok
    assert result.cost.total < 0.8 * classical.cost.total


# -- against the offline optimum (cueing.washout.optimal, written in parallel) -------------------

def _optimal():
    try:
        from cueing.washout import optimal
    except ImportError as error:  # pragma: no cover - until the optimum lands
        pytest.skip(f"cueing.washout.optimal is not importable yet ({error}); the optimum tests wait for it")
    if not hasattr(optimal, "OptimalMotion"):  # pragma: no cover
        pytest.skip("cueing.washout.optimal has no OptimalMotion yet")
    return optimal


def _gentle():
    """A maneuver well inside the envelope: a smooth surge pulse and a small lateral sway."""
    t = np.arange(0, 8.0, DT)
    fx = 1.5 * np.exp(-((t - 3.0) / 0.8) ** 2)
    fy = 0.9 * np.sin(2 * np.pi * 0.4 * t) * np.exp(-((t - 4.0) / 2.0) ** 2)
    return _motion(t, fx=fx, fy=fy)


def _tracking_mpc(**options):
    """An MPC with preview on the perception cost alone: no washout terms, no rest at the horizon's
    end, no dead zone on the reference, OSQP solved to 1e-7, finer move blocks. What is left to set
    it apart from the optimum, on a maneuver the platform can follow, is its model and its timing."""
    weights = MPCWeights(position=0.0, angle=0.0, yaw=0.0, velocity=0.0, angular_velocity=0.0,
                         effort=1e-6, smoothness=1e-6)
    # On the causal filter's 2-s horizon, where the figures in the tests' comments were measured.
    return MPCWashout(platform=PLATFORM, preview=True, weights=weights, terminal_rest=False,
                      deadzone_reference=False, time_limit=NO_BUDGET, max_iter=20000,
                      osqp_settings={"eps_abs": 1e-7, "eps_rel": 1e-7}, horizon=CAUSAL_HORIZON, **options)


def _inside():
    """A maneuver the platform can follow 1:1 with under half its stroke: a 0.5-Hz surge, a 0.8-Hz
    heave and a 0.4-Hz yaw, swelling and fading over 8 s."""
    t = np.arange(0, 8.0, DT)
    swell = np.sin(np.pi * t / 8.0) ** 2
    return _motion(t, fx=0.6 * np.sin(2 * np.pi * 0.5 * t) * swell, dfz=1.0 * np.sin(2 * np.pi * 0.8 * t) * swell,
                   wz=0.05 * np.sin(2 * np.pi * 0.4 * t) * swell)


def test_the_preview_filter_looks_further_ahead_by_default():
    # The known future pays further ahead (benchmarks/bench_mpc.py, the ratio table): 3 s with
    # preview, 2 s causal (live use, where the prediction is a guess). An explicit horizon wins,
    # and a filter with other weights keeps its own.
    causal, preview = MPCWashout(platform=PLATFORM), MPCWashout(platform=PLATFORM, preview=True)
    assert (CAUSAL_HORIZON, CAUSAL_BLOCKS, PREVIEW_HORIZON, PREVIEW_BLOCKS) == (2.0, 12, 3.0, 16)
    for m, horizon, blocks in ((causal, CAUSAL_HORIZON, CAUSAL_BLOCKS), (preview, PREVIEW_HORIZON, PREVIEW_BLOCKS)):
        assert m.blocks.sum() == round(horizon / DT) and m.n_blocks == blocks and m.blocks[0] == 1
        other = m.with_weights(MPCWeights(position=1.0))
        assert np.array_equal(other.blocks, m.blocks) and other.preview == m.preview
    explicit = MPCWashout(platform=PLATFORM, preview=True, horizon=2.0, n_blocks=12)
    assert np.array_equal(explicit.blocks, causal.blocks)
    # Preview's 16 blocks go with its 3-s horizon only: another horizon keeps 12 (as before).
    assert MPCWashout(platform=PLATFORM, preview=True, horizon=2.0).n_blocks == CAUSAL_BLOCKS
    assert MPCWashout(platform=PLATFORM, preview=True, horizon=0.15).blocks.sum() == 15


def test_the_platform_input_is_centred_on_the_vehicle_sample():
    # The MPC returns the pose one sample on and evaluate() differentiates sampled poses centrally,
    # so a vehicle model driven by a zero-order hold of the samples put the felt motion half a
    # sample ahead of the vehicle's (measured 0.51 samples before the fix). Fit the felt heave as
    # gain * (v + lead * v'): v(t + lead) to first order.
    t = np.arange(0, 8.0, DT)
    v = np.sin(2 * np.pi * 0.8 * t) * np.sin(np.pi * t / 8.0) ** 2
    motion = _motion(t, dfz=v)
    result = evaluate(_tracking_mpc(seat=None, n_blocks=12), motion)
    felt = result.felt.specific_force[:, 2] + G
    inner = slice(50, -50)
    X = np.column_stack([v, np.gradient(v, t)])[inner]
    gain, gain_lead = np.linalg.lstsq(X, felt[inner], rcond=None)[0]
    assert abs(gain - 1.0) < 0.02
    assert abs(gain_lead / gain) < 0.1 * DT


@pytest.mark.slow
def test_mpc_with_preview_within_ten_percent_of_the_optimum():
    # Well inside the envelope (the optimum uses under half of every leg's stroke), the MPC with
    # preview on the perception cost alone does what the optimum does; both drive the seat (their
    # default). The optimum on a 0.05-s grid: at these costs its grid is its floor (2.83e-4 on the
    # default 0.1 s, 2.03e-4 on 0.05 s). Measured: MPC 2.54e-4 with 20 blocks, 1.48e-4 with 30,
    # 1.08e-4 with 40. With 20 blocks and the timing of the test above in the pilot model but not
    # in the seat's command and model, 2.2e-3 (the seat made up a half-sample difference); without
    # the seat, optimum 2.9e-4 (0.1 s) and MPC 2.9e-5; on the heave alone with the old timing, 2.5e-2.
    optimal = _optimal()
    motion = _inside()
    best = evaluate(optimal.OptimalMotion(PLATFORM, interval=0.05), motion)
    assert best.envelope.ok and best.envelope.stroke_use.max() < 0.5
    mpc = evaluate(_tracking_mpc(n_blocks=30), motion, vehicle=best.vehicle)
    assert mpc.envelope.ok
    assert mpc.cost.total <= 1.1 * best.cost.total


@pytest.mark.slow
@pytest.mark.xfail(reason="not reached with the default weights. On this maneuver, which fills the stroke, the optimum "
                          "costs 0.0084 with the seat, 0.0086 without it (it uses 98 % of the stroke and pre-positions "
                          "seconds ahead), the MPC with preview 2.20 with the seat on the 2-s horizon (2.70 on the 3-s "
                          "horizon, preview's default since 22 December 2026, 2.90 with the tilt band at 0.9 of the "
                          "threshold, the default until 24 December 2026; 2.33 when the simulator's pilot "
                          "started from the first command's felt motion), 2.21 without it (the default "
                          "classical 645). Measured before the timing fix: finer move blocks close part of it (on a "
                          "third of this maneuver 0.078 with 12 blocks, 0.012 with 30, optimum 2e-4), a longer horizon "
                          "on the same blocks does not; the 2-s horizon, the washout terms and the tilt-rate band (the "
                          "optimum pitches at 2.4 deg/s, the MPC may not pass 1.98) set the rest; on the perception cost "
                          "alone (_tracking_mpc, no seat) 24.0 with a 2-s horizon and 20 blocks, 0.93 with 4 s and "
                          "30, 2.43 with 6 s and 40 (the optimum 0.0086 there). Well inside the "
                          "envelope the defaults cost too: on _inside(), without the seat, optimum 2.9e-4, the MPC "
                          "with preview 1.27, 0.056 without the rest at the horizon's end (the classical 49.5); with the "
                          "seat 0.85, 0.068 without the rest, optimum 2.8e-4 on its 0.1-s grid; on the "
                          "perception cost alone it is within 10 % (the test above)", strict=False)
def test_mpc_with_preview_and_default_weights_within_ten_percent_of_the_optimum():
    optimal = _optimal()
    motion = _gentle()
    best = evaluate(optimal.OptimalMotion(PLATFORM), motion)
    # Both drive the seed's sustained-force seat (their default).
    mpc = evaluate(MPCWashout(platform=PLATFORM, preview=True, time_limit=NO_BUDGET), motion, vehicle=best.vehicle)
    assert mpc.envelope.ok
    assert mpc.cost.total <= 1.1 * best.cost.total + 1e-3


@pytest.mark.slow
def test_the_optimum_is_at_or_below_the_mpc_and_the_classical():
    optimal = _optimal()
    motion = _gentle()
    best = evaluate(optimal.OptimalMotion(PLATFORM), motion)
    # The optimum drives the seed's seat, the filters' default: the bound of the filters with it
    # and of the platform alone.
    for washout in (MPCWashout(platform=PLATFORM), MPCWashout(platform=PLATFORM, preview=True),
                    ClassicalWashout(platform=PLATFORM), MPCWashout(platform=PLATFORM, seat=None, preview=True)):
        other = evaluate(washout, motion, vehicle=best.vehicle)
        assert best.cost.total <= other.cost.total * (1 + 1e-6) + 1e-9, type(washout).__name__


def test_the_mpcs_seat_forces_are_the_allocations_over_the_whole_range():
    # The MPC's fast seat forces clipped only a block's force at zero: above about 3.1 g, where
    # the allocation gives less lateral force (the compartments' pressure runs out), they were up
    # to 780 N off.
    m = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    seat = m.seat
    span = seat.operating_range()
    rng = np.random.default_rng(5)
    load = rng.uniform(span.min_load_g, span.max_load_g, 3000)
    load[:300] = rng.uniform(3.0, span.max_load_g, 300)
    lateral = rng.uniform(-1.0, 1.0, 3000)
    allocation = seat.allocate(load, lateral)
    expected = (allocation.block_forces - seat.rest_block_forces) * (
        m.pilot.params.seat.load_area / (seat.params.tuberosity_area / 2.0))
    fast = np.array([m._seat_force(n, ny) for n, ny in zip(load, lateral)])
    scale = np.abs(expected).max()
    assert np.abs(fast - expected).max() < 0.005 * scale  # 1.8 N of 1300


def test_the_seat_in_the_prediction_model_is_the_seat_the_evaluation_sees():
    # The MPC's seat states (the force the sustained-force seat adds on each side, through its
    # small-signal lag) against what evaluate() derives from the seat commands it sent: the same
    # signal, so the prediction model plans with the seat the pilot will feel.
    from cueing.evaluation import seat_pressure_change

    t = np.arange(0, 8.0, DT)
    motion = _motion(t, fy=1.5 * np.sin(1.2 * t), dfz=2.0 * np.sin(0.7 * t))
    m = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET)
    m.reset()
    sigma, load, lateral = [], [], []
    for k in range(t.size):
        c = m.step(t[k], motion.specific_force[k], motion.angular_velocity[k])
        sigma.append(m._s[-2:].copy())
        load.append(c.seat_load_g)
        lateral.append(c.seat_lateral_g)
    sigma = np.array(sigma)
    seat = m.seat
    span = seat.operating_range()
    assert span.min_load_g < min(load) and max(load) < span.max_load_g  # inside the range: linear
    force = seat_pressure_change(seat, t, np.array(load), np.array(lateral)) * m.pilot.params.seat.load_area
    scale = np.abs(force).max()
    assert scale > 50.0  # the seat works here (N)
    # The model's state is one sample ahead of the evaluation's filter (it includes this sample).
    assert np.abs(sigma[:-1] - force[1:]).max() < 0.05 * scale


def test_on_hexapod_24in_the_mpc_plans_inside_its_limiters_box():
    # The limiter keeps 10 mm in from hexapod-24in's stroke ends (conditioned_margin); the MPC
    # planned to 2 mm from them, and the limiter changed 530 of these 800 samples.
    from platforms import load_platform

    platform = load_platform("hexapod-24in")
    t = np.arange(0, 8, DT)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    f[50:400, 0] = 0.6 * G
    f[400:, 1] = -0.6 * G
    washout = MPCWashout(platform=platform, dt=DT, seat=None, time_limit=NO_BUDGET)
    trajectory = washout.run(HeadMotion(t, f, np.zeros((t.size, 3))))
    legs = platform.leg_lengths(trajectory.pose)
    assert washout.limiter.limited_count == 0
    assert legs.max() > washout.limiter.length_max - 0.01 or legs.min() < washout.limiter.length_min + 0.01  # near it


# -- the vertical load no platform holds (chase_sustained_vertical) -------------------------------

def _turn_like(t):
    """A roll into a turn as the pilot's otoliths see it: the load factor up by a quarter g over
    5 s, held 20 s, back over 5 s, with a slow deceleration of 0.35 m/s^2 meanwhile."""
    ramp = np.clip((t - 2.0) / 5.0, 0.0, 1.0) - np.clip((t - 27.0) / 5.0, 0.0, 1.0)
    return _motion(t, fx=-0.35 * ramp, dfz=-0.25 * G * ramp)


def _low_pass(signal, corner):
    """First-order low-pass of ``signal`` at ``corner`` [rad/s], from its first sample, as the
    filter's reference_split runs it (exact decay per sample)."""
    gain = 1.0 - math.exp(-corner * DT)
    low = np.empty_like(signal)
    low[0] = signal[0]
    for k in range(1, signal.size):
        low[k] = low[k - 1] + gain * (signal[k] - low[k - 1])
    return low


def _references(monkeypatch, motion, **options):
    """The causal reference (before its dead zone) at the last sample of ``motion``, chasing the
    sustained vertical load and not: ``{chase: (filter, reference)}``."""
    out = {}
    for chase in (True, False):
        m = MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET, chase_sustained_vertical=chase, **options)
        seen = []
        shape = m._shape_reference
        monkeypatch.setattr(m, "_shape_reference", lambda y: (seen.append(y.copy()), shape(y))[1])
        m.run(motion)
        out[chase] = m, seen[-1]
    return out


def test_a_load_no_platform_holds_does_not_park_the_heave():
    # Chasing the sustained load over a finite horizon, the MPC parked the heave near the stroke's
    # lower end (z +0.226 m through the c172x roll into turn), waiting to push up; the legs it
    # held there cost it the pitch that cues the deceleration (otolith_x 7.2 against the tuned
    # classical's 2.8). Without the chase it gives the load's onset and washes the heave out.
    # Measured here, over the plateau's last 10 s: z -0.101 .. 0.025 m (chasing 0.227 .. 0.228);
    # otolith_x 0.07 (chasing 15.7).
    t = np.arange(0, 40.0, DT)
    motion = _turn_like(t)
    late = (t > 15.0) & (t < 25.0)
    result = {}
    for chase in (True, False):
        r = evaluate(MPCWashout(platform=PLATFORM, time_limit=NO_BUDGET, chase_sustained_vertical=chase), motion)
        assert r.envelope.ok
        result[chase] = r.trajectory.pose[late, 2], r.cost.channels["otolith_x"].contribution
    assert result[False][0].max() < 0.05
    assert result[False][1] < 0.1 * result[True][1]


def test_with_preview_the_otolith_z_reference_is_that_of_the_rest_of_the_vertical_load():
    # The known future's otolith_z reference is the vehicle pilot's response to f_z less its
    # reference_split low-pass, by the running state's recursion (interval means, steady start);
    # every other channel, and the seat's load, are the whole input's.
    t = np.arange(0, 30.0, DT)
    motion = _turn_like(t)
    whole = MPCWashout(platform=PLATFORM, preview=True)  # preview's default: the whole input
    split = MPCWashout(platform=PLATFORM, preview=True, chase_sustained_vertical=False)
    assert whole.chase_sustained_vertical and not MPCWashout(platform=PLATFORM).chase_sustained_vertical
    whole.set_preview(motion)
    split.set_preview(motion)
    dfz = motion.specific_force[:, 2] + G
    low = _low_pass(dfz, split.reference_split)
    u = dfz - low
    z = split._channels.index(5)
    x = -np.linalg.solve(split._Ap, split._Bp[:, 2]) * u[0]
    expected = np.empty_like(dfz)
    for k in range(dfz.size):
        x = split._Ad_p @ x + split._Bd_p[:, 2] * (0.5 * (u[k - 1] + u[k])) if k else x
        expected[k] = split._Cp[z] @ x + split._Dp[z, 2] * u[k]
    assert np.allclose(split._preview_y[:t.size, z], expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    others = [i for i in range(split._ny) if i != z]
    assert np.array_equal(split._preview_y[:, others], whole._preview_y[:, others])
    assert np.array_equal(split._preview_sums, whole._preview_sums)
    # The sustained load is out: at the plateau's end the reference is a small part of the whole's.
    k = int(round(26.0 / DT))
    assert abs(split._preview_y[k, z]) < 0.05 * abs(whole._preview_y[k, z])


def test_causally_a_held_load_leaves_no_otolith_z_reference(monkeypatch):
    # After a vertical load held for 30 s the low-pass has it all: the causal otolith_z reference
    # at every cost point is next to nothing (chasing, it is the load as perceived, held), the
    # other channels' are the whole input's.
    t = np.arange(0, 35.0, DT)
    motion = _motion(t, dfz=np.where(t > 1.0, -0.25 * G, 0.0), fx=np.where(t > 1.0, 0.3, 0.0))
    refs = _references(monkeypatch, motion)
    m = refs[False][0]
    whole, split = (refs[chase][1].reshape(-1, m._ny) for chase in (True, False))
    z = m._channels.index(5)
    assert np.abs(whole[:, z]).min() > 0.1
    assert np.abs(split[:, z]).max() < 0.01 * np.abs(whole[:, z]).min()  # measured 0.0017: the low-pass's lag
    others = [i for i in range(whole.shape[1]) if i != z]
    assert np.allclose(split[:, others], whole[:, others], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("options", [{}, {"adaptive_reference": False}, {"reference_split": 0.2, "reference_decay": 2.0}])
def test_causally_the_rest_of_the_vertical_load_is_held_and_predicted_as_the_split_holds_it(monkeypatch, options):
    # Mid-ramp of a turn-like load (the low-pass moving): the otolith_z rows of the causal
    # reference lose the vehicle pilot's response to the reference_split low-pass, its state
    # advanced by interval means as the running state is, held over the horizon as the split's
    # sustained part is held; so the predicted transient is what is left, whatever the split's
    # corner and the transient's prediction.
    t = np.arange(0, 6.0, DT)
    motion = _turn_like(t)
    refs = _references(monkeypatch, motion, **options)
    m = refs[False][0]
    dfz = motion.specific_force[:, 2] + G
    low = _low_pass(dfz, m.reference_split)
    x = -np.linalg.solve(m._Ap, m._Bp[:, 2]) * low[0]
    for k in range(1, dfz.size):
        x = m._Ad_p @ x + m._Bd_p[:, 2] * (0.5 * (low[k - 1] + low[k]))
    import scipy.linalg

    z, npil = m._channels.index(5), m._npil
    A = np.zeros((npil + 1, npil + 1))
    A[:npil, :npil], A[:npil, npil] = m._Ap, m._Bp[:, 2]  # the pilot with the low-pass held
    expected = []
    for n in m._cost_samples:  # offset n - 1 samples from the current one
        E = scipy.linalg.expm(A * (n - 1) * DT)
        expected.append(-(m._Cp[z] @ (E[:npil, :npil] @ x + E[:npil, npil] * low[-1]) + m._Dp[z, 2] * low[-1]))
    difference = (refs[False][1] - refs[True][1])[m._z_rows]
    assert np.allclose(difference, expected, rtol=1e-9, atol=1e-12)
    others = np.setdiff1d(np.arange(refs[True][1].size), m._z_rows)
    assert np.array_equal(refs[False][1][others], refs[True][1][others])


def test_without_a_reference_split_the_sustained_vertical_load_is_chased():
    assert MPCWashout(platform=PLATFORM, reference_split=None).chase_sustained_vertical
    with pytest.raises(InputError, match="chase_sustained_vertical: False needs a reference_split"):
        MPCWashout(platform=PLATFORM, reference_split=None, chase_sustained_vertical=False)
    # No otolith_z in the cost: nothing to leave out, and the filter steps.
    m = MPCWashout(platform=PLATFORM, weights=MPCWeights(otolith_z=0.0))
    assert evaluate(m, _turn_like(np.arange(0, 3.0, DT))).envelope.ok


@pytest.mark.parametrize("preview", [False, True])
def test_the_platform_tilts_no_faster_than_the_canal_threshold(preview):
    # With no vehicle rotation the tilt band is the canal threshold either way: a sustained
    # lateral and longitudinal force, reversed, is tilted into at up to that rate and no faster
    # (the applied rate is the mean of two node-1 rates, each inside the band to OSQP's tolerance).
    t = np.arange(0, 20.0, DT)
    fy = np.where((t > 1.0) & (t < 9.0), 1.5, 0.0) - np.where((t > 9.0) & (t < 15.0), 1.5, 0.0)
    motion = _motion(t, fx=np.where(t > 3.0, 1.2, 0.0), fy=fy)
    m = MPCWashout(platform=PLATFORM, preview=preview, time_limit=NO_BUDGET)
    result = evaluate(m, motion)
    assert result.envelope.ok
    threshold = min(m.pilot.thresholds[c][0] for c in ("canal_roll", "canal_pitch"))
    rates = np.abs(np.diff(result.trajectory.pose[:, 3:5], axis=0)) / DT
    assert rates.max() <= threshold
    assert rates.max(axis=0).min() > 0.8 * threshold  # both tilts use the band
