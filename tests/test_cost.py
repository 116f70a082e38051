import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError, Pilot
from cueing.cost import CostWeights, PerceptionError
from cueing.perception import CHANNELS


def _lateral_motion(amplitude, t):
    f = np.zeros((t.size, 3))
    f[:, 2] = -STANDARD_GRAVITY
    f[:, 1] = amplitude * np.sin(0.8 * t) * (t > 1)
    w = np.zeros((t.size, 3))
    w[:, 2] = 0.1 * amplitude * np.sin(0.5 * t) ** 2
    return HeadMotion(t, f, w)


@pytest.fixture(scope="module")
def pilot():
    return Pilot()


def test_exact_reproduction_costs_zero(pilot):
    t = np.arange(0, 30, 0.01)
    motion = _lateral_motion(2.0, t)
    p = pilot.perceive(motion)
    report = PerceptionError(pilot)(p, pilot.perceive(motion))
    assert report.total == 0.0
    assert all(c.rms == 0 and c.false_cue_fraction == 0 and c.missing_cue_fraction == 0
               for c in report.channels.values())


def test_motion_inside_every_threshold_costs_zero(pilot):
    t = np.arange(0, 30, 0.01)
    vehicle = _lateral_motion(0.004, t)        # below every threshold
    simulator = _lateral_motion(0.002, t)      # scaled by a half: still below
    pv, ps = pilot.perceive(vehicle), pilot.perceive(simulator)
    assert np.allclose(pv.perceived - np.array([pv.rest[c] for c in CHANNELS]), 0.0)
    assert PerceptionError(pilot)(pv, ps).total == 0.0


def test_missing_motion_is_missing_cues_with_the_expected_size(pilot):
    t = np.arange(0, 30, 0.01)
    vehicle = pilot.perceive(_lateral_motion(2.0, t))
    still = pilot.perceive(HeadMotion.at_rest(t))
    report = PerceptionError(pilot)(vehicle, still)
    otolith = report.channels["otolith_y"]
    # Error = -vehicle perception: its RMS in threshold units, computed independently.
    expected = np.sqrt(np.mean((vehicle["otolith_y"] / pilot.thresholds["otolith_y"][0]) ** 2))
    assert otolith.rms == pytest.approx(expected, rel=1e-12)
    assert otolith.missing_cue_fraction == pytest.approx(np.mean(vehicle["otolith_y"] != 0))
    assert otolith.false_cue_fraction == 0.0
    assert report.total == pytest.approx(sum(c.contribution for c in report.channels.values()))


def test_reversed_motion_is_false_cues(pilot):
    t = np.arange(0, 30, 0.01)
    forward = pilot.perceive(_lateral_motion(2.0, t))
    backward = pilot.perceive(_lateral_motion(-2.0, t))
    otolith = PerceptionError(pilot)(forward, backward).channels["otolith_y"]
    assert otolith.false_cue_fraction > 0.5


def test_weights_scale_contributions(pilot):
    t = np.arange(0, 30, 0.01)
    vehicle = pilot.perceive(_lateral_motion(2.0, t))
    still = pilot.perceive(HeadMotion.at_rest(t))
    base = PerceptionError(pilot)(vehicle, still)
    only_otolith = PerceptionError(pilot, CostWeights(**{c: (2.0 if c == "otolith_y" else 0.0) for c in CHANNELS}))
    assert only_otolith(vehicle, still).total == pytest.approx(2.0 * base.channels["otolith_y"].contribution)
    assert "otolith_y" in base.table() and "total" in base.table()


def test_weights_round_trip_and_bad_weights(tmp_path):
    weights = CostWeights(neck=0.25, seat_left=3.0)
    assert CostWeights.from_toml(weights.to_toml(tmp_path / "w.toml")) == weights
    with pytest.raises(InputError, match="neck: expected a finite value >= 0"):
        CostWeights(neck=-1.0)
    for typo in ("1", True):  # the cost once raised a NumPy error on them
        with pytest.raises(InputError, match=f"neck: expected a number, got {typo!r}"):
            CostWeights(neck=typo)
    (tmp_path / "bad.toml").write_text("vision = 1.0\n")
    with pytest.raises(InputError, match=r"bad.toml: vision: unknown key"):
        CostWeights.from_toml(tmp_path / "bad.toml")


def test_a_pilot_that_is_no_pilot_is_named():
    with pytest.raises(InputError, match="pilot: expected Pilot or None, got str"):
        PerceptionError(pilot="gum1973")  # once an AttributeError on .thresholds


def test_time_bases_must_match(pilot):
    a = pilot.perceive(HeadMotion.at_rest(np.arange(100) * 0.01))
    b = pilot.perceive(HeadMotion.at_rest(np.arange(120) * 0.01))
    with pytest.raises(InputError, match="simulator: expected the vehicle's time base"):
        PerceptionError(pilot)(a, b)


def test_another_pilots_perception_is_refused(pilot):
    # The errors are in the cost's pilot's thresholds: a reid-nahon pair scored by the gum1973
    # cost (or the other way round) came out 3.4x off, with no error.
    t = np.arange(0, 10, 0.01)
    motion = _lateral_motion(2.0, t)
    other = Pilot("reid-nahon")
    theirs = other.perceive(motion), other.perceive(HeadMotion.at_rest(t))
    assert PerceptionError(other)(*theirs).total > 0
    for cost, label in ((PerceptionError(pilot), "vehicle"), (PerceptionError(pilot, CostWeights(neck=2.0)), "vehicle")):
        with pytest.raises(InputError, match=f"{label}: expected a perception by this cost's pilot"):
            cost(*theirs)
    with pytest.raises(InputError, match="simulator: expected a perception by this cost's pilot"):
        PerceptionError(pilot)(pilot.perceive(motion), theirs[1])
