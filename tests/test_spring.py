"""The stiffening channel's spring loop: compiled where a compiler is, the same doubles either way."""

import math

import numpy as np
import pytest

from cueing.washout import spring
from cueing.washout.compiler import c_compiler, shared_library


def _constants(rng):
    """(a, stiff_0, stiff_per_x2, two_zeta, two_over_a) of a random channel at dt = 10 ms."""
    a = 0.005
    stiff_0 = (rng.uniform(0.2, 5.0) * a) ** 2
    return a, stiff_0, stiff_0 / rng.uniform(0.005, 1.0) ** 2, 2.0 * rng.uniform(0.5, 1.5), 2.0 / a


def test_the_compiled_loop_gives_the_python_loops_doubles():
    if c_compiler() is None:
        pytest.skip("no C compiler here: only the Python loop runs")
    # A compiler that cannot build the loop would leave the tune a fifth slower without a word.
    assert spring.compiled()
    rng = np.random.default_rng(3)
    for _ in range(20):
        constants = _constants(rng)
        impulses = rng.normal(scale=rng.uniform(1e-4, 1e-1), size=5000)
        state = (rng.normal(scale=0.05), rng.normal(scale=0.1))
        compiled, compiled_state = spring.track(constants, state, impulses)
        python, python_state = spring.track_python(constants, state, impulses.tolist())
        np.testing.assert_array_equal(compiled, python)
        assert compiled_state == python_state
        assert np.isfinite(compiled).all() and np.abs(compiled).max() > 0


def test_the_loop_runs_in_python_without_a_compiler(monkeypatch):
    rng = np.random.default_rng(4)
    constants, impulses = _constants(rng), rng.normal(scale=0.01, size=500)
    expected = spring.track_python(constants, (0.0, 0.0), impulses.tolist())
    monkeypatch.setattr(spring, "shared_library", lambda *args: None)
    spring._library.cache_clear()
    try:
        assert not spring.compiled()
        out, state = spring.track(constants, (0.0, 0.0), impulses)
    finally:
        spring._library.cache_clear()
    np.testing.assert_array_equal(out, expected[0])
    assert state == expected[1]


def test_the_loop_at_a_constant_break_frequency_is_the_damped_oscillator():
    # No stiffening (stiff is (w a)^2 throughout), critical damping: a unit impulse from rest, a
    # velocity kick spread over the first sample, is the continuous oscillator's t exp(-w t) with
    # the kick at the first sample's middle (a before the first output), to second order in w dt.
    a, w = 0.005, 2.0
    constants = (a, (w * a) ** 2, 0.0, 2.0, 2.0 / a)
    impulses = np.zeros(2000)
    impulses[0] = 1.0
    x, _ = spring.track(constants, (0.0, 0.0), impulses)
    t = a * (2 * np.arange(2000) + 1)
    peak = math.exp(-1) / w
    assert np.abs(x - t * np.exp(-w * t)).max() < 1e-3 * peak  # 2.7e-4 measured; (w dt)^2 = 4e-4
    assert x.max() == pytest.approx(peak, rel=1e-3)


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
