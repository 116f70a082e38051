import os

import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, InputError, Pilot, maneuvers, seed_report
from cueing.maneuvers import flights

JSBSIM = [n for n in maneuvers.names() if n.startswith("jsbsim-")]
SEED = [n for n in maneuvers.names() if n.startswith("seed-")]


@pytest.fixture(scope="module")
def records():
    """Every JSBSim flight, flown once for the module (about 1.5 s in all)."""
    return {f.name: flights.fly(f) for f in flights.FLIGHTS}


def _seconds(mask, dt=0.01):
    return mask.sum() * dt


# --- the registry -----------------------------------------------------------------------------

def test_names_cover_six_jsbsim_maneuvers_on_two_aircraft_and_the_seed():
    names = maneuvers.names()
    assert names == sorted(names)
    aircraft = {flights.by_name()[n].condition.aircraft for n in JSBSIM}
    assert len(JSBSIM) >= 6 and len(aircraft) >= 2
    assert {"seed-canal-impulse", "seed-canal-doublet", "seed-otolith-impulse", "seed-otolith-doublet",
            "seed-seat-doublet", "seed-lateral-aircraft", "seed-common-lateral-force"} <= set(SEED)


def test_describe_gives_a_line_a_source_and_the_duration():
    for name, entry in maneuvers.registry().items():
        assert entry.name == name and "\n" not in entry.description and entry.source
        assert maneuvers.load(name).duration == pytest.approx(entry.duration_s)


def test_unknown_name_lists_the_names():
    with pytest.raises(InputError, match=r"name: expected a maneuver name \(jsbsim-737-dutch-roll, .*seed-seat-doublet\).*got 'loop'"):
        maneuvers.load("loop")
    with pytest.raises(InputError, match="seed-canal-impulse"):
        maneuvers.describe("loop")


def test_load_is_cached_and_read_only():
    a = maneuvers.load("jsbsim-f16-pull-up")
    assert maneuvers.load("jsbsim-f16-pull-up") is a
    with pytest.raises(ValueError):
        a.specific_force[0, 0] = 0.0


# --- seed maneuvers ---------------------------------------------------------------------------

@pytest.mark.parametrize("name, duration", [
    ("seed-canal-impulse", 60.0), ("seed-canal-doublet", 60.0), ("seed-otolith-impulse", 60.0),
    ("seed-otolith-doublet", 80.0), ("seed-seat-doublet", 14.0), ("seed-lateral-aircraft", 12.0),
    ("seed-common-lateral-force", 8.0)])
def test_seed_durations_and_rate(name, duration):
    m = maneuvers.load(name)
    assert m.dt == pytest.approx(0.01) and m.duration == pytest.approx(duration)


def test_seed_canal_inputs_match_seed_report():
    impulse = maneuvers.load("seed-canal-impulse")
    case = seed_report.canal_impulse()
    np.testing.assert_array_equal(impulse.angular_acceleration[:, 2], case.inputs["angular_acceleration"])
    # Yaw rate is the integral: 10 deg/s^2 for 5 s gives a 50 deg/s plateau after 6 s.
    w = impulse.angular_velocity[:, 2]
    np.testing.assert_allclose(w[impulse.t >= 6.0], np.radians(50.0), rtol=1e-12)
    np.testing.assert_allclose(w[(impulse.t >= 1) & (impulse.t <= 6)],
                               seed_report.CANAL_ACCELERATION * (impulse.t[(impulse.t >= 1) & (impulse.t <= 6)] - 1.0),
                               atol=1e-12)
    np.testing.assert_array_equal(impulse.specific_force[:, 2], -STANDARD_GRAVITY)
    doublet = maneuvers.load("seed-canal-doublet")
    np.testing.assert_array_equal(doublet.angular_acceleration[:, 2], seed_report.canal_doublet().inputs["angular_acceleration"])
    assert doublet.angular_velocity[:, 2].max() == pytest.approx(np.radians(50.0))
    assert abs(doublet.angular_velocity[-1, 2]) < 1e-12  # back to rest after the second lobe


@pytest.mark.parametrize("name, case", [
    ("seed-otolith-impulse", seed_report.otolith_impulse), ("seed-otolith-doublet", seed_report.otolith_doublet)])
def test_seed_otolith_inputs_match_seed_report(name, case):
    m = maneuvers.load(name)
    np.testing.assert_array_equal(m.specific_force[:, 1], case().inputs["specific_force"])
    np.testing.assert_array_equal(m.specific_force[:, 2], -STANDARD_GRAVITY)
    assert np.abs(m.specific_force[:, 1]).max() == pytest.approx(0.1 * STANDARD_GRAVITY)
    assert not m.angular_velocity.any()


def test_seed_seat_doublet_gives_back_50_newton_per_tuberosity():
    m = maneuvers.load("seed-seat-doublet")
    forces = Pilot().seat_forces(m.specific_force)
    expected = seed_report.seat_doublet().inputs["force"]
    np.testing.assert_allclose(forces[:, 0], expected, atol=1e-9)
    np.testing.assert_allclose(forces[:, 1], expected, atol=1e-9)
    assert forces.max() == pytest.approx(seed_report.SEAT_DOUBLET_FORCE)
    assert m.specific_force[:, 2].min() == pytest.approx(-STANDARD_GRAVITY - 50.0 / 28.0)


def test_seed_lateral_aircraft_and_common_lateral_force():
    m = maneuvers.load("seed-lateral-aircraft")
    case = seed_report.lateral_aircraft()
    np.testing.assert_array_equal(m.specific_force[:, 1], case.inputs["lateral_specific_force"])
    np.testing.assert_array_equal(m.angular_velocity[:, 2], case.inputs["yaw_rate"])
    c = maneuvers.load("seed-common-lateral-force")
    np.testing.assert_array_equal(c.specific_force[:, 1], seed_report.common_lateral_force().inputs["lateral_specific_force"])
    assert c.specific_force[:, 1].max() == pytest.approx(seed_report.COMMON_LATERAL_FORCE)


# --- JSBSim flights -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", JSBSIM)
def test_flight_time_base_and_level_start(records, name):
    m = records[name].motion
    assert 20.0 <= m.duration <= 60.0 and m.dt == pytest.approx(0.01)
    for x in (m.specific_force, m.angular_velocity, m.angular_acceleration):
        assert np.isfinite(x).all()
    f0 = m.specific_force[0]
    # Trimmed level flight: f_z about -g (z down), f_x = +g sin(theta), no rotation.
    assert f0[2] == pytest.approx(-STANDARD_GRAVITY, rel=0.05)
    theta0 = records[name].attitude[0, 1]
    assert f0[0] == pytest.approx(STANDARD_GRAVITY * np.sin(theta0), abs=0.05)
    assert np.abs(m.angular_velocity[0]).max() < 1e-3


@pytest.mark.parametrize("name", JSBSIM)
def test_the_flight_holds_its_trim_until_the_onset_and_leaves_it_then(records, name):
    # The causal bound rests the platform until onset_s: nothing a filter could answer comes earlier.
    flight = records[name].flight
    m = records[name].motion
    k = int(round(flight.onset_s / m.dt))
    assert 0 < k < len(m) // 2
    df = np.abs(m.specific_force - m.specific_force[0]).max(axis=1)
    dw = np.abs(m.angular_velocity - m.angular_velocity[0]).max(axis=1)
    assert df[:k].max() < 5e-3 and dw[:k].max() < 5e-5            # JSBSim's trim residual (m/s^2, rad/s)
    assert df[k:k + 50].max() > 0.1 or dw[k:k + 50].max() > 0.01  # within 0.5 s of it


def test_onset_is_the_first_input_that_leaves_the_trim():
    level = flights.FlightCondition("c172x", 1000.0, 50.0)
    holds = (flights.BankHold(0.0, 0.5), flights.AltitudeHold(0.0))
    assert flights.Flight("jsbsim-x-level", "held level", level, 20.0, holds).onset_s == 20.0
    bank = flights.Flight("jsbsim-x-turn", "turn", level, 20.0, holds + (flights.BankHold(0.3, 4.0),))
    assert bank.onset_s == 4.0
    gusts = flights.Flight("jsbsim-x-gusts", "turbulence", level, 20.0, holds + (flights.Schedule(
        "fcs/rudder-cmd-norm", "pulse", 0.1, 7.0),), flights.TURBULENCE, 3.0)
    assert gusts.onset_s == 3.0


def test_pilot_acceleration_sign_and_frame_match_jsbsim_forces():
    """a-pilot is a specific force in body axes (no sign flip) and one frame late (pair k + 1 with k)."""
    import jsbsim
    with flights._quiet_jsbsim(), __import__("tempfile").TemporaryDirectory() as scratch:
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_output_path(scratch)
        fdm.load_model("737")
        fdm.disable_input()
        fdm.disable_output()
        fdm.set_dt(0.01)
        fdm["ic/h-sl-ft"], fdm["ic/vt-fps"] = 15000.0, 600.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm.run()
        fdm["simulation/do_simple_trim"] = 1
        elevator = fdm["fcs/elevator-cmd-norm"]
        nz, fz_cg = [], []
        for k in range(400):
            fdm["fcs/elevator-cmd-norm"] = elevator - 0.3 * np.sin(np.pi * k * 0.01)
            fdm.run()
            nz.append(fdm["accelerations/Nz"])
            fz_cg.append(fdm["forces/fbz-total-lbs"] / fdm["inertia/mass-slugs"])
        del fdm
    g_ft = STANDARD_GRAVITY / flights.FOOT
    nz, fz_cg = np.array(nz), np.array(fz_cg)
    assert fz_cg[0] < 0  # lift up = body force along -z: level flight f_z < 0
    late = np.abs(-nz[1:] * g_ft - fz_cg[:-1]).max()
    same = np.abs(-nz * g_ft - fz_cg).max()
    assert late < 1e-3 < 0.1 < same


def test_pull_up_exceeds_2_5_g_at_the_pilot_for_2_s(records):
    g = records["jsbsim-f16-pull-up"].load_factor
    assert g.max() > 2.5 and _seconds(g > 2.5) >= 2.0
    assert g[0] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("name", ["jsbsim-c172x-dutch-roll", "jsbsim-737-dutch-roll"])
def test_dutch_roll_yaw_rate_oscillates(records, name):
    r = records[name].motion.angular_velocity[:, 2]
    after = r[records[name].motion.t > 3.0]
    big = after[np.abs(after) > 0.1 * np.abs(after).max()]
    assert np.count_nonzero(np.diff(np.sign(big))) >= 2
    assert np.abs(records[name].motion.specific_force[:, 1]).max() > 0.3


@pytest.mark.parametrize("name", ["jsbsim-c172x-roll-into-turn", "jsbsim-737-roll-into-turn"])
def test_roll_into_turn_reaches_and_holds_bank(records, name):
    rec = records[name]
    bank = np.degrees(rec.attitude[:, 0])
    integrated = np.degrees(np.cumsum(rec.motion.angular_velocity[:, 0]) * rec.motion.dt)
    assert bank.max() > 20.0 and integrated.max() > 20.0
    assert bank[-1] > 20.0  # held, not rolled back
    assert rec.load_factor[-500:].mean() > 1.05  # a level turn pulls more than 1 g


@pytest.mark.parametrize("name, sign", [("jsbsim-737-throttle-step", 1.0), ("jsbsim-737-speed-brake", -1.0)])
def test_longitudinal_specific_force(records, name, sign):
    fx = records[name].motion.specific_force[:, 0]
    change = sign * (fx - fx[0])
    assert _seconds(change > 0.5) >= 2.0
    assert np.abs(fx).max() > 0.5


@pytest.mark.parametrize("name", ["jsbsim-c172x-turbulence", "jsbsim-737-turbulence"])
def test_turbulence_is_broadband_vertical_force(records, name):
    m = records[name].motion
    fz = m.specific_force[m.t > 3.0, 2]
    assert fz.std() > 0.3
    # Broadband: a good share of the power above 1 Hz, not one slow oscillation.
    spectrum = np.abs(np.fft.rfft(fz - fz.mean())) ** 2
    freq = np.fft.rfftfreq(fz.size, m.dt)
    assert spectrum[freq > 1.0].sum() > 0.05 * spectrum.sum()
    calm = m.specific_force[m.t < 1.9, 2]
    assert calm.std() < 0.01


def test_flights_are_deterministic(records):
    for name in ("jsbsim-c172x-turbulence", "jsbsim-737-dutch-roll"):
        again = flights.fly(flights.by_name()[name]).motion
        first = records[name].motion
        for attr in ("specific_force", "angular_velocity", "angular_acceleration"):
            np.testing.assert_array_equal(getattr(again, attr), getattr(first, attr))


def _sockets():
    out = []
    for fd in os.listdir("/proc/self/fd"):
        try:
            link = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:"):
            out.append(link)
    return sorted(out)


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc to list sockets")
def test_no_file_no_socket_no_chatter(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    before = _sockets()
    seen = []

    def spy(t, read):
        if abs(t - 1.0) < 1e-9:
            seen.append(_sockets())
        return {}

    capfd.readouterr()
    for aircraft in ("c172x", "737", "f16"):
        base = next(f for f in flights.FLIGHTS if f.condition.aircraft == aircraft)
        flight = flights.Flight(base.name, base.description, base.condition, 20.0, base.pilot + (spy,),
                                base.environment, base.environment_start_s)
        flights.fly(flight)
    out, err = capfd.readouterr()
    assert seen == [before] * 3  # no socket open while JSBSim runs
    assert os.listdir(tmp_path) == []
    assert out == "" and err == ""


def test_flight_parameters_are_checked():
    with pytest.raises(InputError, match="duration_s: expected 20-60 s, got 5.0"):
        flights.Flight("x", "x", flights.FLIGHTS[0].condition, 5.0)
    with pytest.raises(InputError, match="pilot input: expected one of"):
        flights.Schedule("fcs/flaps", "step", 1.0, 0.0)
    with pytest.raises(InputError, match="altitude_m"):
        flights.FlightCondition("737", -1.0, 100.0)
