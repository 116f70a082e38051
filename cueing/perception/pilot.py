"""The whole pilot in six degrees of freedom: the four seed sensors on every axis they sense."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import control
import numpy as np
from scipy.linalg import block_diag

from cueing import validation
from cueing.errors import InputError
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception import presets
from cueing.perception.blocks import Threshold, velocity_input
from cueing.perception.canal import CanalParams, SemicircularCanal
from cueing.perception.neck import NeckMuscleSpindle, NeckParams
from cueing.perception.otolith import Otolith, OtolithParams
from cueing.perception.seat_pressure import SeatPressure, SeatPressureParams

#: Perceived channels, in the column order of :class:`Perception` and of ``Pilot.linear_system()``.
CHANNELS = ("canal_roll", "canal_pitch", "canal_yaw", "otolith_x", "otolith_y", "otolith_z",
            "neck", "seat_left", "seat_right")
#: Unit of each channel.
UNITS = dict(zip(CHANNELS, ("rad/s",) * 3 + ("m/s^2",) * 3 + ("rad", "Pa", "Pa")))
#: Inputs of ``Pilot.linear_system()``: the head's specific force and angular velocity.
MOTION_INPUTS = ("specific_force_x", "specific_force_y", "specific_force_z",
                 "angular_velocity_x", "angular_velocity_y", "angular_velocity_z")
#: The extra inputs of ``Pilot.linear_system(seat_force_inputs=True)`` [N].
SEAT_FORCE_INPUTS = ("seat_force_left", "seat_force_right")

#: What each channel perceives sitting still upright (1 g, no rotation): only the vertical otolith
#: is not zero, it reads the 1 g it sits in (DC gain 1).
REST = dict(zip(CHANNELS, (0.0,) * 5 + (-STANDARD_GRAVITY,) + (0.0,) * 3))

_ROTATION_AXES = ("roll", "pitch", "yaw")
_TRANSLATION_AXES = ("x", "y", "z")


def _field(factory):
    return field(default_factory=factory)


@dataclass(frozen=True)
class PilotParams:
    """Parameters of every sensor of the pilot.

    Parameters
    ----------
    canal_roll, canal_pitch, canal_yaw : CanalParams
        The canals sensing rotation about head x, y, z.
    otolith_x, otolith_y, otolith_z : OtolithParams
        The otolith along head x, y, z.
    neck : NeckParams
        The lateral head/neck servo (head roll relative to the torso).
    seat : SeatPressureParams
        Each tuberosity's body/buttocks/seat model (left and right alike).
    seat_lateral_transfer : float
        Load moved from the right to the left tuberosity per m/s^2 of lateral specific force
        [N/(m/s^2), i.e. kg]. Moment balance of the seated mass 2 M_b with its centre of mass
        h = 0.20 m above the seat over tuberosities s = 0.12 m apart: 2 M_b h / s = 93 kg [U]
        (Gum 1973: "a lateral force shifts the body mass from side to side").
    """

    canal_roll: CanalParams = _field(CanalParams)
    canal_pitch: CanalParams = _field(CanalParams)
    canal_yaw: CanalParams = _field(CanalParams)
    otolith_x: OtolithParams = _field(OtolithParams)
    otolith_y: OtolithParams = _field(OtolithParams)
    otolith_z: OtolithParams = _field(OtolithParams)
    neck: NeckParams = _field(NeckParams)
    seat: SeatPressureParams = _field(SeatPressureParams)
    seat_lateral_transfer: float = 2 * 28.0 * 0.20 / 0.12

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            expected = {"canal": CanalParams, "otolith": OtolithParams, "neck": NeckParams,
                        "seat": SeatPressureParams}.get(f.name.split("_")[0])
            if expected is not None and f.name != "seat_lateral_transfer" and not isinstance(value, expected):
                raise InputError(f"{f.name}: expected {expected.__name__}, got {type(value).__name__}")
        validation.positive(self.seat_lateral_transfer, "seat_lateral_transfer", allow_zero=True)

    @classmethod
    def preset(cls, name: str = presets.GUM1973) -> "PilotParams":
        """``"gum1973"`` (the seed's values on every axis) or ``"reid-nahon"`` (literature set for
        canals and otoliths; the seed's neck and seat, which that set lacks)."""
        presets.check(name)
        return cls(**{f"canal_{a}": CanalParams.preset(name, a) for a in _ROTATION_AXES},
                   **{f"otolith_{a}": OtolithParams.preset(name, a) for a in _TRANSLATION_AXES},
                   neck=NeckParams.preset(name), seat=SeatPressureParams.preset(name))


@dataclass(frozen=True, eq=False)
class Perception:
    """What the pilot perceives of a motion, channel by channel.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Time [s].
    perceived : ndarray, shape (T, 9)
        Perceived channels after delay and threshold, columns in ``CHANNELS`` order, units in
        ``UNITS``.
    linear : ndarray, shape (T, 9)
        The linear parts alone (no delay, no threshold): what ``Pilot.linear_system()`` gives.
    thresholds : dict
        ``{channel: (positive, negative)}`` threshold magnitudes, in channel units, around ``rest``.
    rest : dict
        ``{channel: value}`` perceived sitting still upright (``REST``).
    origin : tuple or None
        What :meth:`Pilot.perceive` made it of: ``(params, motion, past_specific_force,
        seat_pressure)``; None for one made by hand. See :meth:`is_perception_of`.

    ``perception["canal_yaw"]`` is the perceived column of that channel.
    """

    t: np.ndarray
    perceived: np.ndarray
    linear: np.ndarray
    thresholds: dict
    rest: dict = field(default_factory=lambda: dict(REST))
    names: tuple = CHANNELS
    units: dict = field(default_factory=lambda: dict(UNITS))
    origin: tuple | None = field(default=None, repr=False)

    def is_perception_of(self, pilot: "Pilot", motion: HeadMotion) -> bool:
        """Whether this is what ``pilot.perceive(motion)`` gives: the same parameters and motion,
        from the steady state of its first sample (no past, or that sample's), with no extra seat
        pressure (none, or zero). True for a perception made by hand, whose origin is unknown."""
        if self.origin is None:
            return True
        params, source, past, seat_pressure = self.origin
        same_motion = source is motion or all(
            np.array_equal(getattr(source, name), getattr(motion, name))
            for name in ("t", "specific_force", "angular_velocity", "angular_acceleration"))
        return (params == pilot.params and same_motion
                and (past is None or np.array_equal(past, motion.specific_force[0]))
                and (seat_pressure is None or not np.any(seat_pressure)))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.perceived[:, self.index(name)]

    def index(self, name: str) -> int:
        if name not in self.names:
            raise InputError(f"channel: expected one of {list(self.names)}, got {name!r}")
        return self.names.index(name)


class Pilot:
    """The human in 6 DOF: three canals, a three-axis otolith, the neck, left and right seat pressure.

    Parameters
    ----------
    preset : str or PilotParams
        ``"gum1973"`` (default), ``"reid-nahon"``, or explicit parameters.

    Notes
    -----
    Inputs come from a :class:`~cueing.motion.HeadMotion` (head axes):

    - canals: the angular acceleration about x, y, z;
    - otoliths: the specific force along x, y, z (same dynamics on each axis, see
      :class:`~cueing.perception.otolith.Otolith`);
    - neck: the disturbance acceleration ``c f_y - alpha_x`` with c = -M_h r / I_h (the lateral
      inertial force on the head's centre of mass, and the torso's roll acceleration that the
      head lags), no voluntary command;
    - seat: the change of load on each tuberosity, ``-M_b (f_z + g) +- seat_lateral_transfer f_y``
      (left +, right -), plus an optional extra pressure (e.g. a sustained-force seat).

    Every linear part starts in the steady state of the first sample's specific force and angular
    velocity, with zero angular acceleration (a steady state has none), or of a given past
    specific force (:meth:`perceive`; the simulator's pilot, at the platform's rest). Thresholds
    act on the change from sitting still upright (``REST``): the vertical otolith's dead zone is
    around -g, not 0, so that a change of load factor is judged like a change of lateral force.
    """

    def __init__(self, preset: str | PilotParams = presets.GUM1973):
        params = preset if isinstance(preset, PilotParams) else PilotParams.preset(preset)
        self.params = params
        self.canals = {a: SemicircularCanal(getattr(params, f"canal_{a}")) for a in _ROTATION_AXES}
        self.otoliths = {a: Otolith(getattr(params, f"otolith_{a}")) for a in _TRANSLATION_AXES}
        self.neck = NeckMuscleSpindle(params.neck)
        self.seat = SeatPressure(params.seat)
        self._neck_threshold = Threshold(self.neck.threshold)
        self.thresholds = {
            **{f"canal_{a}": (c.threshold, c.threshold) for a, c in self.canals.items()},
            **{f"otolith_{a}": (o.threshold, o.threshold) for a, o in self.otoliths.items()},
            "neck": (self.neck.threshold, self.neck.threshold),
            "seat_left": self.seat.threshold, "seat_right": self.seat.threshold,
        }

    def seat_forces(self, specific_force: np.ndarray) -> np.ndarray:
        """Change of load on the (left, right) tuberosity [N], shape (T, 2), from specific force (T, 3)."""
        vertical = -self.params.seat.body_mass * (specific_force[:, 2] + STANDARD_GRAVITY)
        lateral = self.params.seat_lateral_transfer * specific_force[:, 1]
        return np.column_stack([vertical + lateral, vertical - lateral])

    def neck_disturbance(self, specific_force: np.ndarray, angular_acceleration: np.ndarray) -> np.ndarray:
        """Head disturbance acceleration [rad/s^2], shape (T,)."""
        return (self.params.neck.lateral_force_to_disturbance * specific_force[:, 1]
                - angular_acceleration[:, 0])

    def perceive(self, motion: HeadMotion, seat_pressure=None, past_specific_force=None) -> Perception:
        """Run every sensor on ``motion``.

        Every model starts in a steady state: by default that of the first sample's motion (and
        seat pressure), as for a vehicle in trim; with ``past_specific_force``, that of a head
        held at that specific force with no rotation and the seat idle (a platform at rest before
        the record: :func:`cueing.evaluation.simulator_perception`). The canals start adapted
        either way (the steady past of an angular acceleration is zero).

        Parameters
        ----------
        motion : HeadMotion
        seat_pressure : array_like, shape (T, 2), optional
            Extra pressure change on the (left, right) tuberosity [Pa] applied by the seat itself
            (a sustained-force seat), added to the pressure the body model computes.
        past_specific_force : array_like, shape (3,), optional
            Specific force at the head before the record [m/s^2] (default: the first sample's).

        Returns
        -------
        Perception
        """
        if not isinstance(motion, HeadMotion):
            raise InputError(f"motion: expected HeadMotion, got {type(motion).__name__}")
        dt, n = motion.dt, len(motion)
        f, alpha = motion.specific_force, motion.angular_acceleration
        past = None if past_specific_force is None else validation.signal(past_specific_force, 3, None,
                                                                          "past_specific_force")
        linear = np.empty((n, len(CHANNELS)))
        perceived = np.empty_like(linear)
        for i, (axis, canal) in enumerate(self.canals.items()):
            linear[:, i], perceived[:, i] = canal.perceive(alpha[:, i], dt)
        for i, (axis, otolith) in enumerate(self.otoliths.items()):
            rest = REST[f"otolith_{axis}"]
            # Linear, so the change from rest goes through the model on its own.
            lin, per = otolith.perceive(f[:, i] - rest, dt, None if past is None else past[i] - rest)
            linear[:, 3 + i], perceived[:, 3 + i] = lin + rest, per + rest
        steady = self.params.neck.lateral_force_to_disturbance * (f[0, 1] if past is None else past[1])
        linear[:, 6] = self.neck.perceive(self.neck_disturbance(f, alpha), dt, steady)
        perceived[:, 6] = self._neck_threshold.apply(linear[:, 6])
        forces = self.seat_forces(f)
        extra = None
        if seat_pressure is not None:
            extra = validation.signal(seat_pressure, n, 2, "seat_pressure")
            # An applied tuberosity pressure acts like the load change that would cause it.
            forces = forces + extra * self.params.seat.load_area
        past_forces = None if past is None else self.seat_forces(past[None, :])[0]
        for k in range(2):
            linear[:, 7 + k], perceived[:, 7 + k] = self.seat.perceive(
                forces[:, k], dt, None if past_forces is None else past_forces[k])
        return Perception(t=motion.t, perceived=perceived, linear=linear, thresholds=dict(self.thresholds),
                          origin=(self.params, motion, past, extra))

    def linear_system(self, seat_force_inputs: bool = False) -> control.StateSpace:
        """One continuous state space from the six motion inputs to the nine linear perceived channels.

        Inputs ``MOTION_INPUTS`` (specific force [m/s^2] and angular velocity [rad/s] in head
        axes, as deviations from rest: the seat's -g offset drops out), outputs ``CHANNELS`` (the
        ``linear`` columns of :meth:`perceive`; no delays, no thresholds). The canals and the neck's
        roll-acceleration path take the angular velocity through
        :func:`~cueing.perception.blocks.velocity_input`, so nothing is differentiated.

        With ``seat_force_inputs`` two more inputs, ``SEAT_FORCE_INPUTS``: an extra force [N] on the
        left and right seat-pressure models (what an applied pressure does through
        :meth:`perceive`'s ``seat_pressure``, times :attr:`SeatPressureParams.load_area`).
        """
        width = 8 if seat_force_inputs else 6
        parts = []  # (A, B over the inputs, C row, D row)

        def add(system, output, mix):
            A, B, C, D = (np.asarray(x, dtype=float) for x in (system.A, system.B, system.C, system.D))
            i = list(system.output_labels).index(output)
            parts.append((A, B @ mix, C[i:i + 1], D[i:i + 1] @ mix))

        def unit(k, scale=1.0):
            row = np.zeros((1, width))
            row[0, k] = scale
            return row

        for i, canal in enumerate(self.canals.values()):
            add(velocity_input(canal.linear_system(), ["angular_acceleration"]),
                "perceived_angular_velocity", unit(3 + i))
        for i, otolith in enumerate(self.otoliths.values()):
            add(otolith.linear_system(), "perceived_specific_force", unit(i))
        neck = self.neck.linear_system()
        # Disturbance = c f_y - alpha_x: the f_y part as is, the alpha_x part in rate form.
        c = self.params.neck.lateral_force_to_disturbance
        neck_rate = velocity_input(neck, ["disturbance_acceleration"])
        A, B, C, D = (np.asarray(x, dtype=float) for x in (neck.A, neck.B, neck.C, neck.D))
        Br, Dr = np.asarray(neck_rate.B), np.asarray(neck_rate.D)
        b6 = c * B[:, [1]] @ unit(1) - Br[:, [1]] @ unit(3)
        d6 = c * D[[1], 1:2] @ unit(1) - Dr[[1], 1:2] @ unit(3)
        parts.append((A, b6, C[1:2], d6))
        seat = self.seat.linear_system()
        mb, transfer = self.params.seat.body_mass, self.params.seat_lateral_transfer
        for side, sign in enumerate((1.0, -1.0)):
            mix = unit(2, -mb) + unit(1, sign * transfer)
            if seat_force_inputs:
                mix = mix + unit(6 + side)
            add(seat, "perceived_pressure", mix)
        A = block_diag(*[p[0] for p in parts])
        B = np.vstack([p[1] for p in parts])
        C = block_diag(*[p[2] for p in parts])
        D = np.vstack([p[3] for p in parts])
        inputs = list(MOTION_INPUTS) + (list(SEAT_FORCE_INPUTS) if seat_force_inputs else [])
        return control.StateSpace(A, B, C, D, inputs=inputs, outputs=list(CHANNELS), name="pilot")
