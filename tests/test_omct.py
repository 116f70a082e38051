"""Objective Motion Cueing Test: DFT, analytic frequency responses, conventions, limits, logs, reports."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.signal import freqz

from cueing.errors import InputError
from cueing.motion import STANDARD_GRAVITY
from cueing.scoring import omct
from cueing.scoring.omct import (OMCT_FREQUENCIES, TEST_INPUT_DOF, TESTS, FidelityBoundaries, OMCTLog, OMCTResult,
                                 default_amplitude, fidelity, measurement_window, omct_from_logs, plot_omct, run_omct,
                                 sinusoid_phasor)
from cueing.washout import (ClassicalParams, ClassicalWashout, MPCWashout, RotationalChannel, TiltChannel,
                            TranslationalChannel)
from platforms import PoseTrajectory, load_platform

G = STANDARD_GRAVITY
W = OMCT_FREQUENCIES


def _response(num, den, omega):
    s = 1j * np.asarray(omega)
    return np.polyval(num, s) / np.polyval(den, s)


def _phase_error_deg(measured, expected):
    return np.abs((np.asarray(measured) - np.asarray(expected) + 180.0) % 360.0 - 180.0)


def _sine_logs(frequencies, gain, delay=0.0, dt=0.01, t0=0.0):
    """One record per frequency: vehicle sin(w t), simulator gain sin(w (t - delay)) (a gain per
    frequency, or one for all), t from t0 [s]."""
    entries = []
    for w, gain in zip(frequencies, np.broadcast_to(gain, (len(frequencies),))):
        n_settle, n_win, _ = measurement_window(float(w), dt)
        k = np.arange(n_settle + n_win)
        t = t0 + dt * k
        entries.append((t, np.sin(w * dt * k), gain * np.sin(w * (dt * k - delay))))
    return entries


@pytest.fixture(scope="module")
def classical_result():
    return run_omct(ClassicalWashout(), keep_signals=True)


# --------------------------------------------------------------------------- DFT

def test_frequency_grid():
    assert W.shape == (12,)
    assert W[0] == pytest.approx(0.1)
    assert W[5] == pytest.approx(1.0, rel=1e-15)
    assert W[-1] == pytest.approx(0.1 * 10 ** (11 / 5))
    np.testing.assert_allclose(W[1:] / W[:-1], 10 ** 0.2)


@pytest.mark.parametrize("periods", [3.0, 3.37])  # whole periods, and a window that is not
def test_phasor_recovers_a_sinusoid_exactly(periods):
    omega, amp, phi, offset = 1.7, 0.83, 0.61, -2.4
    t = 5.0 + np.linspace(0.0, periods * 2 * math.pi / omega, 900, endpoint=False)
    x = offset + amp * np.cos(omega * t + phi)
    X, mean, rms = sinusoid_phasor(t, x, omega)
    assert abs(X) == pytest.approx(amp, rel=1e-12)
    assert np.angle(X) == pytest.approx(phi, abs=1e-12)
    assert mean == pytest.approx(offset, rel=1e-12)
    assert rms < 1e-12
    # Two signals at once: the ratio is the gain and phase of y against u.
    y = 0.4 * np.sin(omega * t - 0.2)      # sin = cos - 90 deg
    P, _, _ = sinusoid_phasor(t, np.column_stack([x, y]), omega)
    ratio = P[1] / P[0]
    assert abs(ratio) == pytest.approx(0.4 / amp, rel=1e-12)
    assert np.angle(ratio) == pytest.approx(-0.2 - math.pi / 2 - phi, abs=1e-12)


def test_phasor_flags_what_is_not_the_fundamental():
    omega = 2.0
    t = np.arange(0, 20 * math.pi / omega, 0.01)
    x = np.sin(omega * t) + 0.1 * np.sin(3 * omega * t)
    X, _, rms = sinusoid_phasor(t, x, omega)
    assert abs(X) == pytest.approx(1.0, abs=1e-3)
    assert rms == pytest.approx(0.1 / math.sqrt(2), rel=1e-2)


def test_window_is_whole_periods():
    dt = 0.01
    for omega in W:
        settle, window, periods = measurement_window(float(omega), dt)
        period = 2 * math.pi / omega
        assert abs(window * dt - periods * period) <= dt / 2 + 1e-12
        assert settle * dt >= max(2 * period, 20.0) - 1e-12
        assert periods * period >= 4.0 - 1e-9


# --------------------------------------------------------------------------- analytic responses

def _linear_classical():
    """Classical washout with no tilt, no seat and input limits far out of reach: linear channels."""
    big = dict(limit=1e3)
    params = ClassicalParams(surge=TranslationalChannel(gain=0.7, hp_omega=1.5, hp_zeta=0.8, hp_omega_b=0.3, **big),
                             yaw=RotationalChannel(gain=0.6, hp_omega=0.8, hp_zeta=0.9, hp_omega_b=0.2, **big),
                             tilt=TiltChannel(gain=0.0))
    return ClassicalWashout(params, seat=None)


def test_linear_filter_matches_its_transfer_function():
    washout = _linear_classical()
    result = run_omct(washout)
    p = washout.params
    # surge: felt f_x = x'' (no rotation, so no lever arm) = gain HP2(s) HP1(s) f_x.
    s = p.surge
    surge = s.gain * _response([1, 0, 0], [1, 2 * s.hp_zeta * s.hp_omega, s.hp_omega**2], W) \
        * _response([1, 0], [1, s.hp_omega_b], W)
    # yaw: angle = gain HP2(s) HP1(s) angle (the rate high-passed, then integrated).
    y = p.yaw
    yaw = y.gain * _response([1, 0, 0], [1, 2 * y.hp_zeta * y.hp_omega, y.hp_omega**2], W) \
        * _response([1, 0], [1, y.hp_omega_b], W)
    for test, expected in (("surge", surge), ("yaw", yaw)):
        assert not result.touched_limit[test].any()
        np.testing.assert_allclose(result.gain[test], np.abs(expected), rtol=0.01)
        assert _phase_error_deg(result.phase_deg[test], np.degrees(np.angle(expected))).max() < 1.0
        assert result.linear[test].all()
    # Against the discrete filter itself (Tustin, then x'' of the sampled position) the match is
    # exact to the fourth-order pose differences: what is left above is the Tustin warping.
    f = washout._translational[0]
    _, h = freqz(f.b, f.a, worN=W * washout.dt)
    discrete = s.gain * -(W**2) * h
    np.testing.assert_allclose(result.gain["surge"], np.abs(discrete), rtol=1e-4)
    assert _phase_error_deg(result.phase_deg["surge"], np.degrees(np.angle(discrete))).max() < 0.01


def test_tilt_coordination_is_the_tilt_low_pass(classical_result):
    r = classical_result
    tilt = ClassicalParams().tilt
    expected = tilt.gain * _response([tilt.lp_omega**2], [1, 2 * tilt.lp_zeta * tilt.lp_omega, tilt.lp_omega**2], W)
    for test in ("surge->pitch", "sway->roll"):
        g = r.gain[test]
        assert g[0] == pytest.approx(0.5, abs=0.01)
        assert np.all(np.diff(g) < 0)          # a low-pass
        assert g[-1] < 0.01
        np.testing.assert_allclose(g, np.abs(expected), rtol=0.01)
        assert _phase_error_deg(r.phase_deg[test], np.degrees(np.angle(expected))).max() < 1.0


def test_default_classical_run_stays_linear(classical_result):
    r = classical_result
    for test in TESTS:
        assert not r.touched_limit[test].any(), test
        assert r.distortion[test].max() < 1e-3, test
        assert np.all(np.isfinite(r.gain[test])) and np.all(np.isfinite(r.phase_deg[test]))
    # Symmetric filter: pitch and roll, surge and sway give the same numbers.
    np.testing.assert_allclose(r.gain["pitch"], r.gain["roll"], rtol=1e-4)
    np.testing.assert_allclose(r.gain["surge"], r.gain["sway"], rtol=1e-4)
    # Washout: no yaw or heave at low frequency, the scaled rotation at high frequency.
    assert r.gain["yaw"][0] < 0.01 and r.gain["heave"][0] < 0.01
    assert r.gain["yaw"][-1] == pytest.approx(0.5, abs=0.01)


# --------------------------------------------------------------------------- conventions with perfect filters

class _PerfectRotation:
    """Test filter: the platform takes the aircraft's own rotation, no translation.

    Angles are the integral of the body rates (single-axis tests: body rate = Euler rate), by the
    trapezoid rule with its Euler-Maclaurin end correction (dt^2/12 (a[k] - a[0]), exact to O(dt^4)).
    """

    def __init__(self, platform="hexapod-1.2m", dt=0.01):
        self.platform = load_platform(platform)
        self.dt = dt
        self.reset()

    def reset(self):
        self._angle = np.zeros(3)
        self._last = None

    def step(self, t, specific_force, angular_velocity, angular_acceleration=None):
        w = np.asarray(angular_velocity, float)
        a = np.zeros(3) if angular_acceleration is None else np.asarray(angular_acceleration, float)
        if self._last is not None:
            w0, a0 = self._last
            self._angle = self._angle + self.dt * (w + w0) / 2 - self.dt**2 / 12 * (a - a0)
        self._last = (w, a)
        return np.concatenate([np.zeros(3), self._angle])

    def run(self, motion):
        w, a = motion.angular_velocity, motion.angular_acceleration
        inc = self.dt * (w[1:] + w[:-1]) / 2 - self.dt**2 / 12 * (a[1:] - a[:-1])
        angles = np.vstack([np.zeros((1, 3)), np.cumsum(inc, axis=0)])
        return PoseTrajectory(motion.t, np.hstack([np.zeros((len(motion), 3)), angles]))


class _PerfectTilt(_PerfectRotation):
    """Test filter: tilts so that g * pitch = f_x and -g * roll = f_y (linear tilt coordination)."""

    def run(self, motion):
        pose = np.zeros((len(motion), 6))
        pose[:, 4] = motion.specific_force[:, 0] / G
        pose[:, 3] = -motion.specific_force[:, 1] / G
        return PoseTrajectory(motion.t, pose)


def test_perfect_rotation_gives_unit_gain_and_zero_phase():
    result = run_omct(_PerfectRotation(), head_position=(0.0, 0.0, 0.0))
    # Direct rotations, and the cross couplings (the same gravity tilt felt at the rotation centre).
    for test in ("pitch", "roll", "yaw", "pitch->surge", "roll->sway"):
        np.testing.assert_allclose(result.gain[test], 1.0, atol=1e-5, err_msg=test)
        np.testing.assert_allclose(result.phase_deg[test], 0.0, atol=1e-3, err_msg=test)
        assert not result.touched_limit[test].any()
    # No translation and no tilt from a specific-force input.
    for test in ("surge", "sway", "heave", "surge->pitch", "sway->roll"):
        np.testing.assert_allclose(result.gain[test], 0.0, atol=1e-12)


def test_perfect_rotation_with_a_lever_arm_adds_the_tangential_force():
    # Head 1 m above the rotation centre (z down): felt f_x = g sin(theta) - theta'' * 1 m, so the
    # pitch->surge gain is |1 + omega^2 / g| (same phase) for small angles.
    result = run_omct(_PerfectRotation(), head_position=(0.0, 0.0, -1.0))
    np.testing.assert_allclose(result.gain["pitch->surge"], 1.0 + W**2 / G, rtol=2e-3)
    np.testing.assert_allclose(result.gain["pitch"], 1.0, atol=1e-5)


def test_perfect_tilt_gives_unit_gain_and_sign_convention():
    result = run_omct(_PerfectTilt())
    for test in ("surge->pitch", "sway->roll"):
        np.testing.assert_allclose(result.gain[test], 1.0, rtol=1e-9)
        np.testing.assert_allclose(result.phase_deg[test], 0.0, atol=1e-6)


class _OneToOne(_PerfectRotation):
    """Test filter: a 1:1 copy of the aircraft's motion, its rotation and its translation (the double
    integral of f minus gravity in head axes), refusing a pose beyond 10 m as a pose log's bound does.
    ``refused`` records (input DOF, samples, the error) of each run it refused."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.refused = []

    def run(self, motion):
        pose = np.array(super().run(motion).pose)
        phi, theta = pose[:, 3], pose[:, 4]
        gravity = G * np.column_stack([np.sin(theta), -np.sin(phi) * np.cos(theta), -np.cos(phi) * np.cos(theta)])
        acceleration = motion.specific_force - gravity
        velocity = np.cumsum(acceleration, axis=0) * self.dt
        pose[:, :3] = np.cumsum(velocity, axis=0) * self.dt
        beyond = np.argwhere(np.abs(pose[:, :3]) > 10.0)
        if beyond.size:
            k, i = beyond[0]
            dof = "surge sway heave".split()[int(np.argmax(np.ptp(motion.specific_force, axis=0)))]
            error = InputError(f"1:1 copy, sample {k} (t = {motion.t[k]:g} s): expected {'xyz'[i]} at most 10 m, "
                               f"got {pose[k, i]:.4g} m")
            self.refused.append((dof, len(motion), str(error)))
            raise error
        return PoseTrajectory(motion.t, pose)


def test_a_one_to_one_copy_has_no_tilt():
    # What the module docstring says of a simulator that copies the aircraft's motion 1:1: gain 1 in
    # the direct tests, 0 in the tilt coordinations (it translates, it does not tilt), and in the cross
    # couplings 1 at the centre of its rotation.
    small = {t: 0.01 for t in TESTS if TEST_INPUT_DOF[t] in ("surge", "sway", "heave")}  # [m/s^2]: within 10 m
    result = run_omct(_OneToOne(), head_position=(0.0, 0.0, 0.0), amplitudes=small)
    for test in ("pitch", "roll", "yaw", "pitch->surge", "roll->sway", "surge", "sway", "heave"):
        np.testing.assert_allclose(result.gain[test], 1.0, atol=3e-3, err_msg=test)
    for test in ("surge->pitch", "sway->roll"):
        np.testing.assert_array_equal(result.gain[test], 0.0)


def test_a_run_that_fails_is_marked_failed_and_the_others_are_measured():
    # A 1:1 copy goes past a pose log's 10-m bound at the slow translational runs: the whole OMCT
    # (20 s of an external program's work) ended there, the message naming a sample only.
    washout = _OneToOne()
    result = run_omct(washout, keep_going=True)
    assert washout.refused, "the test needs runs that fail"
    served = {"surge": ("surge", "surge->pitch"), "sway": ("sway", "sway->roll"), "heave": ("heave",)}
    expected = {test: np.zeros(W.size, dtype=bool) for test in TESTS}
    for dof, n, error in washout.refused:
        k = [sum(measurement_window(float(w), 0.01)[:2]) + omct._PAD for w in W].index(n)
        for test in served[dof]:
            expected[test][k] = True
            assert result.failures[test][k] == error
    for test in TESTS:
        np.testing.assert_array_equal(result.failed(test), expected[test], err_msg=test)
        assert np.isnan(result.gain[test][expected[test]]).all() and np.isfinite(result.gain[test][~expected[test]]).all()
    np.testing.assert_allclose(result.gain["pitch"], 1.0, atol=1e-3)
    # The table and the JSON say which points failed and why.
    text = result.table()
    surge = next(line for line in text.splitlines() if line.startswith("surge "))
    assert surge.split()[1:].count("FAILED") == int(expected["surge"].sum())
    points = sum(int(e.sum()) for e in expected.values())
    assert f"FAILED: {points} of 120 points, {len(washout.refused)} run(s):" in text
    assert f"  surge, surge->pitch at 0.1 rad/s: {washout.refused[0][2]}" in text
    data = json.loads(json.dumps(result.to_json_dict()))
    assert data["tests"]["surge"]["failed"][0] == washout.refused[0][2] and data["tests"]["pitch"]["failed"][0] is None


def test_a_run_that_fails_names_its_test_and_frequency():
    # Without keep_going the first failure ends the OMCT, as before, now saying where.
    with pytest.raises(InputError, match=r"^OMCT surge, surge->pitch at 0\.1 rad/s: 1:1 copy, sample \d+ "):
        run_omct(_OneToOne())

    class Broken(_PerfectRotation):  # fails every run: nothing to keep going with
        def run(self, motion):
            raise InputError("broken: expected nothing")

    with pytest.raises(InputError, match=r"^OMCT pitch, pitch->surge at 0\.1 rad/s: broken: expected nothing$"):
        run_omct(Broken(), keep_going=True)


# --------------------------------------------------------------------------- amplitudes and limits

def test_huge_amplitudes_touch_the_limits():
    huge = {"surge": 20.0, "surge->pitch": 20.0, "pitch": math.radians(30.0), "pitch->surge": math.radians(30.0)}
    result = run_omct(ClassicalWashout(), amplitudes=huge)
    for test in ("surge", "surge->pitch", "pitch", "pitch->surge"):
        assert result.touched_limit[test][3:8].all(), test
        assert not result.linear[test][3:8].any()
    np.testing.assert_allclose(result.amplitude["surge"], 20.0)
    # The other tests keep their defaults and stay linear.
    assert not result.touched_limit["roll"].any()
    default = default_amplitude("roll", float(W[0]), load_platform("hexapod-1.2m"))
    assert result.amplitude["roll"][0] == pytest.approx(default)


def test_default_amplitudes_are_small_and_inside_the_envelope():
    platform = load_platform("hexapod-1.2m")
    lim = platform.excursion_limits()
    for test in TESTS:
        a = np.array([default_amplitude(test, float(w), platform) for w in W])
        assert np.all(a > 0)
        if test in ("pitch", "roll", "yaw", "pitch->surge", "roll->sway"):
            assert a.max() <= math.radians(3.0) + 1e-15
            assert np.all(np.diff(a) <= 1e-15)        # never more at higher frequency
        else:
            assert a.max() <= 1.0 + 1e-15
            assert np.all(np.diff(a) >= -1e-15)       # more at higher frequency (less excursion)
    # A unity-gain simulator of a surge input would move A / omega^2: at 10 rad/s that is below
    # a quarter of the excursion limit.
    assert default_amplitude("surge", 10.0, platform) / 100 < 0.25 * lim.positive[0]


def test_callable_amplitudes_and_bad_amplitudes():
    washout = _linear_classical()
    result = run_omct(washout, amplitudes=lambda test, omega: 0.01)
    for test in TESTS:
        np.testing.assert_allclose(result.amplitude[test], 0.01)
    with pytest.raises(InputError, match="amplitudes"):
        run_omct(washout, amplitudes={"surge": -1.0})
    with pytest.raises(InputError, match="amplitudes"):
        run_omct(washout, amplitudes={"bogus": 1.0})
    with pytest.raises(InputError, match="washout"):
        run_omct(object())


def test_mpc_at_its_own_constraints_touched_a_limit():
    # 40 deg of pitch at 6.31 rad/s is beyond what the MPC's constraints let it follow (gain 0.25
    # against 0.73 at the default amplitude): it widens its bounds (stats.soft_violations) while its
    # safety limiter never acts, so only the stats tell. A large time_limit: no wall-clock fallbacks.
    washout = MPCWashout(time_limit=1.0)
    head = np.asarray(omct.DEFAULT_HEAD_POSITION, dtype=float)
    omega = float(W[9])
    n_settle, n_win, *_, hit = omct._one_run(washout, washout.platform, washout.limiter, head, "pitch", omega,
                                             math.radians(40.0), washout.dt, 0.0)
    record = washout.limiter.last_run  # the whole run's, as MPCWashout.run now records it
    assert record.limited.shape == (n_settle + n_win + omct._PAD,) and not record.limited.any()
    assert washout.stats.soft_violations > 0
    assert hit is True
    # At the default amplitude nothing was widened and nothing fell back: not flagged.
    amp = default_amplitude("pitch", omega, washout.platform)
    *_, hit = omct._one_run(washout, washout.platform, washout.limiter, head, "pitch", omega, amp, washout.dt, 0.0)
    assert washout.stats.soft_violations == 0 and washout.stats.fallbacks == 0
    assert hit is False


class _ZeroDt(_PerfectRotation):
    """A filter with a sample time of 0 s."""

    def __init__(self, dt=0.0):
        super().__init__(dt=dt)


def _small_result():
    nf = W.size
    return OMCTResult(W, TESTS, {t: np.ones(nf) for t in TESTS}, {t: np.zeros(nf) for t in TESTS},
                      {t: np.ones(nf) for t in TESTS}, {t: np.zeros(nf, dtype=bool) for t in TESTS},
                      {t: np.zeros(nf) for t in TESTS})


def _roll_logs(**kwargs):
    return omct_from_logs({"roll": _sine_logs(W, 0.5)}, **kwargs)


def _hexapod():
    return load_platform("hexapod-1.2m")


@pytest.mark.parametrize("call, message", [
    pytest.param(lambda: _roll_logs(amplitudes={"roll": [1, 2, 3]}), r"amplitudes\['roll'\]", id="logs-amplitudes-length"),
    pytest.param(lambda: _roll_logs(amplitudes={"roll": "big"}), r"amplitudes\['roll'\]", id="logs-amplitudes-string"),
    pytest.param(lambda: _roll_logs(touched_limit={"roll": [True, False]}), r"touched_limit\['roll'\]",
                 id="logs-touched-length"),
    pytest.param(lambda: _roll_logs(touched_limit={"roll": "no"}), r"touched_limit\['roll'\]", id="logs-touched-string"),
    pytest.param(lambda: omct_from_logs({"roll": 5}), r"logs\['roll'\]", id="logs-not-a-sequence"),
    pytest.param(lambda: _roll_logs(settle_time=-5.0), "settle_time", id="logs-settle-negative"),
    pytest.param(lambda: _roll_logs(settle_time=float("nan")), "settle_time", id="logs-settle-nan"),
    pytest.param(lambda: run_omct(ClassicalWashout(), amplitudes={"surge": "big"}), r"amplitudes\['surge'\]",
                 id="run-amplitudes-string"),
    pytest.param(lambda: run_omct(ClassicalWashout(), amplitudes=lambda test, omega: "x"),
                 r"amplitudes\('pitch', omega\)", id="run-amplitudes-callable-string"),
    pytest.param(lambda: run_omct(ClassicalWashout(), settle_time="20"), "settle_time", id="run-settle-string"),
    pytest.param(lambda: run_omct(ClassicalWashout(), settle_time=None), "settle_time", id="run-settle-none"),
    pytest.param(lambda: run_omct(_ZeroDt()), r"washout\.dt", id="run-dt-zero"),
    pytest.param(lambda: run_omct(_ZeroDt(-0.01)), r"washout\.dt", id="run-dt-negative"),
    pytest.param(lambda: default_amplitude("surge", 0.0, _hexapod()), "omega", id="default-amplitude-omega-zero"),
    pytest.param(lambda: default_amplitude("surge", -1.0, _hexapod()), "omega", id="default-amplitude-omega-negative"),
    pytest.param(lambda: _small_result().at("roll", 0.0), "omega", id="at-omega-zero"),
    pytest.param(lambda: sinusoid_phasor(np.arange(10.0), np.zeros(10), "1"), "omega", id="phasor-omega-string"),
])
def test_bad_input_is_an_input_error_naming_the_argument(call, message):
    with pytest.raises(InputError, match="^" + message + ": expected"):
        call()


# --------------------------------------------------------------------------- fidelity

@pytest.mark.parametrize("gain, phase, region", [
    (0.9, 5.0, "high"), (0.8, -10.0, "high"), (1.0, 0.0, "high"), (0.9, 355.0, "high"),
    (0.9, 20.0, "medium"), (0.6, 5.0, "medium"), (0.5, -30.0, "medium"),
    (0.6, 40.0, "low"), (0.3, 0.0, "low"), (0.9, 31.0, "low"), (float("nan"), 0.0, "low"),
])
def test_fidelity_regions(gain, phase, region):
    assert FidelityBoundaries().region(gain, phase) == region


def test_fidelity_reads_1_rad_s_from_the_result():
    nf = W.size
    gain = {t: np.full(nf, 0.1) for t in TESTS}
    phase = {t: np.zeros(nf) for t in TESTS}
    gain["pitch"][5], phase["pitch"][5] = 0.9, -5.0       # k = 5 is 1 rad/s
    gain["surge"][5], phase["surge"][5] = 0.6, 25.0
    zeros = {t: np.zeros(nf, dtype=bool) for t in TESTS}
    result = OMCTResult(W, TESTS, gain, phase, {t: np.ones(nf) for t in TESTS}, zeros,
                        {t: np.zeros(nf) for t in TESTS})
    fid = fidelity(result)
    assert set(fid) == {"pitch", "roll", "yaw", "surge", "sway", "heave"}
    assert fid["pitch"].region == "high" and fid["pitch"].gain == pytest.approx(0.9)
    assert fid["surge"].region == "medium" and fid["surge"].phase_deg == pytest.approx(25.0)
    assert fid["roll"].region == "low"
    strict = FidelityBoundaries(high_min_gain=0.95)
    assert result.fidelity(strict)["pitch"].region == "medium"
    # Between grid points: linear in log frequency.
    g, _ = result.at("pitch", math.sqrt(W[5] * W[6]))
    assert g == pytest.approx(0.5)


# --------------------------------------------------------------------------- logs

def test_logs_reproduce_run_omct(classical_result, tmp_path):
    r = classical_result
    from_logs = omct_from_logs(r.signals)
    for test in TESTS:
        np.testing.assert_allclose(from_logs.gain[test], r.gain[test], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(from_logs.phase_deg[test], r.phase_deg[test], atol=1e-9)
        # Logs know the amplitude of the input signal only: for pitch->surge and roll->sway that is
        # the aircraft's gravity-tilt force, g sin(angle), in m/s^2.
        expected = G * np.sin(r.amplitude[test]) if test in ("pitch->surge", "roll->sway") else r.amplitude[test]
        np.testing.assert_allclose(from_logs.amplitude[test], expected, rtol=1e-3)
    assert from_logs.units["pitch->surge"] == "m/s^2" and from_logs.units["pitch"] == "rad"
    # Through CSV files for one test, other tests not recorded.
    paths = [log.to_csv(tmp_path / f"surge_{k}.csv") for k, log in enumerate(r.signals["surge"])]
    from_files = omct_from_logs({"surge": paths})
    np.testing.assert_allclose(from_files.gain["surge"], r.gain["surge"], rtol=1e-12)
    assert np.isnan(from_files.gain["pitch"]).all()


def test_logs_of_a_known_sinusoid():
    dt, delay = 0.02, 0.3
    entries = []
    for w in W:
        n_settle, n_win, _ = measurement_window(float(w), dt)
        t = 100.0 + dt * np.arange(n_settle + n_win + 17)     # not ending on a whole period
        entries.append((t, 0.2 * np.sin(w * t), 0.1 + 0.14 * np.sin(w * (t - delay))))
    # Every accepted entry type: an OMCTLog, a dict, (t, vehicle, simulator) tuples.
    mixed = [OMCTLog(*entries[0]), dict(zip(("t", "vehicle", "simulator"), entries[1]))] + entries[2:]
    result = omct_from_logs({"roll": mixed})
    np.testing.assert_allclose(result.gain["roll"], 0.7, rtol=1e-9)
    expected = np.degrees(-W * delay)
    assert _phase_error_deg(result.phase_deg["roll"], expected).max() < 1e-6
    np.testing.assert_allclose(result.amplitude["roll"], 0.2, rtol=1e-9)
    with pytest.raises(InputError, match="entries"):
        omct_from_logs({"roll": entries[:3]})
    with pytest.raises(InputError, match="whole period"):
        omct_from_logs({"roll": [(np.arange(0, 5, 0.01), np.zeros(500), np.zeros(500))] * 12})
    with pytest.raises(InputError, match="tests"):
        omct_from_logs({"rol": entries})


def test_logs_with_epoch_time_stamps():
    # An epoch clock (t0 = 1.7e9 s: a float step there is 2.4e-7 s, 2.4e-5 of 10 ms), also printed
    # to the microsecond: the analytic gain and delay, as from t = 0.
    delay = 0.05
    expected = np.degrees(-W * delay)
    entries = _sine_logs(W, 0.7, delay, t0=1.7e9)
    micro = [(np.round(t, 6), u, y) for t, u, y in entries]
    for logs in (entries, micro):
        result = omct_from_logs({"roll": logs})
        np.testing.assert_allclose(result.gain["roll"], 0.7, rtol=1e-6)
        assert _phase_error_deg(result.phase_deg["roll"], expected).max() < 1e-4
    # A dropped sample and a time going back are still refused.
    t, u, y = entries[5]
    with pytest.raises(InputError, match="^t: expected uniform"):
        OMCTLog(np.delete(t, 700), np.delete(u, 700), np.delete(y, 700))
    t_back = t.copy()
    t_back[700] = t_back[699]
    with pytest.raises(InputError, match="^t: expected strictly increasing"):
        OMCTLog(t_back, u, y)


def test_logs_need_increasing_frequencies_and_report_without_1_rad_s():
    ws = [2.0, 3.0, 4.0]
    result = omct_from_logs({"roll": _sine_logs(ws, [0.5, 0.6, 0.7])}, frequencies=ws)
    np.testing.assert_allclose(result.gain["roll"], [0.5, 0.6, 0.7], rtol=1e-9)
    assert result.at("roll", math.sqrt(6.0))[0] == pytest.approx(0.55)    # linear in log frequency
    assert fidelity(result) == {}
    line = result.table().splitlines()[-1]
    assert line.startswith("fidelity at 1 rad/s") and "n/a" in line and "low" not in line
    data = json.loads(json.dumps(result.to_json_dict()))
    assert data["fidelity"]["roll"]["region"] is None and data["fidelity"]["roll"]["gain"] is None
    for bad in ([4.0, 1.0, 0.5], [1.0, 1.0, 2.0]):
        with pytest.raises(InputError, match="^frequencies: expected strictly increasing"):
            omct_from_logs({"roll": _sine_logs(bad, 0.6)}, frequencies=bad)


def test_no_phase_without_an_output():
    delay = 0.05
    zero = omct_from_logs({"roll": _sine_logs(W, 0.0)})
    np.testing.assert_array_equal(zero.gain["roll"], 0.0)
    assert np.isnan(zero.phase_deg["roll"]).all()
    assert zero.fidelity()["roll"].region == "low"
    # An exactly inverted output is +180 deg (the phase is in (-180, 180]), a tiny one keeps its phase.
    inverted = omct_from_logs({"roll": [(t, u, -u) for t, u, _ in _sine_logs(W, 1.0)]})
    np.testing.assert_array_equal(inverted.phase_deg["roll"], 180.0)
    tiny = omct_from_logs({"roll": _sine_logs(W, 1e-6, delay)})
    assert _phase_error_deg(tiny.phase_deg["roll"], np.degrees(-W * delay)).max() < 1e-6


# --------------------------------------------------------------------------- reports

def test_table_json_and_plot(classical_result, tmp_path):
    r = classical_result
    text = r.table()
    for test in TESTS:
        assert test in text
    assert "1.58" in text and "fidelity" in text
    data = json.loads(json.dumps(r.to_json_dict()))
    assert set(data["tests"]) == set(TESTS)
    assert data["tests"]["surge->pitch"]["gain"][0] == pytest.approx(r.gain["surge->pitch"][0])
    assert len(data["frequencies_rad_s"]) == 12
    path = plot_omct(r, tmp_path / "omct.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 20_000


def test_report_of_partial_logs():
    entries = _sine_logs(W, 0.6)
    entries[0] = None
    result = omct_from_logs({"roll": entries})
    text = result.table()
    assert "nan" not in text and "recorded on" not in text and "(recorded)" in text.splitlines()[0]
    lines = {line.split()[0]: line for line in text.splitlines() if line.split() and line.split()[0] in TESTS}
    assert lines["pitch"].split()[1:] == ["n/a"] * 12
    assert lines["roll"].split()[1:4] == ["gain", "n/a", "0.600"]
    fid = text.splitlines()[-1]
    assert "roll medium (0.60, " in fid and "pitch" not in fid.split(";")[0] and "low" not in fid
    assert set(fidelity(result)) == {"roll"}
    data = json.loads(json.dumps(result.to_json_dict()))
    assert data["fidelity"]["roll"]["region"] == "medium" and data["fidelity"]["pitch"]["region"] is None


def test_omct_json_that_is_one_of_its_outputs_is_refused_first(tmp_path, capsys):
    from cueing.cli import main

    assert main(["omct", "--out", str(tmp_path), "--json", str(tmp_path / "omct.txt")]) == 2
    assert "--json: expected a file other than the outputs in --out" in capsys.readouterr().err
    assert not (tmp_path / "omct.png").exists()
