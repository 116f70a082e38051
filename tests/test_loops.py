"""The classical washout's per-sample loops: compiled where a compiler is, the same doubles either way."""

import math

import numpy as np
import pytest

from cueing.washout import loops
from cueing.washout.compiler import c_compiler, shared_library


def _spring_constants(rng):
    """(a, stiff_0, stiff_per_x2, two_zeta, two_over_a) of a random channel at dt = 10 ms."""
    a = 0.005
    stiff_0 = (rng.uniform(0.2, 5.0) * a) ** 2
    return a, stiff_0, stiff_0 / rng.uniform(0.005, 1.0) ** 2, 2.0 * rng.uniform(0.5, 1.5), 2.0 / a


def _smooth_constants(rng):
    """(step_max, q, 2 / q, far) of a random tilt at dt = 10 ms."""
    dt = 0.01
    step_max, q = rng.uniform(0.005, 0.05) * dt, rng.uniform(0.02, 2.0) * dt * dt
    return step_max, q, 2.0 / q, max(step_max * step_max / (2.0 * q) + 0.5 * step_max, step_max)


def _cases(rng):
    """(compiled loop, Python loop, constants, state, inputs) of each loop, random."""
    walk = np.cumsum(rng.normal(size=5000)) * rng.uniform(1e-4, 1e-2)
    return [(loops.spring, loops.spring_python, _spring_constants(rng),
             (rng.normal(scale=0.05), rng.normal(scale=0.1)), rng.normal(scale=rng.uniform(1e-4, 1e-1), size=5000)),
            (loops.rate_limited, loops.rate_limited_python, (rng.uniform(1e-4, 1e-3),), (rng.normal(scale=0.01), 0.0),
             walk),
            (loops.smooth_limited, loops.smooth_limited_python, _smooth_constants(rng),
             (rng.normal(scale=0.01), rng.normal(scale=1e-4)), walk)]


def test_the_compiled_loops_give_the_python_loops_doubles():
    if c_compiler() is None:
        pytest.skip("no C compiler here: only the Python loops run")
    # A compiler that cannot build the loops would leave the tune a third slower without a word.
    assert loops.compiled()
    rng = np.random.default_rng(3)
    for _ in range(20):
        for compiled_loop, python_loop, constants, state, inputs in _cases(rng):
            compiled, compiled_state = compiled_loop(constants, state, inputs)
            python, python_state = python_loop(constants, state, inputs.tolist())
            np.testing.assert_array_equal(compiled, python)
            assert compiled_state == python_state
            assert np.isfinite(compiled).all() and np.abs(compiled).max() > 0


def test_the_loops_run_in_python_without_a_compiler(monkeypatch):
    rng = np.random.default_rng(4)
    cases = _cases(rng)
    expected = [python_loop(constants, state, inputs.tolist()) for _, python_loop, constants, state, inputs in cases]
    monkeypatch.setattr(loops, "shared_library", lambda *args: None)
    loops._library.cache_clear()
    try:
        assert not loops.compiled()
        got = [loop(constants, state, inputs) for loop, _, constants, state, inputs in cases]
    finally:
        loops._library.cache_clear()
    for (out, state), (out_expected, state_expected) in zip(got, expected):
        np.testing.assert_array_equal(out, out_expected)
        assert state == state_expected


def test_the_spring_at_a_constant_break_frequency_is_the_damped_oscillator():
    # No stiffening (stiff is (w a)^2 throughout), critical damping: a unit impulse from rest, a
    # velocity kick spread over the first sample, is the continuous oscillator's t exp(-w t) with
    # the kick at the first sample's middle (a before the first output), to second order in w dt.
    a, w = 0.005, 2.0
    constants = (a, (w * a) ** 2, 0.0, 2.0, 2.0 / a)
    impulses = np.zeros(2000)
    impulses[0] = 1.0
    x, _ = loops.spring(constants, (0.0, 0.0), impulses)
    t = a * (2 * np.arange(2000) + 1)
    peak = math.exp(-1) / w
    assert np.abs(x - t * np.exp(-w * t)).max() < 1e-3 * peak  # 2.7e-4 measured; (w dt)^2 = 4e-4
    assert x.max() == pytest.approx(peak, rel=1e-3)


def test_the_smooth_tilt_ramps_its_rate_and_stops_at_the_target():
    # A far target from rest: the step grows by q a sample up to step_max, cruises, brakes by q a
    # sample and ends on the target, passing it by less than q on the way (the braking works in
    # whole samples: 2.2e-6 rad here, q = 2e-5 rad).
    dt, rate, acceleration, target = 0.01, 0.03, 0.2, 0.05
    step_max, q = rate * dt, acceleration * dt * dt
    constants = (step_max, q, 2.0 / q, max(step_max * step_max / (2.0 * q) + 0.5 * step_max, step_max))
    angle, (final, last_step) = loops.smooth_limited(constants, (0.0, 0.0), np.full(400, target))
    steps = np.diff(np.concatenate([[0.0], angle]))
    assert steps.max() == pytest.approx(step_max, rel=1e-9) and steps.min() > -q
    assert np.abs(np.diff(np.concatenate([[0.0], steps]))).max() <= q * (1 + 1e-9)
    assert angle.max() < target + q and final == target and last_step == 0.0
    # Speeding up takes step_max / q = 15 samples; the cruise at 0.03 rad/s covers the rest.
    assert np.argmax(steps >= step_max * (1 - 1e-12)) == pytest.approx(step_max / q - 1, abs=1)
    rate_only, _ = loops.rate_limited((step_max,), (0.0, 0.0), np.full(400, target))
    np.testing.assert_allclose(rate_only[:10], step_max * np.arange(1, 11), rtol=1e-12)


def test_a_source_that_does_not_compile_gives_no_library(tmp_path, monkeypatch):
    if c_compiler() is None:
        pytest.skip("no C compiler here")
    monkeypatch.setenv("CUEING_CACHE_DIR", str(tmp_path / "cache"))
    broken = tmp_path / "broken.c"
    broken.write_text("this is not C\n")
    assert shared_library(broken) is None
    good = tmp_path / "good.c"
    good.write_text("double cueing_twice(double x) { return 2.0 * x; }\n")
    path = shared_library(good)
    assert path is not None and path.parent == tmp_path / "cache" and shared_library(good) == path
