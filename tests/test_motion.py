import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError, signals


def test_angular_acceleration_is_derived_when_not_given():
    t = np.arange(0, 10, 0.01)
    w = np.column_stack([np.sin(t), 0.5 * np.cos(2 * t), t**2])
    m = HeadMotion(t, np.zeros((t.size, 3)), w)
    expected = np.column_stack([np.cos(t), -np.sin(2 * t), 2 * t])
    # Second-order central differences: error ~ dt^2 / 6 * w'''.
    np.testing.assert_allclose(m.angular_acceleration[1:-1], expected[1:-1], atol=1e-4)
    assert m.dt == pytest.approx(0.01)


def test_at_rest_is_one_g_upward():
    m = HeadMotion.at_rest(np.arange(5) * 0.1)
    np.testing.assert_array_equal(m.specific_force[:, 2], -STANDARD_GRAVITY)
    assert not m.angular_velocity.any()


def test_arrays_are_frozen():
    m = HeadMotion.at_rest(np.arange(5) * 0.1)
    with pytest.raises(ValueError):
        m.specific_force[0, 0] = 1.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(specific_force=np.zeros((10, 2))), r"specific_force: expected shape \(T, 3\) with T = 10, got \(10, 2\)"),
    (dict(angular_velocity=np.zeros((9, 3))), r"angular_velocity: expected shape \(T, 3\)"),
    (dict(angular_acceleration=np.zeros(10)), r"angular_acceleration: expected shape"),
    (dict(t=np.array([0, 1, 2, 4, 5, 6, 7, 8, 9, 10.0])), r"t: expected uniform sampling"),
    (dict(t=np.arange(10.0)[::-1]), r"t: expected strictly increasing"),
    (dict(t=np.zeros(10)), r"t: expected strictly increasing"),
])
def test_bad_input_names_the_argument(kwargs, message):
    args = dict(t=np.arange(10) * 0.1, specific_force=np.zeros((10, 3)), angular_velocity=np.zeros((10, 3)))
    args.update(kwargs)
    with pytest.raises(InputError, match=message):
        HeadMotion(**args)


def test_the_callers_arrays_stay_theirs():
    # The motion is read-only; it once made the caller's own arrays read-only too.
    t, f, w = np.arange(10) * 0.1, np.zeros((10, 3)), np.zeros((10, 3))
    m = HeadMotion(t, f, w)
    f[0, 0], w[0, 0], t[0] = 1.0, 2.0, -1.0
    assert m.specific_force[0, 0] == 0.0 and m.angular_velocity[0, 0] == 0.0 and m.t[0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        m.specific_force[0, 0] = 1.0
    again = HeadMotion(m.t, m.specific_force, m.angular_velocity, m.angular_acceleration)
    assert again.specific_force is m.specific_force  # a frozen array is shared, not copied


def test_nan_sample_is_reported_with_its_index():
    f = np.zeros((10, 3))
    f[7, 1] = np.nan
    with pytest.raises(InputError, match="specific_force: expected finite values, got .* at sample 7"):
        HeadMotion(np.arange(10) * 0.1, f, np.zeros((10, 3)))
    w = np.zeros((10, 3))
    w[2, 0] = np.inf
    with pytest.raises(InputError, match="angular_velocity.*sample 2"):
        HeadMotion(np.arange(10) * 0.1, np.zeros((10, 3)), w)


def test_signals_have_the_stated_shape():
    t = np.arange(0, 20, 0.01)
    p = signals.pulse(t, 2.0, start=1.0, duration=5.0)
    assert p.sum() * 0.01 == pytest.approx(10.0, rel=1e-3)
    d = signals.doublet(t, 1.0, start=1.0, duration=10.0)
    assert d.sum() == pytest.approx(0.0, abs=1e-9)  # equal lobes
    assert (d[(t >= 1) & (t < 6)] == 1).all() and (d[(t >= 6) & (t < 11)] == -1).all()
    s = signals.step(t, 3.0, start=2.0)
    assert s[t < 2].max() == 0 and s[t >= 2].min() == 3.0


def test_sweep_instantaneous_frequency():
    t = np.arange(0, 100, 0.001)
    x = signals.sweep(t, 1.0, 0.5, 5.0)
    # Zero crossings are half a period apart: pi / spacing is the frequency at their midpoint,
    # which for a logarithmic sweep is w0 (w1 / w0) ** (t / T).
    crossings = t[np.flatnonzero(np.diff(np.signbit(x)))][1:]
    measured = np.pi / np.diff(crossings)
    midpoints = 0.5 * (crossings[1:] + crossings[:-1])
    expected = 0.5 * 10.0 ** (midpoints / t[-1])
    np.testing.assert_allclose(measured, expected, rtol=0.02)
    assert expected[0] < 0.7 and expected[-1] > 4.8  # the whole sweep was checked


def test_signal_arguments_are_checked():
    with pytest.raises(InputError, match="duration"):
        signals.pulse(np.arange(10.0), duration=-1)
    with pytest.raises(InputError, match="frequency_rad_s"):
        signals.sine(np.arange(10.0), frequency_rad_s=0)


def test_an_int_no_float_holds_is_an_input_error():
    # 10**400 raised OverflowError from numpy's conversion, not the InputError naming the argument.
    t = np.arange(3) * 0.01
    with pytest.raises(InputError, match="specific_force: expected numbers"):
        HeadMotion(t, [[10**400, 0.0, -9.8]] * 3, np.zeros((3, 3)))
    with pytest.raises(InputError, match=r"t: expected an array of times \[s\]"):  # in the times too
        HeadMotion([0.0, 0.01, 10**400], np.zeros((3, 3)), np.zeros((3, 3)))


@pytest.mark.parametrize("times, got", [
    # A pandas time index: nanoseconds since 1970 were taken as seconds (dt = 1e7 "s").
    (np.datetime64("2026-12-25T03:00:00", "ns") + np.arange(10) * np.timedelta64(10, "ms"),
     r"got dates \(times as seconds from the start: \(t - t\[0\]\) / np.timedelta64\(1, 's'\)\)"),
    (np.arange(10) * np.timedelta64(10, "ms"), r"got time deltas \(times as seconds"),  # 10 "s" apart
    ([f"{0.1 * k:.1f}" for k in range(10)], r"got text: \['0.0', '0.1'"),
    ([k % 2 == 1 for k in range(10)], r"got booleans"),
])
def test_times_that_numpy_would_convert_but_are_no_seconds_are_refused(times, got):
    from platforms import PoseTrajectory

    f = np.zeros((10, 3))
    f[:, 2] = -STANDARD_GRAVITY
    with pytest.raises(InputError, match=r"t: expected an array of times \[s\], " + got):
        HeadMotion(times, f, np.zeros((10, 3)))
    with pytest.raises(InputError, match=r"t: expected a numeric array of shape \(T,\), " + got):
        PoseTrajectory(times, np.zeros((10, 6)))


def test_values_that_numpy_would_convert_but_are_no_numbers_are_refused():
    from platforms import SustainedForceSeat

    t = np.arange(3) * 0.01
    with pytest.raises(InputError, match=r"specific_force: expected numbers, got text"):
        HeadMotion(t, [["0", "0", "-9.8"]] * 3, np.zeros((3, 3)))
    with pytest.raises(InputError, match=r"angular_velocity: expected numbers, got complex numbers"):
        HeadMotion(t, np.zeros((3, 3)), np.full((3, 3), 1j))
    # A pandas text or nullable-boolean column arrives as an object array.
    for column, got in ((np.array(["0", "0", "-9.8"] * 3, dtype=object).reshape(3, 3), "text"),
                        (np.array([[True, 0.0, -9.8]] * 3, dtype=object), "booleans")):
        with pytest.raises(InputError, match=rf"specific_force: expected numbers, got {got}"):
            HeadMotion(t, column, np.zeros((3, 3)))
    import datetime
    with pytest.raises(InputError, match=r"t: expected an array of times \[s\], got dates \(times as seconds"):
        HeadMotion(np.array([datetime.datetime(2026, 12, 25, 4, 0, k) for k in range(3)], dtype=object),
                   np.zeros((3, 3)), np.zeros((3, 3)))
    assert HeadMotion(np.array([0, 1, 2], dtype=object), np.zeros((3, 3)), np.zeros((3, 3))).dt == 1.0
    seat = SustainedForceSeat()
    for load, got in (("1.0", "text: '1.0'"), (True, "a boolean: True")):
        with pytest.raises(InputError, match=r"load_g: expected a number or a 1-D array of numbers \[g\], got " + got):
            seat.allocate(load)
    assert seat.allocate(np.float32(1.5)).load_g == pytest.approx(1.5)
