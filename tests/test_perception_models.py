"""Invariants and analytic checks of the four sensor models and the pilot."""

import control
import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError, Pilot
from cueing.perception import (CHANNELS, MOTION_INPUTS, CanalParams, NeckMuscleSpindle, NeckParams, Otolith,
                               OtolithParams, PilotParams, SeatPressure, SeatPressureParams, SemicircularCanal)


def test_canal_transfer_function_is_the_seed_form():
    canal = SemicircularCanal()
    p = canal.params
    w = np.logspace(-3, 2, 25)
    s = 1j * w
    expected = p.effective_gain * p.adaptation_time_constant * s / (
        (s + p.a) * (s + p.b) * (p.adaptation_time_constant * s + 1))
    got = canal.linear_system().frequency_response(w).complex[1, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert control.dcgain(canal.linear_system())[1] == pytest.approx(0.0, abs=1e-12)


def test_otolith_transfer_function_and_unit_dc_gain():
    otolith = Otolith()
    w = np.logspace(-3, 2, 25)
    s = 1j * w
    expected = 0.19 * 1.5 * (13.2 * s + 1) / ((s + 0.19) * (s + 1.5))
    np.testing.assert_allclose(otolith.linear_system().frequency_response(w).complex[1, 0], expected, rtol=1e-9)
    assert control.dcgain(otolith.linear_system())[1] == pytest.approx(1.0)


def test_reid_nahon_otolith_bode_point():
    # literature.md [D]: 0.815 / -27.1 deg at 1 rad/s.
    h = Otolith(preset="reid-nahon").linear_system().frequency_response([1.0]).complex[1, 0, 0]
    assert abs(h) == pytest.approx(0.815, abs=0.002)
    assert np.degrees(np.angle(h)) == pytest.approx(-27.1, abs=0.2)


@pytest.mark.parametrize("axis, benson", [("x", 0.063), ("y", 0.057), ("z", 0.154)])
def test_reid_nahon_otolith_perceives_a_sustained_stimulus_at_bensons_threshold(axis, benson):
    # Benson et al. 1986's thresholds are of the stimulus (literature.md section 2): a sustained
    # step 10 % above one is perceived, 10 % below is not (on the output, whose DC gain is 0.4).
    otolith = Otolith(OtolithParams.preset("reid-nahon", axis))
    t = np.arange(0, 60, 0.01)
    for factor, felt in ((1.1, True), (0.9, False)):
        u = np.where(t > 1.0, factor * benson, 0.0)
        perceived = otolith.simulate(t, u).perceived_specific_force
        assert (np.abs(perceived[-100:]) > 0).all() == felt, factor


@pytest.mark.parametrize("axis, gain, phase", [("roll", 0.981, 5.5), ("yaw", 0.990, 1.8)])
def test_reid_nahon_canal_bode_points(axis, gain, phase):
    # literature.md [D]: velocity form at 1 rad/s.
    sys = SemicircularCanal(CanalParams.preset("reid-nahon", axis)).linear_system()
    h = 1j * sys.frequency_response([1.0]).complex[1, 0, 0]
    assert abs(h) == pytest.approx(gain, abs=0.002)
    assert np.degrees(np.angle(h)) == pytest.approx(phase, abs=0.2)


def test_neck_passive_head_and_muscle_path_from_the_seed():
    p = NeckParams()
    # omega_n, zeta of the tissue: I s^2 + B s + K.
    poles = np.roots([p.head_inertia, p.passive_damping, p.passive_stiffness])
    assert abs(poles[0]) == pytest.approx(7.81, rel=1e-9)
    assert -poles[0].real / abs(poles[0]) == pytest.approx(0.64, rel=1e-9)
    # 1640 / (s + 12.5): the muscle path's DC gain times 1 / T_m.
    assert p.muscle_gain / p.muscle_time_constant == pytest.approx(1640.0)
    # Spindle 5 (s + 4) / (s + 20).
    k, t1, alpha = p.spindle_gain, p.spindle_lead_time_constant, p.spindle_ratio
    assert k * t1 / (alpha * t1) == pytest.approx(5.0) and 1 / t1 == pytest.approx(4.0)
    assert 1 / (alpha * t1) == pytest.approx(20.0)
    # Closed loop stable and the servo's DC gain near one.
    sys = NeckMuscleSpindle().linear_system()
    assert (control.poles(sys).real < 0).all()
    assert control.dcgain(sys)[0, 0] == pytest.approx(1.0, abs=0.03)


def test_neck_limits_hold_in_the_nonlinear_simulation():
    neck = NeckMuscleSpindle()
    t = np.arange(0, 6, 0.01)
    big = np.where((t > 1) & (t < 3), 400.0, 0.0)
    r = neck.simulate(t, disturbance_acceleration=big, saturate_muscles=True, head_limit=True)
    assert np.abs(r.head_angle).max() <= neck.params.head_angle_limit + 1e-12
    assert np.abs(r.muscle_acceleration).max() <= neck.params.max_muscle_acceleration + 1e-9
    assert r.saturated.any()
    # Small inputs: the nonlinear integration agrees with the linear one.
    small = np.where((t > 1) & (t < 3), 2.0, 0.0)
    lin = neck.simulate(t, disturbance_acceleration=small)
    nl = neck.simulate(t, disturbance_acceleration=small, saturate_muscles=True, head_limit=True)
    assert np.abs(lin.head_angle - nl.head_angle).max() < 0.01 * np.abs(lin.head_angle).max()


def test_seat_pressure_statics():
    seat = SeatPressure()
    dc = control.dcgain(seat.linear_system()).ravel()
    p = seat.params
    # Static force F: X_s = F / K_s, compression = F / K_b, pressure = F / area, adapted pressure 0.
    assert dc[1] == pytest.approx(1 / p.cushion_stiffness)
    assert dc[2] == pytest.approx(1 / p.flesh_stiffness)
    assert dc[0] == pytest.approx(1 / p.cushion_stiffness + 1 / p.flesh_stiffness)
    assert dc[3] == pytest.approx(1 / p.load_area)
    assert dc[4] == pytest.approx(0.0, abs=1e-9)
    assert seat.threshold == pytest.approx((0.034 * 13.7e3, 0.065 * 13.7e3))


def test_the_body_model_at_1_g_and_3_g_gives_appendix_c_tuberosity_pressures():
    """Appendix C's table: 13.7 kPa on the tuberosities at 1 g, 41.1 kPa at 3 g, the reference of
    the relative thresholds. The half body's weight M_b g through the body model must give the
    same (a model that loads the whole half body on the contact area gives 42.9 kPa at 1 g)."""
    seat = SeatPressure()
    p = seat.params
    t = np.arange(0, 20, 0.01)
    weight = p.body_mass * STANDARD_GRAVITY
    for load_g, seed_pa in ((1.0, 13.7e3), (3.0, 41.1e3)):
        pressure = seat.simulate(t, np.full(t.size, load_g * weight)).pressure
        assert pressure[-1] == pytest.approx(seed_pa, rel=0.01)
    assert p.seated_pressure == pytest.approx(weight / p.load_area, rel=0.01)
    with pytest.raises(InputError, match="tuberosity_share: expected"):
        SeatPressureParams(tuberosity_share=1.5)


@pytest.mark.parametrize("load_g, lateral_g", [(1.3, 0.0), (1.0, 0.1), (1.0, -0.1)])
def test_a_seat_g_and_a_vehicle_g_feel_the_same_on_the_tuberosities(load_g, lateral_g):
    """The sustained-force seat imitates load factor and lateral force by tuberosity pressure
    (Appendix C: 13.7 kPa per g). Its +0.3 g, or 0.1 g to a side, must feel as the vehicle's does
    in the seat channels: the same load change per g in the body model and in the applied
    pressure, and the same lateral moment balance (one body: one centre-of-mass height)."""
    from platforms import SustainedForceSeat

    pilot = Pilot()
    t = np.arange(0, 6, 0.01)
    step = t > 1.0
    f = np.zeros((t.size, 3))
    f[:, 1] = STANDARD_GRAVITY * np.where(step, lateral_g, 0.0)
    f[:, 2] = -STANDARD_GRAVITY * np.where(step, load_g, 1.0)
    by_vehicle = pilot.perceive(HeadMotion(t, f, np.zeros_like(f)))
    seat = SustainedForceSeat()
    per_side = (seat.allocate(load_g, lateral_g).block_forces - seat.allocate(1.0, 0.0).block_forces) / (
        seat.params.tuberosity_area / 2.0)
    extra = np.where(step[:, None], per_side, 0.0)
    by_seat = pilot.perceive(HeadMotion.at_rest(t), seat_pressure=extra)
    for channel in ("seat_left", "seat_right"):
        vehicle, seat_only = (p.linear[:, CHANNELS.index(channel)] for p in (by_vehicle, by_seat))
        peak_vehicle = vehicle[np.argmax(np.abs(vehicle))]
        # 0.3 g on the seated 13.7 kPa is 4.1 kPa before adaptation: well above the 3.4 % threshold.
        assert abs(peak_vehicle) > 0.1 * pilot.params.seat.seated_pressure
        assert seat_only[np.argmax(np.abs(seat_only))] == pytest.approx(peak_vehicle, rel=0.02)


def test_seat_threshold_favours_stressing():
    seat = SeatPressure()
    t = np.arange(0, 10, 0.01)
    # A load change just above the stressing threshold and the same size of destressing.
    force = 0.05 * seat.params.seated_pressure * seat.params.load_area
    up = seat.simulate(t, np.where(t > 1, force, 0.0)).perceived_pressure
    down = seat.simulate(t, np.where(t > 1, -force, 0.0)).perceived_pressure
    assert up.max() > 0          # 5 % stressing is felt
    assert down.min() == 0.0     # 5 % destressing is not


def _motion(t, rng):
    """Smooth random motion with analytic angular acceleration."""
    f = np.zeros((t.size, 3))
    w = np.zeros((t.size, 3))
    alpha = np.zeros((t.size, 3))
    for j in range(3):
        for _ in range(4):
            amp, freq, phase = rng.normal(), rng.uniform(0.2, 6.0), rng.uniform(0, 2 * np.pi)
            f[:, j] += amp * np.sin(freq * t + phase)
            amp_w = 0.2 * rng.normal()
            w[:, j] += amp_w * (np.sin(freq * t + phase) - np.sin(phase))
            alpha[:, j] += amp_w * freq * np.cos(freq * t + phase)
    f[:, 2] -= STANDARD_GRAVITY
    # Start at rest with zero input so a zero-state reference applies.
    ramp = np.clip(t / 2.0, 0, 1) ** 3
    dramp = np.where(t < 2.0, 3 * np.clip(t / 2.0, 0, 1) ** 2 / 2.0, 0.0)
    return HeadMotion(t, (f + [0, 0, STANDARD_GRAVITY]) * ramp[:, None] - [0, 0, STANDARD_GRAVITY],
                      w * ramp[:, None], alpha * ramp[:, None] + w * dramp[:, None])


@pytest.mark.parametrize("preset", ["gum1973", "reid-nahon"])
def test_pilot_linear_system_reproduces_perceive_linear(preset):
    pilot = Pilot(preset)
    t = np.arange(0, 30, 0.01)
    motion = _motion(t, np.random.default_rng(7))
    perception = pilot.perceive(motion)
    sys = pilot.linear_system()
    assert list(sys.input_labels) == list(MOTION_INPUTS)
    assert list(sys.output_labels) == list(CHANNELS)
    u = np.column_stack([motion.specific_force + [0, 0, STANDARD_GRAVITY], motion.angular_velocity])
    reference = np.asarray(control.forced_response(sys, t, u.T).outputs).T
    linear = perception.linear - perception.linear[0]   # deviation form: drop the 1-g offset
    scale = np.abs(reference).max(axis=0)
    # Tustin on 100-Hz samples against the exact solution: within 1 % of each channel's range.
    assert (np.asarray(np.abs(linear - reference).max(axis=0)) < 1e-2 * np.asarray(scale)).all()


def test_pilot_linear_system_seat_force_inputs_reproduce_an_applied_seat_pressure():
    # The two extra inputs are the load change an applied pressure stands for (x load_area): the same
    # seat channels as perceive(seat_pressure=...), and nothing else moves.
    pilot = Pilot()
    t = np.arange(0, 20, 0.01)
    motion = _motion(t, np.random.default_rng(3))
    rng = np.random.default_rng(4)
    pressure = np.column_stack([np.convolve(rng.standard_normal(t.size), np.ones(50) / 50, "same") * 2e3
                                for _ in range(2)]) * np.clip(t / 2.0, 0, 1)[:, None] ** 3
    with_seat = pilot.perceive(motion, seat_pressure=pressure)
    sys = pilot.linear_system(seat_force_inputs=True)
    assert list(sys.input_labels) == list(MOTION_INPUTS) + ["seat_force_left", "seat_force_right"]
    u = np.column_stack([motion.specific_force + [0, 0, STANDARD_GRAVITY], motion.angular_velocity,
                         pressure * pilot.params.seat.load_area])
    reference = np.asarray(control.forced_response(sys, t, u.T).outputs).T
    linear = with_seat.linear - with_seat.linear[0]
    scale = np.abs(reference).max(axis=0)
    assert (np.asarray(np.abs(linear - reference).max(axis=0)) < 1e-2 * np.asarray(scale)).all()
    without = pilot.perceive(motion)
    np.testing.assert_allclose(with_seat.linear[:, :7], without.linear[:, :7])
    assert np.abs(with_seat.linear[:, 7:] - without.linear[:, 7:]).max() > 0.1 * pressure.std()


def test_pilot_at_rest_perceives_nothing():
    pilot = Pilot()
    perception = pilot.perceive(HeadMotion.at_rest(np.arange(0, 20, 0.01)))
    np.testing.assert_allclose(np.delete(perception.perceived, 5, axis=1), 0.0, atol=1e-12)
    # The vertical otolith reads the 1 g it sits in; its threshold acts on changes from it.
    np.testing.assert_allclose(perception["otolith_z"], -STANDARD_GRAVITY, rtol=1e-12)
    assert perception.rest["otolith_z"] == -STANDARD_GRAVITY


def test_vertical_threshold_acts_on_the_change_from_one_g():
    pilot = Pilot()
    t = np.arange(0, 10, 0.01)
    f = np.zeros((t.size, 3))
    f[:, 2] = -STANDARD_GRAVITY
    small = f.copy()
    small[t > 1, 2] -= 0.5 * pilot.thresholds["otolith_z"][0] / 2.5   # below threshold even with the lead
    big = f.copy()
    big[t > 1, 2] -= 0.2 * STANDARD_GRAVITY
    zero = np.zeros_like(f)
    p_small = pilot.perceive(HeadMotion(t, small, zero))["otolith_z"]
    p_big = pilot.perceive(HeadMotion(t, big, zero))["otolith_z"]
    np.testing.assert_allclose(p_small, -STANDARD_GRAVITY, rtol=1e-12)
    assert p_big.min() < -1.1 * STANDARD_GRAVITY


def test_pilot_seat_sides_and_extra_pressure():
    pilot = Pilot()
    t = np.arange(0, 5, 0.01)
    f = np.zeros((t.size, 3))
    f[:, 2] = -STANDARD_GRAVITY
    f[t > 1, 1] = 2.0  # accelerating to the right: the body leans left
    p = pilot.perceive(HeadMotion(t, f, np.zeros_like(f)))
    assert p["seat_left"].max() > 0 and p["seat_right"].min() < 0
    assert p["neck"].min() < 0  # the head lags to the left (negative roll)
    extra = np.zeros((t.size, 2))
    extra[t > 1, :] = 2000.0
    p2 = pilot.perceive(HeadMotion.at_rest(t), seat_pressure=extra)
    assert p2["seat_left"].max() > 1000.0
    with pytest.raises(InputError, match=r"seat_pressure: expected shape \(T, 2\)"):
        pilot.perceive(HeadMotion.at_rest(t), seat_pressure=np.zeros((t.size, 3)))


def test_perception_channel_lookup():
    p = Pilot().perceive(HeadMotion.at_rest(np.arange(10) * 0.01))
    assert p.units["seat_left"] == "Pa" and p.units["canal_yaw"] == "rad/s"
    with pytest.raises(InputError, match="channel: expected one of"):
        p["vision"]


@pytest.mark.parametrize("build, message", [
    (lambda: CanalParams(a=10.0, b=0.0625), r"a: expected a < b"),
    (lambda: CanalParams(adaptation_time_constant=-1.0), r"adaptation_time_constant: expected a finite value >= 0"),
    (lambda: CanalParams(delay=np.nan), r"delay: expected a finite value >= 0, got nan"),
    (lambda: OtolithParams(a=2.0), r"a: expected a < b"),
    (lambda: OtolithParams(threshold=-0.1), r"threshold"),
    (lambda: NeckParams(muscle_time_constant=0.0), r"muscle_time_constant: expected a finite value > 0, got 0.0"),
    (lambda: NeckParams(spindle_ratio=1.5), r"spindle_ratio: expected 0 < alpha < 1"),
    (lambda: SeatPressureParams(body_mass=-28.0), r"body_mass"),
    (lambda: SeatPressureParams(stress_threshold=3.4), r"stress_threshold: expected a fraction"),
    (lambda: Pilot("gum1972"), r"preset: expected one of \['gum1973', 'reid-nahon'\], got 'gum1972'"),
    (lambda: SemicircularCanal(preset="young"), r"preset: expected one of"),
    (lambda: PilotParams(neck=CanalParams()), r"neck: expected NeckParams, got CanalParams"),
    (lambda: Pilot().perceive(np.zeros((10, 6))), r"motion: expected HeadMotion"),
])
def test_bad_parameters_name_the_argument(build, message):
    with pytest.raises(InputError, match=message):
        build()


@pytest.mark.parametrize("model, args, message", [
    (SemicircularCanal(), (np.arange(10) * 0.1, np.zeros(9)), r"u: expected shape \(T,\) with T = 10, got \(9,\)"),
    (Otolith(), (np.array([0.0, 0.1, 0.1, 0.2]), np.zeros(4)), r"t: expected strictly increasing"),
    (SeatPressure(), (np.arange(10) * 0.1, np.r_[np.zeros(9), np.inf]), r"u: expected finite values, got inf at sample 9"),
    (Otolith(), (np.arange(10) * -0.1, np.zeros(10)), r"t: expected strictly increasing"),
])
def test_bad_signals_name_the_argument(model, args, message):
    with pytest.raises(InputError, match=message):
        model.simulate(*args)


def test_rotation_below_threshold_from_the_first_sample_is_not_felt():
    # A tilt ramping at 1.5 deg/s from t = 0 (the angular acceleration jumps at the first sample):
    # the canal must not read that jump as a steady acceleration of the past.
    t = np.arange(0, 30, 0.01)
    w = np.zeros((t.size, 3))
    w[:, 1] = np.radians(1.5)
    alpha = np.zeros_like(w)
    alpha[0, 1] = np.radians(1.5) / 0.01
    f = np.zeros_like(w)
    f[:, 2] = -STANDARD_GRAVITY
    perception = Pilot().perceive(HeadMotion(t, f, w, alpha))
    assert np.abs(perception["canal_pitch"]).max() == 0.0
