import json
import re
import subprocess
import sys

import numpy as np
import pytest

from cueing import HeadMotion, InputError, io
from cueing.felt_motion import felt_motion
from cueing.scoring.logs import score_logs
from platforms import PoseTrajectory, load_platform

HEAD = (0.0, 0.0, -1.0)
PLATFORM = load_platform("hexapod-1.2m")


def _pose(t, shift=0.0):
    s = t - shift
    pose = np.zeros((t.size, 6))
    pose[:, 0] = 0.08 * np.sin(0.9 * s) * np.exp(-0.02 * s)
    pose[:, 1] = 0.05 * np.sin(1.7 * s + 0.3)
    pose[:, 2] = 0.03 * np.sin(2.3 * s)
    pose[:, 3] = 0.04 * np.sin(1.1 * s + 1.0)
    pose[:, 4] = 0.05 * np.sin(0.7 * s)
    pose[:, 5] = 0.06 * np.sin(1.3 * s + 0.5)
    return pose


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    t = np.arange(0, 40, 0.01)
    vehicle = felt_motion(PoseTrajectory(t, _pose(t)), HEAD)
    io.write_motion(d / "vehicle.csv", vehicle)
    io.write_trajectory(d / "pose.csv", t, _pose(t))
    io.write_legs(d / "legs.csv", t, PLATFORM.leg_lengths(_pose(t)))
    io.write_trajectory(d / "delayed.csv", t, _pose(t, shift=0.12))
    return d


def test_a_simulator_that_reproduces_the_vehicle_scores_zero(logs):
    score = score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD)
    assert score.total_cost == 0.0
    assert score.delay_s == 0.0
    assert not score.alignment.resampled
    assert all(g.gain == pytest.approx(1.0, abs=1e-9) and g.phase_deg == pytest.approx(0.0, abs=1e-6)
               for g in score.gain_phase)
    assert len(score.gain_phase) >= 6


def test_leg_and_pose_logs_give_the_same_score(logs):
    pose = score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD)
    legs = score_logs(logs / "vehicle.csv", logs / "legs.csv", PLATFORM, HEAD)
    assert legs.simulator_kind == "legs"
    assert legs.total_cost == pytest.approx(pose.total_cost, abs=1e-9)
    assert legs.delay_s == pose.delay_s
    np.testing.assert_allclose(legs.evaluation.trajectory.pose, pose.evaluation.trajectory.pose, atol=1e-10)


def test_the_delay_estimate_recovers_an_injected_delay(logs):
    score = score_logs(logs / "vehicle.csv", logs / "delayed.csv", PLATFORM, HEAD)
    assert score.delay_s == pytest.approx(0.12, abs=1e-9)   # 12 whole samples
    assert score.total_cost > 0


def _pulses(t, frequency_hz):
    """Three one-period sine pulses at frequency_hz, Hann-shaped, apart from rests."""
    s = np.zeros_like(t)
    for start in (2.0, 2.0 + 2.5 / frequency_hz, 2.0 + 4.5 / frequency_hz):
        u = (t - start) * frequency_hz
        inside = (u >= 0) & (u <= 1)
        s[inside] += np.sin(2 * np.pi * u[inside]) * np.sin(np.pi * u[inside]) ** 2
    return s


def _pulse_motion(t, s):
    f = np.tile([0.0, 0.0, -9.80665], (t.size, 1))
    f[:, 0] += 1.0 * s    # surge [m/s^2]
    w = np.zeros((t.size, 3))
    w[:, 1] = 0.1 * s     # pitch rate [rad/s]
    return HeadMotion(t, f, w)


@pytest.mark.parametrize("frequency_hz", [0.1, 1.0])
@pytest.mark.parametrize("rate_hz", [100, 200])
def test_an_exact_copy_delayed_by_whole_samples_is_estimated_exactly(frequency_hz, rate_hz):
    # Dividing the cross-correlation by the overlap's length read slow motion one sample late: at
    # 0.1 Hz an exact copy read -10 ms (-5 ms at 200 Hz) and 50/100/200 ms 60/110/210 ms, and the
    # correlation printed reached 1.04. An exact copy has a coefficient of 1 at its delay, and no
    # lag can have more.
    from cueing.scoring.logs import estimate_delay

    dt = 1.0 / rate_hz
    t = np.arange(0.0, 8.0 / frequency_hz + 4.0, dt)
    s = _pulses(t, frequency_hz)
    for k in (0, 1, 5 * rate_hz // 100, 10 * rate_hz // 100, 20 * rate_hz // 100, 50 * rate_hz // 100):
        delayed = np.concatenate([np.zeros(k), s[:s.size - k]])
        estimate = estimate_delay(_pulse_motion(t, s), _pulse_motion(t, delayed))
        assert estimate.delay_s == pytest.approx(k * dt, abs=1e-12), (k, estimate)
        assert estimate.correlation == pytest.approx(1.0, abs=1e-9) and estimate.correlation <= 1.0
        assert float(estimate.text().split("correlation ")[1].rstrip(")")) <= 1.0


def test_the_delay_correlation_is_never_above_one():
    # A correlation coefficient is within [-1, 1], for a copy with noise too (the old estimate
    # printed 1.03 for this one).
    from cueing.scoring.logs import estimate_delay

    rng = np.random.default_rng(7)
    t = np.arange(0.0, 12.0, 0.01)
    s = _pulses(t, 1.0)
    noisy = np.concatenate([np.zeros(40), s[:-40]]) + 1e-5 * rng.standard_normal(t.size)
    estimate = estimate_delay(_pulse_motion(t, s), _pulse_motion(t, noisy))
    assert estimate.delay_s == pytest.approx(0.4, abs=1e-12)
    assert -1.0 <= estimate.correlation <= 1.0


@pytest.mark.parametrize("name", ["seed-lateral-aircraft", "jsbsim-737-roll-into-turn", "jsbsim-c172x-dutch-roll"])
def test_the_delay_of_a_washed_out_motion_is_its_transport_delay(name):
    # A washout leads its input at low frequencies: the signals' correlation read that lead as a
    # negative delay (-430, -1350 and -380 ms here for no delay at all; -420 ms on cueing run's own
    # 737 Dutch roll logs). The estimate must find the delay added to the washout's motion.
    from cueing import maneuvers
    from cueing.evaluation import DEFAULT_HEAD_POSITION, evaluate
    from cueing.scoring.logs import MIN_DELAY_CORRELATION, estimate_delay
    from cueing.washout import ClassicalWashout

    motion = maneuvers.load(name)
    pose = evaluate(ClassicalWashout(platform=PLATFORM, dt=motion.dt), motion, PLATFORM).trajectory.pose
    for delay in (0.0, 0.1):
        k = int(round(delay / motion.dt))
        delayed = np.vstack([np.repeat(pose[:1], k, axis=0), pose[:pose.shape[0] - k]])
        estimate = estimate_delay(motion, felt_motion(PoseTrajectory(motion.t, delayed), DEFAULT_HEAD_POSITION))
        assert estimate.delay_s == pytest.approx(delay, abs=1e-9), estimate
        assert estimate.correlation >= MIN_DELAY_CORRELATION


def test_a_motion_that_is_no_delayed_washout_of_the_vehicles_has_no_delay_estimate():
    # The F-16 pull-up is mostly beyond the platform: what the washout makes of it correlates at
    # 0.06 at best, and the lag of that best says nothing.
    from cueing import maneuvers
    from cueing.evaluation import DEFAULT_HEAD_POSITION, evaluate
    from cueing.scoring.logs import estimate_delay
    from cueing.washout import ClassicalWashout

    motion = maneuvers.load("jsbsim-f16-pull-up")
    trajectory = evaluate(ClassicalWashout(platform=PLATFORM, dt=motion.dt), motion, PLATFORM).trajectory
    estimate = estimate_delay(motion, felt_motion(trajectory, DEFAULT_HEAD_POSITION))
    assert estimate.delay_s is None and estimate.correlation < 0.25
    assert estimate.text().startswith("n/a (the logs' motions correlate too weakly for a delay: 0.0")


def test_logs_too_short_for_a_lag_have_no_delay_estimate():
    from cueing.scoring.logs import estimate_delay

    t = np.arange(9) * 0.01  # fewer than the 4 + 4 edge samples and two lags
    motion = felt_motion(PoseTrajectory(t, _pose(t)), HEAD)
    assert estimate_delay(motion, motion).text() == "n/a (the logs are too short for a delay)"


def test_with_no_motion_in_either_log_there_is_no_delay_to_estimate(tmp_path):
    # An idle session (the vehicle parked, the platform at neutral) printed a delay of -500 ms, the
    # edge of the search, for a correlation of nothing.
    t = np.arange(0, 10, 0.01)
    io.write_motion(tmp_path / "vehicle.csv", felt_motion(PoseTrajectory(t, np.zeros((t.size, 6))), HEAD))
    io.write_trajectory(tmp_path / "pose.csv", t, np.zeros((t.size, 6)))
    score = score_logs(tmp_path / "vehicle.csv", tmp_path / "pose.csv", PLATFORM, HEAD)
    assert score.delay_s is None and score.total_cost == 0.0
    assert "estimated simulator delay: n/a (no channel moves in both logs)" in score.table()
    assert score.to_json_dict()["delay_s"] is None


def test_another_rate_with_dropped_samples_and_an_offset_is_resampled(logs, tmp_path):
    t = np.arange(3.0, 38.0, 1 / 60)          # 60 Hz, starts late and ends early
    t = np.delete(t, [100, 101, 102, 900])    # dropped samples
    io.write_trajectory(tmp_path / "sim60.csv", t, _pose(t))
    score = score_logs(logs / "vehicle.csv", tmp_path / "sim60.csv", PLATFORM, HEAD)
    a = score.alignment
    assert a.resampled and a.gaps == 2 and a.start_s == pytest.approx(3.0) and a.end_s <= 38.0
    assert "Resampled" in a.note and "60" in a.note
    # The spline reproduces the smooth motion: the delay is zero and the error small (the same
    # pose at 100 Hz scores exactly zero: test_a_simulator_that_reproduces_the_vehicle_scores_zero).
    assert score.delay_s == 0.0
    assert score.evaluation.cost.channels["otolith_x"].rms < 0.2


@pytest.mark.parametrize("text, message", [
    ("time_s,x_m,y_m\n0,0,0\n0.01,0,0\n", r"line 1: expected the columns of a pose log .* missing z_m"),
    ("time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n0,0,0,0,0,0,0\n0.01,0,nan,0,0,0,0\n",
     r"line 3, column 3 \(y_m\): expected a finite number, got 'nan'"),
    ("# c\ntime_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n0.02,0,0,0,0,0,0\n0.01,0,0,0,0,0,0\n",
     r"line 4, column 1 \(time_s\): expected a time after 0.02 s"),
    ("time_s,leg1_m,leg2_m,leg3_m,leg4_m,leg5_m,leg6_m\n100,1.21,1.21,1.21,1.21,1.21,1.21\n"
     "101,1.21,1.21,1.21,1.21,1.21,1.21\n", r"expected a log overlapping"),
    ("time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,leg1_m\n", r"mixed with leg1_m"),
    # Beyond any platform's pose: a log in mm or degrees, or a corrupt sample (1e300 was scored inf).
    ("time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n0,0,0,0,0,0,0\n0.01,0,1e300,0,0,0,0\n",
     r"line 3, column 3 \(y_m\): expected at most 10 m in size .* got 1e\+300"),
    ("time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n0,0,0,0,0,0,0\n0.01,0,0,0,0,-5.7,0\n",
     r"line 3, column 6 \(pitch_rad\): expected at most 3.14159 rad in size .* got -5.7"),
    # Three samples of a 40-s run (or a log in ms): once scored, perfectly, on their 0.02 s.
    ("time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n0,0,0,0,0,0,0\n0.01,0,0,0,0,0,0\n0.02,0,0,0,0,0,0\n",
     r"expected at least 4 samples within the overlap with .*vehicle.csv \(0 to 0.02 s\), got 3"),
])
def test_malformed_simulator_logs_name_file_line_and_column(logs, tmp_path, text, message):
    path = tmp_path / "sim.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as error:
        score_logs(logs / "vehicle.csv", path, PLATFORM, HEAD)
    assert "sim.csv" in str(error.value)


def test_score_command_never_writes_over_its_input(logs, tmp_path):
    vehicle = tmp_path / "vehicle.csv"
    vehicle.write_bytes((logs / "vehicle.csv").read_bytes())
    before = vehicle.read_bytes()
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "score", "--vehicle", str(vehicle), "--simulator",
                             str(logs / "pose.csv"), "--out", str(tmp_path / "score"), "--json", str(vehicle)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "--json: expected a file other than the inputs" in result.stderr
    assert vehicle.read_bytes() == before


@pytest.mark.parametrize("json_name, message", [
    ("score/report.md", "--json: expected a file other than the outputs in --out, got '.*report.md', which this "
                        "command writes there"),
    ("score", "--json: expected a file, got '.*score', the --out directory")])
def test_score_json_that_is_the_report_or_its_directory_is_refused_first(logs, tmp_path, capsys, json_name, message):
    # --json s/report.md replaced the report by the JSON (exit 0); --json s failed only after the
    # work, once --out had made s.
    from cueing.cli import main

    out = tmp_path / "score"
    if json_name == "score/report.md":
        out.mkdir()
        (out / "report.md").write_text("an earlier report\n")
    argv = ["score", "--vehicle", str(logs / "vehicle.csv"), "--simulator", str(logs / "pose.csv"), "--out", str(out),
            "--json", str(tmp_path / json_name)]
    assert main(argv) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (out / "perception.png").exists()  # refused before the work
    if json_name == "score/report.md":
        assert (out / "report.md").read_text() == "an earlier report\n"


def test_score_command_writes_table_report_and_json(logs, tmp_path):
    out = tmp_path / "score"
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "score", "--vehicle", str(logs / "vehicle.csv"),
                             "--simulator", str(logs / "delayed.csv"), "--platform", "hexapod-1.2m",
                             "--head", "0,0,-1", "--out", str(out), "--json", str(tmp_path / "s.json")],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "estimated simulator delay: 120 ms" in result.stdout
    figures = json.loads((tmp_path / "s.json").read_text())
    assert figures["delay_s"] == pytest.approx(0.12, abs=0.0100001)
    assert figures["total_cost"] > 0 and "otolith_x" in figures["cost"]["channels"]
    report = (out / "report.md").read_text()
    assert "perception.png" in report and (out / "perception.png").stat().st_size > 10_000


def test_a_log_from_engagement_scored_from_rest_matches_evaluate(logs, tmp_path):
    # A classical washout engaged at t = 0 on the fixture's vehicle motion, which already
    # accelerates at its first sample: the washout's first command moves the platform.
    from cueing.evaluation import evaluate
    from cueing.washout import ClassicalWashout

    vehicle = io.read_motion(logs / "vehicle.csv")
    washout = ClassicalWashout(platform=PLATFORM, dt=vehicle.dt, seat=None)
    run = evaluate(washout, vehicle, PLATFORM, head_position=HEAD)
    io.write_trajectory(tmp_path / "engaged.csv", run.trajectory.t, run.trajectory.pose)
    at_rest = score_logs(logs / "vehicle.csv", tmp_path / "engaged.csv", PLATFORM, HEAD, platform_at_rest=True)
    # From the platform's rest, the log's score is evaluate()'s: the same pilot, started the same way.
    assert at_rest.total_cost == pytest.approx(run.cost.total, rel=1e-9)
    assert at_rest.platform_at_rest and "at rest at its first logged pose" in at_rest.table()
    # From the first sample (the default, for a log that may start mid-run) the first command is
    # taken as felt forever: another score.
    mid_run = score_logs(logs / "vehicle.csv", tmp_path / "engaged.csv", PLATFORM, HEAD)
    assert not mid_run.platform_at_rest
    assert abs(mid_run.total_cost - run.cost.total) > 0.01 * run.cost.total


def test_score_command_platform_at_rest_flag(logs, tmp_path):
    result = subprocess.run([sys.executable, "-m", "cueing.cli", "score", "--vehicle", str(logs / "vehicle.csv"),
                             "--simulator", str(logs / "pose.csv"), "--platform-at-rest", "--out",
                             str(tmp_path / "score"), "--json", str(tmp_path / "s.json")],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "simulator's pilot starts from the platform at rest" in result.stdout
    figures = json.loads((tmp_path / "s.json").read_text())
    # The vehicle's motion replayed exactly, but the simulator's pilot starts at rest while the
    # vehicle's was in its first sample's steady state: no longer zero.
    assert figures["platform_at_rest"] is True and figures["total_cost"] > 0


# ------------------------------------------------------------------ the seat

@pytest.fixture(scope="module")
def seat_run(tmp_path_factory):
    """The default classical washout, with its sustained-force seat, engaged on the c172x Dutch roll, and its logs."""
    from cueing import maneuvers
    from cueing.evaluation import evaluate
    from cueing.washout import ClassicalWashout

    d = tmp_path_factory.mktemp("seat_run")
    motion = maneuvers.load("jsbsim-c172x-dutch-roll")
    run = evaluate(ClassicalWashout(platform=PLATFORM, dt=motion.dt), motion, PLATFORM, head_position=HEAD)
    seat = run.seat_command
    io.write_motion(d / "vehicle.csv", motion)
    io.write_trajectory(d / "trajectory.csv", run.trajectory.t, run.trajectory.pose)
    io.write_seat_log(d / "seat.csv", seat.t, seat.load_g, seat.lateral_g)
    return d, run


def test_a_run_with_its_seat_scored_from_its_logs_matches_evaluate(seat_run, tmp_path):
    d, run = seat_run
    assert np.abs(run.seat_pressure).max() > 100.0   # the seat works on this maneuver [Pa]
    score = score_logs(d / "vehicle.csv", d / "trajectory.csv", PLATFORM, HEAD, platform_at_rest=True,
                       seat=d / "seat.csv")
    assert score.total_cost == pytest.approx(run.cost.total, rel=1e-9)
    assert score.evaluation.cost.channels["seat_left"].rms == pytest.approx(run.cost.channels["seat_left"].rms,
                                                                           rel=1e-9)
    np.testing.assert_allclose(score.evaluation.seat_pressure, run.seat_pressure, rtol=0, atol=1e-9)
    assert "seat: " + str(d / "seat.csv") in score.table()
    # The command itself, not its file, scores the same.
    given = score_logs(d / "vehicle.csv", d / "trajectory.csv", PLATFORM, HEAD, platform_at_rest=True,
                       seat=run.seat_command)
    assert given.total_cost == pytest.approx(run.cost.total, rel=1e-9)
    # Without the seat's log the seat is scored as idle, another score, and the report says so.
    idle = score_logs(d / "vehicle.csv", d / "trajectory.csv", PLATFORM, HEAD, platform_at_rest=True)
    assert abs(idle.total_cost - run.cost.total) > 0.01 * run.cost.total
    assert idle.evaluation.seat_pressure is None
    assert "seat: none logged, scored as idle" in idle.table()
    figures = json.loads(json.dumps(idle.to_json_dict()))
    assert figures["seat"] == "none logged, scored as idle" and figures["seat_file"] is None
    assert json.loads(json.dumps(score.to_json_dict()))["seat_file"] == str(d / "seat.csv")


def test_a_seat_log_from_mid_run_starts_settled_at_its_first_command(logs, tmp_path):
    # Mid-run (the default), every model starts in its first sample's steady state: so does the seat, a
    # constant command is a constant pressure change from the first sample (from rest its lag rises over 0.1 s).
    t = np.arange(0, 40, 0.01)
    io.write_seat_log(tmp_path / "seat.csv", t, np.full(t.size, 1.3), np.full(t.size, 0.1))
    mid_run = score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD, seat=tmp_path / "seat.csv")
    p = mid_run.evaluation.seat_pressure
    assert np.abs(p[-1]).min() > 100.0
    np.testing.assert_allclose(p, np.repeat(p[-1:], t.size, axis=0), rtol=1e-9)
    at_rest = score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD, seat=tmp_path / "seat.csv",
                         platform_at_rest=True)
    assert np.all(np.abs(at_rest.evaluation.seat_pressure[0]) < 0.1 * np.abs(p[0]))


def test_a_seat_log_that_does_not_fit_the_other_logs_is_refused(logs, tmp_path):
    t = np.arange(0, 30, 0.01)
    io.write_seat_log(tmp_path / "seat.csv", t, np.ones(t.size), np.zeros(t.size))
    with pytest.raises(InputError, match=r"seat\.csv: expected a seat log covering .* 0 to 39\.99 s, got 0 to 29\.99 s"):
        score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD, seat=tmp_path / "seat.csv")
    t = np.arange(0, 41, 0.05)
    io.write_seat_log(tmp_path / "seat20.csv", t, np.ones(t.size), np.zeros(t.size))
    with pytest.raises(InputError, match=r"seat20\.csv: expected a seat log .* step at most 2 x the vehicle's "
                                         r"\(0\.02 s\), got 0\.05 s"):
        score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD, seat=tmp_path / "seat20.csv")
    t = np.arange(0, 41, 0.02)
    io.write_seat_log(tmp_path / "seat50.csv", t, np.ones(t.size), np.zeros(t.size))
    score = score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD, seat=tmp_path / "seat50.csv")
    assert "seat50.csv (seat command log, resampled from 50 Hz onto the vehicle's 100-Hz grid" in score.table()
    np.testing.assert_allclose(score.evaluation.seat_command.load_g, 1.0, rtol=0, atol=1e-12)
    with pytest.raises(InputError, match=r"seat: expected a seat log's path, a SeatCommand or None, got int"):
        score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD, seat=3)
    with pytest.raises(InputError, match=r"seat_model: expected a SustainedForceSeat or None, got str"):
        score_logs(logs / "vehicle.csv", logs / "pose.csv", PLATFORM, HEAD, seat=tmp_path / "seat.csv",
                   seat_model="default")


# ------------------------------------------------------------------ time bases

def test_a_large_clock_scores_as_at_zero(logs, tmp_path):
    # Seconds since boot after a year of uptime: the crop's tolerance grew with the clock (0.03 s at 3e7 s),
    # took vehicle samples outside the simulator's log and the spline extrapolated into them.
    vehicle = io.read_motion(logs / "vehicle.csv")
    scores = []
    for t0 in (0.0, 3e7):
        t = t0 + np.arange(vehicle.t.size) * 0.01
        io.write_motion(tmp_path / f"v{t0:g}.csv", HeadMotion(t, vehicle.specific_force, vehicle.angular_velocity,
                                                                vehicle.angular_acceleration))
        io.write_trajectory(tmp_path / f"s{t0:g}.csv", t[500:3500], _pose(vehicle.t[500:3500], shift=0.12))
        scores.append(score_logs(tmp_path / f"v{t0:g}.csv", tmp_path / f"s{t0:g}.csv", PLATFORM, HEAD))
    at_zero, late = scores
    assert late.alignment.vehicle_samples == at_zero.alignment.vehicle_samples == 3000
    # The same samples on both clocks: equal but for the round-off of differencing times near 3e7 s.
    assert late.total_cost == pytest.approx(at_zero.total_cost, rel=1e-9)
    assert "30000005 to 30000034.99 s" in late.alignment.note
    assert late.total_cost > 0.1


def _one_in(logs, tmp_path, t, name="sim.csv"):
    io.write_trajectory(tmp_path / name, t, _pose(t))
    return tmp_path / name


def test_a_simulator_log_coarser_than_twice_the_vehicle_step_is_refused(logs, tmp_path):
    # A 1-Hz log: the spline invents the motion between its samples.
    path = _one_in(logs, tmp_path, np.arange(0, 40, 1.0))
    with pytest.raises(InputError, match=r"sim\.csv: expected a simulator log .* step at most 2 x the vehicle's "
                                         r"\(0\.02 s\), got a median step of 1 s"):
        score_logs(logs / "vehicle.csv", path, PLATFORM, HEAD)
    # Possible on request.
    score = score_logs(logs / "vehicle.csv", path, PLATFORM, HEAD, max_step_ratio=200)
    assert score.alignment.rate_ratio == pytest.approx(0.01)


def test_an_overlap_with_too_few_vehicle_samples_is_refused(logs, tmp_path):
    # A 1-s vehicle log against a 100-Hz simulator log of 2.5 s: three vehicle samples, once scored.
    vehicle = io.read_motion(logs / "vehicle.csv")
    k = slice(0, None, 100)
    io.write_motion(tmp_path / "v1hz.csv", HeadMotion(vehicle.t[k], vehicle.specific_force[k],
                                                      vehicle.angular_velocity[k]))
    path = _one_in(logs, tmp_path, np.arange(0, 2.5, 0.01))
    with pytest.raises(InputError, match=r"v1hz\.csv: expected at least 4 vehicle samples within the overlap with "
                                         r".*sim\.csv \(0 to 2\.49 s\), got 3"):
        score_logs(tmp_path / "v1hz.csv", path, PLATFORM, HEAD)


def test_a_gap_in_the_simulator_log_is_refused_unless_allowed(logs, tmp_path):
    t = np.arange(0, 40, 0.01)
    t = t[(t < 3.0) | (t >= 9.0)]           # the logger stalled for 6 s
    path = _one_in(logs, tmp_path, t)
    with pytest.raises(InputError, match=r"sim\.csv: expected no gap in the simulator log longer than 5 of its "
                                         r"steps \(0\.05 s\), got 6\.01 s from t = 2\.99 to 9 s: .* pass "
                                         r"max_gap_s=, cueing score's --max-gap, to bridge it\)"):
        score_logs(logs / "vehicle.csv", path, PLATFORM, HEAD)
    score = score_logs(logs / "vehicle.csv", path, PLATFORM, HEAD, max_gap_s=7.0)
    assert score.alignment.longest_gap_s == pytest.approx(6.01, abs=1e-6)
    assert "longest gap 6.01 s" in score.alignment.note
    # Four dropped samples in a row (five steps) are still bridged.
    t = np.delete(np.arange(0, 40, 0.01), [500, 501, 502, 503])
    score = score_logs(logs / "vehicle.csv", _one_in(logs, tmp_path, t), PLATFORM, HEAD)
    assert score.alignment.gaps == 1 and score.alignment.longest_gap_s == pytest.approx(0.05)


def test_a_finer_simulator_log_is_decimated_and_the_coverage_reported(logs, tmp_path):
    path = _one_in(logs, tmp_path, np.arange(10, 30, 0.0025))       # 400 Hz over half the vehicle log
    score = score_logs(logs / "vehicle.csv", path, PLATFORM, HEAD)
    a = score.alignment
    assert a.rate_ratio == pytest.approx(4.0) and a.vehicle_coverage == pytest.approx(0.5, abs=0.001)
    assert "decimated 4x" in a.note and "50 % of the vehicle log" in a.note
    assert score.to_json_dict()["alignment"]["vehicle_coverage"] == a.vehicle_coverage


def test_the_printed_cost_table_says_its_units_and_its_column_adds_up_to_the_total(logs):
    # stdout had no units (only report.md's footnote) and headed the contributions "share", though
    # they are not shares but the terms of the total.
    score = score_logs(logs / "vehicle.csv", logs / "delayed.csv", PLATFORM, HEAD)
    lines = score.table().splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("channel "))
    assert "units of its perception threshold" in lines[k - 1] and "adding up to the total" in lines[k - 1]
    assert lines[k].split()[-2:] == ["of", "total"] and "share" not in lines[k]
    rows = [line.split() for line in lines[k + 2:] if line.split() and line.split()[0] in score.evaluation.cost.channels]
    terms = [float(row[-1]) for row in rows]
    assert len(terms) == len(score.evaluation.cost.channels)
    total = float(next(line for line in lines if line.startswith("total ")).split()[-1])
    assert sum(terms) == pytest.approx(total, rel=1e-3) and total == pytest.approx(score.total_cost, rel=1e-3)
