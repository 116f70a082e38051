"""The seed report's test inputs (Gum 1973, Section III) as motions at the pilot's head.

Each maneuver is the input of one seed figure, expressed as a :class:`~cueing.motion.HeadMotion`
at 100 Hz so that the whole pilot (and any washout) can be run on it. Amplitudes, start times and
durations are those of :mod:`cueing.seed_report` (imported, not repeated here), built from the
forcing functions of :mod:`cueing.signals`. Every maneuver sits on top of upright 1-g flight:
f = (0, 0, -g) plus the test input.
"""

from __future__ import annotations

import numpy as np

from cueing import seed_report, signals
from cueing.lateral_aircraft import LateralAircraft
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception.seat_pressure import SeatPressureParams

#: Sample time [s] (that of the seed cases).
DT = seed_report.DT
#: Start of every seed input [s] (Gum 1973 Figures 30-40 as built in ``seed_report``).
START_S = 1.0


def _time(duration_s: float) -> np.ndarray:
    return np.arange(int(round(duration_s / DT)) + 1) * DT


def _integral(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Running integral of the zero-order-hold signal ``x`` (exact for the seed's rectangular
    pulses, whose edges fall on samples)."""
    out = np.zeros_like(x)
    out[1:] = np.cumsum(x[:-1] * np.diff(t))
    return out


def _yaw(t: np.ndarray, alpha_z: np.ndarray) -> HeadMotion:
    f = np.zeros((t.size, 3))
    f[:, 2] = -STANDARD_GRAVITY
    w = np.zeros((t.size, 3))
    w[:, 2] = _integral(t, alpha_z)
    alpha = np.zeros((t.size, 3))
    alpha[:, 2] = alpha_z
    return HeadMotion(t, f, w, alpha)


def _force(t: np.ndarray, axis: int, delta: np.ndarray) -> HeadMotion:
    f = np.zeros((t.size, 3))
    f[:, 2] = -STANDARD_GRAVITY
    f[:, axis] += delta
    zeros = np.zeros((t.size, 3))
    return HeadMotion(t, f, zeros, zeros)


def canal_impulse(duration_s: float = 60.0) -> HeadMotion:
    """Figure 30: yaw angular acceleration pulse of ``seed_report.CANAL_ACCELERATION`` (10 deg/s^2)
    for 5 s from 1 s; yaw rate is its integral (a 50 deg/s plateau)."""
    t = _time(duration_s)
    return _yaw(t, signals.pulse(t, seed_report.CANAL_ACCELERATION, START_S, 5.0))


def canal_doublet(duration_s: float = 60.0) -> HeadMotion:
    """Figure 31: yaw angular acceleration doublet (two 5-s lobes of 10 deg/s^2) from 1 s."""
    t = _time(duration_s)
    return _yaw(t, signals.doublet(t, seed_report.CANAL_ACCELERATION, START_S, 10.0))


def otolith_impulse(duration_s: float = 60.0) -> HeadMotion:
    """Figure 32: lateral specific force pulse f_y of ``seed_report.OTOLITH_FORCE`` (0.1 g) for 25 s
    from 1 s."""
    t = _time(duration_s)
    return _force(t, 1, signals.pulse(t, seed_report.OTOLITH_FORCE, START_S, 25.0))


def otolith_doublet(duration_s: float = 80.0) -> HeadMotion:
    """Figure 33: lateral specific force doublet (two 20-s lobes of 0.1 g) from 1 s."""
    t = _time(duration_s)
    return _force(t, 1, signals.doublet(t, seed_report.OTOLITH_FORCE, START_S, 40.0))


def seat_doublet(duration_s: float = 14.0) -> HeadMotion:
    """Figure 37: the 50-N per tuberosity 8-s doublet as a change of vertical specific force.

    delta f_z = -F / M_b with M_b = 28 kg, the half-body mass on each tuberosity
    (:class:`~cueing.perception.seat_pressure.SeatPressureParams`), so that
    ``Pilot.seat_forces`` (-M_b (f_z + g) per side) gives back F on both tuberosities.
    """
    t = _time(duration_s)
    force = signals.doublet(t, seed_report.SEAT_DOUBLET_FORCE, START_S, 8.0)
    return _force(t, 2, -force / SeatPressureParams().body_mass)


def lateral_aircraft(duration_s: float = 12.0) -> HeadMotion:
    """Figures 38-39: the F-100-like lateral mode's response to a rudder step at 1 s
    (:meth:`LateralAircraft.rudder_step`), at the pilot's head."""
    return LateralAircraft().rudder_step(duration=duration_s, dt=DT, start=START_S).head_motion()


def common_lateral_force(duration_s: float = 8.0) -> HeadMotion:
    """Figure 40: lateral specific force pulse of ``seed_report.COMMON_LATERAL_FORCE`` (0.1 g) for
    4 s from 1 s."""
    t = _time(duration_s)
    return _force(t, 1, signals.pulse(t, seed_report.COMMON_LATERAL_FORCE, START_S, 4.0))


#: ``(name, function, description, figure)`` of every seed maneuver.
MANEUVERS = (
    ("seed-canal-impulse", canal_impulse, "yaw: 10 deg/s^2 angular acceleration for 5 s", "Fig. 30"),
    ("seed-canal-doublet", canal_doublet, "yaw: +/-10 deg/s^2 angular acceleration doublet, 2 x 5 s", "Fig. 31"),
    ("seed-otolith-impulse", otolith_impulse, "lateral: 0.1 g specific force for 25 s", "Fig. 32"),
    ("seed-otolith-doublet", otolith_doublet, "lateral: +/-0.1 g specific force doublet, 2 x 20 s", "Fig. 33"),
    ("seed-seat-doublet", seat_doublet, "vertical: +/-50 N per tuberosity doublet (2 x 4 s) as delta f_z = -F / 28 kg",
     "Fig. 37"),
    ("seed-lateral-aircraft", lateral_aircraft, "F-100-like lateral mode, rudder step: yaw rate and lateral force",
     "Figs. 38-39"),
    ("seed-common-lateral-force", common_lateral_force, "lateral: 0.1 g specific force for 4 s", "Fig. 40"),
)
