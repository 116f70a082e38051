"""The whole pipeline on one maneuver: washout -> platform -> felt motion -> pilot -> perception error."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from cueing.cost import CostReport, CostWeights, PerceptionError
from cueing.errors import InputError
from cueing.felt_motion import DEFAULT_HEAD_POSITION, checked_head_position, felt_motion, rest_specific_force
from cueing.motion import HeadMotion
from cueing.perception import Perception, Pilot
from cueing.washout.discrete import DiscreteFilter
from platforms import EnvelopeReport, PoseTrajectory, StewartPlatform, SustainedForceSeat, load_platform



@dataclass(frozen=True, eq=False)
class Evaluation:
    """Everything one run of the pipeline produced.

    Attributes
    ----------
    cost : CostReport
        ``total`` and the per-channel figures.
    envelope : EnvelopeReport
        The platform's report on the trajectory (``ok`` when no limit was exceeded). :func:`evaluate`
        checks it from neutral at rest (``check(..., from_rest=True)``), where every filter
        starts: a first pose away from neutral is a jump. :func:`~cueing.scoring.score_logs`
        checks a log from its first pose (a log may start anywhere).
    trajectory : PoseTrajectory
        The platform command.
    felt : HeadMotion
        The motion at the pilot's head in the simulator.
    vehicle, simulator : Perception
        What the pilot perceives in the vehicle and in the simulator.
    seat_pressure : ndarray (T, 2) or None
        Pressure change the sustained-force seat applies on the left and right tuberosity [Pa].
    seat_command : SeatCommand or None
        The washout's seat command (``run_with_seat``), None without one.
    """

    cost: CostReport
    envelope: EnvelopeReport
    trajectory: PoseTrajectory
    felt: HeadMotion
    vehicle: Perception
    simulator: Perception
    seat_pressure: np.ndarray | None
    seat_command: object = None


def seat_pressure_change(seat: SustainedForceSeat, t: np.ndarray, load_g: np.ndarray,
                         lateral_g: np.ndarray) -> np.ndarray:
    """Pressure change on the (left, right) tuberosity [Pa], shape (T, 2), for a seat command.

    The static allocation of the command, less the 1-g allocation, through the seat's small-signal
    first-order lag (:attr:`SustainedForceSeat.time_constant`, about 79 ms): fast enough for whole
    maneuvers, and within the seat's own pneumatics for commands the washout's low-pass has smoothed.
    """
    alloc = seat.allocate(load_g, lateral_g)
    area = seat.params.tuberosity_area / 2.0
    change = (alloc.block_forces - seat.rest_block_forces) / area
    lag = _seat_lag(seat.time_constant, float(t[1] - t[0]))
    return np.column_stack([lag.run(change[:, k]) for k in range(2)])


@functools.lru_cache(maxsize=16)
def _seat_lag(tau: float, dt: float) -> DiscreteFilter:
    """The seat's first-order lag ``1 / (tau s + 1)`` at ``dt`` (its ``run`` keeps no state)."""
    return DiscreteFilter([1.0], [tau, 1.0], dt)


def simulator_perception(pilot: Pilot, felt: HeadMotion, trajectory: PoseTrajectory,
                         seat_pressure=None) -> Perception:
    """What the pilot perceives in the simulator, every model starting at the platform's rest.

    ``pilot.perceive(felt, seat_pressure)`` from the steady state of a platform at rest at the
    trajectory's first pose (gravity in that attitude, no rotation, the seat idle), not from that
    of the first sample's felt motion as for the vehicle in trim: the platform was at rest before
    the record, so a filter's first command is a change from rest, not a steady past. From the
    first sample instead, whatever the first command does (and the one-sided differences of the
    poses there) would be taken as sustained forever, and the otolith's slow adaptation carries it
    for tens of seconds. Measured, the MPC with preview on the 737 Dutch roll, whose first samples
    start a roll (0.7 m/s^2 lateral at the head): 29.8 from the first sample, 2.40 from rest.

    Parameters
    ----------
    pilot : Pilot
    felt : HeadMotion
        The felt motion of ``trajectory`` at the head (:func:`cueing.felt_motion.felt_motion`).
    trajectory : PoseTrajectory
        The platform's poses (the first one is the rest pose).
    seat_pressure : ndarray (T, 2), optional
        The seat's own pressure change [Pa] (:func:`seat_pressure_change`).
    """
    rest = rest_specific_force(trajectory.pose[0])
    return pilot.perceive(felt, seat_pressure=seat_pressure, past_specific_force=rest)


def _maneuver(maneuver) -> HeadMotion:
    if isinstance(maneuver, HeadMotion):
        return maneuver
    if isinstance(maneuver, str):
        from cueing import maneuvers

        return maneuvers.load(maneuver)
    raise InputError(f"maneuver: expected a HeadMotion or a maneuver name, got {type(maneuver).__name__}")


@functools.lru_cache(maxsize=1)
def _default_pilot() -> Pilot:
    """``Pilot()``, built once: building its models (state spaces, thresholds) took 1.0 ms of each
    evaluate's 17-20 (60 s at 100 Hz); perceiving leaves a Pilot as it was, and evaluate does not
    hand it out."""
    return Pilot()


def evaluate(washout, maneuver, platform=None, pilot: Pilot | None = None, weights: CostWeights | None = None,
             head_position=None, vehicle: Perception | None = None) -> Evaluation:
    """Run ``washout`` on ``maneuver`` and score what the pilot feels.

    Parameters
    ----------
    washout
        Anything with the washout protocol: ``run(motion) -> PoseTrajectory`` (and optionally
        ``run_with_seat(motion) -> (PoseTrajectory, SeatCommand)`` and a ``seat`` attribute).
    maneuver : HeadMotion or str
        The vehicle motion at the pilot's head, or a built-in maneuver name.
    platform : StewartPlatform or str, optional
        Default: the washout's own ``platform``, else ``"hexapod-1.2m"``.
    pilot : Pilot, optional
        Default ``Pilot()`` (gum1973).
    weights : CostWeights, optional
    head_position : array_like, shape (3,), optional
        Pilot's head in the platform frame [m]. Default: the washout's own ``head_position`` (the
        head its tilt pivot, residual seat or prediction model works with), else
        :data:`~cueing.felt_motion.DEFAULT_HEAD_POSITION` (1 m above the platform's origin). (The
        default was that 1 m whatever the washout's: a filter built for a 1.4-m head was scored
        at 1 m, 5 % off on the 737 Dutch roll.)
    vehicle : Perception, optional
        The vehicle's perception if already computed (tuning scores many filters on one maneuver).
    """
    motion = _maneuver(maneuver)
    if platform is None:
        platform = getattr(washout, "platform", None) or "hexapod-1.2m"
    if not isinstance(platform, StewartPlatform):
        platform = load_platform(platform, "platform")
    if not callable(getattr(washout, "run", None)):
        raise InputError(f"washout: expected a filter with run(motion) -> PoseTrajectory, got {type(washout).__name__}")
    if head_position is None:
        head_position = getattr(washout, "head_position", None)
        head_position = DEFAULT_HEAD_POSITION if head_position is None else head_position
    head = checked_head_position(head_position)
    pilot = _default_pilot() if pilot is None else pilot
    if not isinstance(pilot, Pilot):
        raise InputError(f"pilot: expected Pilot or None, got {type(pilot).__name__}")
    if vehicle is None:
        vehicle = pilot.perceive(motion)
    elif not isinstance(vehicle, Perception):
        raise InputError(f"vehicle: expected Perception or None, got {type(vehicle).__name__}")
    elif not vehicle.is_perception_of(pilot, motion):
        # Another maneuver's, or another pilot's, on the same time base would be scored silently.
        # Checked (as the rest) before the filter runs: an optimum's run can take minutes.
        raise InputError("vehicle: expected this pilot's perception of this maneuver, pilot.perceive(maneuver); "
                         "got that of another motion, pilot or start")
    if hasattr(washout, "run_with_seat"):
        trajectory, seat_command = washout.run_with_seat(motion)
    else:
        trajectory, seat_command = washout.run(motion), None
    if not isinstance(trajectory, PoseTrajectory):
        raise InputError(f"washout: expected run() to return a PoseTrajectory, got {type(trajectory).__name__}")
    envelope = platform.check(trajectory, from_rest=True)  # a filter starts at neutral at rest
    felt = felt_motion(trajectory, head)
    seat = getattr(washout, "seat", None)
    extra = None
    if seat_command is not None and seat is not None:
        extra = seat_pressure_change(seat, motion.t, seat_command.load_g, seat_command.lateral_g)
    simulator = simulator_perception(pilot, felt, trajectory, seat_pressure=extra)
    cost = PerceptionError(pilot, weights)(vehicle, simulator)
    return Evaluation(cost=cost, envelope=envelope, trajectory=trajectory, felt=felt, vehicle=vehicle,
                      simulator=simulator, seat_pressure=extra, seat_command=seat_command)
