import control
import numpy as np

from cueing.perception.blocks import Delay, LinearPart, Threshold, velocity_input


def _second_order():
    return control.ss(control.tf([2.0, 1.0], [1.0, 0.4, 4.0]))


def test_linear_part_matches_exact_response_of_a_smooth_input():
    sys = control.ss(control.tf([3.0], [1.0, 0.7, 9.0]))
    sys = control.StateSpace(sys.A, sys.B, sys.C, sys.D, inputs=["u"], outputs=["y"])
    t = np.arange(0, 20, 0.01)
    u = np.sin(1.3 * t) ** 2
    y = LinearPart(sys).simulate(u[:, None], 0.01, steady_start=False)[:, 0]
    reference = control.forced_response(sys, t, u).outputs
    assert np.abs(y - reference).max() < 1e-3 * np.abs(reference).max()


def test_steady_start_holds_a_constant_input():
    sys = control.StateSpace(*control.ssdata(_second_order()), inputs=["u"], outputs=["y"])
    u = np.full((500, 1), 2.5)
    y = LinearPart(sys).simulate(u, 0.01)
    np.testing.assert_allclose(y[:, 0], 2.5 * control.dcgain(sys), rtol=1e-9)


def test_zero_input_after_a_steady_past_is_its_free_response():
    # An input that is zero throughout still starts from its steady past: the state's free decay.
    sys = control.StateSpace(*control.ssdata(_second_order()), inputs=["u"], outputs=["y"])
    t = np.arange(0, 10, 0.01)
    y = LinearPart(sys).simulate(np.zeros((t.size, 1)), 0.01, initial=[1.5])[:, 0]
    x0 = -np.linalg.solve(sys.A, sys.B[:, 0]) * 1.5  # the steady state of the input 1.5
    # Between samples Tustin takes the input as linear: the step from 1.5 to 0 is at -dt/2.
    fine = np.arange(0, 10.01, 0.0005)
    reference = np.interp(t + 0.005, fine, control.initial_response(sys, fine, x0).outputs)
    np.testing.assert_allclose(y, reference, atol=1e-3 * abs(reference).max())


def test_slow_poles_stay_accurate():
    # Canal-like poles 1/30 and 0.0625 rad/s: a polynomial form would lose digits at 1 kHz.
    sys = control.ss(control.tf([30.0, 0.0], [1.0, 0.0625 + 1 / 30, 0.0625 / 30]))
    sys = control.StateSpace(sys.A, sys.B, sys.C, sys.D, inputs=["u"], outputs=["y"])
    t = np.arange(0, 120, 0.001)
    u = (t < 5).astype(float)
    y = LinearPart(sys).simulate(u[:, None], 0.001, steady_start=False)[:, 0]
    reference = control.forced_response(sys, t, u).outputs
    assert np.abs(y - reference).max() < 2e-3 * np.abs(reference).max()


def test_velocity_input_is_s_times_the_acceleration_path():
    sys = control.ss(control.tf([5.0], [1.0, 3.0, 2.0]))
    sys = control.StateSpace(sys.A, sys.B, sys.C, sys.D, inputs=["alpha"], outputs=["y"])
    rate = velocity_input(sys, ["alpha"])
    w = np.logspace(-2, 2, 9)
    np.testing.assert_allclose(rate.frequency_response(w).complex.ravel(),
                               1j * w * sys.frequency_response(w).complex.ravel(), rtol=1e-9)


def test_delay_is_an_exact_shift_and_interpolates():
    x = np.arange(10.0)
    np.testing.assert_allclose(Delay(0.3).apply(x, 0.1), [0, 0, 0, 0, 1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(Delay(0.25).apply(x, 0.1)[3:], x[3:] - 2.5)
    np.testing.assert_array_equal(Delay(0.0).apply(x, 0.1), x)


def test_threshold_is_a_dead_zone_with_unequal_sides():
    th = Threshold(1.0, 2.0)
    np.testing.assert_allclose(th.apply(np.array([-3.0, -2.0, -1.5, 0.0, 0.5, 1.0, 4.0])),
                               [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0])
