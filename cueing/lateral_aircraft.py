"""The seed's lateral aircraft dynamics: a rudder step exciting an underdamped lateral mode.

Gum 1973 (Figures 1, 38, 39) excites its models with "the short-period lateral dynamics of a
fighter aircraft such as the F-100": a rudder step and the resulting sideslip, sideslip rate and
acceleration, yaw rate and acceleration, and lateral specific force at the pilot's head. The seed
gives no numbers, so the mode is a documented choice (see :class:`LateralAircraft`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

from cueing import signals, validation
from cueing.errors import InputError
from cueing.motion import STANDARD_GRAVITY, HeadMotion


@dataclass(frozen=True)
class LateralAircraft:
    """Two-degree-of-freedom (sideslip, yaw) lateral mode of an F-100-like fighter, wings level.

    Parameters
    ----------
    natural_frequency_rad_s : float
        Undamped natural frequency of the lateral mode [rad/s]. Default 2.5 (period 2.5 s): a
        choice inside the 2-3 s band that literature.md section 7 finds defensible for a 1950s
        fighter (F-104A at Mach 0.8 sea level 4.5 rad/s, at Mach 0.26 2.1 rad/s; MIL-F-8785C
        Class IV minimum 1.0 rad/s).
    damping_ratio : float
        Damping ratio [-]. Default 0.15, inside the 0.1-0.2 band of literature.md section 7
        ("underdamped sinusoid", Gum 1973 Section II).
    speed_m_s : float
        True airspeed [m/s]. Default 200 (about Mach 0.65 at 6 km, an F-100 cruise condition) [U].
    side_force_derivative : float
        Y_beta = (rho V S C_Ybeta) / (2 m) [1/s], the sideslip damping by side force. Default -0.12 [U].
    pilot_station_m : float
        Distance of the pilot's head ahead of the centre of gravity [m]. Default 4.9 (F-100:
        15 m fuselage, cockpit about a third of the length ahead of the c.g.) [U].
    steady_sideslip_rad : float
        Sideslip the rudder step settles to [rad]. Default 0.087 (5 deg): yaw rates up to about
        10 deg/s, well above the canal threshold, as the seed's Figure 39 shows.

    Notes
    -----
    Wings level, roll neglected (as the seed's rigid torso, head-fixed test does)::

        beta' = Y_beta beta - r + Y_delta delta
        r'    = N_beta beta + N_r r + N_delta delta

    with N_r = -2 zeta omega - Y_beta and N_beta = omega^2 - Y_beta N_r so that the characteristic
    polynomial is s^2 + 2 zeta omega s + omega^2. The rudder's side force Y_delta = -Y_beta beta_ss
    balances the sideslip's in the steady state and N_delta = -N_beta beta_ss sets that steady
    sideslip, so the aircraft settles into a steady sideslip on a straight path (r = 0) and the
    lateral force is what the seed calls "essentially an underdamped sinusoid". The lateral
    specific force at the head is V (beta' + r) + x_p r' (at the c.g. plus the yaw acceleration's
    lever arm); f_z stays -g.
    """

    natural_frequency_rad_s: float = 2.5
    damping_ratio: float = 0.15
    speed_m_s: float = 200.0
    side_force_derivative: float = -0.12
    pilot_station_m: float = 4.9
    steady_sideslip_rad: float = float(np.radians(5.0))

    def __post_init__(self):
        validation.positive(self.natural_frequency_rad_s, "natural_frequency_rad_s")
        validation.positive(self.speed_m_s, "speed_m_s")
        validation.positive(self.pilot_station_m, "pilot_station_m", allow_zero=True)
        zeta = validation.positive(self.damping_ratio, "damping_ratio")
        if zeta >= 1.0:
            raise InputError(f"damping_ratio: expected an underdamped mode (0 < zeta < 1), got {zeta!r}")

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of states ``[beta, r]`` and input rudder (normalised so a unit step gives
        ``steady_sideslip_rad``)."""
        w, z, yb = self.natural_frequency_rad_s, self.damping_ratio, self.side_force_derivative
        n_r = -2.0 * z * w - yb
        n_beta = w**2 - yb * n_r
        beta_ss = self.steady_sideslip_rad
        return np.array([[yb, -1.0], [n_beta, n_r]]), np.array([[-yb * beta_ss], [-n_beta * beta_ss]])

    def rudder_step(self, duration: float = 10.0, dt: float = 0.01, start: float = 1.0) -> "LateralResponse":
        """Response to a unit rudder step at ``start`` [s], sampled every ``dt`` [s] for ``duration`` [s]."""
        duration = validation.positive(duration, "duration")
        dt = validation.sample_time(dt)
        t = np.arange(int(round(duration / dt)) + 1) * dt
        rudder = signals.step(t, 1.0, start)
        a, b = self.state_space()
        # Exact for the piecewise-constant rudder (zero-order hold on the sample grid).
        system = sps.StateSpace(a, b, np.eye(2), np.zeros((2, 1)))
        _, y, _ = sps.lsim(system, rudder, t, interp=False)
        beta, r = y[:, 0], y[:, 1]
        x_dot = y @ a.T + rudder[:, None] @ b.T
        beta_rate, yaw_acceleration = x_dot[:, 0], x_dot[:, 1]
        beta_acceleration = np.gradient(beta_rate, dt)
        lateral = self.speed_m_s * (beta_rate + r) + self.pilot_station_m * yaw_acceleration
        return LateralResponse(t=t, rudder=rudder, sideslip=beta, sideslip_rate=beta_rate,
                               sideslip_acceleration=beta_acceleration, yaw_rate=r,
                               yaw_acceleration=yaw_acceleration, lateral_specific_force=lateral)


@dataclass(frozen=True, eq=False)
class LateralResponse:
    """Time histories of :meth:`LateralAircraft.rudder_step` (all shape (T,), SI units).

    Attributes: ``t`` [s], ``rudder`` (normalised step), ``sideslip`` [rad], ``sideslip_rate``
    [rad/s], ``sideslip_acceleration`` [rad/s^2], ``yaw_rate`` [rad/s], ``yaw_acceleration``
    [rad/s^2], ``lateral_specific_force`` at the pilot's head [m/s^2].
    """

    t: np.ndarray
    rudder: np.ndarray
    sideslip: np.ndarray
    sideslip_rate: np.ndarray
    sideslip_acceleration: np.ndarray
    yaw_rate: np.ndarray
    yaw_acceleration: np.ndarray
    lateral_specific_force: np.ndarray

    def head_motion(self) -> HeadMotion:
        """The motion at the pilot's head, rigidly fixed to the aircraft (the seed's assumption)."""
        n = self.t.size
        f = np.zeros((n, 3))
        f[:, 1] = self.lateral_specific_force
        f[:, 2] = -STANDARD_GRAVITY
        w = np.zeros((n, 3))
        w[:, 2] = self.yaw_rate
        alpha = np.zeros((n, 3))
        alpha[:, 2] = self.yaw_acceleration
        return HeadMotion(self.t, f, w, alpha)
