"""Platform definition files (platforms/data/*.toml) and platforms.loading."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from platforms.errors import InputError
from platforms.loading import (load_platform, platform_from_dict, platform_names, platform_to_dict,
                               platform_to_toml, save_platform)
from platforms.stewart import StewartPlatform

DATA = Path(__file__).resolve().parents[1] / "platforms" / "data"

# literature.md section 5 (source frame: x forward, y left, z up from the base joint plane)
BASE_XY = [(-0.4633, 1.0525), (-0.6798, 0.9275), (-0.6798, -0.9275),
           (-0.4633, -1.0525), (1.1432, -0.1250), (1.1432, 0.1250)]
PLAT_XY = [(0.2361, 0.6590), (-0.6888, 0.1250), (-0.6888, -0.1250),
           (0.2361, -0.6590), (0.4526, -0.5340), (0.4526, 0.5340)]

# A user's file in project axes (the literature geometry with other limits). The edits below rely
# on its exact text.
GOOD = """\
name = "mine"
[geometry]
base_joints = [[-0.4633, -1.0525, 0.0], [-0.6798, -0.9275, 0.0], [-0.6798, 0.9275, 0.0], [-0.4633, 1.0525, 0.0], [1.1432, 0.125, 0.0], [1.1432, -0.125, 0.0]]
platform_joints = [[0.2361, -0.659, 0.0], [-0.6888, -0.125, 0.0], [-0.6888, 0.125, 0.0], [0.2361, 0.659, 0.0], [0.4526, 0.534, 0.0], [0.4526, -0.534, 0.0]]
neutral_position = [0.0, 0.0, -1.0]
[limits]
leg_min = 0.8
leg_max = 1.4
leg_speed_max = 0.4
leg_accel_max = 5.0
"""


def test_builtin_names():
    names = platform_names()
    assert "hexapod-1.2m" in names and "hexapod-24in" in names
    assert names == tuple(sorted(p.stem for p in DATA.glob("*.toml")))
    for name in names:
        platform = load_platform(name)
        assert isinstance(platform, StewartPlatform) and platform.name == name
        assert platform.description  # every built-in says where its numbers come from


def test_hexapod_1_2m_matches_the_literature_table():
    p = load_platform("hexapod-1.2m")
    # source frame -> project axes: (x, y, z) -> (x, -y, -z), joints in z = 0 planes
    np.testing.assert_array_equal(p.base_joints, [[x, -y, 0.0] for x, y in BASE_XY])
    np.testing.assert_array_equal(p.platform_joints, [[x, -y, 0.0] for x, y in PLAT_XY])
    np.testing.assert_array_equal(p.neutral_position, [0.0, 0.0, -0.9055])
    np.testing.assert_allclose(p.neutral_legs, 1.21, atol=1e-3)
    assert (p.leg_min, p.leg_max) == (1.045, 1.375)
    assert (p.leg_speed_max, p.leg_accel_max) == (0.5, 6.9)
    # radii of literature.md: base 1.15 m, platform 0.70 m
    np.testing.assert_allclose(np.linalg.norm(p.base_joints, axis=1), 1.15, atol=1e-4)
    np.testing.assert_allclose(np.linalg.norm(p.platform_joints, axis=1), 0.70, atol=1e-4)
    # project axes: leg 5/6 base pair straddles +x (forward); legs 0, 1 are on the left (y < 0)
    assert np.all(p.base_joints[4:, 0] > 1.0) and np.all(p.base_joints[:2, 1] < 0)


def test_larger_hexapod_has_about_twice_the_excursions():
    small = load_platform("hexapod-1.2m").excursion_limits()
    large_platform = load_platform("hexapod-24in")
    large = large_platform.excursion_limits()
    assert large_platform.stroke == pytest.approx(0.6096, abs=1e-3)
    np.testing.assert_allclose(large_platform.neutral_legs, (large_platform.leg_min + large_platform.leg_max) / 2,
                               atol=2e-4)
    ratio = np.concatenate([large.negative[:3] / small.negative[:3], large.positive[:3] / small.positive[:3]])
    assert np.all((ratio > 1.6) & (ratio < 2.4)), ratio
    assert np.all(large.positive[3:] > small.positive[3:]) and np.all(large.negative[3:] < small.negative[3:])


@pytest.mark.parametrize("name", ["hexapod-1.2m", "hexapod-24in"])
def test_round_trip_through_toml(tmp_path, name):
    platform = load_platform(name)
    path = save_platform(platform, tmp_path / "copy.toml")
    again = load_platform(path)
    assert again == platform
    assert load_platform(str(path)) == platform  # a path given as a string
    assert platform_from_dict(platform_to_dict(platform)) == platform
    assert 'axes = "x-forward-y-right-z-down"' in platform_to_toml(platform)
    # the built-in file itself also loads by path
    assert load_platform(DATA / f"{name}.toml") == platform


def test_a_platform_no_file_takes_is_not_saved(tmp_path):
    # A limit switched off with a large one (a test's platform) was saved, and its file refused on
    # loading as millimetres for metres: save and load take the same limits.
    fast = load_platform("hexapod-1.2m").with_limits(leg_accel_max=1e3)
    with pytest.raises(InputError, match=r"platform: limits\.leg_accel_max: expected at most 100 m/s\^2"):
        save_platform(fast, tmp_path / "fast.toml")
    assert not (tmp_path / "fast.toml").exists()


def test_a_file_in_millimetres_is_refused_as_one(tmp_path):
    # Every length of hexapod-1.2m in millimetres (the speed and acceleration in metres) loaded,
    # and cueing run on it said "envelope ok" with stroke margins of 116 m.
    data = platform_to_dict(load_platform("hexapod-1.2m"))
    for key in ("base_joints", "platform_joints", "neutral_position"):
        data["geometry"][key] = (1000.0 * np.asarray(data["geometry"][key])).tolist()
    mm = dict(data, limits=dict(data["limits"], leg_min=1045.0, leg_max=1375.0))
    with pytest.raises(InputError, match=r"mm\.toml: limits\.leg_max: expected at most 20 m \(in metres, not "
                                         r"millimetres\), got 1375"):
        platform_from_dict(mm, "mm.toml")
    # The joints alone in millimetres: named, not as a neutral leg outside the stroke.
    joints = dict(data, limits=platform_to_dict(load_platform("hexapod-1.2m"))["limits"])
    with pytest.raises(InputError, match=r"geometry\.base_joints: expected coordinates within 20 m \(in metres, "
                                         r"not millimetres\), got 11"):
        platform_from_dict(joints, "mm.toml")


def test_user_file_in_project_axes(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(GOOD)
    p = load_platform(path)
    assert p.name == "mine" and p.leg_speed_max == 0.4
    np.testing.assert_array_equal(p.neutral_position, [0.0, 0.0, -1.0])  # no conversion by default
    z_up = GOOD.replace('name = "mine"', 'name = "mine"\naxes = "x-forward-y-left-z-up"').replace(
        "neutral_position = [0.0, 0.0, -1.0]", "neutral_position = [0.0, 0.0, 1.0]")
    (tmp_path / "up.toml").write_text(z_up)
    q = load_platform(tmp_path / "up.toml")
    np.testing.assert_array_equal(q.base_joints, p.base_joints * [1, -1, -1])
    np.testing.assert_array_equal(q.neutral_position, [0.0, 0.0, -1.0])


@pytest.mark.parametrize("edit, pattern", [
    (lambda s: s.replace("leg_max = 1.4\n", ""), r"limits\.leg_max: missing key"),
    (lambda s: s.replace('name = "mine"\n', ""), r"name: missing key"),
    (lambda s: s.replace("[-0.4633, -1.0525, 0.0], ", "", 1), r"geometry\.base_joints: expected shape \(6, 3\), got \(5, 3\)"),
    (lambda s: s.replace("neutral_position = [0.0, 0.0, -1.0]", "neutral_position = [0.0, -1.0]"),
     r"geometry\.neutral_position: expected shape \(3,\), got \(2,\)"),
    (lambda s: s.replace("leg_min = 0.8", 'leg_min = "short"'), r"limits\.leg_min: expected a number"),
    (lambda s: s.replace("leg_min = 0.8", "leg_min = 0.8\nleg_mni = 0.7"), r"limits\.leg_mni: unknown key"),
    (lambda s: s.replace("[limits]", "[limit]"), r"limit: unknown key"),
    (lambda s: s.replace("leg_max = 1.4", "leg_max = [1.4"), r"not valid TOML"),
    (lambda s: 'axes = "z-up"\n' + s, r"axes: expected one of"),
    (lambda s: s.replace("[-0.6798, -0.9275, 0.0]", "[-0.4633, -1.0525, 0.0]", 1), r"base_joints: expected six distinct"),
    (lambda s: s.replace("leg_max = 1.4", "leg_max = 1.2"), r"neutral_position: expected every neutral leg"),
    # The platform's own checks named the key without its table ("leg_speed_max:").
    (lambda s: s.replace("leg_speed_max = 0.4", "leg_speed_max = -0.4"), r"limits\.leg_speed_max: expected a positive"),
    # Millimetres for metres: one limit in mm hung cueing run for hours (the limiter's conditioned
    # box searched a stroke of 2 km in 1-mm steps); a speed in mm/s was taken.
    (lambda s: s.replace("leg_max = 1.4", "leg_max = 1400.0"), r"limits\.leg_max: expected at most 3 times leg_min"),
    (lambda s: s.replace("leg_speed_max = 0.4", "leg_speed_max = 400.0"),
     r"limits\.leg_speed_max: expected at most 10 m/s \(in metres, not millimetres\), got 400"),
    (lambda s: s.replace("leg_accel_max = ", "leg_accel_max = 1000"),
     r"limits\.leg_accel_max: expected at most 100 m/s\^2"),
    # A limit no leg could move at was blamed on the sample time ("dt: expected a sample time long
    # enough for the float-noise margin").
    (lambda s: s.replace("leg_speed_max = 0.4", "leg_speed_max = 1e-300"),
     r"limits\.leg_speed_max: expected at least 0\.001 m/s \(a motion platform's legs\), got 1e-300"),
    (lambda s: s.replace("leg_accel_max = 5.0", "leg_accel_max = 1e-9"), r"limits\.leg_accel_max: expected at least 0\.001"),
    # NumPy reads true as 1.0: the file was refused for a neutral leg of 0.808 m.
    (lambda s: s.replace("[-0.6798, -0.9275, 0.0]", "[-0.6798, -0.9275, true]", 1),
     r"geometry\.base_joints: expected numbers in shape \(6, 3\), got True among them"),
    # TOML's integers have no bound: one no float holds raised OverflowError (a traceback in cueing run).
    (lambda s: s.replace("leg_speed_max = 0.4", "leg_speed_max = 1" + "0" * 400),
     r"limits\.leg_speed_max: expected a number a float holds, got an integer of about 401 digits"),
    # One of more digits than Python converts to text (4300): tomllib's ValueError was a traceback.
    (lambda s: s.replace("leg_speed_max = 0.4", "leg_speed_max = 1" + "0" * 5000), r"not valid TOML \(Exceeds the limit"),
    (lambda s: s.replace("[-0.6798, -0.9275, 0.0]", "[-0.6798, -0.9275, 1" + "0" * 400 + "]", 1),
     r"geometry\.base_joints: expected numbers in shape \(6, 3\)"),
])
def test_malformed_user_file_names_file_and_key(tmp_path, edit, pattern):
    path = tmp_path / "bad.toml"
    path.write_text(edit(GOOD))
    with pytest.raises(InputError, match=re.escape(str(path)) + ": .*" + pattern):
        load_platform(path)


def test_unknown_name_and_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"name_or_path: .*hexapod-1\.2m.*got 'hexapod-9m'"):
        load_platform("hexapod-9m")
    missing = tmp_path / "nope.toml"
    with pytest.raises(InputError, match=re.escape(str(missing)) + ": cannot read"):
        load_platform(missing)
    with pytest.raises(InputError, match="name_or_path"):
        load_platform(42)
