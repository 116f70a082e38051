import numpy as np
import pytest

from cueing import STANDARD_GRAVITY, HeadMotion, InputError, Pilot, maneuvers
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


def test_a_vehicle_perception_of_another_motion_pilot_or_start_is_refused():
    # On the same time base the cost once took any of them and scored the filter against it.
    motion = maneuvers.load("seed-otolith-impulse")
    pilot = Pilot()
    own = evaluate(_Neutral(), motion, platform="hexapod-1.2m")
    # Its own perception, computed by the caller once (as a tune does), or of an equal motion: the same score.
    again = evaluate(_Neutral(), motion, platform="hexapod-1.2m", vehicle=pilot.perceive(motion))
    assert again.cost.total == own.cost.total
    copy = HeadMotion(motion.t.copy(), motion.specific_force.copy(), motion.angular_velocity.copy())
    # An equal motion, its own first sample as the past, a zero extra seat pressure: the same perception.
    for same in (pilot.perceive(copy), pilot.perceive(motion, past_specific_force=motion.specific_force[0]),
                 pilot.perceive(motion, seat_pressure=np.zeros((len(motion), 2)))):
        assert evaluate(_Neutral(), motion, platform="hexapod-1.2m", vehicle=same).cost.total == own.cost.total
    mirrored = HeadMotion(motion.t, motion.specific_force * [1, -1, 1], motion.angular_velocity)
    turning = HeadMotion(motion.t, motion.specific_force, motion.angular_velocity + [0.0, 0.0, 0.1])
    others = {"another motion": pilot.perceive(mirrored),
              "another rotation": pilot.perceive(turning),
              "another pilot": Pilot("reid-nahon").perceive(motion),
              "another start": pilot.perceive(motion, past_specific_force=[0.0, 1.0, -STANDARD_GRAVITY]),
              "a seat pressure": pilot.perceive(motion, seat_pressure=np.full((len(motion), 2), 100.0))}
    for label, vehicle in others.items():
        with pytest.raises(InputError, match="vehicle: expected this pilot's perception of this maneuver"):
            evaluate(_Neutral(), motion, platform="hexapod-1.2m", vehicle=vehicle)
    with pytest.raises(InputError, match="vehicle: expected Perception or None, got ndarray"):
        evaluate(_Neutral(), motion, platform="hexapod-1.2m", vehicle=own.vehicle.perceived)


@pytest.mark.parametrize("washout, pilot, match", [
    (None, None, "washout: expected a filter with run\\(motion\\) -> PoseTrajectory, got NoneType"),
    (object(), None, "washout: expected a filter with run\\(motion\\) -> PoseTrajectory, got object"),
    (_Neutral(), "gum1973", "pilot: expected Pilot or None, got str"),
])
def test_a_bad_washout_or_pilot_is_named(washout, pilot, match):
    # Once AttributeErrors from inside evaluate.
    with pytest.raises(InputError, match=match):
        evaluate(washout, "seed-otolith-impulse", platform="hexapod-1.2m", pilot=pilot)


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


def test_the_head_is_taken_from_the_washout():
    # A filter built for a 1.4-m head (its tilt pivot and residual seat work there) was scored at
    # the default 1 m: 5 % off on the 737 Dutch roll. Now at its own head, unless told otherwise.
    from cueing.felt_motion import felt_motion

    head = (0.0, 0.0, -1.4)
    washout = ClassicalWashout(platform="hexapod-1.2m", head_position=head)
    own = evaluate(washout, "jsbsim-737-dutch-roll")
    np.testing.assert_allclose(own.felt.specific_force, felt_motion(own.trajectory, head).specific_force)
    at_one_metre = evaluate(washout, "jsbsim-737-dutch-roll", head_position=(0.0, 0.0, -1.0))
    assert own.cost.total != pytest.approx(at_one_metre.cost.total, rel=0.01)
    assert own.cost.total == evaluate(washout, "jsbsim-737-dutch-roll", head_position=head).cost.total


class _Lurch:
    """A washout whose first command is a 40-ms lateral lurch of 1 m/s^2 (then it coasts and stops),
    from a platform tilted 2 deg in roll at rest."""

    def run(self, motion):
        t = motion.t
        acc = np.where(t < 0.04, 1.0, 0.0) - np.where((t >= 0.5) & (t < 0.54), 1.0, 0.0)
        vel = np.cumsum(acc) * motion.dt
        pose = np.zeros((len(t), 6))
        pose[:, 1] = np.cumsum(vel) * motion.dt
        pose[:, 3] = np.radians(2.0)
        return PoseTrajectory(t, pose)


def test_the_simulator_pilot_starts_at_the_platform_rest_not_at_its_first_command():
    # The platform was at rest before the record: a first command that moves is a change from
    # rest. The simulator's perception equals the pilot's models run on the record with one sample
    # of rest (gravity in the first pose's attitude, no rotation) before it.
    from cueing.evaluation import simulator_perception
    from cueing.perception import Pilot

    t = np.arange(0, 12, 0.01)
    ev = evaluate(_Lurch(), HeadMotion.at_rest(t), platform="hexapod-1.2m")
    felt = ev.felt
    tilt = np.radians(2.0)
    rest = np.array([0.0, -STANDARD_GRAVITY * np.sin(tilt), -STANDARD_GRAVITY * np.cos(tilt)])  # rolled right
    np.testing.assert_allclose(felt.specific_force[-1], rest, atol=1e-9)   # at rest again, at the same tilt
    padded = HeadMotion(np.concatenate([[-felt.dt], t]), np.vstack([rest, felt.specific_force]),
                        np.vstack([np.zeros(3), felt.angular_velocity]), np.vstack([np.zeros(3), felt.angular_acceleration]))
    expected = Pilot().perceive(padded).linear[1:]
    np.testing.assert_allclose(ev.simulator.linear, expected, rtol=1e-7, atol=1e-9)   # the filters' round-off
    assert np.array_equal(simulator_perception(Pilot(), felt, ev.trajectory).linear, ev.simulator.linear)
    # Long after the lurch the otoliths are back at the tilt's steady state. Started from the
    # first sample's felt motion (the lurch taken as sustained), they would still be adapting.
    y = CHANNELS.index("otolith_y")
    steady = Pilot().perceive(HeadMotion(t, np.tile(rest, (t.size, 1)), np.zeros((t.size, 3)))).linear[:, y]
    assert abs(ev.simulator.linear[-1, y] - steady[-1]) < 2e-3
    from_first = Pilot().perceive(felt).linear[:, y]
    assert abs(from_first[-1] - steady[-1]) > 10 * abs(ev.simulator.linear[-1, y] - steady[-1])


def test_the_default_pilot_is_gum1973_whatever_pilot_came_before():
    # evaluate builds its default Pilot once (1 ms of each call); a cache that kept the last
    # pilot given would score a later default call with it.
    washout = ClassicalWashout(platform="hexapod-1.2m")
    default = evaluate(washout, "seed-otolith-doublet").cost.total
    other = evaluate(washout, "seed-otolith-doublet", pilot=Pilot("reid-nahon")).cost.total
    assert evaluate(washout, "seed-otolith-doublet").cost.total == default
    assert evaluate(washout, "seed-otolith-doublet", pilot=Pilot()).cost.total == default
    assert other != default
