import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cueing import STANDARD_GRAVITY, HeadMotion, InputError
from cueing.felt_motion import felt_motion
from cueing.washout import ClassicalParams, ClassicalWashout, RotationalChannel, TranslationalChannel
from cueing.washout.classical import TiltChannel
from platforms import PoseTrajectory, load_platform

G = STANDARD_GRAVITY
PLATFORM = load_platform("hexapod-1.2m")


def _motion(t, fx=0.0, fy=0.0, dfz=0.0, wx=0.0, wy=0.0, wz=0.0):
    n = t.size
    f = np.column_stack([np.broadcast_to(fx, n), np.broadcast_to(fy, n), -G + np.broadcast_to(dfz, n)])
    w = np.column_stack([np.broadcast_to(wx, n), np.broadcast_to(wy, n), np.broadcast_to(wz, n)])
    return HeadMotion(t, f.astype(float), w.astype(float))


@pytest.fixture(scope="module")
def washout():
    return ClassicalWashout(platform=PLATFORM)


def test_defaults_are_the_issue_starting_point():
    p = ClassicalParams()
    assert (p.surge.gain, p.surge.hp_omega, p.surge.hp_zeta, p.surge.hp_omega_b) == (0.5, 2.0, 1.0, 0.5)
    assert (p.yaw.gain, p.yaw.hp_omega, p.yaw.hp_zeta, p.yaw.hp_omega_b) == (0.5, 1.0, 1.0, 0.0)
    assert (p.tilt.gain, p.tilt.lp_omega, p.tilt.lp_zeta) == (0.5, 1.5, 1.0)
    assert p.tilt.rate_limit == pytest.approx(math.radians(3)) and p.tilt.angle_limit == pytest.approx(math.radians(15))


def test_position_channel_matches_its_transfer_function():
    channel = TranslationalChannel(gain=1.0, hp_omega=2.0, hp_zeta=0.7, hp_omega_b=0.5)
    washout = ClassicalWashout(ClassicalParams(surge=channel, tilt=TiltChannel(gain=0.0)), PLATFORM, seat=None)
    t = np.arange(0, 60, 0.01)
    w = 1.3
    surge = 0.5 * np.sin(w * t)
    x = washout.run(_motion(t, fx=surge)).pose[:, 0]
    s = 1j * w
    h = s / ((s**2 + 2 * 0.7 * 2.0 * s + 4.0) * (s + 0.5))  # high-passes over s^2
    expected = 0.5 * np.abs(h) * np.sin(w * t + np.angle(h))
    late = t > 30
    assert np.abs(x[late] - expected[late]).max() < 2e-3 * 0.5 * np.abs(h)


def test_sustained_acceleration_washes_out_and_tilts(washout):
    t = np.arange(0, 60, 0.01)
    motion = _motion(t, fx=np.where(t > 1, 1.0, 0.0))
    trajectory = washout.run(motion)
    pose = trajectory.pose
    # Position returns to neutral (zero DC gain with hp_omega_b > 0).
    assert abs(pose[-1, 0]) < 1e-4
    assert np.abs(pose[:, 0]).max() > 0.01
    # Tilt settles to asin(gain f / g) and never rotates faster than the rate limit.
    assert pose[-1, 4] == pytest.approx(math.asin(0.5 * 1.0 / G), rel=1e-3)
    assert np.abs(np.diff(pose[:, 4]) / 0.01).max() <= math.radians(3.0) * (1 + 1e-9)
    # The pilot feels the tilt as the sustained forward specific force.
    felt = felt_motion(trajectory, (0.0, 0.0, -1.0))
    assert felt.specific_force[-1, 0] == pytest.approx(0.5, rel=2e-3)


def _tilt_only(**tilt):
    """Tilt coordination alone (no translational or rotational channel): the pose's pitch is the tilt."""
    from cueing.washout import RotationalChannel

    still_t, still_r = TranslationalChannel(gain=0.0), RotationalChannel(gain=0.0)
    return ClassicalParams(surge=still_t, sway=still_t, heave=still_t, roll=still_r, pitch=still_r, yaw=still_r,
                           tilt=TiltChannel(**tilt))


def test_tilt_acceleration_limit_bounds_rate_and_acceleration_and_stops_at_the_target():
    rate, accel = math.radians(2.0), 0.05
    t = np.arange(0, 40, 0.01)
    # A 1 m/s^2 surge step with a fast low-pass: the target jumps ahead of the rate limit.
    motion = _motion(t, fx=np.where(t > 1, 1.0, 0.0))
    free = ClassicalWashout(_tilt_only(gain=1.0, lp_omega=5.0, rate_limit=rate), PLATFORM, seat=None).run(motion)
    smooth = ClassicalWashout(_tilt_only(gain=1.0, lp_omega=5.0, rate_limit=rate, acceleration_limit=accel),
                              PLATFORM, seat=None).run(motion)
    for pose in (free.pose, smooth.pose):
        pitch_rate = np.diff(pose[:, 4]) / 0.01
        assert np.abs(pitch_rate).max() <= rate * (1 + 1e-9)
        # Both settle on asin(f / g), without overshoot (beyond one sample's acceleration quantum).
        assert pose[-1, 4] == pytest.approx(math.asin(1.0 / G), rel=1e-6)
        assert pose[:, 4].max() <= math.asin(1.0 / G) + accel * 0.01**2
    # The rate limit alone switches the rate within a sample: impulses of up to rate / dt, here
    # 50x the limit; with the limit, the angular acceleration stays within it.
    free_accel = np.abs(np.diff(free.pose[:, 4], n=2)).max() / 0.01**2
    smooth_accel = np.abs(np.diff(smooth.pose[:, 4], n=2)).max() / 0.01**2
    assert rate / 0.01 * (1 + 1e-9) >= free_accel > 50 * accel
    assert smooth_accel <= accel * (1 + 1e-6)
    # So the head, 1 m above the platform, feels the tilt's angular acceleration through its lever
    # arm (f_x less the gravity of the tilt) at most as accel x 1 m, against 1.5 m/s^2 without it.
    for trajectory, most in ((smooth, accel * (1 + 1e-6)), (free, None)):
        felt = felt_motion(trajectory, (0.0, 0.0, -1.0)).specific_force[:, 0]
        tangential = np.abs(felt - G * np.sin(trajectory.pose[:, 4])).max()
        assert tangential <= most if most else tangential > 1.0
    # The fastest motion within both limits: up to the full rate and back down take rate / accel
    # seconds each, at the mean rate of half the limit: it arrives at most rate / accel later.
    arrive = lambda pose: t[np.argmax(pose[:, 4] >= 0.999 * math.asin(1.0 / G))]  # noqa: E731
    assert 0.5 * rate / accel <= arrive(smooth.pose) - arrive(free.pose) <= rate / accel + 0.02


@pytest.mark.parametrize("angle_limit", [0.1, 0.5, 1.5])
def test_the_steps_tilt_targets_are_the_runs_to_the_last_bit(angle_limit):
    # step's float path and run's array path: forces beyond +-1 g (arcsin's clip), angles beyond
    # the limit, signed zeros.
    washout = ClassicalWashout(ClassicalParams(tilt=TiltChannel(angle_limit=angle_limit)))
    rng = np.random.default_rng(7)
    sway = np.concatenate([rng.normal(0, 3, 4000), rng.uniform(-12, 12, 4000), [G, -G, 0.0, -0.0, 2 * G]])
    surge = rng.permutation(sway)
    roll, pitch = washout._tilt_targets(sway, surge)
    assert (np.abs(roll) == angle_limit).any() and (np.abs(roll) < angle_limit).any()
    steps = np.array([washout._tilt_target_step(float(y), float(x)) for y, x in zip(sway, surge)])
    np.testing.assert_array_equal(steps, np.column_stack([roll, pitch]))
    np.testing.assert_array_equal(np.signbit(steps), np.signbit(np.column_stack([roll, pitch])))


def _wandering_force(seed, scale):
    """15 s of a random-walk specific force [m/s^2] about 1 g, no rotation."""
    t = np.arange(0, 15, 0.01)
    f = np.cumsum(np.random.default_rng(seed).normal(size=(t.size, 3)), axis=0) * scale
    f[:, 2] -= G
    return HeadMotion(t, f, np.zeros((t.size, 3)))


def _assert_steps_as_it_runs(washout, motion):
    """``step`` sample by sample gives ``run``'s poses to the last bit; returns the trajectory."""
    trajectory = washout.run(motion)
    washout.reset()
    steps = np.array([washout.step(t, f, w).pose for t, f, w in zip(motion.t, motion.specific_force,
                                                                     motion.angular_velocity)])
    np.testing.assert_array_equal(steps, trajectory.pose)
    return trajectory


def test_tilt_acceleration_limit_steps_as_it_runs_and_is_checked():
    params = ClassicalParams(tilt=TiltChannel(lp_omega=4.0, acceleration_limit=0.2))
    _assert_steps_as_it_runs(ClassicalWashout(params, platform=PLATFORM), _wandering_force(5, 0.05))
    for bad in (0.0, -1.0, float("nan"), "fast"):
        with pytest.raises(InputError, match="tilt.acceleration_limit"):
            ClassicalParams(tilt=TiltChannel(acceleration_limit=bad))


def test_tilt_about_the_head_keeps_the_head_still_and_its_onset_unfelt():
    rate = math.radians(2.0)
    t = np.arange(0, 30, 0.01)
    # A lateral step with a fast low-pass: the rate limiter switches the roll rate at once.
    motion = _motion(t, fy=np.where(t > 1, 1.0, 0.0))
    head = np.array([0.0, 0.0, -1.0])
    runs = {k: ClassicalWashout(_tilt_only(gain=1.0, lp_omega=5.0, rate_limit=rate, pivot=k), PLATFORM,
                                seat=None).run(motion) for k in (0.0, 1.0)}
    about_head, about_centre = runs[1.0], runs[0.0]
    # The same tilt either way; about the head, the platform's translation holds the head where it
    # was: p + R r = r, to round-off.
    np.testing.assert_array_equal(about_head.pose[:, 3:], about_centre.pose[:, 3:])
    assert about_head.pose[-1, 3] == pytest.approx(-math.asin(1.0 / G), rel=1e-6)
    from platforms.stewart import rotation_matrix

    held = about_head.pose[:, :3] + rotation_matrix(about_head.pose[:, 3:]) @ head
    assert np.abs(held - head).max() < 1e-12
    assert np.abs(about_centre.pose[:, :3]).max() == 0.0
    # Felt at the head: gravity through the tilt alone (f_y = -g sin(phi)), to the felt motion's
    # differences; about the centre, the rate limiter's switches are felt through the 1-m lever arm
    # (1.55 m/s^2: rate / dt x 1 m spread over the two samples of a central difference).
    for trajectory, bound in ((about_head, 1e-6), (about_centre, None)):
        felt = felt_motion(trajectory, tuple(head)).specific_force[:, 1]
        tangential = np.abs(felt + G * np.sin(trajectory.pose[:, 3])).max()
        assert tangential < bound if bound else tangential > 1.0


def test_tilt_pivot_steps_as_it_runs_and_is_checked():
    params = ClassicalParams(tilt=TiltChannel(lp_omega=4.0, acceleration_limit=0.3, pivot=0.6))
    washout = ClassicalWashout(params, platform=PLATFORM)
    motion = _wandering_force(7, 0.02)
    trajectory = _assert_steps_as_it_runs(washout, motion)
    assert washout.limiter.limited_count == 0  # so the poses below are the filter's own
    # The shift is the pivot's share of the head's move: its lateral part is -0.6 sin(roll) x 1 m.
    plain = ClassicalWashout(ClassicalParams(tilt=TiltChannel(lp_omega=4.0, acceleration_limit=0.3)),
                             platform=PLATFORM, seat=None).run(motion).pose
    np.testing.assert_allclose(trajectory.pose[:, 1] - plain[:, 1], -0.6 * np.sin(plain[:, 3]), atol=1e-12)
    for bad in (-0.1, 1.5, float("nan"), True, "head"):
        with pytest.raises(InputError, match="tilt.pivot"):
            ClassicalParams(tilt=TiltChannel(pivot=bad))
    assert ClassicalParams.from_dict(ClassicalParams(tilt=TiltChannel(pivot=0.25)).to_dict()).tilt.pivot == 0.25


def _surge_only(**surge):
    """The surge channel alone at unit gain (no tilt): the pose's x is the channel's position."""
    return ClassicalParams(surge=TranslationalChannel(gain=1.0, **surge), tilt=TiltChannel(gain=0.0))


def test_stiffening_at_a_far_excursion_is_the_linear_tustin_channel():
    # The spring loop is the trapezoidal rule, so at a constant break frequency it must be the
    # Tustin filter of the linear channel, with and without the 1st-order high-pass.
    motion = _wandering_force(11, 0.03)
    for omega_b in (0.0, 0.6):
        shape = dict(hp_omega=1.3, hp_zeta=0.8, hp_omega_b=omega_b)
        linear = ClassicalWashout(_surge_only(**shape), PLATFORM, seat=None).run(motion).pose[:, 0]
        far = ClassicalWashout(_surge_only(**shape, stiffening_excursion=1e9), PLATFORM, seat=None).run(motion).pose[:, 0]
        assert np.abs(linear).max() > 0.05
        # Round-off only (a forward-Euler spring is off by about 1e-3 here): 5e-11 measured.
        assert np.abs(far - linear).max() < 1e-9 * np.abs(linear).max()


def test_stiffening_holds_a_sustained_force_where_the_stiffened_spring_balances_it():
    # Without the 1st-order high-pass a sustained f leaves the offset where the spring balances
    # it: hp_omega^2 (1 + (x / e)^2) x = f, a cubic (f / hp_omega^2 = 0.25 m when linear).
    omega, e, f = 2.0, 0.05, 1.0
    t = np.arange(0, 30, 0.01)
    motion = _motion(t, fx=np.where(t > 1, f, 0.0))
    held = {}
    for excursion in (math.inf, e):
        washout = ClassicalWashout(_surge_only(hp_omega=omega, hp_omega_b=0.0, stiffening_excursion=excursion),
                                   PLATFORM, seat=None)
        washout.run(motion)
        held[excursion] = washout.last_desired_pose[:, 0]
    root = [r.real for r in np.roots([omega**2 / e**2, 0.0, omega**2, -f]) if abs(r.imag) < 1e-12]
    assert held[math.inf][-1] == pytest.approx(f / omega**2, rel=1e-6)
    assert held[e][-1] == pytest.approx(root[0], rel=1e-6) and root[0] < 0.6 * f / omega**2
    # The same small force moves both alike: the stiffening grows as (x / e)^2.
    small = _motion(t, fx=0.02 * np.sin(2.0 * t))
    x = [ClassicalWashout(_surge_only(hp_omega=omega, stiffening_excursion=k), PLATFORM, seat=None).run(small).pose[:, 0]
         for k in (math.inf, e)]
    assert np.abs(x[1] - x[0]).max() < 0.01 * np.abs(x[0]).max()


def test_stiffening_steps_as_it_runs_and_is_checked():
    stiff = TranslationalChannel(hp_omega=0.5, stiffening_excursion=0.04)
    params = ClassicalParams(sway=stiff, heave=TranslationalChannel(hp_omega=0.4, hp_omega_b=0.0,
                                                                    stiffening_excursion=0.03))
    washout = ClassicalWashout(params, platform=PLATFORM)
    _assert_steps_as_it_runs(washout, _wandering_force(13, 0.01))
    assert washout.limiter.limited_count == 0
    for bad in (0.0, -1.0, float("nan"), True, "stiff"):
        with pytest.raises(InputError, match="sway.stiffening_excursion"):
            ClassicalParams(sway=TranslationalChannel(stiffening_excursion=bad))
    for excursion in (0.07, math.inf):
        params = ClassicalParams(heave=TranslationalChannel(stiffening_excursion=excursion))
        assert ClassicalParams.from_dict(params.to_dict()).heave.stiffening_excursion == excursion


def _wandering_rate(seed, scale):
    """15 s of a random-walk angular rate [rad/s] at 1 g."""
    t = np.arange(0, 15, 0.01)
    w = np.cumsum(np.random.default_rng(seed).normal(size=(t.size, 3)), axis=0) * scale
    return HeadMotion(t, np.tile([0.0, 0.0, -G], (t.size, 1)), w)


def _rotation_only(**channel):
    """The three rotational channels alike at unit gain, no tilt, the translations at rest."""
    rotational = RotationalChannel(gain=1.0, **channel)
    return ClassicalParams(roll=rotational, pitch=rotational, yaw=rotational, tilt=TiltChannel(gain=0.0))


def test_rotational_stiffening_at_a_far_excursion_is_the_linear_tustin_channel():
    # The rotational spring takes the rate's step q[k] - q[k-1] as its impulse, the trapezoid of
    # the q' that drives the angle: at a constant break frequency, the Tustin filter of s / (s^2
    # + 2 zeta w s + w^2), with and without the 1st-order high-pass.
    motion = _wandering_rate(17, 0.004)
    for omega_b in (0.0, 0.7):
        shape = dict(hp_omega=1.1, hp_zeta=0.7, hp_omega_b=omega_b)
        linear = ClassicalWashout(_rotation_only(**shape), PLATFORM, seat=None).run(motion).pose[:, 3:]
        far = ClassicalWashout(_rotation_only(**shape, stiffening_excursion=1e9), PLATFORM,
                               seat=None).run(motion).pose[:, 3:]
        assert np.abs(linear).max() > 0.02
        assert np.abs(far - linear).max() < 1e-9 * np.abs(linear).max()


def test_rotational_stiffening_holds_a_steady_angular_acceleration_where_the_spring_balances_it():
    # A rate ramp q = c t drives the angle with q' = c: without the 1st-order high-pass the angle
    # settles where hp_omega^2 (1 + (theta / e)^2) theta = c (c / hp_omega^2 = 0.05 rad linear).
    omega, e, c = 2.0, 0.02, 0.2
    t = np.arange(0, 12, 0.01)
    motion = _motion(t, wz=np.where(t > 1, c * (t - 1), 0.0))
    held = {}
    for excursion in (math.inf, e):
        params = ClassicalParams(yaw=RotationalChannel(gain=1.0, limit=10.0, hp_omega=omega,
                                                       stiffening_excursion=excursion), tilt=TiltChannel(gain=0.0))
        held[excursion] = ClassicalWashout(params, PLATFORM, seat=None).request(motion).poses[:, 5]
    root = [r.real for r in np.roots([omega**2 / e**2, 0.0, omega**2, -c]) if abs(r.imag) < 1e-12]
    assert held[math.inf][-1] == pytest.approx(c / omega**2, rel=1e-6)
    assert held[e][-1] == pytest.approx(root[0], rel=1e-6) and root[0] < 0.5 * c / omega**2


def test_rotational_stiffening_steps_as_it_runs_and_is_checked():
    params = ClassicalParams(roll=RotationalChannel(hp_omega=0.6, hp_omega_b=0.3, stiffening_excursion=0.01),
                             yaw=RotationalChannel(hp_omega=0.4, stiffening_excursion=0.02),
                             heave=TranslationalChannel(hp_omega=0.5, stiffening_excursion=0.03))
    motion = _wandering_rate(19, 0.003)
    motion = HeadMotion(motion.t, _wandering_force(19, 0.01).specific_force, motion.angular_velocity)
    washout = ClassicalWashout(params, platform=PLATFORM)
    trajectory = _assert_steps_as_it_runs(washout, motion)
    assert washout.limiter.limited_count == 0 and np.abs(trajectory.pose[:, 3]).max() > 0.01
    for bad in (0.0, -1.0, float("nan"), True, "stiff", 1e-170):  # 1e-170 divided by zero
        with pytest.raises(InputError, match=r"pitch.stiffening_excursion: expected a value >= 0.0001 \[rad\]"):
            ClassicalParams(pitch=RotationalChannel(stiffening_excursion=bad))
    for excursion in (0.05, math.inf):
        params = ClassicalParams(roll=RotationalChannel(stiffening_excursion=excursion))
        assert ClassicalParams.from_dict(params.to_dict()).roll.stiffening_excursion == excursion


@pytest.mark.parametrize("channel, field, value, match", [
    ("sway", "hp_omega", 1e200, r"sway.hp_omega: expected at most 1000 \[rad/s\], got 1e\+200"),  # overflowed
    ("roll", "hp_omega", 1e200, r"roll.hp_omega: expected at most 1000 \[rad/s\]"),
    ("surge", "hp_omega_b", 1001.0, r"surge.hp_omega_b: expected at most 1000 \[rad/s\]"),
    ("tilt", "lp_omega", 1e200, r"tilt.lp_omega: expected at most 1000 \[rad/s\]"),
    ("sway", "hp_zeta", 1e300, r"sway.hp_zeta: expected at most 100 \[-\]"),  # NaN coefficients, silently
    ("tilt", "lp_zeta", 101.0, r"tilt.lp_zeta: expected at most 100 \[-\]"),
])
def test_filter_constants_beyond_any_washout_are_refused(channel, field, value, match):
    import dataclasses

    default = getattr(ClassicalParams(), channel)
    with pytest.raises(InputError, match=match):
        ClassicalParams(**{channel: dataclasses.replace(default, **{field: value})})
    # At the bounds the discretised filters are finite, and a step stays finite and inside.
    at_bound = 1000.0 if "omega" in field else 100.0
    params = ClassicalParams(**{channel: dataclasses.replace(default, **{field: at_bound})})
    washout = ClassicalWashout(params, platform=PLATFORM)
    t = np.arange(0, 2, 0.01)
    pose = washout.run(_motion(t, fy=np.where(t > 0.5, 2.0, 0.0), wx=np.where(t > 0.5, 0.1, 0.0))).pose
    assert np.isfinite(pose).all()


def test_a_tilt_acceleration_limit_no_step_can_hold_is_refused():
    # 5e-324 rad/s^2 was accepted, and the filter's set-up divided by its limit * dt^2 = 0.
    for bad in (5e-324, 1e-5, 0.0, -1.0, float("nan"), True):
        with pytest.raises(InputError, match=r"tilt.acceleration_limit: expected a value >= 0.0001 \[rad/s\^2\]"):
            ClassicalParams(tilt=TiltChannel(acceleration_limit=bad))
    washout = ClassicalWashout(ClassicalParams(tilt=TiltChannel(acceleration_limit=1e-4)), platform=PLATFORM, dt=0.001)
    t = np.arange(0, 2, 0.001)
    assert np.isfinite(washout.run(_motion(t, fy=np.where(t > 0.5, 2.0, 0.0))).pose).all()


def test_rotation_washes_out(washout):
    t = np.arange(0, 40, 0.01)
    pose = washout.run(_motion(t, wz=np.where(t > 1, 0.2, 0.0))).pose
    assert abs(pose[-1, 5]) < 1e-4 and np.abs(pose[:, 5]).max() > 0.02


def test_sustained_load_goes_to_the_seat(washout):
    t = np.arange(0, 20, 0.01)
    trajectory, seat = washout.run_with_seat(_motion(t, dfz=np.where(t > 1, -G, 0.0)))   # 2 g
    assert seat.load_g[-1] == pytest.approx(2.0, rel=1e-3)
    assert seat.load_g[0] == pytest.approx(1.0)
    span = washout.seat.operating_range()
    trajectory, seat = washout.run_with_seat(_motion(t, dfz=np.where(t > 1, -5 * G, 0.0)))  # 6 g
    assert seat.load_g.max() == pytest.approx(span.max_load_g)  # held within the seat's range


@pytest.mark.parametrize("seat_drive", ["sustained", "residual"])
def test_step_and_run_agree(seat_drive):
    washout = ClassicalWashout(platform=PLATFORM, seat_drive=seat_drive)
    t = np.arange(0, 20, 0.01)
    rng = np.random.default_rng(3)
    f = np.cumsum(rng.normal(size=(t.size, 3)), axis=0) * 0.05
    f[:, 2] -= G
    w = np.cumsum(rng.normal(size=(t.size, 3)), axis=0) * 0.005
    motion = HeadMotion(t, f, w)
    trajectory, seat = washout.run_with_seat(motion)
    washout.reset()
    commands = [washout.step(t[k], f[k], w[k]) for k in range(t.size)]
    np.testing.assert_array_equal(np.array([c.pose for c in commands]), trajectory.pose)
    np.testing.assert_array_equal(np.array([c.seat_load_g for c in commands]), seat.load_g)
    np.testing.assert_allclose(np.array([c.seat_lateral_g for c in commands]), seat.lateral_g, atol=1e-15)


def test_residual_seat_drive_makes_up_what_the_platform_does_not_deliver():
    t = np.arange(0, 20, 0.01)
    dfz = np.where(t > 1, -0.1 * G, 0.0)  # a 1.1-g step, small enough for the platform's stroke
    motion = _motion(t, dfz=dfz)
    # No heave channel: the platform delivers nothing vertical, the seat all of it at once.
    still = ClassicalParams(heave=TranslationalChannel(gain=0.0))
    _, seat = ClassicalWashout(still, platform=PLATFORM, seat_drive="residual").run_with_seat(motion)
    np.testing.assert_allclose(seat.load_g, 1.0 - dfz / G, atol=1e-9)
    # Full heave gain: the platform delivers the onset, so the seat starts near 1 g, while the
    # sustained law starts at 1 g whatever the platform does; both carry the whole 1.1 g once the
    # platform has washed out.
    full = ClassicalParams(heave=TranslationalChannel(gain=1.0, limit=10.0))
    washout = ClassicalWashout(full, platform=PLATFORM, seat_drive="residual")
    trajectory, seat = washout.run_with_seat(motion)
    assert washout.limiter.limited_count == 0
    felt = felt_motion(trajectory, (0.0, 0.0, -1.0))
    delivered = felt.specific_force[:, 2] + G
    onset = (t > 1.02) & (t < 1.1)
    assert np.all(delivered[onset] < -0.06 * G)                      # the platform moves ...
    assert np.abs(seat.load_g[onset] - 1.0).max() < 0.05              # ... so the seat need not
    assert seat.load_g[-1] == pytest.approx(1.1, abs=1e-3)
    # What the two deliver together is the vehicle's force (to the backward differences' lag).
    late = t > 1.5
    np.testing.assert_allclose(delivered[late] - (seat.load_g[late] - 1.0) * G, dfz[late], atol=0.005 * G)


def test_seat_drive_lowers_the_perception_error_on_an_oscillation():
    from cueing import maneuvers
    from cueing.evaluation import evaluate

    motion = maneuvers.load("jsbsim-737-dutch-roll")
    sustained = evaluate(ClassicalWashout(platform=PLATFORM, seat_drive="sustained"), motion)
    residual = evaluate(ClassicalWashout(platform=PLATFORM, seat_drive="residual"), motion,
                        vehicle=sustained.vehicle)
    assert residual.envelope.ok
    # The residual law makes up in the seat what the platform's heave and sway leave out, so the
    # seat channels' error falls most (measured: 3.4 against 18.4) and the total with it (140.5
    # against 155.5); the sustained law feeds the seat the vehicle's low-passed load whatever the
    # platform delivers.
    seat = lambda e: e.cost.channels["seat_left"].contribution + e.cost.channels["seat_right"].contribution
    assert seat(residual) < 0.5 * seat(sustained)
    assert residual.cost.total < sustained.cost.total


def test_unknown_seat_drive_is_an_error():
    with pytest.raises(InputError, match="seat_drive"):
        ClassicalWashout(platform=PLATFORM, seat_drive="all")
    with pytest.raises(InputError, match="seat: expected SustainedForceSeat or None, got str"):
        ClassicalWashout(platform=PLATFORM, seat="yes")


@pytest.mark.parametrize("bad_t", [None, "a", math.nan, [1.0, 2.0], True])
def test_a_bad_time_is_an_error_before_the_sample_is_taken(bad_t):
    # The caller's clock, not the vehicle's data: an error (it once raised a TypeError after the
    # filter had advanced), and the filter's state is as before.
    tried, twin = ClassicalWashout(platform=PLATFORM), ClassicalWashout(platform=PLATFORM)
    for w in (tried, twin):
        w.step(0.0, [2.0, 0.0, -G], [0.0, 0.1, 0.0])
    with pytest.raises(InputError, match=r"t: expected a finite number \[s\], got"):
        tried.step(bad_t, [5.0, 0.0, -G], [0.0, 0.0, 0.0])
    a, b = tried.step(0.01, [2.0, 0.0, -G], [0.0, 0.1, 0.0]), twin.step(0.01, [2.0, 0.0, -G], [0.0, 0.1, 0.0])
    assert np.array_equal(a.pose, b.pose) and a.t == 0.01


def test_missing_samples_are_no_motion(washout):
    washout.reset()
    for k in range(200):
        washout.step(k * 0.01, [3.0, 0.0, -G], [0.0, 0.0, 0.0])
    moving = washout.step(2.0, [3.0, 0.0, -G], [0.0, 0.0, 0.0]).pose
    bad = [washout.step(2.01 + 0.01 * k, [math.nan, 0.0, -G], [0.0, None, 0.0]) for k in range(3000)]
    assert all(not c.valid_input for c in bad)
    assert washout.invalid_samples == 3000
    assert np.isfinite(np.array([c.pose for c in bad])).all()
    assert np.abs(bad[-1].pose).max() < 1e-3 < np.abs(moving).max()  # washed out to neutral


def test_params_round_trip_through_toml(tmp_path):
    params = ClassicalParams(surge=TranslationalChannel(gain=0.7, hp_omega=1.2), tilt=TiltChannel(lp_omega=0.9))
    path = params.to_toml(tmp_path / "classical.toml")
    assert ClassicalParams.from_toml(path) == params
    assert "[surge]" in path.read_text() and "hp_omega = 1.2" in path.read_text()


def test_numpy_numbers_are_taken_as_floats_and_saved(tmp_path):
    # A float32 gain was accepted and to_toml then raised TypeError (not TOML serializable); a
    # float32 excursion, pivot or acceleration limit was refused with its own value in the message.
    f32 = np.float32
    params = ClassicalParams(sway=TranslationalChannel(gain=f32(0.5), stiffening_excursion=f32(0.25)),
                             roll=RotationalChannel(hp_omega=np.int64(2)),
                             tilt=TiltChannel(pivot=f32(0.5), acceleration_limit=f32(1.0)))
    values = (params.sway.gain, params.sway.stiffening_excursion, params.roll.hp_omega, params.tilt.pivot,
              params.tilt.acceleration_limit)
    assert all(type(v) is float for v in values) and values == (0.5, 0.25, 2.0, 0.5, 1.0)
    assert ClassicalParams.from_toml(params.to_toml(tmp_path / "p.toml")) == params
    from cueing.washout.mpc import MPCWeights

    weights = MPCWeights(position=f32(2.0), neck=np.int64(3))
    assert type(weights.position) is float and MPCWeights.from_toml(weights.to_toml(tmp_path / "w.toml")) == weights


@pytest.mark.parametrize("text, message", [
    ("[surge]\nhp_omega = -1.0\n", r"surge.hp_omega: expected a finite value > 0, got -1.0"),
    ("[surge]\nbreak = 1.0\n", r"surge.break: unknown key"),
    ("[wobble]\ngain = 1.0\n", r"wobble: unknown key"),
    ("[tilt]\nangle_limit = 2.0\n", r"tilt.angle_limit: expected below pi/2"),
    # 3 meant as deg/s (user trial): 172 deg/s, no tilt rate limit at all.
    ("[tilt]\nrate_limit = 3\n", r"tilt.rate_limit: expected at most 0.5 rad/s \(28.6 deg/s; .*a value in deg/s\?\), "
                                  r"got 3"),
    ("[tilt\n", r"not valid TOML"),
    # A quoted number or a bool is a typo, not a number (it once built, and step() then raised).
    ('[surge]\ngain = "0.5"\n', r"surge.gain: expected a number, got '0.5'"),
    ("[heave]\nhp_zeta = true\n", r"heave.hp_zeta: expected a number, got True"),
    # TOML's integers have no bound: one no float holds raised OverflowError.
    ("[heave]\nhp_zeta = 1" + "0" * 400 + "\n",
     r"heave.hp_zeta: expected a number a float holds, got an integer of about 401"),
    ("[heave]\nhp_zeta = 1" + "0" * 5000 + "\n", r"not valid TOML \(Exceeds the limit"),
])
def test_bad_parameter_files_name_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        ClassicalParams.from_toml(path)


def test_wrong_timebase_is_an_error(washout):
    t = np.arange(0, 2, 0.02)
    with pytest.raises(InputError, match="motion: expected dt = 0.01 s"):
        washout.run(_motion(t))


_values = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf, -math.inf, 100.0, -100.0, 1e30]))


#: A set of the kind a tune returns: every translational channel stiffening, slow washouts, full
#: gains, the tilt about the head with an acceleration limit.
_STIFF = TranslationalChannel(gain=1.0, hp_omega=0.3, hp_omega_b=0.2, stiffening_excursion=0.02)
_TUNED_KIND = ClassicalParams(surge=_STIFF, sway=_STIFF, heave=_STIFF,
                              tilt=TiltChannel(gain=1.0, lp_omega=4.0, acceleration_limit=1.0, pivot=1.0))


@pytest.mark.parametrize("params", [ClassicalParams(), _TUNED_KIND], ids=["defaults", "tuned-kind"])
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(samples=st.lists(st.tuples(*[_values] * 6), min_size=2, max_size=60), repeat=st.integers(1, 40),
       jitter=st.floats(0.0, 0.02))
def test_whatever_arrives_the_legs_stay_inside(params, samples, repeat, jitter):
    washout = ClassicalWashout(params, platform=PLATFORM)
    rng = np.random.default_rng(0)
    poses = []
    for k, sample in enumerate(samples * repeat):
        # Time stamps with jitter (even going backwards): each call is one filter step.
        poses.append(washout.step(k * 0.01 + jitter * rng.uniform(-1, 1), sample[:3], sample[3:]).pose)
    poses = np.array([np.zeros(6), np.zeros(6)] + poses)  # from neutral at rest
    report = PLATFORM.check(PoseTrajectory(np.arange(len(poses)) * 0.01, poses))
    assert report.ok, report.violations[:3]


@pytest.mark.parametrize("params", [ClassicalParams(), _TUNED_KIND], ids=["defaults", "tuned-kind"])
@pytest.mark.parametrize("platform_name", ["hexapod-1.2m", "hexapod-24in"])
def test_violent_steps_stay_inside(platform_name, params):
    platform = load_platform(platform_name)
    washout = ClassicalWashout(params, platform=platform)
    t = np.arange(0, 20, 0.01)
    steps = np.where((t > 1) & (t < 6), 100.0, 0.0)
    motion = HeadMotion(t, np.column_stack([steps, -steps, steps - G]), np.column_stack([steps / 10] * 3))
    trajectory = washout.run(motion)
    assert platform.check(trajectory).ok
    assert washout.limiter.last_run.limited.any()  # it was the limiter that held it


@pytest.mark.parametrize("bad_force, bad_rates", [
    ([0.0, 1e300, -G], [0.0, 0.0, 0.0]),       # finite, absurd: held the tilt at its limit for 466 s
    ([1e3, 0.0, -G], [0.0, 0.0, 0.0]),         # 102 g
    ([0.0, 0.0, -60.0 * G], [0.0, 0.0, 0.0]),
    ([0.0, 0.0, -G], [0.0, -1e6, 0.0]),
    ([0.0, 0.0, -G], [0.0, 0.0, 51.0]),        # rad/s
    ([10**400, 0.0, -G], [0.0, 0.0, 0.0]),     # an int no float holds
    # "No data" markers: abs() of NumPy's most negative integers overflowed and passed them
    (np.array([0, np.iinfo(np.int32).min, -10], dtype=np.int32), [0.0, 0.0, 0.0]),
    ([0.0, 0.0, -G], np.array([np.iinfo(np.int64).min, 0, 0], dtype=np.int64)),
    (["0", "1", "-9.8"], [0.0, 0.0, 0.0]),     # text: a TypeError from abs()
    ([0.0, 0.0, -G], "123"),
    (b"abc", [0.0, 0.0, 0.0]),                 # bytes were read as (97, 98, 99)
    ([True, 0.0, -G], [0.0, 0.0, 0.0]),
    ([0.0, 0.0, -G], {0.0, 1.0, 2.0}),         # a set has no order
])
def test_a_sample_beyond_the_plausible_is_no_motion(bad_force, bad_rates):
    # A glitch in an otherwise still input: rejected like a NaN, so the filter goes on exactly as
    # one given rest there (not knocked off neutral for seconds or minutes).
    glitched, clean = ClassicalWashout(platform=PLATFORM), ClassicalWashout(platform=PLATFORM)
    for k in range(400):
        f, w = ([2.0, -1.0, -G], [0.0, 0.0, 0.05]) if k < 100 else ([0.0, 0.0, -G], [0.0, 0.0, 0.0])
        a = glitched.step(k * 0.01, bad_force if k == 150 else f, bad_rates if k == 150 else w)
        b = clean.step(k * 0.01, f, w)
        assert a.valid_input == (k != 150) and b.valid_input
        assert np.array_equal(a.pose, b.pose) and a.seat_load_g == b.seat_load_g
        assert a.seat_lateral_g == b.seat_lateral_g
    assert glitched.invalid_samples == 1


def test_the_samples_run_rejects_are_those_step_rejects():
    # implausible_samples has a whole-array shortcut for the usual case of none; at the limit itself
    # a sample is plausible, beyond it (on any component) it is not, as vehicle_sample decides.
    from cueing.motion import MAX_ANGULAR_VELOCITY, MAX_SPECIFIC_FORCE
    from cueing.washout.classical import implausible_samples, vehicle_sample

    t = np.arange(0.0, 0.1, 0.01)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    w = np.zeros((t.size, 3))
    f[1, 0], f[2, 1], f[3, 2] = MAX_SPECIFIC_FORCE, -MAX_SPECIFIC_FORCE, np.nextafter(-MAX_SPECIFIC_FORCE, -np.inf)
    w[4, 2], w[5, 1] = -MAX_ANGULAR_VELOCITY, np.nextafter(MAX_ANGULAR_VELOCITY, np.inf)
    f[6, 0] = 1e300
    for k in (slice(None), slice(0, 3)):  # some beyond; none beyond (at the limits only)
        motion = HeadMotion(t[k], f[k], w[k])
        expected = [vehicle_sample(fk, wk) is None for fk, wk in zip(f[k], w[k])]
        assert implausible_samples(motion).tolist() == expected
    assert expected == [False] * 3 and implausible_samples(HeadMotion(t, f, w)).tolist() == [
        False, False, False, True, False, True, True, False, False, False]


def test_run_takes_a_sample_beyond_the_plausible_as_step_does():
    # A HeadMotion may hold any finite size (a platform's felt motion off its envelope can be
    # absurd); run takes what step rejects as rest, so both give the same commands and seat.
    t = np.arange(0.0, 3.0, 0.01)
    motion = _motion(t, fx=np.where(t > 0.5, 2.0, 0.0), fy=np.where(np.arange(t.size) == 80, 60.0 * G, 0.0),
                     wz=np.where(np.arange(t.size) == 120, 51.0, 0.1))
    rest, rates, alpha = (a.copy() for a in (motion.specific_force, motion.angular_velocity,
                                             motion.angular_acceleration))
    rest[[80, 120]] = (0.0, 0.0, -G)  # the whole sample, as step takes it
    rates[[80, 120]] = 0.0
    alpha[[80, 120]] = 0.0
    washout = ClassicalWashout(platform=PLATFORM)
    trajectory, seat = washout.run_with_seat(motion)
    assert washout.invalid_samples == 2  # counted as step counts them
    clean, clean_seat = washout.run_with_seat(HeadMotion(t, rest, rates, alpha))
    assert washout.invalid_samples == 0
    assert np.array_equal(trajectory.pose, clean.pose) and np.array_equal(seat.lateral_g, clean_seat.lateral_g)
    washout.reset()
    commands = [washout.step(tk, f, w) for tk, f, w in zip(t, motion.specific_force, motion.angular_velocity)]
    assert np.array_equal(np.array([c.pose for c in commands]), trajectory.pose)
    assert np.array_equal(np.array([c.seat_lateral_g for c in commands]), seat.lateral_g)
    assert washout.invalid_samples == 2


@pytest.mark.parametrize("params", [ClassicalParams(), _TUNED_KIND], ids=["defaults", "tuned-kind"])
def test_a_force_beyond_one_g_tilts_as_one_g(params):
    # The tilt's input is clipped at 1 g (no tilt gives more): a 20-g and a 40-g spike (within
    # the plausible 50 g) ask the same of every channel (both beyond the translational input
    # limits), so the poses are the same, in step and in run. The roll is the tilt's response to a 1-g input
    # for one sample: at most dt omega / e rad, the peak of a critically damped low-pass's impulse
    # response (0.32 deg for the defaults; without the clip the 40-g spike rolled them 4.3 deg).
    t = np.arange(0.0, 6.0, 0.01)
    poses = []
    for g_spike in (20.0, 40.0):
        fy = np.where(np.arange(t.size) == 100, g_spike * G, 0.0)
        motion = _motion(t, fy=fy)
        washout = ClassicalWashout(params, platform=PLATFORM)
        run = washout.run(motion).pose
        washout.reset()
        stepped = np.array([washout.step(tk, f, w).pose for tk, f, w in
                            zip(t, motion.specific_force, motion.angular_velocity)])
        assert np.array_equal(run, stepped)
        poses.append(run)
    assert np.array_equal(poses[0], poses[1])
    tilt = params.tilt
    assert tilt.lp_zeta == 1.0
    assert np.abs(poses[1][:, 3]).max() < 1.001 * 0.01 * tilt.lp_omega / math.e
    assert np.abs(np.degrees(poses[1][t >= 5.0, 3])).max() < 0.02


def _switched_mid_motion(old, make_new, continue_motion):
    """Poses of ``old`` pushed for 3 s (0.3 g of surge and 0.4 g of sway), then of the filter
    ``make_new(old, continue_motion)`` for 3 s more on the same push, from neutral at rest."""
    f, w = (3.0, 4.0, -STANDARD_GRAVITY), (0.0, 0.0, 0.0)
    poses = [old.step(k * 0.01, f, w).pose for k in range(300)]
    new = make_new(old, continue_motion)
    poses += [new.step(k * 0.01, f, w).pose for k in range(300, 600)]
    assert np.abs(PLATFORM.leg_lengths(poses[299]) - PLATFORM.neutral_legs).max() > 0.05  # out at the switch
    return PLATFORM.check(PoseTrajectory(0.01 * np.arange(600), np.array(poses)), from_rest=True)


def _mpc(**kw):
    from cueing.washout.mpc import MPCWashout
    return MPCWashout(platform=PLATFORM, dt=0.01, time_limit=1.0, **kw)


def _to_mpc(old, continue_motion):
    new = _mpc()
    if continue_motion:
        new.limiter.take_over(old.limiter)
        new.reset()
    return new


@pytest.mark.parametrize("old, make_new", [
    (lambda: ClassicalWashout(platform=PLATFORM), lambda w, c: w.with_params(ClassicalParams(), continue_motion=c)),
    (lambda: _mpc(), lambda w, c: w.with_weights(w.weights, continue_motion=c)),
    (lambda: ClassicalWashout(platform=PLATFORM), _to_mpc),
], ids=["classical with_params", "mpc with_weights", "classical to mpc"])
def test_a_filter_switched_to_mid_motion_continues_from_where_the_platform_is(old, make_new):
    # A new filter's limiter is at neutral at rest: switched to while the platform is out and
    # moving, its first command asked for a jump back (33 times the leg speed limit, 239 times the
    # acceleration limit). Taking over the old limiter's state, its commands brake from there.
    jumped = _switched_mid_motion(old(), make_new, continue_motion=False)
    assert not jumped.ok and all(2.99 <= v.start <= 3.05 for v in jumped.violations)  # at the switch
    report = _switched_mid_motion(old(), make_new, continue_motion=True)
    assert report.ok, report.violations[:3]


def test_take_over_needs_the_same_platform_and_dt():
    limiter = ClassicalWashout(platform=PLATFORM).limiter
    others = (ClassicalWashout(platform="hexapod-24in"), ClassicalWashout(platform=PLATFORM, dt=0.005))
    for other in (w.limiter for w in others):
        with pytest.raises(InputError, match=r"other: expected the limiter of a filter on the same platform at the same"):
            limiter.take_over(other)
    with pytest.raises(InputError, match=r"other: expected a SafetyLimiter, got ClassicalWashout"):
        limiter.take_over(ClassicalWashout(platform=PLATFORM))
    from cueing.washout.limiter import SafetyLimiter
    with pytest.raises(InputError, match=r"the same dt and margin .*got one on hexapod-1.2m at 0.01 s, 0.01 m"):
        limiter.take_over(SafetyLimiter(PLATFORM, 0.01, margin=0.01))


@pytest.mark.parametrize("kind", ["classical", "mpc"])
def test_a_reset_mid_motion_brakes_back_to_neutral_and_a_run_leaves_the_platform_where_it_was(kind):
    # The filter's reset is not the platform's: out at 0.16 m and moving, the commands after a
    # reset must brake back to neutral within the limits (the limiter restarting at neutral made
    # a one-sample jump of 0.165 m, 16.5 m/s). A whole-maneuver run on the same filter starts from
    # neutral and hands the limiter back its state.
    from cueing.washout.mpc import MPCWashout

    # The MPC without a time budget: at a load average of 4 the default 3 ms ran out and the
    # fallbacks changed the plan (the seat's residual below read 1.15 g).
    washout = (ClassicalWashout(platform=PLATFORM, dt=0.01) if kind == "classical"
               else MPCWashout(platform=PLATFORM, dt=0.01, time_limit=1.0))
    poses, lateral = [], []
    for k in range(800):
        if k == 150:
            washout.run(HeadMotion.at_rest(np.arange(0.0, 1.0, 0.01)))
            washout.reset()
        f = (0.0, 2.0 * STANDARD_GRAVITY if 10 <= k < 150 else 0.0, -STANDARD_GRAVITY)
        command = washout.step(k * 0.01, f, (0.0, 0.0, 0.0))
        poses.append(command.pose)
        lateral.append(command.seat_lateral_g)
    poses = np.array(poses)
    # The seat after the reset: no jump read from neutral (the residual drive read a 0.16-m one:
    # -239 g of lateral force asked, a 3.1-g load). 0.89 g is the residual of the platform's tilt
    # (felt, and no longer asked for), while it brakes back.
    assert np.abs(lateral[150:160]).max() < 1.0
    assert np.abs(PLATFORM.leg_lengths(poses[149]) - PLATFORM.neutral_legs).max() > 0.05  # far out
    report = PLATFORM.check(PoseTrajectory(0.01 * np.arange(802), np.vstack([np.zeros((2, 6)), poses])))
    assert report.ok, report.violations[:3]
    # Back to neutral (the classical's within 2 s, to the bit; the MPC, whose plan starts where
    # the limiter says the platform is, washes out slower: legs within 2 cm after 6.5 s).
    assert np.abs(PLATFORM.leg_lengths(poses[-1]) - PLATFORM.neutral_legs).max() < 0.03


def test_a_filters_platform_argument_is_named_platform_in_its_errors():
    # They named load_platform's own argument, name_or_path, which the caller never typed.
    from cueing.evaluation import evaluate
    from cueing.washout.mpc import MPCWashout, MPCWeights

    with pytest.raises(InputError, match=r"^platform: expected a StewartPlatform, a platform name or a file path, "
                                         r"got MPCWeights"):
        MPCWashout(MPCWeights())
    with pytest.raises(InputError, match=r"^platform: expected a built-in platform \[.*\] or a \.toml path, got 'nope'"):
        ClassicalWashout(platform="nope")
    with pytest.raises(InputError, match=r"^platform: expected a StewartPlatform"):
        evaluate(ClassicalWashout(platform=PLATFORM), "seed-canal-impulse", platform=3)
