"""felt_motion: specific force and angular motion at the head from a platform pose trajectory.

References are analytic solutions (static tilt, surge sinusoid, rotation about the head, constant
yaw rate and yaw acceleration) and an independent finite-difference computation of the rigid-body
kinematics (head position in the base frame differenced twice; angular velocity from R^T dR/dt).
"""

import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError
from cueing.felt_motion import euler_rates, felt_at_head, felt_motion, felt_sample
from platforms.stewart import rotation_matrix
from platforms.trajectory import PoseTrajectory

G = STANDARD_GRAVITY
GRAVITY_BASE = np.array([0.0, 0.0, G])  # z down: gravity points along +z
EXACT = dict(rtol=0, atol=1e-12)


def _static(pose, n=5, dt=0.01):
    t = dt * np.arange(n)
    return PoseTrajectory(t, np.tile(np.asarray(pose, float), (n, 1)), np.zeros((n, 6)), np.zeros((n, 6)))


class RandomMotion:
    """Sum-of-sinusoids pose in all six axes with analytic first and second derivatives."""

    def __init__(self, seed=4):
        rng = np.random.default_rng(seed)
        k = 3  # sinusoids per axis
        # Large angles on purpose (seed 4 reaches 0.46 rad roll, 0.63 rad pitch, 0.98 rad yaw).
        scale = np.array([0.3, 0.3, 0.2, 0.3, 0.3, 0.5])
        self.amp = scale[:, None] * rng.uniform(0.2, 1.0, (6, k))
        self.w = rng.uniform(0.5, 6.0, (6, k))
        self.phase = rng.uniform(0, 2 * np.pi, (6, k))

    def __call__(self, t, order=0):
        t = np.asarray(t, float)[:, None, None]
        arg = self.w * t + self.phase
        terms = {0: np.sin(arg), 1: self.w * np.cos(arg), 2: -self.w**2 * np.sin(arg)}[order]
        return (self.amp * terms).sum(axis=-1)

    def trajectory(self, t):
        return PoseTrajectory(t, self(t), self(t, 1), self(t, 2))


def test_neutral_at_rest_is_one_g_upward_and_no_rotation():
    m = felt_motion(_static(np.zeros(6)), (0.3, -0.2, -1.0))
    assert isinstance(m, HeadMotion)
    np.testing.assert_array_equal(m.specific_force, np.tile([0.0, 0.0, -G], (5, 1)))
    np.testing.assert_array_equal(m.angular_velocity, 0.0)
    np.testing.assert_array_equal(m.angular_acceleration, 0.0)
    assert m.dt == pytest.approx(0.01)


@pytest.mark.parametrize("phi", [0.1, -0.3, 1.2, 3.0])
def test_static_roll_tilts_gravity_into_y(phi):
    # Right wing down (phi > 0): gravity has a +y component in head axes, f = -g_head has -y.
    m = felt_motion(_static([0, 0, 0, phi, 0, 0]), (0, 0, -1.0))
    np.testing.assert_allclose(m.specific_force, np.tile([0, -G * np.sin(phi), -G * np.cos(phi)], (5, 1)), **EXACT)


@pytest.mark.parametrize("theta", [0.1, -0.25, 1.0])
def test_static_pitch_nose_up_gives_forward_specific_force(theta):
    # theta > 0 is nose up (Ry(theta) takes x forward to (cos, 0, -sin): -z is up). Gravity then
    # has a -x (backward) component in head axes, so f = -g_head points forward: f_x = +g sin(theta),
    # the tilt-coordination cue of a forward acceleration (pushed back into the seat).
    m = felt_motion(_static([0, 0, 0, 0, theta, 0]), (0, 0, -1.0))
    np.testing.assert_allclose(m.specific_force, np.tile([G * np.sin(theta), 0, -G * np.cos(theta)], (5, 1)), **EXACT)


def test_static_combined_tilt_is_exact_and_independent_of_yaw_and_translation():
    # f = g (sin th, -sin ph cos th, -cos ph cos th) for ZYX; an XYZ order or R instead of R^T fails.
    phi, theta = 0.7, -0.5
    expected = G * np.array([np.sin(theta), -np.sin(phi) * np.cos(theta), -np.cos(phi) * np.cos(theta)])
    for yaw, xyz in [(0.0, (0, 0, 0)), (2.0, (0.1, -0.2, 0.05)), (-1.0, (0, 0, -0.3))]:
        m = felt_motion(_static([*xyz, phi, theta, yaw]), (0.5, 0.4, -1.1))
        np.testing.assert_allclose(m.specific_force, np.tile(expected, (5, 1)), **EXACT)
        np.testing.assert_allclose(np.linalg.norm(m.specific_force, axis=1), G, rtol=1e-14)


def test_roll_sinusoid_about_the_head_has_no_translation_term():
    # Head at the platform origin, zero translation: f = R^T (-g_base) only, omega = (phi', 0, 0).
    t = np.arange(0, 4, 0.01)
    A, w = 0.4, 2.5
    phi, dphi, ddphi = A * np.sin(w * t), A * w * np.cos(w * t), -A * w**2 * np.sin(w * t)
    z = np.zeros_like(t)
    pose = np.column_stack([z, z, z, phi, z, z])
    traj = PoseTrajectory(t, pose, np.column_stack([z, z, z, dphi, z, z]), np.column_stack([z, z, z, ddphi, z, z]))
    m = felt_motion(traj, (0, 0, 0))
    np.testing.assert_allclose(m.specific_force, np.column_stack([z, -G * np.sin(phi), -G * np.cos(phi)]), **EXACT)
    np.testing.assert_allclose(m.angular_velocity, np.column_stack([dphi, z, z]), **EXACT)
    np.testing.assert_allclose(m.angular_acceleration, np.column_stack([ddphi, z, z]), **EXACT)


def test_roll_about_an_axis_through_an_offset_head_cancels_the_lever_arm():
    # Head 1 m above the platform origin; the platform translates so that the head stays put in
    # the base frame: p = r_h - Rx(phi) r_h = (0, -sin phi, cos phi - 1). The head only rotates,
    # so f = R^T (-g_base) exactly, although p'' and the lever-arm terms are each large.
    t = np.arange(0, 4, 0.01)
    A, w = 0.6, 3.0
    phi, dphi, ddphi = A * np.sin(w * t), A * w * np.cos(w * t), -A * w**2 * np.sin(w * t)
    s, c = np.sin(phi), np.cos(phi)
    z = np.zeros_like(t)
    pose = np.column_stack([z, -s, c - 1, phi, z, z])
    vel = np.column_stack([z, -c * dphi, -s * dphi, dphi, z, z])
    acc = np.column_stack([z, -(c * ddphi - s * dphi**2), -(s * ddphi + c * dphi**2), ddphi, z, z])
    m = felt_motion(PoseTrajectory(t, pose, vel, acc), (0, 0, -1.0))
    np.testing.assert_allclose(m.specific_force, np.column_stack([z, -G * s, -G * c]), rtol=0, atol=1e-12)
    # The same rotation with the head left at the origin does feel the translation.
    off = felt_motion(PoseTrajectory(t, pose, vel, acc), (0, 0, 0))
    assert np.abs(off.specific_force - m.specific_force).max() > 1.0


def test_constant_yaw_rate_gives_centripetal_term_at_offset_head():
    # Head 1 m ahead of the yaw axis, yaw rate W: the head accelerates toward the axis (-x in head
    # axes) by W^2 * 1 m, and f = a - g has f_x = -W^2, f_y = 0, f_z = -g.
    W, t = 1.5, np.arange(0, 3, 0.01)
    z = np.zeros_like(t)
    traj = PoseTrajectory(t, np.column_stack([z, z, z, z, z, W * t]), np.column_stack([z, z, z, z, z, W + z]),
                          np.zeros((t.size, 6)))
    m = felt_motion(traj, (1.0, 0, 0))
    np.testing.assert_allclose(m.specific_force, np.tile([-W**2, 0, -G], (t.size, 1)), **EXACT)
    np.testing.assert_allclose(m.angular_velocity, np.tile([0, 0, W], (t.size, 1)), **EXACT)
    np.testing.assert_allclose(m.angular_acceleration, 0.0, **EXACT)
    # Head on the axis: nothing but gravity.
    m0 = felt_motion(traj, (0, 0, -1.0))
    np.testing.assert_allclose(m0.specific_force, np.tile([0, 0, -G], (t.size, 1)), **EXACT)


def test_yaw_acceleration_gives_tangential_term_at_offset_head():
    # yaw = a t^2 / 2, head at (1, 0, 0): tangential alpha x r = (0, a, 0), centripetal -(a t)^2 x.
    a, t = 0.8, np.arange(0, 3, 0.01)
    z = np.zeros_like(t)
    traj = PoseTrajectory(t, np.column_stack([z, z, z, z, z, 0.5 * a * t**2]),
                          np.column_stack([z, z, z, z, z, a * t]), np.column_stack([z, z, z, z, z, a + z]))
    m = felt_motion(traj, (1.0, 0, 0))
    np.testing.assert_allclose(m.specific_force, np.column_stack([-(a * t) ** 2, a + z, -G + z]), **EXACT)
    np.testing.assert_allclose(m.angular_acceleration, np.tile([0, 0, a], (t.size, 1)), **EXACT)


def test_surge_sinusoid_exact_with_analytic_derivatives():
    A, w = 0.2, 2 * np.pi * 0.5
    t = np.arange(0, 4, 0.01)
    pose = np.zeros((t.size, 6))
    vel = np.zeros((t.size, 6))
    acc = np.zeros((t.size, 6))
    pose[:, 0], vel[:, 0], acc[:, 0] = A * np.sin(w * t), A * w * np.cos(w * t), -A * w**2 * np.sin(w * t)
    m = felt_motion(PoseTrajectory(t, pose, vel, acc), (0.3, 0.1, -1.0))
    expected = np.zeros((t.size, 3))
    expected[:, 0], expected[:, 2] = -A * w**2 * np.sin(w * t), -G
    np.testing.assert_allclose(m.specific_force, expected, **EXACT)
    np.testing.assert_array_equal(m.angular_velocity, 0.0)

    # The same pose with numpy.gradient-derived derivatives (PoseTrajectory's default): gradient of
    # gradient is a 2-dt central second difference, which scales a sinusoid's acceleration by
    # (sin(w dt) / (w dt))^2, a relative error ~ (w dt)^2 / 3 = 3.3e-4, i.e. 6.5e-4 m/s^2 on the
    # amplitude A w^2 = 1.97 m/s^2. The one-sided end samples are left out.
    m_fd = felt_motion(PoseTrajectory(t, pose), (0.3, 0.1, -1.0))
    np.testing.assert_allclose(m_fd.specific_force[2:-2], expected[2:-2], rtol=0, atol=1e-3)
    scale = (np.sin(w * 0.01) / (w * 0.01)) ** 2
    np.testing.assert_allclose(m_fd.specific_force[2:-2, 0], scale * expected[2:-2, 0], rtol=0, atol=1e-9)


def _reference(motion, t, head, h=1e-4):
    """Independent reference: finite differences of the head's base-frame position and of R."""
    def head_in_base(tt):
        pose = motion(tt)
        return pose[:, :3] + np.einsum("tij,j->ti", rotation_matrix(pose[:, 3:]), head)

    R = rotation_matrix(motion(t)[:, 3:])
    a = (head_in_base(t + h) - 2 * head_in_base(t) + head_in_base(t - h)) / h**2
    f = np.einsum("tji,tj->ti", R, a - GRAVITY_BASE)
    dR = (rotation_matrix(motion(t + h)[:, 3:]) - rotation_matrix(motion(t - h)[:, 3:])) / (2 * h)
    S = np.einsum("tji,tjk->tik", R, dR)  # R^T R' = [omega]x in body axes
    omega = np.column_stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]])
    return f, omega, S


def test_random_large_motion_matches_independent_finite_difference_kinematics():
    motion = RandomMotion()
    t = np.arange(0, 5, 0.05)
    head = np.array([0.4, -0.3, -1.1])
    m = felt_motion(motion.trajectory(t), head)
    f_ref, omega_ref, S = _reference(motion, t, head)
    # The motion is large (tilts well beyond small-angle, rotation-induced terms of several m/s^2)
    assert np.abs(motion(t)[:, 3:5]).max() > 0.5
    assert np.abs(m.specific_force[:, :2]).max() > 5.0
    # h = 1e-4 s central differences: truncation ~ h^2/12 * |d^4 x/dt^4| (observed 2e-6 m/s^2 and
    # 2.5e-7 rad/s, scaling as h^2 from h = 1e-3), round-off ~ eps * |x| / h^2 ~ 1e-8;
    # tolerance 1e-5 m/s^2 and 1e-6 rad/s.
    np.testing.assert_allclose(m.specific_force, f_ref, rtol=0, atol=1e-5)
    np.testing.assert_allclose(m.angular_velocity, omega_ref, rtol=0, atol=1e-6)
    # R^T R' is skew-symmetric (sanity of the reference itself).
    np.testing.assert_allclose(S + np.transpose(S, (0, 2, 1)), 0.0, atol=1e-6)


def test_one_sample_on_floats_matches_the_independent_kinematics():
    """felt_sample (the real-time path) against the same finite-difference reference, sample by sample."""
    motion = RandomMotion(seed=7)
    t = np.arange(0, 5, 0.05)
    head = np.array([0.4, -0.3, -1.1])
    f_ref, omega_ref, _ = _reference(motion, t, head)
    pose, velocity, acceleration = motion(t), motion(t, 1), motion(t, 2)
    for k in range(t.size):
        f, omega = felt_sample(pose[k].tolist(), velocity[k].tolist(), acceleration[k].tolist(), head.tolist())
        np.testing.assert_allclose(f, f_ref[k], rtol=0, atol=1e-5)
        np.testing.assert_allclose(omega, omega_ref[k], rtol=0, atol=1e-6)
    # And the whole-run path's arithmetic (the same doubles where math's and NumPy's sines agree,
    # as they do here; a SIMD sine may differ by an ulp).
    f_run, omega_run, _ = felt_at_head(pose, velocity, acceleration, head)
    samples = [felt_sample(pose[k].tolist(), velocity[k].tolist(), acceleration[k].tolist(), head.tolist())
               for k in range(t.size)]
    np.testing.assert_allclose([s[0] for s in samples], f_run, rtol=0, atol=1e-12)
    np.testing.assert_allclose([s[1] for s in samples], omega_run, rtol=0, atol=1e-12)


def test_angular_acceleration_is_the_time_derivative_of_angular_velocity():
    motion = RandomMotion(seed=11)
    t = np.arange(0, 5, 0.05)
    h = 1e-4
    head = (0, 0, -1.0)
    m = felt_motion(motion.trajectory(t), head)
    w_plus = felt_motion(motion.trajectory(t + h), head).angular_velocity
    w_minus = felt_motion(motion.trajectory(t - h), head).angular_velocity
    # Central difference with h = 1e-4 s: error ~ h^2/6 |omega'''| ~ 1e-8 rad/s^2.
    np.testing.assert_allclose(m.angular_acceleration, (w_plus - w_minus) / (2 * h), rtol=0, atol=1e-6)
    assert np.abs(m.angular_acceleration).max() > 1.0  # not trivially zero


def test_euler_rates_inverts_the_angular_velocity_map():
    motion = RandomMotion(seed=7)
    t = np.arange(0, 5, 0.05)
    traj = motion.trajectory(t)
    m = felt_motion(traj, (0, 0, 0))
    np.testing.assert_allclose(euler_rates(traj.pose[:, 3:], m.angular_velocity), traj.velocity[:, 3:],
                               rtol=0, atol=1e-12)
    # Body rates differ from Euler rates at large angles (the map is not the identity).
    assert np.abs(m.angular_velocity - traj.velocity[:, 3:]).max() > 0.1


@pytest.mark.parametrize("head, message", [
    ((0, 0), r"head_position: expected shape \(3,\), got \(2,\)"),
    ([[0, 0, -1]], r"head_position: expected shape \(3,\), got \(1, 3\)"),
    ((0, np.nan, -1), r"head_position: expected finite values"),
    ((0, np.inf, -1), r"head_position: expected finite values"),
    ("up", r"head_position: expected a 3-vector"),
    # Millimetres for metres; 1e308 m, which the washouts took (the seat was asked for 2e306 g).
    ((0, 0, -1000), r"head_position: expected a head within 5 m of the platform frame's origin \(in metres"),
    ((0, 0, 1e308), r"head_position: expected a head within 5 m"),
])
def test_bad_head_position_names_the_argument(head, message):
    from cueing.washout import ClassicalWashout
    from cueing.washout.mpc import MPCWashout

    with pytest.raises(InputError, match=message):
        felt_motion(_static(np.zeros(6)), head)
    for washout in (ClassicalWashout, MPCWashout):  # the filters check it as felt_motion does
        with pytest.raises(InputError, match=message):
            washout(platform="hexapod-1.2m", head_position=head)


@pytest.mark.parametrize("trajectory", [np.zeros((5, 6)), None, HeadMotion.at_rest(np.arange(5) * 0.1)])
def test_bad_trajectory_names_the_argument(trajectory):
    with pytest.raises(InputError, match=r"trajectory: expected a PoseTrajectory, got"):
        felt_motion(trajectory, (0, 0, -1.0))


def test_head_position_is_required():
    with pytest.raises(TypeError):
        felt_motion(_static(np.zeros(6)))


@pytest.mark.parametrize("angles, rates, message", [
    (np.zeros((4, 2)), np.zeros((4, 3)), r"angles: expected shape \(T, 3\)"),
    (np.zeros((4, 3)), np.zeros((5, 3)), r"angular_velocity: expected shape \(4, 3\), got \(5, 3\)"),
    (np.full((4, 3), np.nan), np.zeros((4, 3)), r"angles: expected finite values"),
    (np.tile([0, np.pi / 2, 0], (4, 1)), np.zeros((4, 3)), r"angles: expected pitch away from \+-90 deg"),
])
def test_euler_rates_bad_input_names_the_argument(angles, rates, message):
    with pytest.raises(InputError, match=message):
        euler_rates(angles, rates)
