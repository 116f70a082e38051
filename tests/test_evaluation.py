import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion
from cueing.evaluation import evaluate
from cueing.perception import CHANNELS
from cueing.washout import ClassicalWashout
from platforms import PoseTrajectory, load_platform


class _Neutral:
    """A washout that never moves (the protocol's minimum)."""

    def run(self, motion):
        return PoseTrajectory(motion.t, np.zeros((len(motion), 6)))


def test_a_still_vehicle_on_a_still_platform_costs_zero():
    t = np.arange(0, 10, 0.01)
    ev = evaluate(_Neutral(), HeadMotion.at_rest(t), platform="hexapod-1.2m")
    assert ev.cost.total == 0.0 and ev.envelope.ok
    np.testing.assert_allclose(ev.felt.specific_force, HeadMotion.at_rest(t).specific_force, atol=1e-12)
    assert ev.seat_pressure is None


def test_a_platform_that_stays_still_misses_every_cue_the_vehicle_gives():
    ev = evaluate(_Neutral(), "seed-otolith-impulse", platform="hexapod-1.2m")
    otolith = ev.cost.channels["otolith_y"]
    assert otolith.missing_cue_fraction > 0.3 and otolith.false_cue_fraction == 0.0
    assert ev.cost.total > 0


@pytest.mark.parametrize("maneuver", ["jsbsim-737-throttle-step", "seed-otolith-impulse"])
def test_classical_pipeline_beats_a_still_platform_on_sustained_cues(maneuver):
    washout = ClassicalWashout()
    ev = evaluate(washout, maneuver)
    assert ev.envelope.ok
    assert set(ev.cost.channels) == set(CHANNELS)
    # Tilt coordination gives the sustained force a still platform cannot: the error drops.
    still = evaluate(_Neutral(), maneuver, platform=washout.platform)
    assert ev.cost.total < 0.7 * still.cost.total
    assert ev.simulator.t.shape == ev.vehicle.t.shape == ev.trajectory.t.shape


def test_seat_pressure_follows_a_sustained_pull():
    t = np.arange(0, 20, 0.01)
    f = np.zeros((t.size, 3))
    f[:, 2] = np.where(t > 1, -2 * STANDARD_GRAVITY, -STANDARD_GRAVITY)
    washout = ClassicalWashout()
    ev = evaluate(washout, HeadMotion(t, f, np.zeros_like(f)))
    # At 2 g the blocks carry twice their 1-g force: +175/2 N per side on 0.0064 m^2.
    expected = 175.0 / 2 / 0.0064
    assert ev.seat_pressure[-1] == pytest.approx([expected, expected], rel=2e-3)
    # and the simulator's seat channel gets more of the vehicle's sustained cue than without the seat.
    no_seat = evaluate(ClassicalWashout(seat=None), HeadMotion(t, f, np.zeros_like(f)))
    assert ev.cost.channels["seat_left"].rms < no_seat.cost.channels["seat_left"].rms


def test_platform_is_taken_from_the_washout():
    big = load_platform("hexapod-24in")
    ev = evaluate(ClassicalWashout(platform=big), "seed-lateral-aircraft")
    assert ev.envelope.ok and ev.trajectory.pose.shape[1] == 6
