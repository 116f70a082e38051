"""The test cases of Gum 1973, Section III, as data: the inputs the seed applied and the model outputs.

The seed plots its responses without printing the input amplitudes; the amplitudes below are
documented choices of a plausible size (well above threshold, inside each model's linear range).
The test-suite checks the seed's claims on exactly these cases, and ``cueing figures seed`` draws
them (Figures 25-40).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cueing import signals
from cueing.lateral_aircraft import LateralAircraft
from cueing.motion import STANDARD_GRAVITY
from cueing.perception import NeckMuscleSpindle, Otolith, Pilot, SeatPressure, SemicircularCanal

#: Sample time of every case [s].
DT = 0.01
#: Canal impulse and doublet amplitude [rad/s^2] (10 deg/s^2).
CANAL_ACCELERATION = float(np.radians(10.0))
#: Otolith impulse and doublet amplitude [m/s^2] (0.1 g).
OTOLITH_FORCE = 0.1 * STANDARD_GRAVITY
#: Voluntary head commands of Figure 34 [rad].
HEAD_COMMANDS = tuple(float(np.radians(a)) for a in (5.0, 10.0, 15.0))
#: Disturbance accelerations of Figure 35's 4-s impulses [rad/s^2].
HEAD_DISTURBANCES = (5.0, 10.0, 20.0)
#: Tuberosity load changes of Figure 36's 4-s impulses [N].
SEAT_FORCES = (25.0, 50.0, 100.0)
#: Tuberosity load change of Figure 37's 8-s doublet [N].
SEAT_DOUBLET_FORCE = 50.0
#: Lateral specific force of Figure 40's common lateral force, a 4-s pulse [m/s^2] (0.1 g).
COMMON_LATERAL_FORCE = 0.1 * STANDARD_GRAVITY


@dataclass(frozen=True, eq=False)
class Case:
    """One seed test: its time base, input(s) and named outputs (all shape (T,), SI units)."""

    title: str
    t: np.ndarray
    inputs: dict
    outputs: dict


def _time(duration: float) -> np.ndarray:
    return np.arange(int(round(duration / DT)) + 1) * DT


def canal_impulse(duration: float = 60.0) -> Case:
    """Figure 30: 5-s angular acceleration impulse, starting at 1 s."""
    t = _time(duration)
    u = signals.pulse(t, CANAL_ACCELERATION, 1.0, 5.0)
    r = SemicircularCanal().simulate(t, u)
    return Case("Semicircular canal, 5-s impulse (Fig. 30)", t, {"angular_acceleration": u},
                {"cupula": r.cupula, "perceived_angular_velocity": r.perceived_angular_velocity})


def canal_doublet(duration: float = 60.0) -> Case:
    """Figure 31: 10-s angular acceleration doublet (two 5-s lobes), starting at 1 s."""
    t = _time(duration)
    u = signals.doublet(t, CANAL_ACCELERATION, 1.0, 10.0)
    r = SemicircularCanal().simulate(t, u)
    return Case("Semicircular canal, 10-s doublet (Fig. 31)", t, {"angular_acceleration": u},
                {"cupula": r.cupula, "perceived_angular_velocity": r.perceived_angular_velocity})


def otolith_impulse(duration: float = 60.0) -> Case:
    """Figure 32: 25-s specific force impulse, starting at 1 s."""
    t = _time(duration)
    u = signals.pulse(t, OTOLITH_FORCE, 1.0, 25.0)
    r = Otolith().simulate(t, u)
    return Case("Otolith, 25-s impulse (Fig. 32)", t, {"specific_force": u},
                {"displacement": r.displacement, "perceived_specific_force": r.perceived_specific_force})


def otolith_doublet(duration: float = 80.0) -> Case:
    """Figure 33: 40-s specific force doublet (two 20-s lobes), starting at 1 s."""
    t = _time(duration)
    u = signals.doublet(t, OTOLITH_FORCE, 1.0, 40.0)
    r = Otolith().simulate(t, u)
    return Case("Otolith, 40-s doublet (Fig. 33)", t, {"specific_force": u},
                {"displacement": r.displacement, "perceived_specific_force": r.perceived_specific_force})


def head_commands(duration: float = 6.0) -> list[Case]:
    """Figure 34: voluntary head position steps at 0.5 s (position-servo mode)."""
    t = _time(duration)
    neck = NeckMuscleSpindle()
    cases = []
    for angle in HEAD_COMMANDS:
        u = signals.step(t, angle, 0.5)
        r = neck.simulate(t, head_angle_command=u)
        cases.append(Case(f"Head/muscle, {np.degrees(angle):.0f}-deg command (Fig. 34)", t,
                          {"head_angle_command": u},
                          {"head_angle": r.head_angle, "spindle_feedback": r.spindle_feedback}))
    return cases


def head_disturbances(duration: float = 8.0) -> list[Case]:
    """Figure 35: 4-s disturbance (torque / I_h) impulses at 1 s."""
    t = _time(duration)
    neck = NeckMuscleSpindle()
    cases = []
    for accel in HEAD_DISTURBANCES:
        u = signals.pulse(t, accel, 1.0, 4.0)
        r = neck.simulate(t, disturbance_acceleration=u)
        cases.append(Case(f"Head/muscle, {accel:g} rad/s^2 4-s disturbance (Fig. 35)", t,
                          {"disturbance_acceleration": u},
                          {"head_angle": r.head_angle, "spindle_feedback": r.spindle_feedback}))
    return cases


def seat_impulses(duration: float = 8.0) -> list[Case]:
    """Figure 36: 4-s tuberosity load impulses at 1 s."""
    t = _time(duration)
    seat = SeatPressure()
    cases = []
    for force in SEAT_FORCES:
        u = signals.pulse(t, force, 1.0, 4.0)
        r = seat.simulate(t, u)
        cases.append(Case(f"Body/buttocks/seat, {force:g} N 4-s impulse (Fig. 36)", t, {"force": u},
                          {"body_displacement": r.body_displacement, "seat_displacement": r.seat_displacement,
                           "compression": r.compression}))
    return cases


def seat_doublet(duration: float = 14.0) -> Case:
    """Figure 37: 8-s tuberosity load doublet (two 4-s lobes) at 1 s."""
    t = _time(duration)
    u = signals.doublet(t, SEAT_DOUBLET_FORCE, 1.0, 8.0)
    r = SeatPressure().simulate(t, u)
    return Case("Body pressure sensing, 8-s doublet (Fig. 37)", t, {"force": u},
                {"compression": r.compression, "pressure": r.pressure, "perceived_pressure": r.perceived_pressure})


def lateral_aircraft(duration: float = 12.0) -> Case:
    """Figures 38 and 39: the rudder step, the aircraft's lateral motion and the vestibular responses."""
    r = LateralAircraft().rudder_step(duration=duration, dt=DT, start=1.0)
    motion = r.head_motion()
    canal = SemicircularCanal().simulate(r.t, r.yaw_acceleration)
    otolith = Otolith().simulate(r.t, r.lateral_specific_force)
    return Case("Lateral aircraft dynamics (Figs. 38, 39)", r.t,
                {"rudder": r.rudder, "sideslip": r.sideslip, "sideslip_rate": r.sideslip_rate,
                 "sideslip_acceleration": r.sideslip_acceleration, "yaw_rate": r.yaw_rate,
                 "yaw_acceleration": r.yaw_acceleration, "lateral_specific_force": r.lateral_specific_force},
                {"perceived_yaw_rate": canal.perceived_angular_velocity,
                 "perceived_lateral_force": otolith.perceived_specific_force,
                 "motion": motion})


def common_lateral_force(duration: float = 8.0) -> Case:
    """Figure 40: otolith, head/muscle and seat pressure for one lateral specific force pulse."""
    t = _time(duration)
    f_y = signals.pulse(t, COMMON_LATERAL_FORCE, 1.0, 4.0)
    pilot = Pilot()
    f = np.column_stack([np.zeros_like(t), f_y, np.full_like(t, -STANDARD_GRAVITY)])
    otolith = pilot.otoliths["y"].simulate(t, f_y).perceived_specific_force
    neck = pilot.neck.simulate(t, disturbance_acceleration=pilot.neck_disturbance(f, np.zeros((t.size, 3))))
    seat = pilot.seat.simulate(t, pilot.seat_forces(f)[:, 0])
    return Case("Common lateral force (Fig. 40)", t, {"lateral_specific_force": f_y},
                {"otolith": otolith, "neck_spindle": neck.spindle_feedback, "seat_pressure_left": seat.pressure})


def frequency_responses(w_rad_s=None) -> dict:
    """Figures 25-29: gain and phase of each model's linear part.

    Returns ``{name: (w [rad/s], gain, phase_deg)}`` for: the canal's velocity form (Fig. 25,
    perceived / actual angular velocity), the canal (Fig. 26), the otolith (Fig. 27) and the neck
    spindle (Fig. 28) with acceleration inputs, and the seat pressure per applied force (Fig. 29).
    """
    w = np.logspace(-3, 2.5, 300) if w_rad_s is None else np.asarray(w_rad_s, dtype=float)
    canal = SemicircularCanal().linear_system()
    otolith = Otolith().linear_system()
    neck = NeckMuscleSpindle().linear_system()
    seat = SeatPressure().linear_system()
    responses = {
        "canal_velocity": 1j * w * canal.frequency_response(w).complex[1, 0],
        "canal": canal.frequency_response(w).complex[1, 0],
        "otolith": otolith.frequency_response(w).complex[1, 0],
        "neck_spindle": neck.frequency_response(w).complex[1, 1],
        "seat_pressure": seat.frequency_response(w).complex[3, 0],
    }
    return {name: (w, np.abs(h), np.degrees(np.unwrap(np.angle(h)))) for name, h in responses.items()}


def lag_s(reference: np.ndarray, response: np.ndarray, dt: float = DT) -> float:
    """Time by which ``response`` lags ``reference`` [s]: the peak of their cross-correlation."""
    corr = np.correlate(response, reference, "full")
    return (int(np.argmax(corr)) - (reference.size - 1)) * dt
