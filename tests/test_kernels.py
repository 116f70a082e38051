"""The real-time step's one-sample kernels: compiled where a compiler is, the same doubles either way."""

import pickle

import numpy as np
import pytest

from cueing.felt_motion import felt_sample
from cueing.motion import STANDARD_GRAVITY
from cueing.washout import ClassicalParams, ClassicalWashout, TiltChannel, kernels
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


def _deciding_states(rng, limiter, n):
    """(pose, last legs, last leg speeds) where one bound alone decides: a leg moving towards a
    stroke end at the speed that stops it there (the braking bound, to 1e-3 either way), or a
    change of leg speed of exactly ``A dt`` (the acceleration bound's equality)."""
    A, dt = limiter.accel_max, limiter.dt
    ends = (limiter.length_min, limiter.length_max)
    found = 0
    while found < n:
        q = tuple(rng.normal(scale=[0.15, 0.15, 0.1, 0.2, 0.2, 0.3]).tolist())
        legs = limiter._lengths(q)
        inside = [i for i in range(6) if ends[0] < legs[i] < ends[1]]
        if len(inside) < 6:
            continue
        last, speeds = list(legs), [0.0] * 6
        i = int(rng.integers(6))
        if found % 2 == 0:  # braking: stop = L + v |v| / 2A at the end
            end = min(ends, key=lambda e: abs(e - legs[i]))
            v = np.sign(end - legs[i]) * np.sqrt(2.0 * A * abs(end - legs[i])) * (1.0 + rng.choice([-1e-3, 1e-3]))
            if abs(v) > limiter.speed_max:
                continue
            last[i] = legs[i] - v * dt
            speeds[i] = (legs[i] - last[i]) / dt - 0.5 * A * dt  # so that |v_prev| is not |v|
        else:  # acceleration: |v - v_prev| == A dt to the last bit
            v = (legs[i] - last[i]) / dt
            speeds[i] = v - rng.choice([-1.0, 1.0]) * A * dt
            if abs(v - speeds[i]) != A * dt:
                continue
        found += 1
        yield q, last, speeds


@pytest.mark.parametrize("name", PLATFORMS)
def test_the_limiter_kernel_decides_each_bound_as_the_python(compiled, name):
    limiter = SafetyLimiter(load_platform(name), dt=0.01)
    rng = np.random.default_rng(15)
    verdicts = {0: [], 1: []}
    for k, (q, last, speeds) in enumerate(_deciding_states(rng, limiter, 400)):
        limiter._L, limiter._v = last, speeds
        legs, transparent, _ = limiter._legs_of(q)
        assert legs == limiter._lengths(q)
        assert transparent == limiter._transparent(legs)
        verdicts[k % 2].append(transparent)
    assert 0.2 < np.mean(verdicts[0]) < 0.8  # the braking bound passed and refused
    assert all(verdicts[1])  # a change of exactly A dt is allowed (<=)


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
    # No tilt: its arcsine is NumPy's without the kernels and the C library's with them, which
    # agree here but need not on a CPU where NumPy has a SIMD loop (step equals run either way).
    motion = _violent_motion()
    params = ClassicalParams(tilt=TiltChannel(gain=0.0))
    washout = ClassicalWashout(params, platform="hexapod-1.2m", seat_drive="residual")
    poses, rest = _commands(washout, motion)
    assert 50 < rest[:, 2].sum() < len(motion) - 50  # the limiter acted, and passed requests
    monkeypatch.setattr(kernels, "shared_library", lambda *args: None)
    kernels._library.cache_clear()
    try:
        assert not kernels.compiled()
        python_poses, python_rest = _commands(ClassicalWashout(params, platform="hexapod-1.2m", seat_drive="residual"),
                                              motion)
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


def test_the_limits_are_read_only():
    # The compiled check holds copies of them: a limit narrowed after the first step went unseen.
    limiter = SafetyLimiter(load_platform("hexapod-1.2m"), dt=0.01)
    for name in ("dt", "length_min", "length_max", "speed_max", "accel_max"):
        with pytest.raises(AttributeError):
            setattr(limiter, name, 1.0)


def test_admits_from_another_thread_never_lets_a_step_pass_unlimited():
    # admits used the step's compiled buffer: from a second thread it let 1655 of 200,000 steps
    # of a 0.3-m jump from neutral pass unlimited (a leg at 19.5 m/s against 0.5).
    import sys
    import threading
    limiter = SafetyLimiter(load_platform("hexapod-1.2m"), dt=0.01)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # threads switch as often as they can
    jump, neutral = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0]), np.zeros(6)
    done = threading.Event()

    def ask():
        while not done.is_set():
            limiter.admits(neutral)

    other = threading.Thread(target=ask)
    other.start()
    try:
        passed = 0
        for _ in range(20000):
            limiter.reset()
            passed += bool(np.array_equal(limiter.step(jump), jump))
    finally:
        done.set()
        other.join()
        sys.setswitchinterval(interval)
    assert passed == 0


def test_kernels_built_with_fused_multiply_add_are_refused(monkeypatch, tmp_path):
    # With FMA (or fast math) the C rounds otherwise than the Python: step would no longer equal
    # run to the last bit. The load-time check then leaves the Python in place.
    if c_compiler() is None:
        pytest.skip("no C compiler here")
    with open("/proc/cpuinfo") as cpu:
        if " fma " not in cpu.read():
            pytest.skip("no FMA on this CPU")
    monkeypatch.setenv("CUEING_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernels, "_FLAGS", ("-O2", "-mfma", "-ffp-contract=fast"))
    kernels._library.cache_clear()
    try:
        assert not kernels.compiled()
        assert list(tmp_path.glob("kernels-*.so"))  # it was built, and refused
    finally:
        monkeypatch.undo()
        kernels._library.cache_clear()
    assert kernels.compiled()  # the project's own flags pass the check
