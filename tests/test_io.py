import re

import numpy as np
import pytest

from cueing import HeadMotion, InputError, maneuvers
from cueing.io import (ALL_COLUMNS, REQUIRED_COLUMNS, read_motion, read_platform_log, read_seat_log, write_motion,
                       write_seat_log)


def _motion(n=50, seed=0):
    """Random motion: a random angular acceleration and the angular velocity it integrates to
    (trapezoids), so the acceleration is not what read_motion would derive."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    alpha = 10.0 * rng.normal(size=(n, 3))
    w = rng.normal(size=3) + np.concatenate([np.zeros((1, 3)), np.cumsum(0.005 * (alpha[1:] + alpha[:-1]), axis=0)])
    return HeadMotion(t, rng.normal(size=(n, 3)) * [1, 1, 0.1] - [0, 0, 9.80665], w, alpha)


def test_round_trip_is_bit_exact(tmp_path):
    m = _motion()
    path = write_motion(tmp_path / "m.csv", m)
    back = read_motion(path)
    for name in ("t", "specific_force", "angular_velocity", "angular_acceleration"):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name))
    assert back.dt == m.dt


def test_header_names_the_units(tmp_path):
    lines = write_motion(tmp_path / "m.csv", _motion()).read_text().splitlines()
    assert lines[0].startswith("#")
    assert lines[1].split(",") == list(ALL_COLUMNS)
    assert "specific_force_z_m_s2" in lines[1] and "angular_velocity_x_rad_s" in lines[1]


def test_without_angular_acceleration_it_is_derived(tmp_path):
    m = _motion()
    path = write_motion(tmp_path / "m.csv", m, angular_acceleration=False)
    assert path.read_text().splitlines()[1].split(",") == list(REQUIRED_COLUMNS)
    back = read_motion(path)
    np.testing.assert_array_equal(back.angular_velocity, m.angular_velocity)
    np.testing.assert_allclose(back.angular_acceleration, np.gradient(m.angular_velocity, m.dt, axis=0))


def test_columns_in_any_order_and_comments(tmp_path):
    m = _motion(5)
    order = list(REQUIRED_COLUMNS)[::-1]
    data = {c: v for c, v in zip(REQUIRED_COLUMNS, np.hstack([m.t[:, None], m.specific_force, m.angular_velocity]).T)}
    lines = ["# a note", ",".join(order)] + [",".join(repr(float(data[c][k])) for c in order) for k in range(5)]
    lines.insert(4, "   ")
    (tmp_path / "r.csv").write_text("\n".join(lines))
    back = read_motion(tmp_path / "r.csv")
    np.testing.assert_array_equal(back.specific_force, m.specific_force)
    np.testing.assert_array_equal(back.t, m.t)


def test_seed_maneuver_round_trips_through_load(tmp_path):
    m = maneuvers.load("seed-lateral-aircraft")
    path = write_motion(tmp_path / "lat.csv", m)
    back = maneuvers.load(str(path))
    np.testing.assert_array_equal(back.specific_force, m.specific_force)
    np.testing.assert_array_equal(back.angular_acceleration, m.angular_acceleration)


def _good_lines(n=6):
    m = _motion(n)
    return [write_motion_line(row) for row in np.hstack([m.t[:, None], m.specific_force, m.angular_velocity])]


def write_motion_line(row):
    return ",".join(repr(float(v)) for v in row)


HEADER = ",".join(REQUIRED_COLUMNS)


def _write(tmp_path, lines):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def _replace_cell(line, column, value):
    cells = line.split(",")
    cells[column - 1] = value
    return ",".join(cells)


@pytest.mark.parametrize("mutate, message", [
    # missing column: line 2 is the header (after the comment line)
    (lambda h, rows: (h.replace(",specific_force_y_m_s2", ""), [",".join(r.split(",")[:2] + r.split(",")[3:]) for r in rows]),
     r"bad\.csv, line 2: expected the column\(s\) specific_force_y_m_s2"),
    (lambda h, rows: (h.replace("specific_force_z_m_s2", "specific_force_z_g"), rows),
     r"bad\.csv, line 2, column 4: expected a column name .* got 'specific_force_z_g'"),
    (lambda h, rows: (h + ",angular_acceleration_x_rad_s2", [r + ",0.0" for r in rows]),
     r"bad\.csv, line 2: expected all three angular acceleration columns or none"),
    (lambda h, rows: (h, rows[:2] + [_replace_cell(rows[2], 5, "abc")] + rows[3:]),
     r"bad\.csv, line 5, column 5 \(angular_velocity_x_rad_s\): expected a finite number, got 'abc'"),
    (lambda h, rows: (h, rows[:3] + [_replace_cell(rows[3], 4, "nan")] + rows[4:]),
     r"bad\.csv, line 6, column 4 \(specific_force_z_m_s2\): expected a finite number, got 'nan'"),
    (lambda h, rows: (h, rows[:1] + [_replace_cell(rows[1], 7, "")] + rows[2:]),
     r"bad\.csv, line 4, column 7 \(angular_velocity_z_rad_s\): expected a finite number, got ''"),
    (lambda h, rows: (h, rows[:4] + [rows[4] + ",1.0"] + rows[5:]),
     r"bad\.csv, line 7: expected 7 cells \(as the header on line 2\), got 8"),
    (lambda h, rows: (h, rows[:4] + [",".join(rows[4].split(",")[:6])] + rows[5:]),
     r"bad\.csv, line 7: expected 7 cells \(as the header on line 2\), got 6"),
    (lambda h, rows: (h, rows[:3] + [_replace_cell(rows[3], 1, "0.01")] + rows[4:]),
     r"bad\.csv, line 6, column 1 \(time_s\): expected a time after 0\.02 s \(line 5\), got 0\.01 s"),
    (lambda h, rows: (h, rows[:3] + [_replace_cell(rows[3], 1, "0.035")] + rows[4:]),
     r"bad\.csv, line 6, column 1 \(time_s\): expected uniform sampling"),
    (lambda h, rows: (h, rows[:1]),
     r"bad\.csv: expected at least 2 samples after the header, got 1"),
    (lambda h, rows: (h.replace("time_s,", "time_s,time_s,"), rows),
     r"bad\.csv, line 2, column 2: expected each column once, got 'time_s' again"),
    # Beyond 50 g or 50 rad/s: a log in other units (mm/s^2, deg/s) or a corrupt sample.
    (lambda h, rows: (h, rows[:2] + [_replace_cell(rows[2], 3, "-9806.65")] + rows[3:]),
     r"bad\.csv, line 5, column 3 \(specific_force_y_m_s2\): expected at most 490\.3.* m/s\^2 in size .* got -9806\.65"),
    (lambda h, rows: (h, rows[:4] + [_replace_cell(rows[4], 7, "57.3")] + rows[5:]),
     r"bad\.csv, line 7, column 7 \(angular_velocity_z_rad_s\): expected at most 50 rad/s in size .* got 57\.3"),
])
def test_malformed_file_names_file_line_and_column(tmp_path, mutate, message):
    header, rows = mutate(HEADER, _good_lines())
    path = _write(tmp_path, ["# comment"] + [header] + rows)
    with pytest.raises(InputError, match=message):
        read_motion(path)


def test_sample_times_too_short_are_refused_and_epoch_time_stamps_are_uniform(tmp_path):
    from cueing import validation

    # dt = 1e-300 s raised ZeroDivisionError in the safety limiter (it divides by dt^2).
    rows = [_replace_cell(r, 1, repr(k * 1e-300)) for k, r in enumerate(_good_lines())]
    with pytest.raises(InputError, match=r"bad\.csv, column 1 \(time_s\): expected samples at least 1e-05 s apart"):
        read_motion(_write(tmp_path, [HEADER] + rows))
    with pytest.raises(InputError, match=r"dt: expected a sample time of at least 1e-05 s \(100 kHz\), got 1e-06 s"):
        validation.sample_time(1e-6)
    # Just below the bound the sample time was shown rounded to it: "at least 1e-05 s apart, got 1e-05 s".
    with pytest.raises(InputError, match=r"t: expected samples at least 1e-05 s apart \(100 kHz\), got dt = 9\.99e-06 s"):
        HeadMotion(np.arange(3) * 9.99e-6, np.zeros((3, 3)), np.zeros((3, 3)))
    # Unix-epoch time stamps at 100 Hz: their own round-off (2.4e-7 s at 1.7e9 s) is 2.4e-5 of a
    # step, and a 1e-6 tolerance refused them as not uniform; a real 1 % gap still is refused.
    epoch = [repr(1.7e9 + 0.01 * k) for k in range(6)]
    rows = [_replace_cell(r, 1, t) for r, t in zip(_good_lines(), epoch)]
    motion = read_motion(_write(tmp_path, [HEADER] + rows))
    assert motion.dt == pytest.approx(0.01, rel=1e-4)
    rows[3] = _replace_cell(rows[3], 1, repr(1.7e9 + 0.0301))
    with pytest.raises(InputError, match="expected uniform sampling"):
        read_motion(_write(tmp_path, [HEADER] + rows))


def test_angular_accelerations_beyond_the_plausible_are_refused(tmp_path):
    # 1e6 rad/s^2 in the optional columns passed and was scored at a cost of 9e15.
    header = HEADER + ",angular_acceleration_x_rad_s2,angular_acceleration_y_rad_s2,angular_acceleration_z_rad_s2"
    alpha = _motion(6).angular_acceleration  # the rows' own
    rows = [r + "," + write_motion_line(a) for r, a in zip(_good_lines(), alpha)]
    assert np.array_equal(read_motion(_write(tmp_path, [header] + rows)).angular_acceleration, alpha)
    rows[2] = _good_lines()[2] + ",1000000.0,0.0,0.0"
    with pytest.raises(InputError, match=r"bad\.csv, line 4, column 8 \(angular_acceleration_x_rad_s2\): expected "
                                         r"at most 1000 rad/s\^2 in size .* got 1e\+06"):
        read_motion(_write(tmp_path, [header] + rows))


@pytest.mark.parametrize("mistake, gain", [(np.degrees, "57.3"), (np.negative, "-1"),
                                            (lambda a: a[:, [2, 0, 1]], "-?0.")])
def test_an_angular_acceleration_that_is_not_the_rate_of_the_angular_velocity_is_refused(tmp_path, mistake, gain):
    # The neck model takes the column as given: one in deg/s^2 (still under 1000) was scored as rad/s^2.
    t = np.arange(0.0, 10.0, 0.01)
    w = np.column_stack([0.2 * np.sin(1.3 * t), 0.1 * np.sin(0.7 * t + 1), 0.15 * np.sin(2.1 * t + 2)])
    alpha = np.column_stack([0.26 * np.cos(1.3 * t), 0.07 * np.cos(0.7 * t + 1), 0.315 * np.cos(2.1 * t + 2)])
    f = np.tile([0.0, 0.0, -9.80665], (t.size, 1))
    assert read_motion(write_motion(tmp_path / "ok.csv", HeadMotion(t, f, w, alpha))).angular_acceleration is not None
    path = write_motion(tmp_path / "bad.csv", HeadMotion(t, f, w, mistake(alpha)))
    with pytest.raises(InputError, match=rf"bad\.csv: column angular_acceleration_x_rad_s2: expected the rate of change "
                                         rf"of angular_velocity_x_rad_s, got {gain}\d* times it"):
        read_motion(path)
    # A logged rate with noise (5 mrad/s) is judged by its increments, not by its noisy derivative
    # (that read 0 on an axis that never turns, 0.48 on one that does); an axis that hardly turns
    # is not judged.
    noise = np.random.default_rng(1).normal(0.0, 5e-3, w.shape)
    still = np.column_stack([np.zeros_like(t), w[:, 1:]]) + noise
    held = np.column_stack([np.zeros_like(t), alpha[:, 1:]])
    assert read_motion(write_motion(tmp_path / "noisy.csv", HeadMotion(t, f, still, held))).dt == pytest.approx(0.01)
    # A white-noise rate has no derivative to compare with: written with its derived column and
    # read back, it is not judged.
    rough = np.random.default_rng(2).normal(0.0, 0.5, w.shape)
    assert read_motion(write_motion(tmp_path / "rough.csv", HeadMotion(t, f, rough))).dt == pytest.approx(0.01)
    # A column of zeros where the rate turns is refused too.
    path = write_motion(tmp_path / "zero.csv", HeadMotion(t, f, w, np.zeros_like(alpha)))
    with pytest.raises(InputError, match=r"zero\.csv: column angular_acceleration_x_rad_s2: .* got 0 times it"):
        read_motion(path)


@pytest.mark.parametrize("mistake, message", [
    (lambda f: f / 9.80665, r"got a median \|f\| of 1\.?\d* m/s\^2 \(0\.1\d? g\): a log in g, or of the change from rest"),
    (lambda f: f - [0.0, 0.0, -9.80665], r"got a median \|f\| of \d\.\d+ m/s\^2 \(0\.\d+ g\): .*of the change from rest"),
    (lambda f: f * [1.0, 1.0, -1.0], r"column specific_force_z_m_s2: expected z down .*got a median f_z of \+1\d\.?\d* "
                                      r"m/s\^2: z up\?"),
    (lambda f: f / 0.3048, r"got a median \|f\| of 3\d\.?\d* m/s\^2 \(3\.\d g\): a log in ft/s\^2"),
], ids=["in g", "change from rest", "z up", "in ft/s^2"])
def test_a_specific_force_that_is_no_vehicles_in_gravity_with_z_down_is_refused(tmp_path, mistake, message):
    # The header names the unit, not the values: a log in g (f_z about -1 "m/s^2", read as a 0.9-g
    # climb), one of the change from rest, or one with z up was scored as it came, at 1e4-1e5.
    t = np.arange(0.0, 20.0, 0.01)
    f = np.column_stack([2.0 * np.sin(0.5 * t), 1.0 * np.sin(0.3 * t), -9.80665 - 1.5 * np.sin(0.2 * t)])
    w = np.column_stack([0.1 * np.sin(0.4 * t), 0.05 * np.sin(0.6 * t), 0.02 * np.sin(0.1 * t)])
    assert read_motion(write_motion(tmp_path / "ok.csv", HeadMotion(t, f, w))).dt == pytest.approx(0.01)
    path = write_motion(tmp_path / "bad.csv", HeadMotion(t, mistake(f), w))
    with pytest.raises(InputError, match=r"bad\.csv: .*" + message + r".*add the line '# cueing: no gravity check'"):
        read_motion(path)
    assert read_motion(path, check_gravity=False).dt == pytest.approx(0.01)  # a log of free fall, or inverted
    # The file's own comment line takes it too, for every command that reads it.
    marked = tmp_path / "marked.csv"
    marked.write_text("# cueing: no gravity check\n" + path.read_text())
    assert read_motion(marked).dt == pytest.approx(0.01)


def test_every_built_in_maneuver_looks_like_a_vehicle_in_gravity(tmp_path):
    for name in maneuvers.names():
        motion = maneuvers.load(name)
        back = read_motion(write_motion(tmp_path / f"{name}.csv", motion))
        np.testing.assert_array_equal(back.specific_force, motion.specific_force)


@pytest.mark.parametrize("header, reader, kinds", [
    ("time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad", read_motion, ("platform", "motion")),
    ("time_s,leg1_m,leg2_m,leg3_m,leg4_m,leg5_m,leg6_m", read_seat_log, ("platform", "seat")),
    (",".join(REQUIRED_COLUMNS), read_platform_log, ("motion", "platform")),
    (",".join(REQUIRED_COLUMNS), read_seat_log, ("motion", "seat")),
    ("time_s,load_g,lateral_g", read_motion, ("seat", "motion")),
])
def test_a_log_of_another_kind_is_named_as_such(tmp_path, header, reader, kinds):
    # e.g. cueing score --vehicle pose.csv --simulator vehicle.csv: say which log each file is
    cells = len(header.split(","))
    path = _write_named(tmp_path, "log.csv", "\n".join([header] + [",".join([str(0.01 * k)] + ["0"] * (cells - 1))
                                                               for k in range(3)]))
    with pytest.raises(InputError, match=rf"log\.csv, line 1, column 2: expected a column name .*; its header is "
                                         rf"that of a {kinds[0]} log, not of a {kinds[1]} log$"):
        reader(path)


def test_a_misspelt_column_gets_no_such_guess(tmp_path):
    path = _write_named(tmp_path, "log.csv", "time_s,x_m,y_mm\n0,0,0\n0.01,0,0\n")
    with pytest.raises(InputError, match=r"got 'y_mm'$"):
        read_platform_log(path)


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(InputError, match=re.escape(str(tmp_path / "none.csv")) + ": expected a motion CSV file"):
        read_motion(tmp_path / "none.csv")
    with pytest.raises(InputError, match=r"empty\.csv: expected a header line"):
        read_motion(_write_named(tmp_path, "empty.csv", "# only a comment\n"))


def _write_named(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_write_rejects_non_motion(tmp_path):
    with pytest.raises(InputError, match="motion: expected HeadMotion, got ndarray"):
        write_motion(tmp_path / "x.csv", np.zeros((3, 7)))


def _without(lines, number, cut=None):
    """``lines`` (line 1 first) without line ``number``, or with its cells after the first ``cut`` dropped."""
    k = number - 1
    if cut is None:
        return lines[:k] + lines[k + 1:]
    return lines[:k] + [",".join(lines[k].split(",")[:cut])] + lines[k + 1:]


@pytest.mark.parametrize("motion, number", [
    (maneuvers.load("seed-otolith-impulse"), 50),  # as `cueing maneuvers export` writes it: 6001 samples
    (maneuvers.load("seed-otolith-impulse"), 6000),
    (_motion(300), 4),
    (_motion(6), 6),
])
def test_a_missing_sample_names_the_line_after_the_gap(tmp_path, motion, number):
    # The spacing was checked against the mean step, which one missing sample moves off every step: the
    # message named the first sample's step (line 4) wherever the gap was.
    lines = write_motion(tmp_path / "m.csv", motion).read_text().splitlines()
    path = _write(tmp_path, _without(lines, number))
    # Line ``number`` is now the sample after the gap (line 1 the comment, line 2 the header).
    with pytest.raises(InputError, match=rf"bad\.csv, line {number}, column 1 \(time_s\): expected uniform sampling "
                                         rf"\(dt = 0\.01 s\), got a step of 0\.02 s from line {number - 1};"):
        read_motion(path)


@pytest.mark.parametrize("number", [3, 50, 6003])
def test_a_short_sample_names_its_line(tmp_path, number):
    lines = write_motion(tmp_path / "m.csv", maneuvers.load("seed-otolith-impulse")).read_text().splitlines()
    path = _write(tmp_path, _without(lines, number, cut=9))
    with pytest.raises(InputError, match=rf"bad\.csv, line {number}: expected 10 cells \(as the header on line 2\), "
                                         "got 9$"):
        read_motion(path)


# ------------------------------------------------------------------ seat command logs

def _seat(n=50):
    t = np.arange(n) * 0.01
    return t, 1.0 + 0.3 * np.sin(t), 0.2 * np.cos(3 * t)


def test_seat_log_round_trips_bit_exact(tmp_path):
    from cueing.washout import SeatCommand

    t, load, lateral = _seat()
    path = write_seat_log(tmp_path / "seat.csv", t, load, lateral)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#") and lines[1] == "time_s,load_g,lateral_g"
    back = read_seat_log(path)
    assert isinstance(back, SeatCommand)
    np.testing.assert_array_equal(back.t, t)
    np.testing.assert_array_equal(back.load_g, load)
    np.testing.assert_array_equal(back.lateral_g, lateral)


def _seat_lines():
    t, load, lateral = _seat(6)
    return ["# seat", "time_s,load_g,lateral_g"] + [write_motion_line(r) for r in np.column_stack([t, load, lateral])]


@pytest.mark.parametrize("mutate, message", [
    (lambda lines: lines[:1] + ["time_s,load_g"] + [",".join(r.split(",")[:2]) for r in lines[2:]],
     r"seat\.csv, line 2: expected the column\(s\) lateral_g"),
    (lambda lines: lines[:1] + ["time_s,load_m_s2,lateral_g"] + lines[2:],
     r"seat\.csv, line 2, column 2: expected a column name out of time_s, load_g, lateral_g, got 'load_m_s2'"),
    (lambda lines: lines[:4] + [_replace_cell(lines[4], 3, "nan")] + lines[5:],
     r"seat\.csv, line 5, column 3 \(lateral_g\): expected a finite number, got 'nan'"),
    (lambda lines: lines[:4] + [_replace_cell(lines[4], 1, "0.025")] + lines[5:],
     r"seat\.csv, line 5, column 1 \(time_s\): expected uniform sampling"),
    # A log in m/s^2: 9.8 at 1 g.
    (lambda lines: lines[:5] + [_replace_cell(lines[5], 2, "9.80665")] + lines[6:],
     r"seat\.csv, line 6, column 2 \(load_g\): expected at most 9 g in size .* got 9\.80665"),
    (lambda lines: lines[:3] + [_replace_cell(lines[3], 3, "-12")] + lines[4:],
     r"seat\.csv, line 4, column 3 \(lateral_g\): expected at most 9 g in size .* got -12"),
])
def test_malformed_seat_log_names_file_line_and_column(tmp_path, mutate, message):
    path = _write_named(tmp_path, "seat.csv", "\n".join(mutate(_seat_lines())) + "\n")
    with pytest.raises(InputError, match=message):
        read_seat_log(path)


@pytest.mark.parametrize("args, message", [
    ((np.array([0.0, 0.01, 0.03]), np.ones(3), np.zeros(3)), r"t: expected uniform sampling"),
    ((np.arange(3) * 0.01, np.ones(2), np.zeros(3)), r"load_g: expected shape \(T,\) with T = 3, got \(2,\)"),
    ((np.arange(3) * 0.01, np.ones(3), [0, np.inf, 0]), r"lateral_g: expected finite values"),
    ((np.arange(3) * 0.01, [1, 9.80665, 1], np.zeros(3)),
     r"load_g: expected at most 9 g in size \(beyond is a unit error.*\), got 9\.80665 at sample 1"),
])
def test_write_seat_log_refuses_what_read_seat_log_would(tmp_path, args, message):
    with pytest.raises(InputError, match=message):
        write_seat_log(tmp_path / "seat.csv", *args)
    assert not (tmp_path / "seat.csv").exists()


def test_a_byte_order_mark_is_skipped_in_csv_and_toml_files(tmp_path):
    # Excel's "CSV UTF-8" and Windows editors start the file with one: the header was taken for
    # an unknown column (a CSV) and the file for invalid TOML.
    from cueing.washout import ClassicalParams
    from platforms import load_platform

    path = tmp_path / "bom.csv"
    path.write_text("\ufeff" + "\n".join([HEADER] + _good_lines()) + "\n", encoding="utf-8")
    assert len(read_motion(path)) == 6
    params = tmp_path / "bom.toml"
    params.write_text("\ufeff[sway]\ngain = 0.4\n", encoding="utf-8")
    assert ClassicalParams.from_toml(params).sway.gain == 0.4
    from platforms.loading import platform_to_toml

    reference = load_platform("hexapod-1.2m")
    platform = tmp_path / "platform.toml"
    platform.write_text("\ufeff" + platform_to_toml(reference), encoding="utf-8")
    assert np.array_equal(load_platform(platform).neutral_legs, reference.neutral_legs)
