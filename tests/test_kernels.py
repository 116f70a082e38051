"""The real-time step's one-sample kernels: compiled where a compiler is, the same doubles either way."""

import pickle

import numpy as np
import pytest

from cueing.felt_motion import felt_sample
from cueing.motion import STANDARD_GRAVITY
from cueing.washout import ClassicalWashout, kernels
from cueing.washout.compiler import c_compiler
from cueing.washout.limiter import SafetyLimiter
from platforms import load_platform

PLATFORMS = ("hexapod-1.2m", "hexapod-24in")


@pytest.fixture
def compiled():
    if c_compiler() is None:
        pytest.skip("no C compiler here: only the Python runs")
    # A compiler that cannot build the kernels would leave the real-time step a third slower unsaid.
    assert kernels.compiled()


@pytest.fixture
def python_only(monkeypatch):
    """The kernels as on a machine without a compiler."""
    monkeypatch.setattr(kernels, "shared_library", lambda *args: None)
    kernels._library.cache_clear()
    yield
    kernels._library.cache_clear()


def _random_states(rng, limiter, n):
    """(pose, last legs, last leg speeds) near the platform's neutral: most moves admissible, the
    others failing on one of the speed, acceleration or stroke bounds; a few far poses clamped."""
    neutral = np.array(limiter._neutral_legs)
    for k in range(n):
        pose = rng.normal(scale=[0.05, 0.05, 0.05, 0.05, 0.05, 0.05])
        if k % 25 == 0:
            pose[:3] = rng.normal(scale=1e6, size=3)  # beyond the translation clamp
        legs = np.array(limiter._lengths(tuple(pose.tolist())))
        step = rng.normal(scale=[1e-4, 1e-3, 3e-3][k % 3], size=6)  # speeds of 0.01-0.3 m/s at 10 ms
        last = legs - step
        if k % 7 == 0:
            last = neutral  # a jump from neutral: far beyond the speed limit
        speeds = (legs - last) / limiter.dt + rng.normal(scale=[1e-3, 0.02, 0.1][k % 3], size=6)
        yield tuple(pose.tolist()), last.tolist(), speeds.tolist()


@pytest.mark.parametrize("name", PLATFORMS)
def test_the_limiter_kernel_gives_the_python_legs_and_verdict(compiled, name):
    limiter = SafetyLimiter(load_platform(name), dt=0.01)
    rng = np.random.default_rng(11)
    verdicts = []
    for q, last, speeds in _random_states(rng, limiter, 3000):
        limiter._L, limiter._v = last, speeds
        legs, transparent, new_speeds = limiter._legs_of(q)
        python_legs = limiter._lengths(q)
        assert legs == python_legs  # bit for bit
        assert transparent == limiter._transparent(python_legs)
        assert new_speeds == [(a - b) * (1.0 / limiter.dt) for a, b in zip(python_legs, last)]
        verdicts.append(transparent)
    # Both verdicts were tested, each often.
    assert 0.1 < np.mean(verdicts) < 0.9


def test_the_felt_kernel_gives_the_python_felt_force(compiled):
    washout = ClassicalWashout(platform="hexapod-1.2m", head_position=(0.1, -0.2, -1.1))
    rng = np.random.default_rng(12)
    dt = washout.dt
    for _ in range(2000):
        before = rng.normal(scale=0.1, size=6)
        last = before + rng.normal(scale=0.02, size=6)
        pose = last + rng.normal(scale=0.02, size=6)
        washout._applied = (before.tolist(), last.tolist())
        dev = rng.normal(size=3).tolist()
        load, lateral = washout._residual_seat_step(dev, pose.tolist())
        velocity = [(c - b) / dt for b, c in zip(last.tolist(), pose.tolist())]
        acceleration = [((c - b) - (b - a)) / (dt * dt) for a, b, c in zip(before.tolist(), last.tolist(), pose.tolist())]
        felt, _ = felt_sample(pose.tolist(), velocity, acceleration, [0.1, -0.2, -1.1])
        g = STANDARD_GRAVITY
        low, high = washout._seat_range
        assert lateral == (dev[1] - felt[1]) / g
        assert load == min(max(1.0 - (dev[2] - (felt[2] + g)) / g, low), high)


def _commands(washout, motion):
    washout.reset()
    washout.limiter.reset()
    out = [washout.step(motion.t[k], motion.specific_force[k], motion.angular_velocity[k]) for k in range(len(motion))]
    return np.array([c.pose for c in out]), np.array([[c.seat_load_g, c.seat_lateral_g, c.limited] for c in out])


def _violent_motion():
    """20 s of random half-second steps (2 m/s^2, 0.2 rad/s rms): the limiter acts on about a
    quarter of the samples."""
    from cueing.motion import HeadMotion
    rng = np.random.default_rng(13)
    t = np.arange(0.0, 20.0, 0.01)
    held = np.repeat(rng.normal(size=(len(t) // 50 + 1, 6)), 50, axis=0)[:len(t)]
    f = held[:, :3] * 2.0
    f[:, 2] -= STANDARD_GRAVITY
    return HeadMotion(t, f, held[:, 3:] * 0.2)


def test_a_step_compiled_is_the_step_in_python(compiled, monkeypatch):
    motion = _violent_motion()
    washout = ClassicalWashout(platform="hexapod-1.2m", seat_drive="residual")
    poses, rest = _commands(washout, motion)
    assert 50 < rest[:, 2].sum() < len(motion) - 50  # the limiter acted, and passed requests
    monkeypatch.setattr(kernels, "shared_library", lambda *args: None)
    kernels._library.cache_clear()
    try:
        assert not kernels.compiled()
        python_poses, python_rest = _commands(ClassicalWashout(platform="hexapod-1.2m", seat_drive="residual"), motion)
    finally:
        kernels._library.cache_clear()
    np.testing.assert_array_equal(poses, python_poses)
    np.testing.assert_array_equal(rest, python_rest)


def test_a_stepped_filter_pickles_and_goes_on_as_it_would_have():
    motion = _violent_motion()
    washout = ClassicalWashout(platform="hexapod-1.2m", seat_drive="residual")
    for k in range(300):
        washout.step(motion.t[k], motion.specific_force[k], motion.angular_velocity[k])
    copy = pickle.loads(pickle.dumps(washout))
    for k in range(300, 600):
        a = washout.step(motion.t[k], motion.specific_force[k], motion.angular_velocity[k])
        b = copy.step(motion.t[k], motion.specific_force[k], motion.angular_velocity[k])
        np.testing.assert_array_equal(a.pose, b.pose)
        assert (a.seat_load_g, a.seat_lateral_g, a.limited) == (b.seat_load_g, b.seat_lateral_g, b.limited)


def test_without_a_compiler_the_step_runs_in_python(python_only):
    assert not kernels.compiled() and kernels.limiter_legs() is None and kernels.felt_backward() is None
    washout = ClassicalWashout(platform="hexapod-1.2m", seat_drive="residual")
    motion = _violent_motion()
    trajectory, seat = washout.run_with_seat(motion)
    poses, rest = _commands(washout, motion)
    np.testing.assert_array_equal(poses, trajectory.pose)  # step equals run, in Python too
    np.testing.assert_array_equal(rest[:, 0], seat.load_g)


@pytest.mark.parametrize("name", ["asin", "sin", "cos"])
@pytest.mark.parametrize("build", ["compiled", "python_only"])
def test_elementwise_and_one_sample_give_the_same_doubles(name, build, request):
    request.getfixturevalue(build)
    rng = np.random.default_rng(14)
    x = rng.uniform(-1.0, 1.0, size=(4000, 2)) * (1.0 if name == "asin" else 4.0)
    x[0, 0], x[0, 1] = -0.0, 1.0
    y = kernels.elementwise(name, x)
    assert y.shape == x.shape
    one = kernels.one_sample(name)
    np.testing.assert_array_equal(y, [[one(v) for v in row] for row in x.tolist()])
    assert np.signbit(y[0, 0]) == (name != "cos")  # asin and sin of -0 are -0 (its cos is 1)
    np.testing.assert_allclose(y, getattr(np, {"asin": "arcsin"}.get(name, name))(x), rtol=0, atol=1e-15)
    assert kernels.elementwise(name, 0.5).shape == ()
