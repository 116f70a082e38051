"""Neck muscle spindle: the lateral head position servo and its length feedback (Gum 1973)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from cueing import validation
from cueing.errors import InputError
from cueing.motion import STANDARD_GRAVITY
from cueing.perception import presets
from cueing.perception.blocks import LinearPart
from cueing.perception.head_model import HeadBlocks

_HEAD = HeadBlocks()


@dataclass(frozen=True)
class NeckParams:
    """Parameters of the lateral head/neck muscle model (roll of the head about the first cervical).

    Parameters
    ----------
    head_mass : float
        M_h [kg]. Gum 1973: 4.6 kg.
    head_inertia : float
        I_h about the pivot [kg m^2]. Gum 1973 Appendix B: 0.0304.
    centre_of_mass_height : float
        r, pivot to head centre of mass [m]. Not printed in the seed; derived from its Appendix B
        two-block head (volume-weighted centroid height, 0.0428 m), see :class:`HeadBlocks`.
    natural_frequency : float
        omega_n of the passive head, I_h s^2 + B_n s + K_n [rad/s]. Gum 1973: 7.81.
    damping_ratio : float
        zeta of the passive head [-]. Gum 1973: 0.64.
    muscle_gain : float
        DC gain of the muscle path, head angular acceleration per rad of servo error [1/s^2].
        Gum 1973 Figure 15: T_n / I_h = 1640 / (s + 12.5) (theta_i - theta_f), i.e. 131.2.
    muscle_time_constant : float
        T_m [s]. Gum 1973: 0.08 s (slow skeletal muscle, 50-100 ms).
    muscle_moment_arm : float
        d, pivot to sternocleidomastoid line of action [m]. Gum 1973: 0.075.
    max_muscle_force : float
        F_max of each muscle [N]. Gum 1973: 43 N. With T_n = d (F_r - F_l) and 0 <= F <= F_max the
        muscle torque is limited to d F_max.
    spindle_gain : float
        K of the lead-lag K (T1 s + 1) / (alpha T1 s + 1) [-]. Gum 1973: 1 (its 5 (s+4)/(s+20)).
    spindle_lead_time_constant : float
        T1 [s]. Gum 1973: 0.25.
    spindle_ratio : float
        alpha [-]. Gum 1973: 0.20.
    head_angle_limit : float
        Anatomical stop of the head roll relative to the torso [rad]. Gum 1973: about 20 deg.
    threshold : float
        Threshold of the spindle feedback [rad]. The seed gives none; default: the steady spindle
        feedback produced by a lateral specific force at the otolith's threshold (0.005 g), so that
        the two lateral-force sensors are compared on one scale [D].
    """

    head_mass: float = _HEAD.mass
    head_inertia: float = 0.0304
    centre_of_mass_height: float = _HEAD.centre_of_mass_height
    natural_frequency: float = 7.81
    damping_ratio: float = 0.64
    muscle_gain: float = 1640.0 / 12.5
    muscle_time_constant: float = 0.08
    muscle_moment_arm: float = 0.075
    max_muscle_force: float = 43.0
    spindle_gain: float = 1.0
    spindle_lead_time_constant: float = 0.25
    spindle_ratio: float = 0.20
    head_angle_limit: float = float(np.radians(20.0))
    threshold: float | None = None

    def __post_init__(self):
        for name in ("head_mass", "head_inertia", "natural_frequency", "damping_ratio", "muscle_gain",
                     "muscle_time_constant", "muscle_moment_arm", "max_muscle_force", "spindle_gain",
                     "spindle_lead_time_constant", "head_angle_limit"):
            validation.positive(getattr(self, name), name)
        validation.positive(self.centre_of_mass_height, "centre_of_mass_height", allow_zero=True)
        ratio = validation.positive(self.spindle_ratio, "spindle_ratio")
        if ratio >= 1.0:
            raise InputError(f"spindle_ratio: expected 0 < alpha < 1 (a lead), got {ratio!r}")
        if self.threshold is not None:
            validation.positive(self.threshold, "threshold", allow_zero=True)

    @property
    def passive_stiffness(self) -> float:
        """K_n = I_h omega_n^2 [N m/rad] (the tissue alone; gravity is its own loop)."""
        return self.head_inertia * self.natural_frequency**2

    @property
    def passive_damping(self) -> float:
        """B_n = 2 zeta omega_n I_h [N m s/rad]."""
        return 2.0 * self.damping_ratio * self.natural_frequency * self.head_inertia

    @property
    def gravity_stiffness(self) -> float:
        """M_h g r / I_h [1/s^2], the inverted pendulum's destabilising term."""
        return self.head_mass * STANDARD_GRAVITY * self.centre_of_mass_height / self.head_inertia

    @property
    def lateral_force_to_disturbance(self) -> float:
        """Head angular acceleration per lateral specific force at the pivot [rad/s^2 per m/s^2].

        The inertial-plus-gravity force -M_h f acting at the centre of mass r above the pivot
        gives a roll torque -M_h r f_y (x forward, y right, z down).
        """
        return -self.head_mass * self.centre_of_mass_height / self.head_inertia

    @property
    def max_muscle_acceleration(self) -> float:
        """d F_max / I_h [rad/s^2]: the most head angular acceleration the muscle pair can give."""
        return self.muscle_moment_arm * self.max_muscle_force / self.head_inertia

    @classmethod
    def preset(cls, name: str = presets.GUM1973) -> "NeckParams":
        """The seed's values; the literature set has no neck model, so ``"reid-nahon"`` uses them too."""
        presets.check(name)
        return cls()


@dataclass(frozen=True, eq=False)
class NeckResponse:
    """Response of :meth:`NeckMuscleSpindle.simulate` (shape (T,) each).

    Attributes: ``t`` [s], ``head_angle`` relative to the torso [rad], ``spindle_feedback`` theta_f
    [rad-equivalent], ``muscle_acceleration`` T_n / I_h [rad/s^2], ``saturated`` (bool, muscle or
    head stop active).
    """

    t: np.ndarray
    head_angle: np.ndarray
    spindle_feedback: np.ndarray
    muscle_acceleration: np.ndarray
    saturated: np.ndarray


class NeckMuscleSpindle:
    """Lateral head position servo with muscle-spindle length feedback (Gum 1973, Figures 14, 15).

    Notes
    -----
    Head (inverted pendulum on the first cervical, small angle)::

        theta'' = -(B_n / I_h) theta' - (K_n / I_h) theta + (M_h g r / I_h) theta + m + d

    with the muscle path m = G / (T_m s + 1) (theta_i - theta_f), the spindle
    theta_f = K (T1 s + 1) / (alpha T1 s + 1) theta, the voluntary command theta_i and the
    disturbance acceleration d (a torque over I_h, e.g. from a lateral force on the body). The
    passive omega_n, zeta are read as the tissue alone (K_n, B_n), gravity being the seed's
    separate "inner positive feedback loop"; this reading gives a position servo with DC gain
    1.02, where folding gravity into omega_n would give 0.68 and not the seed's "follows
    voluntary commands". (The passive head with gravity alone is then unstable, a pole at
    +0.25 rad/s: the servo holds it up.)

    The closed loop is lightly damped: poles -2.46 +- 16.15j rad/s (zeta 0.15, 2.6 Hz). The
    spindle's gain to the disturbance peaks there at 4.4 times its DC gain, and a 4-s torque pulse
    overshoots its plateau by about 80 % and rings for about a second. The threshold is set at DC
    (see :class:`NeckParams`), so in threshold units the neck is 8.5 times as sensitive as the
    lateral otolith at 2 Hz and 19 times at 2.6 Hz: a missing lateral cue near 2-3 Hz costs
    mostly neck error. The seed's Figure 35 ("very representative of the disturbance input") is
    not in its text to check the ringing against.

    References
    ----------
    Gum 1973, Section II (muscle spindle sensing) and Appendix B.
    """

    input_names = ("head_angle_command", "disturbance_acceleration")
    output_names = ("head_angle", "spindle_feedback")

    def __init__(self, params: NeckParams | None = None, preset: str | None = None):
        params = presets.resolve(params, preset, NeckParams)
        self.params = params
        self.delay = 0.0
        self._linear = LinearPart(self.linear_system())
        if params.threshold is None:
            lateral = 0.005 * STANDARD_GRAVITY * abs(params.lateral_force_to_disturbance)
            dc = abs(control.dcgain(self.linear_system())[1, 1])
            self.threshold = float(lateral * dc)
        else:
            self.threshold = float(params.threshold)

    def _matrices(self):
        p = self.params
        ih = p.head_inertia
        tm = p.muscle_time_constant
        at1 = p.spindle_ratio * p.spindle_lead_time_constant
        k, alpha = p.spindle_gain, p.spindle_ratio
        # States: theta, theta', m (muscle acceleration), q (spindle lag state).
        # theta_f = K (theta / alpha + (1 - 1/alpha) q), q' = (theta - q) / (alpha T1).
        cf = np.array([k / alpha, 0.0, 0.0, k * (1.0 - 1.0 / alpha)])
        A = np.zeros((4, 4))
        A[0, 1] = 1.0
        A[1, 0] = -p.passive_stiffness / ih + p.gravity_stiffness
        A[1, 1] = -p.passive_damping / ih
        A[1, 2] = 1.0
        A[2, :] = -p.muscle_gain * cf / tm
        A[2, 2] -= 1.0 / tm
        A[3, 0], A[3, 3] = 1.0 / at1, -1.0 / at1
        B = np.zeros((4, 2))
        B[2, 0] = p.muscle_gain / tm
        B[1, 1] = 1.0
        C = np.vstack([[1.0, 0.0, 0.0, 0.0], cf])
        return A, B, C, cf

    def linear_system(self) -> control.StateSpace:
        """Linear part (no saturation, no head stop): ``head_angle_command`` [rad],
        ``disturbance_acceleration`` [rad/s^2] -> ``head_angle`` [rad], ``spindle_feedback``."""
        A, B, C, _ = self._matrices()
        return control.StateSpace(A, B, C, np.zeros((2, 2)), inputs=list(self.input_names),
                                  outputs=list(self.output_names), name="neck_muscle_spindle")

    def simulate(self, t, head_angle_command=None, disturbance_acceleration=None,
                 saturate_muscles: bool = False, head_limit: bool = False) -> NeckResponse:
        """Response to a voluntary command and a disturbance on the times ``t`` [s].

        Parameters
        ----------
        t : array_like, shape (T,)
        head_angle_command : array_like, shape (T,), optional
            theta_i [rad]; zero if omitted.
        disturbance_acceleration : array_like, shape (T,), optional
            d [rad/s^2]; zero if omitted.
        saturate_muscles : bool
            Limit the muscle acceleration to d F_max / I_h (each muscle 0..43 N).
        head_limit : bool
            Stop the head at +-``head_angle_limit`` (20 deg) relative to the torso.

        Notes
        -----
        Without the two options the linear part runs vectorised (Tustin sections); with either,
        a fixed-step fourth-order Runge-Kutta integration (sub-steps of at most 1 ms) applies the
        limits at every sub-step. The system starts at rest (zero state).
        """
        t, dt = validation.time_base(t)
        n = t.size
        cmd = np.zeros(n) if head_angle_command is None else validation.signal(
            head_angle_command, n, None, "head_angle_command")
        dist = np.zeros(n) if disturbance_acceleration is None else validation.signal(
            disturbance_acceleration, n, None, "disturbance_acceleration")
        if not (saturate_muscles or head_limit):
            u = np.column_stack([cmd, dist])
            y = self._linear.simulate(u, dt, steady_start=False)
            A, B, C, cf = self._matrices()
            # The muscle state is not an output of the linear system; rebuild it from theta.
            muscle = LinearPart(control.StateSpace(A, B, np.array([[0.0, 0.0, 1.0, 0.0]]), np.zeros((1, 2)),
                                                   inputs=list(self.input_names), outputs=["m"]))
            m = muscle.simulate(u, dt, steady_start=False)[:, 0]
            return NeckResponse(t=t, head_angle=y[:, 0], spindle_feedback=y[:, 1], muscle_acceleration=m,
                                saturated=np.zeros(n, dtype=bool))
        return self._simulate_nonlinear(t, dt, cmd, dist, saturate_muscles, head_limit)

    def _simulate_nonlinear(self, t, dt, cmd, dist, saturate_muscles, head_limit) -> NeckResponse:
        A, B, C, cf = self._matrices()
        p = self.params
        m_max = p.max_muscle_acceleration if saturate_muscles else np.inf
        th_max = p.head_angle_limit if head_limit else np.inf
        substeps = max(1, int(np.ceil(dt / 1e-3)))
        h = dt / substeps
        x = np.zeros(4)
        n = t.size
        states = np.zeros((n, 4))
        saturated = np.zeros(n, dtype=bool)

        def rhs(x, u):
            xd = A @ x + B @ u
            if abs(x[2]) >= m_max and np.sign(xd[2]) == np.sign(x[2]):
                xd[2] = 0.0  # the muscle force is at its limit and cannot grow
            return xd

        for k in range(n):
            states[k] = x
            saturated[k] = abs(x[2]) >= m_max or abs(x[0]) >= th_max
            if k == n - 1:
                break
            u0 = np.array([cmd[k], dist[k]])
            u1 = np.array([cmd[k + 1], dist[k + 1]])
            for i in range(substeps):
                ua = u0 + (u1 - u0) * (i / substeps)
                um = u0 + (u1 - u0) * ((i + 0.5) / substeps)
                ub = u0 + (u1 - u0) * ((i + 1) / substeps)
                k1 = rhs(x, ua)
                k2 = rhs(x + 0.5 * h * k1, um)
                k3 = rhs(x + 0.5 * h * k2, um)
                k4 = rhs(x + h * k3, ub)
                x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
                x[2] = np.clip(x[2], -m_max, m_max)
                if abs(x[0]) > th_max:
                    x[0] = np.sign(x[0]) * th_max
                    if np.sign(x[1]) == np.sign(x[0]):
                        x[1] = 0.0  # the head stops at the anatomical limit
        return NeckResponse(t=t, head_angle=states[:, 0], spindle_feedback=states @ cf,
                            muscle_acceleration=states[:, 2], saturated=saturated)

    def perceive(self, disturbance_acceleration: np.ndarray, dt: float, steady_disturbance: float = 0.0) -> np.ndarray:
        """Spindle feedback [rad] for a validated disturbance, no voluntary command; used by the pilot.

        ``steady_disturbance`` is the disturbance of the steady past (the lateral force part; the
        torso's angular acceleration is zero in a steady state).
        """
        u = np.column_stack([np.zeros_like(disturbance_acceleration), disturbance_acceleration])
        return self._linear.simulate(u, dt, outputs=["spindle_feedback"], initial=[0.0, steady_disturbance])[:, 0]
