"""Safety limiter (cueing.washout.limiter): whatever comes in, the legs stay inside the envelope.

Every output is judged by the platform's own envelope check (platforms.stewart.StewartPlatform.check)
on the output trajectory, with two neutral samples prepended: the limiter starts at neutral at rest,
so the check then also measures the speed and acceleration of the first two outputs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cueing.errors import InputError, SolverError
from cueing.washout.limiter import SafetyLimiter
from platforms.loading import load_platform
from platforms.trajectory import PoseTrajectory

PLATFORM_NAMES = ("hexapod-1.2m", "hexapod-24in")
DT = 0.01


@pytest.fixture(scope="module", params=PLATFORM_NAMES)
def platform(request):
    return load_platform(request.param)


@pytest.fixture(scope="module")
def platforms():
    return {name: load_platform(name) for name in PLATFORM_NAMES}


def envelope(platform, dt, out):
    """The check's report on ``out`` (T, 6) preceded by two neutral samples (at rest)."""
    poses = np.vstack([np.zeros((2, 6)), out])
    return platform.check(PoseTrajectory(dt * np.arange(len(poses)), poses))


def assert_safe(platform, dt, out):
    assert out.shape[1] == 6
    assert np.all(np.isfinite(out))
    report = envelope(platform, dt, out)
    assert report.ok, report.summary()
    return report


def excursions(platform):
    ex = platform.excursion_limits()
    return np.minimum(-ex.negative, ex.positive)


def smooth_from_rest(rng, platform, dt, n, fraction):
    """Sums of ``1 - cos`` (at rest at neutral at t = 0) in every DOF, a ``fraction`` of the excursions."""
    t = dt * np.arange(1, n + 1)
    freq = rng.uniform(0.05, 0.4, 6)
    amp = fraction * excursions(platform) * rng.uniform(-1, 1, 6) / 2
    return amp * (1 - np.cos(2 * np.pi * np.outer(t, freq)))


# --------------------------------------------------------------------------- transparency

@pytest.mark.parametrize("seed", range(4))
def test_transparent_inside_limits(platform, seed):
    """A trajectory well inside the envelope comes out bit for bit, with no sample flagged."""
    rng = np.random.default_rng(seed)
    q = smooth_from_rest(rng, platform, DT, 1500, fraction=0.3)
    report_in = envelope(platform, DT, q)
    assert report_in.ok and report_in.speed_use.max() < 0.7 and report_in.acceleration_use.max() < 0.7
    limiter = SafetyLimiter(platform, DT)
    out = limiter.run(q)
    assert np.array_equal(out, q)
    assert not limiter.last_run.limited.any()
    assert limiter.limited_count == 0


@settings(deadline=None, max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), fraction=st.floats(0.0, 0.35), which=st.sampled_from(PLATFORM_NAMES))
def test_transparent_property(platforms, seed, fraction, which):
    platform = platforms[which]
    q = smooth_from_rest(np.random.default_rng(seed), platform, DT, 300, fraction)
    # Six DOFs each at up to 35 % of its own excursion can together pass the stroke (about 1 % of
    # draws at 0.3-0.35: a leg at 1.026 of it, limited on 42 samples); those are not this test's.
    report = envelope(platform, DT, q)
    assume(report.ok and report.stroke_use.max() < 0.95
           and max(report.speed_use.max(), report.acceleration_use.max()) < 0.7)
    limiter = SafetyLimiter(platform, DT)
    assert np.array_equal(limiter.run(q), q)


def test_returns_to_transparency_after_a_small_step(platform):
    """A step inside the workspace: limited while moving, then exactly the request again, without ringing."""
    n, k0, amp = 300, 20, 0.03
    q = np.zeros((n, 6))
    q[k0:, 0] = amp
    limiter = SafetyLimiter(platform, DT)
    out = limiter.run(q)
    assert_safe(platform, DT, out)
    flags = limiter.last_run.limited
    assert not flags[:k0].any() and flags[k0]
    assert np.array_equal(out[:k0], q[:k0])
    assert np.array_equal(out[-100:], q[-100:])  # settled on the request, transparent again
    assert out[:, 0].max() < amp + 0.005  # at most a few mm over (a plain velocity clip overshoots ~15 %)


# --------------------------------------------------------------------------- violent inputs

@pytest.mark.parametrize("dof", range(6))
@pytest.mark.parametrize("sign", (1.0, -1.0))
def test_large_steps(platform, dof, sign):
    """0.5 m and 30 deg steps (beyond every excursion): safe, the leg reaches its stroke end and stops."""
    n, k0 = 250, 10
    size = 0.5 if dof < 3 else math.radians(30.0)
    q = np.zeros((n, 6))
    q[k0:, dof] = sign * size
    limiter = SafetyLimiter(platform, DT)
    out = limiter.run(q)
    report = assert_safe(platform, DT, out)
    assert np.array_equal(out[:k0], q[:k0])
    assert limiter.last_run.limited[k0:].all()
    legs = platform.leg_lengths(out)
    # it went as far as it could (to the limiter's box: 10 mm in from the stroke on hexapod-24in)
    assert max(legs.max() - limiter.length_max, limiter.length_min - legs.min()) > -0.005
    assert report.acceleration_use.max() > 0.99  # and as fast as allowed
    assert np.abs(limiter.leg_velocity).max() < 1e-9  # at rest at the end
    assert out[-1, dof] * sign > 0  # in the requested direction


def test_random_jumps(platform):
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, (800, 6)) * np.array([0.5, 0.5, 0.5, 0.6, 0.6, 0.6])
    limiter = SafetyLimiter(platform, DT)
    report = assert_safe(platform, DT, limiter.run(q))
    assert report.speed_use.max() > 0.99 and report.acceleration_use.max() > 0.99
    assert limiter.fallback_count == 0


def test_admits_is_what_step_passes_unchanged_and_changes_nothing(platform):
    # Small moves (passed), jumps (limited) and garbage (replaced by neutral), in random order.
    rng = np.random.default_rng(3)
    q = np.cumsum(rng.normal(0.0, 2e-4, (600, 6)), axis=0)
    jumps = rng.random(600) < 0.1
    q[jumps] = rng.uniform(-0.3, 0.3, (int(jumps.sum()), 6))
    requests = list(q) + [np.full(6, np.nan), [10**400, 0, 0, 0, 0, 0]] + list(q[:50])
    limiter, twin = SafetyLimiter(platform, DT), SafetyLimiter(platform, DT)
    passed = 0
    for request in requests:
        admitted = limiter.admits(request)
        assert limiter.admits(request) == admitted
        out = limiter.step(request)
        assert np.array_equal(out, twin.step(request))  # the twin never asked: admits changed nothing
        assert admitted == (not limiter.last_limited and not limiter.last_invalid)
        if admitted:
            assert np.array_equal(out, np.asarray(request, dtype=float))
        passed += admitted
    assert 0 < passed < len(requests) - 2  # both answers were given


@pytest.mark.parametrize("scale", (10.0, 1e6, 1e300))
def test_far_outside_the_workspace(platform, scale):
    rng = np.random.default_rng(2)
    q = np.vstack([np.tile([1.0, 0, 0, 0, 0, 0], (100, 1)),
                   rng.uniform(-1, 1, (200, 6))]) * scale
    limiter = SafetyLimiter(platform, DT)
    assert_safe(platform, DT, limiter.run(q))
    assert limiter.last_run.limited.all()
    assert limiter.invalid_count == 0  # huge is not invalid, only far


def test_alternating_extremes(platform):
    """The worst case for an acceleration limit: a full reversal requested every sample."""
    a = np.array([0.5, 0.5, -0.5, 0.6, -0.6, 0.6])
    q = np.array([a, -a] * 300)
    limiter = SafetyLimiter(platform, DT)
    report = assert_safe(platform, DT, limiter.run(q))
    assert report.acceleration_use.max() > 0.99


def test_jittered_sampling_of_a_fast_sine(platform):
    """A request beyond the speed limit, sampled with +-40 % time jitter (noisy, not smooth)."""
    rng = np.random.default_rng(3)
    n = 600
    t = DT * (np.arange(n) + rng.uniform(-0.4, 0.4, n))
    q = 0.8 * excursions(platform) * np.sin(2 * np.pi * 1.5 * t)[:, None] * np.array([1, -1, 1, 1, -1, 1])
    limiter = SafetyLimiter(platform, DT)
    assert_safe(platform, DT, limiter.run(q))
    assert limiter.last_run.limited.any()


def test_shorter_sample_time():
    platform = load_platform("hexapod-1.2m")
    dt = 0.001
    rng = np.random.default_rng(4)
    n = 1500
    steps = np.zeros((n, 6))
    steps[100:, 0] = 0.5
    steps[700:, 3] = -math.radians(30.0)
    jumps = rng.uniform(-1, 1, (n, 6)) * 0.4
    limiter = SafetyLimiter(platform, dt)
    for q in (steps, jumps):
        limiter.reset()
        report = assert_safe(platform, dt, limiter.run(q))
        assert report.acceleration_use.max() > 0.99


def test_wrapped_angles(platform):
    """Angles a multiple of 2 pi away give the same legs: passed on as their equivalent within
    +/-pi (the commanded angles stay continuous), and limited safely."""
    rng = np.random.default_rng(7)
    smooth = smooth_from_rest(rng, platform, DT, 200, 0.3)
    q = smooth.copy()
    q[:, 3:] += 2 * np.pi * np.array([3, -1000, 2e5])
    q[100:, 0] = 2.0  # then a step far beyond the surge limit
    limiter = SafetyLimiter(platform, DT)
    out = limiter.run(q)
    assert_safe(platform, DT, out)
    np.testing.assert_allclose(out[:100], smooth[:100], rtol=0, atol=1e-9)  # 2 pi 2e5 rad keeps 1e-10
    assert np.abs(np.diff(out[:, 3:], axis=0)).max() < 0.01
    assert limiter.last_run.limited[100:].all() and limiter.fallback_count == 0
    limiter.reset()
    assert np.array_equal(np.array([limiter.step(row) for row in q]), out)


def test_a_request_a_turn_away_moves_the_shortest_way(platform):
    # Roll 2 pi + 0.1 from neutral: the legs of roll 0.1, reached at the leg limits and never as
    # a 2 pi jump of the commanded roll once they are (it was 0.0955, 0.0978, 6.3832, 0.1011).
    limiter = SafetyLimiter(platform, DT)
    out = np.array([limiter.step([0, 0, 0, 2 * np.pi + 0.1, 0, 0]) for _ in range(200)])
    assert_safe(platform, DT, out)
    assert np.abs(np.diff(out[:, 3])).max() < 0.02
    assert out[-1, 3] == pytest.approx(0.1, abs=1e-12)


# --------------------------------------------------------------------------- invalid requests

def test_nan_burst_brakes_and_returns_to_neutral(platform):
    """Moving fast at a stroke end when 2 s of NaN arrive: finite, safe, back at neutral at rest."""
    n_move, n_nan = 150, 200
    move = np.zeros((n_move, 6))
    move[5:, 0] = 0.5  # full speed into the surge limit
    burst = np.full((n_nan, 6), np.nan)
    burst[::7, 2] = 0.1  # partly-NaN rows are invalid too
    q = np.vstack([move, burst])
    limiter = SafetyLimiter(platform, DT)
    out = limiter.run(q)
    assert_safe(platform, DT, out)
    assert limiter.invalid_count == n_nan
    assert np.array_equal(limiter.last_run.invalid, np.arange(len(q)) >= n_move)
    np.testing.assert_allclose(limiter.legs, platform.neutral_legs, atol=1e-9)
    np.testing.assert_allclose(platform.leg_lengths(out[-1]), platform.neutral_legs, atol=1e-9)
    assert np.abs(limiter.leg_velocity).max() < 1e-9
    assert np.abs(out[-1]).max() < 1e-9


def test_nan_burst_mid_motion_is_braked_not_dropped(platform):
    """The first NaN sample does not stop the platform dead (that would be a huge acceleration)."""
    q = np.zeros((80, 6))
    q[5:, 2] = -0.5  # heave up, limited
    q[40:] = np.inf
    limiter = SafetyLimiter(platform, DT)
    out = limiter.run(q)
    assert_safe(platform, DT, out)
    assert np.abs(platform.leg_lengths(out[39]) - platform.leg_lengths(out[38])).max() > 1e-3


@pytest.mark.parametrize("bad", [np.full(6, np.nan), [np.inf, 0, 0, 0, 0, 0], np.zeros(5), np.zeros((2, 6)),
                                 "surge", None, [0, 0, 0, 0, 0, float("-inf")], np.zeros(7),
                                 [10**400, 0, 0, 0, 0, 0]])
def test_step_never_raises_on_garbage(bad):
    platform = load_platform("hexapod-1.2m")
    limiter = SafetyLimiter(platform, DT)
    out = limiter.step(bad)
    assert limiter.last_invalid and limiter.invalid_count == 1
    assert np.array_equal(out, np.zeros(6))  # at rest at neutral: neutral is reachable
    assert not limiter.last_limited


def test_nan_never_passes_through():
    platform = load_platform("hexapod-24in")
    limiter = SafetyLimiter(platform, DT)
    rng = np.random.default_rng(5)
    q = rng.uniform(-0.3, 0.3, (400, 6))
    q[rng.random((400, 6)) < 0.2] = np.nan
    out = limiter.run(q)
    assert_safe(platform, DT, out)
    assert np.array_equal(limiter.last_run.invalid, np.isnan(q).any(axis=1))


FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-2.0, 2.0), st.sampled_from([0.0, 0.5, -0.5, 1e6, -1e300]))


@settings(deadline=None, max_examples=150)
@given(rows=st.lists(st.lists(FLOATS, min_size=6, max_size=6), min_size=1, max_size=80),
       which=st.sampled_from(PLATFORM_NAMES))
def test_arbitrary_sequences_are_safe(platforms, rows, which):
    platform = platforms[which]
    limiter = SafetyLimiter(platform, DT)
    out = limiter.run(np.array(rows, dtype=float))
    assert_safe(platform, DT, out)
    assert limiter.fallback_count == 0


# --------------------------------------------------------------------------- start, step == run

def test_starts_from_neutral_at_rest(platform):
    """A far first request is approached from neutral at rest at the acceleration limit."""
    limiter = SafetyLimiter(platform, DT)
    first = limiter.step(np.array([0.3, -0.2, 0.2, 0.3, 0.3, -0.3]))
    assert limiter.last_limited
    moved = np.abs(platform.leg_lengths(first) - platform.neutral_legs)
    bound = platform.leg_accel_max * DT**2  # v[-1] = 0, |a[0]| <= A: |L[0] - L[-1]| <= A dt^2
    assert moved.max() <= bound * (1 + 1e-9)
    assert moved.max() > 0.99 * bound  # and not timidly
    np.testing.assert_allclose(limiter.legs, platform.leg_lengths(first), atol=1e-12)


def test_step_and_run_agree_exactly(platform):
    rng = np.random.default_rng(6)
    q = np.vstack([smooth_from_rest(rng, platform, DT, 200, 0.3),
                   rng.uniform(-0.6, 0.6, (200, 6)),
                   np.full((50, 6), np.nan),
                   smooth_from_rest(rng, platform, DT, 200, 2.0)])
    a = SafetyLimiter(platform, DT)
    ran = a.run(q)
    b = SafetyLimiter(platform, DT)
    stepped, limited, invalid = [], [], []
    for row in q:
        stepped.append(b.step(row.copy()))
        limited.append(b.last_limited)
        invalid.append(b.last_invalid)
    assert np.array_equal(ran, np.array(stepped))
    assert np.array_equal(a.last_run.limited, limited) and np.array_equal(a.last_run.invalid, invalid)
    assert a.limited_count == b.limited_count > 0
    # run continues from the current state; reset() starts again from neutral at rest
    a.reset()
    assert np.array_equal(a.run(q), ran)


# --------------------------------------------------------------------------- run()'s fast path == step()

def step_loop(limiter, q):
    """What run() must reproduce: step() on every row, and the record built from the flags."""
    out, flags = [], []
    for row in q:
        out.append(limiter.step(np.array(row)))
        flags.append((limiter.last_limited, limiter.last_invalid, limiter.last_fallback))
    flags = np.array(flags, dtype=bool).reshape(-1, 3)
    return np.array(out).reshape(-1, 6), flags


def state(limiter):
    return (limiter._L, limiter._v, limiter._Ld, limiter._pose, limiter.last_limited, limiter.last_invalid,
            limiter.last_fallback, limiter.limited_count, limiter.invalid_count, limiter.fallback_count)


def assert_run_equals_steps(platform, q, dt=DT, limiter=None):
    """run() and the step() loop from the same state: same poses, record, counters and state, bit for bit.
    Returns the run limiter and the number of step() calls run() made."""
    a = limiter if limiter is not None else SafetyLimiter(platform, dt)
    b = SafetyLimiter(platform, dt)
    b._L, b._v, b._Ld, b._pose = list(a._L), list(a._v), list(a._Ld), a._pose
    b.limited_count, b.invalid_count, b.fallback_count = a.limited_count, a.invalid_count, a.fallback_count
    expected, flags = step_loop(b, q)
    calls = []
    real_step = a.step
    a.step = lambda row: calls.append(1) or real_step(row)  # count the samples run() left to step()
    try:
        ran = a.run(q)
    finally:
        del a.step
    assert ran.shape == expected.shape
    assert np.array_equal(ran, expected, equal_nan=False)
    assert np.array_equal(np.signbit(ran), np.signbit(expected))  # -0.0 stays -0.0
    assert np.array_equal(a.last_run.limited, flags[:, 0])
    assert np.array_equal(a.last_run.invalid, flags[:, 1])
    assert np.array_equal(a.last_run.fallback, flags[:, 2])
    assert state(a) == state(b)  # lists and tuples of floats: exact
    return a, len(calls)


def smooth_with_step(rng, platform, n, k0, size):
    q = smooth_from_rest(rng, platform, DT, n, 0.3)
    q[k0:, 0] += size
    return q


def test_run_fast_path_transparent(platform):
    """(a) A transparent trajectory never reaches step(): one vectorised pass, same bits and state."""
    q = smooth_from_rest(np.random.default_rng(11), platform, DT, 6000, 0.3)
    limiter, calls = assert_run_equals_steps(platform, q)
    assert calls == 0 and not limiter.last_run.limited.any()
    assert np.array_equal(limiter.run(np.zeros((0, 6))), np.zeros((0, 6))) and limiter.last_run.limited.size == 0


@pytest.mark.parametrize("size", (0.03, -0.05, 0.5))
def test_run_fast_path_clipping_burst(platform, size):
    """(b) Smooth motion with a step in the middle: clipped, transparent again, and only the burst is stepped."""
    n, k0 = 3000, 1000
    q = smooth_with_step(np.random.default_rng(12), platform, n, k0, size)
    if abs(size) > 0.1:
        q[k0 + 300:, 0] -= size  # and back (a 0.5 m step would hold the leg at its stroke end)
    limiter, calls = assert_run_equals_steps(platform, q)
    flags = limiter.last_run.limited
    assert not flags[:k0].any() and flags[k0] and not flags[-500:].any()
    assert 2 < calls < 0.3 * n  # the burst and a few samples after it, not the whole run


def test_run_fast_path_several_bursts_and_short_gaps(platform):
    """Bursts separated by transparent stretches of every length from 0 to 5 samples."""
    rng = np.random.default_rng(13)
    q = smooth_from_rest(rng, platform, DT, 1200, 0.2)
    k = 100
    for gap in (0, 1, 2, 3, 4, 5, 0, 1, 2):
        q[k, :3] += 0.02  # one-sample spikes: limited at once
        k += 1 + gap
    q[600:603] = np.nan
    q[605] = np.nan
    assert_run_equals_steps(platform, q)


ADVERSARIAL = {
    "random jumps": lambda rng, p: rng.uniform(-1, 1, (400, 6)) * np.array([0.5, 0.5, 0.5, 0.6, 0.6, 0.6]),
    "far outside": lambda rng, p: np.vstack([np.tile([1.0, 0, 0, 0, 0, 0], (50, 1)),
                                             rng.uniform(-1, 1, (100, 6))]) * 1e300,
    "alternating extremes": lambda rng, p: np.array([[0.5, 0.5, -0.5, 0.6, -0.6, 0.6],
                                                     [-0.5, -0.5, 0.5, -0.6, 0.6, -0.6]] * 150),
    "jittered fast sine": lambda rng, p: (0.8 * excursions(p) * np.array([1, -1, 1, 1, -1, 1])
                                          * np.sin(2 * np.pi * 1.5 * DT * (np.arange(400)
                                                                            + rng.uniform(-0.4, 0.4, 400)))[:, None]),
    "wrapped angles": lambda rng, p: np.hstack([np.zeros((300, 3)), np.full((300, 3), 2 * np.pi)
                                                * np.array([3, -1000, 2e5])])
    + np.where(np.arange(300)[:, None] >= 150, [2.0, 0, 0, 0, 0, 0], 0.0)
    + smooth_from_rest(rng, p, DT, 300, 0.3),
    "nan burst at a stroke end": lambda rng, p: np.vstack([np.where(np.arange(150)[:, None] >= 5,
                                                                    [0.5, 0, 0, 0, 0, 0], 0.0),
                                                           np.where(np.arange(200)[:, None] % 7 == 0,
                                                                    [np.nan, np.nan, 0.1, np.nan, np.nan, np.nan],
                                                                    np.nan)]),
    "inf mid motion": lambda rng, p: np.where(np.arange(80)[:, None] >= 40, np.inf,
                                              np.where(np.arange(80)[:, None] >= 5, [0, 0, -0.5, 0, 0, 0], 0.0)),
    "sparse nan": lambda rng, p: np.where(rng.random((400, 6)) < 0.2, np.nan, rng.uniform(-0.3, 0.3, (400, 6))),
    "nan at rest": lambda rng, p: np.vstack([np.zeros((20, 6)), np.full((30, 6), np.nan), np.zeros((20, 6))]),
    "the existing mix": lambda rng, p: np.vstack([smooth_from_rest(rng, p, DT, 200, 0.3),
                                                  rng.uniform(-0.6, 0.6, (200, 6)), np.full((50, 6), np.nan),
                                                  smooth_from_rest(rng, p, DT, 200, 2.0)]),
}


@pytest.mark.parametrize("case", sorted(ADVERSARIAL))
def test_run_fast_path_adversarial(platform, case):
    """(c) The violent and invalid inputs of this file: run() == step() loop, record and state included."""
    q = ADVERSARIAL[case](np.random.default_rng(14), platform)
    assert q.shape[1] == 6
    assert_run_equals_steps(platform, q)


def test_run_fast_path_shorter_sample_time():
    platform = load_platform("hexapod-1.2m")
    rng = np.random.default_rng(15)
    q = smooth_from_rest(rng, platform, 0.001, 3000, 0.3)
    q[1000:1400, 3] -= math.radians(3.0)
    q[2000:2010] = rng.uniform(-0.4, 0.4, (10, 6))
    assert_run_equals_steps(platform, q, dt=0.001)


def test_run_fast_path_on_the_bounds(platform):
    """The limiter's own output fed back: every limited sample sits on a bound (to FK noise), the hardest
    case for the vectorised test. It must leave those to step(), which decides each one exactly (a few
    pass, most are clipped again by a hair: the noise margins sit just inside the bounds)."""
    q = np.zeros((300, 6))
    q[10:, 0] = 0.5
    q[150:, 0] = -0.1
    q[150:, 3] = 0.2
    limiter = SafetyLimiter(platform, DT)
    on_bounds = limiter.run(q)
    assert limiter.last_run.limited.sum() > 100
    replay, _ = assert_run_equals_steps(platform, on_bounds)
    assert 0 < replay.limited_count < limiter.limited_count


def test_run_continues_from_the_current_state(platform):
    """run() on pieces (cut inside a transparent stretch, inside a burst, right after one) == stepping."""
    q = smooth_with_step(np.random.default_rng(16), platform, 900, 300, 0.04)
    limiter = SafetyLimiter(platform, DT)
    for start, stop in ((0, 1), (1, 150), (150, 301), (301, 320), (320, 321), (321, 900)):
        assert_run_equals_steps(platform, q[start:stop], limiter=limiter)
    whole = SafetyLimiter(platform, DT)
    whole.run(q)
    assert state(whole) == state(limiter)


def test_run_first_samples_use_the_current_state(platform):
    """The first two samples of a run are judged against the limiter's state (legs and velocity), not rest."""
    t = DT * np.arange(1, 151)
    q = np.zeros((150, 6))
    q[:, 2] = -0.45 * excursions(platform)[2] * (1 - np.cos(np.pi * t / t[-1]))  # heave, fastest mid-way
    limiter = SafetyLimiter(platform, DT)
    _, calls = assert_run_equals_steps(platform, q[:75], limiter=limiter)  # moving fast now
    assert calls == 0 and np.abs(limiter.leg_velocity).max() > 2 * platform.leg_accel_max * DT
    mid = (limiter._L, limiter._v, limiter._pose)
    _, calls = assert_run_equals_steps(platform, q[75:], limiter=limiter)  # carries on: transparent
    assert calls == 0 and not limiter.last_run.limited.any()
    for request in (q[74], np.zeros(6)):  # stop dead (an acceleration), jump back to neutral (a speed)
        limiter._L, limiter._v, limiter._pose = mid
        assert_run_equals_steps(platform, np.tile(request, (50, 1)), limiter=limiter)
        assert limiter.last_run.limited[0]


@settings(deadline=None, max_examples=60)
@given(rows=st.lists(st.lists(FLOATS, min_size=6, max_size=6), min_size=0, max_size=30),
       where=st.integers(0, 400), which=st.sampled_from(PLATFORM_NAMES), seed=st.integers(0, 2**32 - 1))
def test_run_fast_path_property(platforms, rows, where, which, seed):
    """Arbitrary rows dropped into a smooth trajectory."""
    platform = platforms[which]
    q = smooth_from_rest(np.random.default_rng(seed), platform, DT, 400, 0.3)
    if rows:
        q = np.vstack([q[:where], np.array(rows, dtype=float), q[where:]])
    assert_run_equals_steps(platform, q)


def test_vectorised_legs_match_step_legs(platform):
    """run()'s vectorised inverse kinematics is within SCAN_TOL of step()'s (the assumption of its scan;
    bit-identical where numpy's cos/sin are the C library's), wrapped angles and clamped translations too."""
    from cueing.washout.limiter import SCAN_TOL
    limiter = SafetyLimiter(platform, DT)
    rng = np.random.default_rng(17)
    q = rng.uniform(-1, 1, (3000, 6)) * np.array([0.5, 0.5, 0.5, 0.6, 0.6, 0.6])
    q[:500, 3:] += 2 * np.pi * np.array([3, -1000, 2e5])
    q[500:600] *= 1e300
    q[600:700, 3:] *= 1e6
    vectorised = limiter._lengths_many(np.ascontiguousarray(q.T)).T
    scalar = np.array([limiter._lengths(tuple(row)) for row in q.tolist()])
    assert np.abs(vectorised - scalar).max() <= SCAN_TOL / 100


# --------------------------------------------------------------------------- the math

@settings(deadline=None, max_examples=200)
@given(distance=st.floats(0.0, 1.0), dt=st.sampled_from([0.01, 0.001]))
def test_braking_bound(distance, dt):
    """b(D) solves v dt + v^2 / (2 A) = D, and braking at A from b(D) after one step at b(D) stays within D."""
    limiter = SafetyLimiter(load_platform("hexapod-1.2m"), dt)
    A = limiter.accel_max
    b = limiter._brake(distance)
    assert b >= 0
    assert b * dt + b * b / (2 * A) == pytest.approx(distance, rel=1e-12, abs=1e-18)
    travelled, v = b * dt, b
    while v > 0:
        v = max(v - A * dt, 0.0)
        travelled += v * dt
    assert travelled <= distance * (1 + 1e-12) + 1e-18
    assert limiter._brake(-distance - 1.0) == 0.0


def test_fk_failure_falls_back_to_braking(monkeypatch):
    """When forward kinematics fails on the clipped legs, the maximum-braking legs are used: still safe."""
    platform = load_platform("hexapod-1.2m")
    limiter = SafetyLimiter(platform, DT)
    real = limiter._forward_kinematics
    q = np.zeros((120, 6))
    q[:, 0] = 0.5
    out = [limiter.step(row) for row in q[:40]]  # accelerate
    planned_calls = []

    def failing(target, guess):
        if not planned_calls or planned_calls[-1] == "braking":
            planned_calls.append("planned")
            raise SolverError("injected")
        planned_calls.append("braking")
        return real(target, guess)

    monkeypatch.setattr(limiter, "_forward_kinematics", failing)
    out += [limiter.step(row) for row in q[40:]]
    out = np.array(out)
    assert_safe(platform, DT, out)
    assert limiter.fallback_count == 80
    assert np.abs(limiter.leg_velocity).max() < 1e-9  # it braked to a stop


# --------------------------------------------------------------------------- construction

def test_bad_arguments():
    platform = load_platform("hexapod-1.2m")
    for kwargs in (dict(dt=0.0), dict(dt=-0.01), dict(dt=float("nan")), dict(dt="fast"), dict(dt=1e-7),
                   dict(dt=DT, margin=-1e-6), dict(dt=DT, margin=0.2), dict(dt=10**400), dict(dt=DT, margin=10**400)):
        with pytest.raises(InputError):
            SafetyLimiter(platform, **kwargs)
    with pytest.raises(InputError, match="platform"):
        SafetyLimiter("hexapod-1.2m", DT)
    limiter = SafetyLimiter(platform, DT)
    for bad in (np.zeros(6), np.zeros((3, 5)), "poses", [[10**400, 0, 0, 0, 0, 0]]):
        with pytest.raises(InputError, match="poses"):
            limiter.run(bad)


def test_a_sample_time_in_milliseconds_is_refused_by_every_filter():
    # dt = 10 meant as 10 ms, commands sent every 10 ms: the limiter would have let a leg move
    # 5 m a command at its 0.5 m/s limit. Every filter makes its limiter at its own dt.
    from cueing.scoring.blackbox import CallableWashout
    from cueing.washout import ClassicalWashout
    from cueing.validation import MAX_COMMAND_SAMPLE_TIME
    from cueing.washout.mpc import MPCWashout

    platform = load_platform("hexapod-1.2m")
    assert MAX_COMMAND_SAMPLE_TIME == 0.1
    makers = (lambda dt: SafetyLimiter(platform, dt), lambda dt: ClassicalWashout(platform=platform, dt=dt),
              lambda dt: MPCWashout(platform, dt=dt), lambda dt: CallableWashout(lambda t, s: [0.0] * 6, platform, dt))
    for make in makers:
        for dt in (10.0, 0.1001):
            with pytest.raises(InputError, match=r"dt: expected a sample time of at most 0.1 s \(commands at 10 Hz "
                                                 r"or more.*in seconds: 0.01 for 100 Hz"):
                make(dt)
        for dt in (0.1, 0.10000000031895462):  # the second: a 10-Hz log of Unix-epoch stamps, read
            made = make(dt)
            assert (made if isinstance(made, SafetyLimiter) else made.limiter).dt == dt


def test_limits_are_just_inside_the_platform_limits(platform):
    limiter = SafetyLimiter(platform, DT, margin=1e-6)
    inward = 1e-6 + limiter.conditioned_margin
    assert limiter.length_min == platform.leg_min + inward and limiter.length_max == platform.leg_max - inward
    assert 0 < platform.leg_speed_max - limiter.speed_max < 1e-6 * platform.leg_speed_max
    assert 0 < platform.leg_accel_max - limiter.accel_max < 1e-6 * platform.leg_accel_max


@pytest.mark.parametrize("name, inward", [("hexapod-1.2m", 0.0), ("hexapod-24in", 0.010)])
def test_every_leg_combination_the_limiter_allows_is_a_well_conditioned_pose(name, inward):
    # The limiter clips each leg on its own, so any combination inside its box may be asked of the
    # forward kinematics. hexapod-24in's whole stroke box reaches past a singular surface (three of
    # its corners have no pose near neutral): the limiter keeps 10 mm in from each end there.
    from cueing.washout.limiter import MIN_JACOBIAN_RATIO

    platform = load_platform(name)
    limiter = SafetyLimiter(platform, DT)
    assert limiter.conditioned_margin == pytest.approx(inward, abs=1e-12)
    rng = np.random.default_rng(1)
    legs = rng.uniform(limiter.length_min, limiter.length_max, (4000, 6))
    corners = np.where(rng.random((4000, 6)) < 0.5, limiter.length_min, limiter.length_max)
    for box in (legs, corners):
        poses = platform.forward_kinematics(box, max_iter=50)
        ratio = np.abs(np.linalg.det(platform.jacobian(poses))) / abs(np.linalg.det(platform.jacobian(np.zeros(6))))
        assert ratio.min() >= MIN_JACOBIAN_RATIO and np.abs(poses[:, 3:]).max() < 0.5 * math.pi


@pytest.mark.parametrize("dt", [0.01, 0.002])
def test_a_request_held_near_the_singular_corner_stays_inside_the_limits(dt):
    # Held here, hexapod-24in's full stroke box led the limiter to legs its forward kinematics could
    # not solve, and the fallback's held pose broke the acceleration limit (18.8 m/s^2 against 6.9).
    platform = load_platform("hexapod-24in")
    limiter = SafetyLimiter(platform, dt)
    requests = np.tile([0.67, 0.0, 0.381, 0.0, 0.51, 0.0], (int(3.0 / dt), 1))
    out = limiter.run(requests)
    assert not limiter.last_run.fallback.any()
    assert_safe(platform, dt, out)


def test_a_stroke_with_singular_combinations_everywhere_is_refused():
    platform = load_platform("hexapod-1.2m").with_limits(name="long-stroke", leg_min=1.0, leg_max=2.0)
    with pytest.raises(InputError, match=r"platform: expected a stroke whose legs can take every combination"):
        SafetyLimiter(platform, DT)
