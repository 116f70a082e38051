"""Stewart platform kinematics and envelope check (platforms.stewart, platforms.trajectory).

The platform under test is built here from the table of literature.md section 5 (converted to
project axes in the test, independently of platforms.loading), so these tests do not trust the
data files; tests/test_platform_files.py checks the files against the same table.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from platforms import load_platform
from platforms.errors import InputError, SolverError
from platforms.stewart import StewartPlatform, rotation_matrix
from platforms.trajectory import PoseTrajectory

# literature.md section 5, source frame: x forward, y left, z up from the base joint plane.
BASE_XY = [(-0.4633, 1.0525), (-0.6798, 0.9275), (-0.6798, -0.9275),
           (-0.4633, -1.0525), (1.1432, -0.1250), (1.1432, 0.1250)]
PLAT_XY = [(0.2361, 0.6590), (-0.6888, 0.1250), (-0.6888, -0.1250),
           (0.2361, -0.6590), (0.4526, -0.5340), (0.4526, 0.5340)]
HEIGHT = 0.9055


def project(xy):
    """Source (x, y) in a z = 0 plane -> project axes (x, -y, 0)."""
    return np.array([[x, -y, 0.0] for x, y in xy])


GEOMETRY = dict(name="test-hexapod", base_joints=project(BASE_XY), platform_joints=project(PLAT_XY),
                neutral_position=np.array([0.0, 0.0, -HEIGHT]), leg_min=1.045, leg_max=1.375,
                leg_speed_max=0.5, leg_accel_max=6.9)

# A box of poses well inside the workspace of the 1.2 m hexapod (about 1/4 of its excursions).
BOX = np.array([0.06, 0.06, 0.05, 0.06, 0.06, 0.08])


@pytest.fixture(scope="module")
def hexapod() -> StewartPlatform:
    return StewartPlatform(**GEOMETRY)


def direct_rotation(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def direct_leg_lengths(pose):
    """One leg at a time, straight from the definition."""
    R = direct_rotation(*pose[3:])
    o = GEOMETRY["neutral_position"] + pose[:3]
    return np.array([np.linalg.norm(o + R @ p - b)
                     for b, p in zip(GEOMETRY["base_joints"], GEOMETRY["platform_joints"])])


def random_poses(n, seed, scale=1.0):
    return np.random.default_rng(seed).uniform(-1, 1, (n, 6)) * BOX * scale


# ----------------------------------------------------------------------------- geometry

def test_neutral_legs_and_attributes(hexapod):
    assert hexapod.neutral_legs.shape == (6,)
    np.testing.assert_allclose(hexapod.neutral_legs, 1.21, atol=1e-3)
    np.testing.assert_allclose(hexapod.leg_lengths(np.zeros(6)), hexapod.neutral_legs, atol=1e-15)
    assert hexapod.stroke == pytest.approx(0.33)
    # the platform is above the base (z down): moving it up (negative z) lengthens every leg
    assert np.all(hexapod.leg_lengths([0, 0, -0.01, 0, 0, 0]) > hexapod.neutral_legs)


def test_rotation_convention():
    angles = np.array([0.3, -0.2, 1.1])
    expected = Rotation.from_euler("ZYX", angles[::-1]).as_matrix()  # intrinsic yaw, pitch, roll
    np.testing.assert_allclose(rotation_matrix(angles), expected, atol=1e-15)
    np.testing.assert_allclose(rotation_matrix(angles), direct_rotation(*angles), atol=1e-15)
    # yaw +90 deg turns the nose (x forward) to the right (+y)
    np.testing.assert_allclose(rotation_matrix([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    batch = rotation_matrix(np.array([angles, -angles]))
    assert batch.shape == (2, 3, 3)
    np.testing.assert_allclose(batch[1], direct_rotation(*-angles), atol=1e-15)
    with pytest.raises(InputError, match=r"angles: expected shape \(3,\) or \(T, 3\), got \(4,\)"):
        rotation_matrix(np.zeros(4))


def test_leg_lengths_against_direct_computation(hexapod):
    poses = random_poses(200, seed=1, scale=2.0)
    expected = np.array([direct_leg_lengths(p) for p in poses])
    np.testing.assert_allclose(hexapod.leg_lengths(poses), expected, rtol=0, atol=1e-14)
    # a single pose gives (6,), the same numbers
    np.testing.assert_allclose(hexapod.leg_lengths(poses[7]), expected[7], atol=1e-14)
    assert hexapod.leg_lengths(poses[7]).shape == (6,)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=6, max_size=6))
def test_leg_lengths_property(unit):
    platform = StewartPlatform(**GEOMETRY)
    pose = np.array(unit) * BOX * 3
    np.testing.assert_allclose(platform.leg_lengths(pose), direct_leg_lengths(pose), atol=1e-14)


def test_leg_vectors(hexapod):
    poses = random_poses(5, seed=2)
    vectors = hexapod.leg_vectors(poses)
    assert vectors.shape == (5, 6, 3)
    for pose, v in zip(poses, vectors):
        R = direct_rotation(*pose[3:])
        expected = GEOMETRY["neutral_position"] + pose[:3] + GEOMETRY["platform_joints"] @ R.T - GEOMETRY["base_joints"]
        np.testing.assert_allclose(v, expected, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=-1), hexapod.leg_lengths(poses), atol=1e-15)


# ----------------------------------------------------------------------------- Jacobian

@pytest.mark.parametrize("scale", [0.0, 1.0, 6.0])
def test_jacobian_against_central_differences(hexapod, scale):
    # scale 6 reaches +-0.48 rad in yaw: exercises the Euler-rate part of the parametrisation
    poses = random_poses(20, seed=3, scale=scale) if scale else np.zeros((1, 6))
    J = hexapod.jacobian(poses)
    assert J.shape == (poses.shape[0], 6, 6)
    h = 1e-6
    fd = np.stack([(hexapod.leg_lengths(poses + h * e) - hexapod.leg_lengths(poses - h * e)) / (2 * h)
                   for e in np.eye(6)], axis=-1)
    np.testing.assert_allclose(J, fd, atol=1e-8)
    np.testing.assert_allclose(hexapod.jacobian(poses[0]), J[0], atol=1e-15)


@pytest.mark.parametrize("name", ["hexapod-1.2m", "hexapod-24in"])
def test_one_pose_gives_the_batched_doubles(name):
    # A single pose takes its own path (the MPC's real-time step): it must give the doubles of the
    # same pose as a batch of one (the same joint product, so on any BLAS), from neutral to large
    # rotations (yaw 1.5 rad, pitch 0.5 rad), and agree with a long batch to rounding.
    platform = load_platform(name)
    poses = np.vstack([np.zeros(6), np.random.default_rng(7).uniform(-1, 1, (400, 6)) * [0.3, 0.3, 0.3, 0.5, 0.5, 1.5]])
    L, J = platform.lengths_and_jacobian(poses)
    assert np.array_equal(L, platform.leg_lengths(poses)) and np.array_equal(J, platform.jacobian(poses))
    for k, pose in enumerate(poses):
        lengths, jacobian = platform.lengths_and_jacobian(pose)
        assert lengths.shape == (6,) and jacobian.shape == (6, 6)
        L1, J1 = platform.lengths_and_jacobian(pose[None])
        assert np.array_equal(lengths, L1[0]) and np.array_equal(jacobian, J1[0]), k
        assert np.array_equal(platform.leg_lengths(pose.tolist()), L1[0])
        assert np.array_equal(platform.jacobian(pose), J1[0])
        np.testing.assert_allclose(lengths, L[k], rtol=1e-15)
        np.testing.assert_allclose(jacobian, J[k], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(platform.leg_lengths(poses[5]), np.linalg.norm(platform.leg_vectors(poses[5]), axis=1),
                               rtol=1e-15)


def test_jacobian_translation_columns_are_unit_leg_vectors(hexapod):
    pose = random_poses(1, seed=4)[0]
    v = hexapod.leg_vectors(pose)
    np.testing.assert_allclose(hexapod.jacobian(pose)[:, :3], v / np.linalg.norm(v, axis=1)[:, None], atol=1e-15)


# ----------------------------------------------------------------------------- forward kinematics

def test_fk_of_ik_is_identity_random(hexapod):
    poses = random_poses(500, seed=5, scale=2.5)
    poses = poses[hexapod.within_stroke(poses)]
    assert poses.shape[0] > 100
    back = hexapod.forward_kinematics(hexapod.leg_lengths(poses))
    np.testing.assert_allclose(back, poses, rtol=0, atol=1e-9)
    np.testing.assert_allclose(hexapod.leg_lengths(back), hexapod.leg_lengths(poses), rtol=0, atol=1e-12)


def test_fk_of_ik_is_identity_along_trajectory(hexapod):
    t = np.arange(0.0, 20.0, 0.01)
    w = np.array([0.5, 0.7, 0.3, 0.4, 0.6, 0.2])
    pose = BOX * 1.5 * np.sin(np.outer(t, w) + np.arange(6))
    assert hexapod.within_stroke(pose).all()
    back = hexapod.forward_kinematics(hexapod.leg_lengths(pose))
    np.testing.assert_allclose(back, pose, rtol=0, atol=1e-9)
    # warm start from a guess (e.g. the previous solution shifted by one sample)
    guess = np.vstack([pose[:1], pose[:-1]])
    np.testing.assert_allclose(hexapod.forward_kinematics(hexapod.leg_lengths(pose), guess=guess), pose, atol=1e-9)


def test_fk_single_pose_and_guess(hexapod):
    pose = np.array([0.1, -0.05, 0.08, 0.1, -0.1, 0.15])
    L = hexapod.leg_lengths(pose)
    out = hexapod.forward_kinematics(L, guess=np.zeros(6))
    assert out.shape == (6,)
    np.testing.assert_allclose(out, pose, atol=1e-9)


def test_fk_raises_when_a_sample_does_not_converge(hexapod):
    lengths = np.tile(hexapod.neutral_legs, (6, 1))
    lengths[3] = hexapod.leg_lengths([0.08, -0.05, 0.05, 0.08, -0.05, 0.1])
    assert hexapod.within_stroke([0.08, -0.05, 0.05, 0.08, -0.05, 0.1])
    with pytest.raises(SolverError, match=r"sample 3\b.*residual"):
        hexapod.forward_kinematics(lengths, max_iter=1)
    # with enough steps the same input converges
    hexapod.forward_kinematics(lengths)


@pytest.mark.parametrize("kwargs, match", [
    (dict(tol="abc"), r"tol: expected a positive number \[m\], got 'abc'"),
    (dict(tol=None), r"tol: expected a positive number \[m\], got None"),
    (dict(tol=0.0), r"tol: expected a positive finite number \[m\], got 0.0"),
    (dict(max_iter="x"), r"max_iter: expected a whole number >= 1, got 'x'"),
    (dict(max_iter=math.nan), r"max_iter: expected a whole number >= 1, got nan"),
    (dict(max_iter=2.5), r"max_iter: expected a whole number >= 1, got 2.5"),
    (dict(max_iter=True), r"max_iter: expected a whole number >= 1, got True"),
])
def test_fk_bad_tolerance_or_step_count_is_named(hexapod, kwargs, match):
    # A string or NaN once raised NumPy's TypeError or int()'s ValueError.
    with pytest.raises(InputError, match=match):
        hexapod.forward_kinematics(hexapod.neutral_legs, **kwargs)


@pytest.mark.parametrize("rtol", ["x", None, -1e-9, math.inf, True])
def test_a_bad_envelope_tolerance_is_named(hexapod, rtol):
    trajectory = PoseTrajectory(np.arange(5) * 0.01, np.zeros((5, 6)))
    for check in (lambda: hexapod.check(trajectory, rtol=rtol), lambda: hexapod.within_stroke(np.zeros(6), rtol=rtol)):
        with pytest.raises(InputError, match=f"rtol: expected a non-negative relative tolerance, got {rtol!r}"):
            check()


BIG = 10**400  # an int no float holds: float() and NumPy raise OverflowError


@pytest.mark.parametrize("call, name", [
    (lambda h: h.leg_lengths([BIG, 0, 0, 0, 0, 0]), "pose"),
    (lambda h: h.within_stroke([[0, 0, 0, 0, 0, BIG]]), "pose"),
    (lambda h: rotation_matrix([0.0, BIG, 0.0]), "angles"),
    (lambda h: h.with_limits(leg_speed_max=BIG), "leg_speed_max"),
    (lambda h: dataclasses.replace(h, leg_max=BIG), "leg_max"),
    (lambda h: dataclasses.replace(h, neutral_position=[0.0, 0.0, -BIG]), "neutral_position"),
    (lambda h: PoseTrajectory([0.0, BIG], np.zeros((2, 6))), "t"),
    (lambda h: PoseTrajectory([0.0, 0.01], [[BIG, 0, 0, 0, 0, 0]] * 2), "pose"),
])
def test_an_int_no_float_holds_is_an_input_error_naming_the_argument(hexapod, call, name):
    # Each raised OverflowError before (the review of session 26 fixed HeadMotion and the limiter's run only).
    with pytest.raises(InputError, match=rf"^{name}: expected"):
        call(hexapod)


def test_fk_rejects_lengths_outside_stroke(hexapod):
    lengths = np.tile(hexapod.neutral_legs, (4, 1))
    lengths[2, 5] = hexapod.leg_max + 0.01
    with pytest.raises(InputError, match=r"lengths: .*leg 5 .*sample 2"):
        hexapod.forward_kinematics(lengths)
    pose = hexapod.forward_kinematics(lengths, check_stroke=False)
    np.testing.assert_allclose(hexapod.leg_lengths(pose), lengths, atol=1e-12)


def test_fk_validates_arguments(hexapod):
    with pytest.raises(InputError, match=r"lengths: expected shape \(6,\) or \(T, 6\), got \(3, 5\)"):
        hexapod.forward_kinematics(np.ones((3, 5)))
    with pytest.raises(InputError, match="guess: expected shape"):
        hexapod.forward_kinematics(np.tile(hexapod.neutral_legs, (3, 1)), guess=np.zeros((2, 6)))
    with pytest.raises(InputError, match="tol"):
        hexapod.forward_kinematics(hexapod.neutral_legs, tol=0.0)


# ----------------------------------------------------------------------------- envelope

DT = 0.01


def leg_space_trajectory(hexapod, offsets):
    """Poses whose leg lengths are exactly ``neutral_legs + offsets`` (T, 6), by forward kinematics."""
    lengths = hexapod.neutral_legs + offsets
    pose = hexapod.forward_kinematics(lengths, check_stroke=False)
    return PoseTrajectory(DT * np.arange(lengths.shape[0]), pose), lengths


def accel_profile(phases, t):
    """Position of a piecewise-constant acceleration profile [(duration, accel), ...] sampled at t."""
    x, v, t0 = 0.0, 0.0, 0.0
    out = np.zeros_like(t)
    for duration, a in phases:
        m = (t >= t0 - 1e-12) & (t < t0 + duration - 1e-12)
        out[m] = x + v * (t[m] - t0) + 0.5 * a * (t[m] - t0) ** 2
        x, v, t0 = x + v * duration + 0.5 * a * duration ** 2, v + a * duration, t0 + duration
    out[t >= t0 - 1e-12] = x + v * (t[t >= t0 - 1e-12] - t0)
    return out


def expected_runs(values, limit, times):
    """(start time, stop time, worst time, worst excess) of each run of values > limit (reference)."""
    runs, k = [], 0
    while k < len(values):
        if values[k] > limit:
            j = k
            while j + 1 < len(values) and values[j + 1] > limit:
                j += 1
            w = k + int(np.argmax(values[k:j + 1]))
            runs.append((times[k], times[j], times[w], values[w] - limit))
            k = j + 1
        else:
            k += 1
    return runs


@pytest.mark.parametrize("scale", [0.5, 1.3])
def test_peak_use_is_the_checks_largest_use(hexapod, scale):
    # The tune's shortcut: the same doubles as the report's maxima, inside the envelope and beyond it.
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 4.0, DT)
    pose = scale * BOX * np.sin(np.outer(t, rng.uniform(0.5, 3.0, 6)) + rng.uniform(0, 6, 6))
    trajectory = PoseTrajectory(t, pose)
    report = hexapod.check(trajectory)
    assert report.ok == (scale < 1)
    assert hexapod.peak_use(trajectory) == {"stroke": float(np.max(report.stroke_use)),
                                            "speed": float(np.max(report.speed_use)),
                                            "acceleration": float(np.max(report.acceleration_use))}
    with pytest.raises(InputError, match="trajectory: expected a PoseTrajectory"):
        hexapod.peak_use(pose)


def test_from_rest_checks_the_move_from_neutral_into_the_first_pose(hexapod):
    # A trajectory that starts 5 cm off neutral and then holds still: from its first pose it asks
    # nothing; from neutral at rest it is a 5-cm jump in one sample (5 m/s on a 0.5 m/s leg).
    t = np.arange(0.0, 1.0, DT)
    pose = np.zeros((t.size, 6))
    pose[:, 1] = 0.05
    trajectory = PoseTrajectory(t, pose)
    assert hexapod.check(trajectory).ok
    report = hexapod.check(trajectory, from_rest=True)
    L = hexapod.leg_lengths(pose[0])
    expected_speed = np.abs(L - hexapod.neutral_legs) / DT
    assert np.allclose(report.peak_speed, expected_speed, rtol=1e-12)
    assert np.allclose(report.peak_acceleration, expected_speed / DT, rtol=1e-12)  # from rest, then a stop
    # One run each per leg: the speed at sample 0, the acceleration at 0 and 1 (into the jump, out of it).
    assert {(v.kind, v.start, v.stop) for v in report.violations} == {("speed", t[0], t[0]), ("acceleration", t[0], t[1])}
    assert all(v.time == t[v.index] for v in report.violations)
    assert hexapod.peak_use(trajectory, from_rest=True) == report.peak_use()
    # A run from neutral at rest is checked the same either way.
    gentle = np.vstack([np.zeros((3, 6)), 0.5 * BOX * (1 - np.cos(np.outer(t[:50], np.full(6, 0.5))))])
    a = hexapod.check(PoseTrajectory(np.arange(len(gentle)) * DT, gentle))
    b = hexapod.check(PoseTrajectory(np.arange(len(gentle)) * DT, gentle), from_rest=True)
    assert a.ok and b.ok and np.array_equal(a.peak_speed, b.peak_speed)
    with pytest.raises(InputError, match="from_rest: expected True or False"):
        hexapod.check(trajectory, from_rest="yes")


def test_gentle_trajectory_is_ok(hexapod):
    t = np.arange(0.0, 10.0, DT)
    pose = 0.5 * BOX * np.sin(0.5 * t)[:, None]
    report = hexapod.check(PoseTrajectory(t, pose))
    assert report.ok and report.violations == ()
    assert np.all(report.stroke_margin > 0) and np.all(report.speed_margin > 0)
    assert np.all(report.acceleration_margin > 0)
    for use in (report.stroke_use, report.speed_use, report.acceleration_use):
        assert np.all((use > 0) & (use < 1))
    L = hexapod.leg_lengths(pose)
    np.testing.assert_allclose(report.length_min, L.min(axis=0))
    np.testing.assert_allclose(report.length_max, L.max(axis=0))
    np.testing.assert_allclose(report.peak_speed, np.abs(np.diff(L, axis=0)).max(axis=0) / DT)
    np.testing.assert_allclose(report.peak_acceleration, np.abs(np.diff(L, 2, axis=0)).max(axis=0) / DT ** 2)
    np.testing.assert_allclose(report.speed_use, report.peak_speed / 0.5)
    np.testing.assert_allclose(report.stroke_margin, np.minimum(L.min(0) - 1.045, 1.375 - L.max(0)))


def test_stroke_violations_each_run_reported(hexapod):
    # slow raised-cosine bumps (< 0.2 m/s, < 0.5 m/s^2): leg 1 twice beyond leg_max, leg 3 once below leg_min
    t = DT * np.arange(1000)
    offsets = np.zeros((t.size, 6))
    bump = lambda tc: 0.5 * (1 + np.cos(2 * np.pi * (t - tc) / 3.0)) * (np.abs(t - tc) < 1.5)
    over = hexapod.leg_max - hexapod.neutral_legs[1]
    under = hexapod.neutral_legs[3] - hexapod.leg_min
    offsets[:, 1] = (over + 0.01) * bump(2.0) + (over + 0.02) * bump(7.0)
    offsets[:, 3] = -(under + 0.015) * bump(5.0)
    traj, lengths = leg_space_trajectory(hexapod, offsets)
    report = hexapod.check(traj)

    assert not report.ok
    assert {(v.leg, v.kind) for v in report.violations} == {(1, "stroke_max"), (3, "stroke_min")}
    above = report.violations_of("stroke_max", leg=1)
    assert len(above) == 2
    reference = expected_runs(lengths[:, 1], hexapod.leg_max, t)
    assert len(reference) == 2
    for v, (start, stop, worst, size) in zip(above, reference):
        assert abs(v.time - worst) <= DT and abs(v.start - start) <= DT and abs(v.stop - stop) <= DT
        assert v.size == pytest.approx(size, abs=1e-9)
    assert [v.time for v in above] == pytest.approx([2.0, 7.0], abs=DT)
    assert [v.size for v in above] == pytest.approx([0.01, 0.02], abs=1e-9)
    (below,) = report.violations_of("stroke_min")
    assert below.leg == 3 and abs(below.time - 5.0) <= DT
    assert below.size == pytest.approx(0.015, abs=1e-9)
    assert below.value == pytest.approx(hexapod.leg_min - 0.015, abs=1e-9) and below.limit == hexapod.leg_min
    assert report.stroke_margin[1] == pytest.approx(-0.02, abs=1e-9)
    assert report.stroke_margin[3] == pytest.approx(-0.015, abs=1e-9)
    assert report.stroke_use[1] == pytest.approx(1 + 0.02 / over, abs=1e-8)
    assert np.all(np.delete(report.stroke_margin, [1, 3]) > 0)
    assert [v.time for v in report.violations] == sorted(v.time for v in report.violations)


def test_stroke_violation_of_a_pose_trajectory(hexapod):
    # heave up 0.3 m (beyond the ~0.21 m limit) and back, slowly: every leg beyond leg_max
    t = np.arange(0.0, 20.0, DT)
    pose = np.zeros((t.size, 6))
    pose[:, 2] = -0.3 * np.sin(np.pi * t / 20.0)
    report = hexapod.check(PoseTrajectory(t, pose))
    assert sorted(v.leg for v in report.violations) == list(range(6))
    assert all(v.kind == "stroke_max" and abs(v.time - 10.0) <= DT for v in report.violations)
    L = hexapod.leg_lengths(pose)
    np.testing.assert_allclose([v.size for v in sorted(report.violations, key=lambda v: v.leg)],
                               L.max(axis=0) - hexapod.leg_max, atol=1e-12)


def discrete_speed(lengths):
    """Reference: |backward difference| / dt of one leg, attributed to t[1:]."""
    return np.abs(np.diff(lengths)) / DT


def discrete_acceleration(lengths):
    """Reference: |second backward difference| / dt^2 of one leg, attributed to t[2:]."""
    return np.abs(lengths[2:] - 2 * lengths[1:-1] + lengths[:-2]) / DT ** 2


def test_speed_violation(hexapod):
    # leg 2: +-3 m/s^2 ramps to 0.6 m/s (limit 0.5), 0.1 s cruise; accelerations stay below 6.9 m/s^2
    t = DT * np.arange(150)
    offsets = np.zeros((t.size, 6))
    offsets[:, 2] = -0.09 + accel_profile([(0.3, 0.0), (0.2, 3.0), (0.1, 0.0), (0.2, -3.0)], t)
    traj, lengths = leg_space_trajectory(hexapod, offsets)
    report = hexapod.check(traj)
    assert [(v.leg, v.kind) for v in report.violations] == [(2, "speed")]
    (v,) = report.violations
    ((start, stop, worst, size),) = expected_runs(discrete_speed(lengths[:, 2]), 0.5, t[1:])
    assert v.size == pytest.approx(size, abs=1e-9) and v.size == pytest.approx(0.1, abs=1e-7)
    assert v.value == pytest.approx(0.6, abs=1e-7) and v.limit == 0.5
    assert abs(v.start - start) <= DT and abs(v.stop - stop) <= DT and v.start <= v.time <= v.stop
    assert 0.5 <= v.time <= 0.6 + DT  # the cruise phase
    assert report.speed_margin[2] == pytest.approx(-0.1, abs=1e-7)
    assert report.peak_acceleration[2] == pytest.approx(3.0, abs=1e-5)
    assert np.all(np.delete(report.peak_speed, 2) < 1e-6)


def test_acceleration_violation(hexapod):
    # leg 4: +8 m/s^2 for 0.05 s, then -8 m/s^2 (limit 6.9): two runs; speeds below 0.4 m/s
    t = DT * np.arange(60)
    offsets = np.zeros((t.size, 6))
    offsets[:, 4] = accel_profile([(0.2, 0.0), (0.05, 8.0), (0.05, -8.0)], t)
    traj, lengths = leg_space_trajectory(hexapod, offsets)
    report = hexapod.check(traj)
    assert [(v.leg, v.kind) for v in report.violations] == [(4, "acceleration")] * 2
    reference = expected_runs(discrete_acceleration(lengths[:, 4]), 6.9, t[2:])
    assert len(reference) == 2
    for v, (start, stop, worst, size) in zip(report.violations, reference):
        assert v.size == pytest.approx(size, abs=1e-5) and v.size == pytest.approx(1.1, abs=1e-5)
        # a plateau of equal accelerations: the worst sample is any of the run's samples
        assert abs(v.start - start) <= DT and abs(v.stop - stop) <= DT and v.start <= v.time <= v.stop
    first, second = report.violations
    assert 0.2 <= first.time <= 0.25 + DT and 0.25 <= second.time <= 0.3 + DT
    assert report.acceleration_margin[4] == pytest.approx(-1.1, abs=1e-5)
    assert report.peak_speed[4] == pytest.approx(discrete_speed(lengths[:, 4]).max(), abs=1e-9)
    assert report.acceleration_use[4] == pytest.approx(8.0 / 6.9, abs=1e-6)


def test_limits_met_exactly_are_not_violations(hexapod):
    # a leg driven exactly to leg_max at exactly leg_speed_max (as a limiter would clamp it)
    t = DT * np.arange(100)
    offsets = np.zeros((t.size, 6))
    room = hexapod.leg_max - hexapod.neutral_legs[0]
    offsets[:, 0] = np.minimum(room, np.maximum(0.0, 0.5 * (t - 0.3)))  # 0.5 m/s ramp, then hold
    slow = hexapod.with_limits(leg_accel_max=1e3)  # the corners of the ramp are sharp
    traj, lengths = leg_space_trajectory(slow, offsets)
    report = slow.check(traj)
    assert report.ok, report.summary()
    assert report.stroke_use[0] == pytest.approx(1.0, abs=1e-9)
    assert report.speed_use[0] == pytest.approx(1.0, abs=1e-7)
    strict = slow.check(traj, rtol=0.0)  # float noise alone may then be reported, but sizes are tiny
    assert all(v.size < 1e-9 for v in strict.violations)


def test_within_stroke(hexapod):
    assert hexapod.within_stroke(np.zeros(6)) is True
    poses = np.array([np.zeros(6), [0, 0, -0.3, 0, 0, 0], [0, 0, 0.3, 0, 0, 0]])
    np.testing.assert_array_equal(hexapod.within_stroke(poses), [True, False, False])


def test_check_rejects_non_trajectory(hexapod):
    with pytest.raises(InputError, match="trajectory: expected a PoseTrajectory"):
        hexapod.check(np.zeros((10, 6)))


# ----------------------------------------------------------------------------- excursion limits

def test_excursion_limits(hexapod):
    ex = hexapod.excursion_limits()
    assert np.all(ex.negative < 0) and np.all(ex.positive > 0)
    for k in range(6):
        for value, leg in ((ex.negative[k], ex.negative_leg[k]), (ex.positive[k], ex.positive_leg[k])):
            pose = np.zeros(6)
            pose[k] = value
            L = hexapod.leg_lengths(pose)
            gap = np.minimum(np.abs(L - hexapod.leg_min), np.abs(L - hexapod.leg_max))
            assert gap[leg] < 1e-9 and gap.min() < 1e-9  # a leg exactly at a stroke limit
            assert hexapod.within_stroke(pose)
            assert hexapod.within_stroke(0.999 * pose)
            assert not hexapod.within_stroke(1.001 * pose, rtol=0.0)
    coarse = hexapod.excursion_limits(10)  # a coarse grid brackets the same crossings
    np.testing.assert_allclose([coarse.negative, coarse.positive], [ex.negative, ex.positive], rtol=0, atol=1e-12)
    for n_grid in (0, 2, 2.5):  # 0 gave every limit inf ("no limit"), 2 a heave limit of 2 m
        with pytest.raises(InputError, match="n_grid: expected a whole number >= 10"):
            hexapod.excursion_limits(n_grid)
    # the geometry is symmetric about the x-z plane: sway, roll and yaw limits are symmetric
    for k in (1, 3, 5):
        assert ex.negative[k] == pytest.approx(-ex.positive[k], abs=1e-9)
    # heave up (negative z) is limited by a leg at full extension, down by one fully retracted
    pose = np.array([0, 0, ex.negative[2], 0, 0, 0])
    assert hexapod.leg_lengths(pose).max() == pytest.approx(hexapod.leg_max, abs=1e-9)
    pose = np.array([0, 0, ex.positive[2], 0, 0, 0])
    assert hexapod.leg_lengths(pose).min() == pytest.approx(hexapod.leg_min, abs=1e-9)
    # magnitudes of a 0.33 m-stroke hexapod: 0.2-0.3 m, 15-25 deg
    assert np.all((np.abs(ex.negative[:3]) > 0.2) & (ex.positive[:3] < 0.3))
    assert np.all((np.degrees(ex.positive[3:]) > 15) & (np.degrees(ex.positive[3:]) < 25))
    assert set(ex.as_dict()) == {"surge", "sway", "heave", "roll", "pitch", "yaw"}


# ----------------------------------------------------------------------------- validation

def make(**changes):
    return StewartPlatform(**{**GEOMETRY, **changes})


@pytest.mark.parametrize("changes, pattern", [
    (dict(base_joints=np.vstack([project(BASE_XY)[:5], project(BASE_XY)[:1]])), r"base_joints: expected six distinct joints"),
    (dict(platform_joints=np.vstack([project(PLAT_XY)[1:], project(PLAT_XY)[1:2]])), r"platform_joints: expected six distinct"),
    (dict(base_joints=project(BASE_XY)[:5]), r"base_joints: expected shape \(6, 3\), got \(5, 3\)"),
    (dict(neutral_position=[0.0, 0.0]), r"neutral_position: expected shape \(3,\), got \(2,\)"),
    (dict(neutral_position=[0.0, np.nan, -HEIGHT]), r"neutral_position: expected finite"),
    (dict(platform_joints=np.full((6, 3), np.inf)), r"platform_joints: expected finite"),
    (dict(leg_max=1.2), r"neutral_position: expected every neutral leg strictly inside"),
    (dict(neutral_position=[0.0, 0.0, -0.5]), r"neutral_position: expected every neutral leg"),
    # z up without saying so: the platform hangs below its base (it loaded, and moved upside down)
    (dict(neutral_position=[0.0, 0.0, HEIGHT]),
     r"neutral_position: expected the platform.s joints above the base.s .* 0.9055 m below"),
    (dict(leg_min=-1.0), r"leg_min: expected a positive"),
    (dict(leg_max=1.0), r"leg_max: expected more than leg_min"),
    (dict(leg_speed_max=-0.5), r"leg_speed_max: expected a positive"),
    (dict(leg_accel_max=0.0), r"leg_accel_max: expected a positive"),
    (dict(leg_accel_max=float("nan")), r"leg_accel_max: expected a positive finite"),
    (dict(name=""), r"name: expected a non-empty string"),
])
def test_geometry_validation_names_the_argument(changes, pattern):
    with pytest.raises(InputError, match=pattern):
        make(**changes)


def test_singular_geometry_rejected():
    # platform in the base joint plane: every leg horizontal, so heave, roll and pitch move no leg
    base = project(BASE_XY)
    with pytest.raises(InputError, match="singular"):
        make(base_joints=base, platform_joints=0.5 * base, neutral_position=[0.0, 0.0, 0.0],
             leg_min=0.1, leg_max=2.0)


@pytest.mark.parametrize("pose, pattern", [
    (np.zeros(5), r"pose: expected shape \(6,\) or \(T, 6\), got \(5,\)"),
    (np.zeros((4, 7)), r"pose: expected shape \(6,\) or \(T, 6\), got \(4, 7\)"),
    (np.zeros((2, 3, 6)), r"pose: expected shape \(6,\) or \(T, 6\), got \(2, 3, 6\)"),
    (np.array([[0, 0, 0, 0, 0, 0], [0, 0, np.nan, 0, 0, 0]]), r"pose: expected finite values, got a non-finite value at sample 1"),
    ([0, 0, 0, math.inf, 0, 0], r"pose: expected finite values, got a non-finite value$"),
    ("abc", r"pose: expected numbers of shape \(6,\) or \(T, 6\), got 'abc'"),
])
def test_pose_validation(hexapod, pose, pattern):
    for method in (hexapod.leg_lengths, hexapod.jacobian, hexapod.lengths_and_jacobian, hexapod.leg_vectors,
                   hexapod.within_stroke):
        with pytest.raises(InputError, match=pattern):
            method(pose)


def test_platform_is_frozen_and_read_only(hexapod):
    with pytest.raises(dataclasses.FrozenInstanceError):
        hexapod.leg_max = 2.0
    with pytest.raises(ValueError):
        hexapod.base_joints[0, 0] = 1.0
    assert make() == hexapod.with_limits(name="test-hexapod")
    assert hexapod.with_limits(leg_speed_max=0.8).leg_speed_max == 0.8
    with pytest.raises(InputError, match="with_limits"):
        hexapod.with_limits(base_joints=np.zeros((6, 3)))


# ----------------------------------------------------------------------------- PoseTrajectory

def test_trajectory_derivatives_are_derived():
    t = 0.5 + DT * np.arange(50)
    c = np.arange(1, 7) * 0.01
    pose = np.outer(t ** 2, c) + np.outer(t, c[::-1])
    traj = PoseTrajectory(t, pose)
    assert traj.dt == pytest.approx(DT) and len(traj) == 50
    np.testing.assert_allclose(traj.velocity, np.outer(2 * t, c) + c[::-1], atol=1e-10)
    np.testing.assert_allclose(traj.acceleration, np.broadcast_to(2 * c, (50, 6)), atol=1e-8)
    given_v = np.ones((50, 6))
    assert np.array_equal(PoseTrajectory(t, pose, velocity=given_v).velocity, given_v)
    with pytest.raises(ValueError):
        traj.pose[0, 0] = 1.0


@pytest.mark.parametrize("t, pose, kwargs, pattern", [
    (np.array([0.0, 0.01, 0.03]), np.zeros((3, 6)), {}, r"t: expected a uniform time base"),
    (np.array([0.0, 0.01, 0.01]), np.zeros((3, 6)), {}, r"t: expected strictly increasing"),
    (np.array([0.0]), np.zeros((1, 6)), {}, r"t: expected at least 2 samples"),
    (np.zeros((3, 1)), np.zeros((3, 6)), {}, r"t: expected shape \(T,\), got \(3, 1\)"),
    (DT * np.arange(3), np.zeros((3, 5)), {}, r"pose: expected shape \(3, 6\), got \(3, 5\)"),
    (DT * np.arange(3), np.zeros((4, 6)), {}, r"pose: expected shape \(3, 6\), got \(4, 6\)"),
    (DT * np.arange(3), np.full((3, 6), np.nan), {}, r"pose: expected finite"),
    (DT * np.arange(3), np.zeros((3, 6)), {"velocity": np.zeros((2, 6))}, r"velocity: expected shape \(3, 6\)"),
    (np.array([0.0, np.inf]), np.zeros((2, 6)), {}, r"t: expected finite"),
])
def test_trajectory_validation(t, pose, kwargs, pattern):
    with pytest.raises(InputError, match=pattern):
        PoseTrajectory(t, pose, **kwargs)


def test_trajectory_accepts_float_noise_in_time():
    t = np.arange(6000) * 0.01 + 1e-12 * np.random.default_rng(0).standard_normal(6000)
    assert PoseTrajectory(t, np.zeros((6000, 6))).dt == pytest.approx(0.01, rel=1e-9)


def test_trajectory_from_samples_and_short_check(hexapod):
    traj = PoseTrajectory.from_samples(np.zeros((2, 6)), dt=0.02, t0=1.0)
    np.testing.assert_allclose(traj.t, [1.0, 1.02])
    report = hexapod.check(traj)  # two samples: one speed, no acceleration sample
    assert report.ok and np.all(report.peak_acceleration == 0)
    with pytest.raises(InputError, match="dt: expected a positive"):
        PoseTrajectory.from_samples(np.zeros((2, 6)), dt=0.0)
    # A str or None raised numpy's TypeError, 10**400 too; 1e306 was refused as non-finite "t", a
    # name the caller never gave.
    for dt in ("0.01", None, True):
        with pytest.raises(InputError, match="dt: expected a number"):
            PoseTrajectory.from_samples(np.zeros((2, 6)), dt=dt)
    with pytest.raises(InputError, match="dt, t0: expected numbers a float holds"):
        PoseTrajectory.from_samples(np.zeros((2, 6)), dt=10**400)
    with pytest.raises(InputError, match="dt: expected a sample time whose 500 samples from t0 = 0.0 s are finite"):
        PoseTrajectory.from_samples(np.zeros((500, 6)), dt=1e306)
