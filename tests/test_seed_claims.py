"""The claims of Gum 1973, Section III, on the cases of cueing.seed_report (tolerances stated)."""

import numpy as np
import pytest

from cueing import seed_report
from cueing.perception import HeadBlocks, NeckParams, Otolith, SemicircularCanal


def test_canal_impulse_turns_negative_20_to_25_s_after_it_ends():
    case = seed_report.canal_impulse(duration=60.0)
    perceived = case.outputs["perceived_angular_velocity"]
    impulse_end = 6.0
    first_negative = case.t[np.flatnonzero(perceived < 0)[0]]
    # Seed: "about 25 seconds after the positive impulse input ends"; the issue asks 20-25 s.
    # The linear model crosses zero 19.25 s after the end (19.55 s with the delay); the 2-deg/s
    # threshold moves the first perceived negative later by an amount that depends on the
    # impulse's size, which the seed does not give (case: 10 deg/s^2; 5 gives 26.3 s, 50 20.05 s).
    assert 20.0 <= first_negative - impulse_end <= 25.0
    assert perceived.max() > 0.3  # a clear positive sensation first (rad/s)
    # The cupula itself never goes negative: the reversal is adaptation.
    assert case.outputs["cupula"].min() > -1e-9


def test_canal_doublet_negative_lobe_disproportionately_large():
    case = seed_report.canal_doublet()
    cupula, perceived = case.outputs["cupula"], case.outputs["perceived_angular_velocity"]
    cupula_ratio = -cupula.min() / cupula.max()
    perceived_ratio = -perceived.min() / perceived.max()
    # The perceived negative lobe is larger relative to the positive one than the cupula's is.
    assert perceived_ratio > 1.3 * cupula_ratio


def test_otolith_impulse_settles_and_removal_is_negative():
    case = seed_report.otolith_impulse()
    t, p = case.t, case.outputs["perceived_specific_force"]
    force = seed_report.OTOLITH_FORCE
    threshold = Otolith().threshold
    before_removal = p[(t > 24.0) & (t < 26.0)]
    # Decays to a fixed non-zero level: the DC gain 1, less the dead zone (within 3 %).
    assert before_removal.mean() == pytest.approx(force - threshold, rel=0.03)
    assert p.max() > 1.5 * before_removal.mean()  # the onset is sensed more strongly
    after = p[t > 26.0]
    assert after.min() < -threshold  # removal sensed as a negative acceleration
    assert -after.min() < p.max()    # weaker than the onset
    # Linear dynamics mirror the removal's undershoot on the onset's overshoot (the dead zone
    # cancels; 4 % short: the level still decays at 25 s). With Young & Meiry's 13.2-s lead (the
    # seed names the lead, not its value) the overshoot is 1.0 of the sustained level, so the
    # seed's "slight" negative comes out as large as the level itself: a known deviation (a lead
    # of 8 s would give a third of it).
    assert -after.min() == pytest.approx(p.max() - before_removal.mean(), rel=0.06)
    assert -after.min() > 0.9 * before_removal.mean()


def test_otolith_doublet_enhanced_negative():
    case = seed_report.otolith_doublet()
    p = case.outputs["perceived_specific_force"]
    assert -p.min() > 1.3 * p.max()


def _gain_at(name, hz):
    w, gain, _ = seed_report.frequency_responses(np.array([2 * np.pi * hz]))[name]
    return gain[0]


@pytest.mark.parametrize("name", ["canal", "otolith"])
def test_vestibular_models_fall_off_beyond_0_1_hz(name):
    # Between 0.1 Hz and 1 Hz the gain falls by more than half (Fig. 26, 27).
    assert _gain_at(name, 1.0) < 0.5 * _gain_at(name, 0.1)


def test_otolith_is_up_to_0_1_hz_and_the_canal_peaks_below():
    # The otolith's gain peaks near 0.1 Hz (poles 0.03 and 0.24 Hz, lead zero 0.012 Hz). The
    # canal's, for acceleration input, peaks near 0.01 Hz (adaptation 30 s, pole 0.0625 rad/s)
    # and is at 0.16 of its peak by 0.1 Hz: the seed's "falling off beyond 0.1 hertz" fits it
    # only as "falls there too".
    assert _gain_at("otolith", 0.1) > max(_gain_at("otolith", hz) for hz in (0.01, 0.03, 0.3, 1.0))
    assert _gain_at("canal", 0.01) > 5 * _gain_at("canal", 0.1)


@pytest.mark.parametrize("name", ["neck_spindle", "seat_pressure"])
def test_neck_and_seat_stay_up_to_about_2_hz(name):
    low = _gain_at(name, 0.05)
    assert _gain_at(name, 2.0) > 0.9 * low     # still up at 2 Hz (Fig. 28, 29)
    assert _gain_at(name, 12.0) < 0.6 * low    # and falling off well beyond it


def test_canal_velocity_form_is_unity_at_1_rad_s():
    w, gain, phase = seed_report.frequency_responses(np.array([1.0]))["canal_velocity"]
    assert gain[0] == pytest.approx(1.0, rel=1e-9)


def test_spindle_senses_torque_disturbance_with_little_delay():
    for case in seed_report.head_disturbances():
        u, fb = case.inputs["disturbance_acceleration"], case.outputs["spindle_feedback"]
        onset = np.flatnonzero(u > 0)[0]
        # Feedback reaches half its plateau within 0.1 s of the torque onset.
        plateau = fb[np.flatnonzero(case.t < 4.9)[-1]]
        half = np.flatnonzero(fb > 0.5 * plateau)[0]
        assert (half - onset) * seed_report.DT < 0.1
        # and has the form of the input: strongly correlated with it.
        assert np.corrcoef(u, fb)[0, 1] > 0.9  # 0.93: the lead overshoots at the edges


def test_head_follows_voluntary_commands():
    for case in seed_report.head_commands():
        command, angle = case.inputs["head_angle_command"], case.outputs["head_angle"]
        settled = angle[case.t > 4.0]
        assert np.abs(settled - command[-1]).max() < 0.03 * command[-1]


def test_seat_compression_follows_force_and_perception_fades():
    case = seed_report.seat_doublet()
    t, u = case.t, case.inputs["force"]
    compression, perceived = case.outputs["compression"], case.outputs["perceived_pressure"]
    assert np.corrcoef(u, compression)[0, 1] > 0.97
    lobe = (t > 1.0) & (t < 5.0)
    peak = perceived[lobe].max()
    assert peak > 0
    # Perceived pressure fades within seconds: below 10 % of its peak by the lobe's end.
    assert perceived[np.flatnonzero(t < 4.99)[-1]] < 0.1 * peak


def test_lateral_aircraft_lags():
    case = seed_report.lateral_aircraft()
    otolith_lag = seed_report.lag_s(case.inputs["lateral_specific_force"], case.outputs["perceived_lateral_force"])
    canal_lag = seed_report.lag_s(case.inputs["yaw_rate"], case.outputs["perceived_yaw_rate"])
    # Seed: otolith about 0.5 s. We get 0.37 s (phase of the model at the 2.5 rad/s mode).
    assert 0.3 <= otolith_lag <= 0.6
    # Seed: canal about 0.25 s. We get 0.38 s: 0.08 s of canal dynamics plus the seed's own
    # 0.3 s central delay, which the seed's 0.25 s cannot include in full (the seed's numbers
    # disagree with each other: see the strict xfail below).
    assert 0.3 <= canal_lag <= 0.45
    linear = SemicircularCanal().with_params(delay=0.0, threshold=0.0).simulate(
        case.t, case.inputs["yaw_acceleration"]).perceived_angular_velocity
    assert seed_report.lag_s(case.inputs["yaw_rate"], linear) == pytest.approx(canal_lag - 0.3, abs=0.011)


@pytest.mark.xfail(strict=True, reason="known deviation: the seed's canal lags its aircraft's yaw rate by about "
                   "0.25 s, less than its own 0.3-s central delay; the model lags 0.38 s")
def test_lateral_aircraft_canal_lag_is_the_seeds_quarter_second():
    case = seed_report.lateral_aircraft()
    canal_lag = seed_report.lag_s(case.inputs["yaw_rate"], case.outputs["perceived_yaw_rate"])
    assert canal_lag == pytest.approx(0.25, abs=0.05)


def test_neck_and_seat_respond_before_the_otolith():
    case = seed_report.common_lateral_force()
    onset = np.flatnonzero(case.inputs["lateral_specific_force"] > 0)[0]

    def rise_time(x):
        x = np.abs(x)
        return (np.flatnonzero(x > 0.5 * x.max())[0] - onset) * seed_report.DT

    assert rise_time(case.outputs["neck_spindle"]) < 0.1
    assert rise_time(case.outputs["seat_pressure_left"]) < 0.2
    assert rise_time(case.outputs["otolith"]) > 2 * rise_time(case.outputs["seat_pressure_left"])


def test_appendix_b_head_inertia():
    head = HeadBlocks()
    assert head.inertia_integrals()[0] == pytest.approx(25.1e-6, rel=0.005)
    assert head.inertia_integrals()[1] == pytest.approx(3.38e-6, rel=0.005)
    assert head.volume == pytest.approx(0.00432, rel=0.005)
    assert head.density == pytest.approx(1.06e3, rel=0.01)
    assert head.lateral_inertia == pytest.approx(0.0304, rel=0.01)
    # The derived pivot-to-centre-of-mass distance the neck model uses.
    assert NeckParams().centre_of_mass_height == pytest.approx(head.centre_of_mass_height)
    assert 0.03 < head.centre_of_mass_height < 0.06
