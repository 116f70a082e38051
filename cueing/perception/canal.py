"""Semicircular canal: perceived angular velocity about one head axis (Gum 1973, after Young & Oman)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import control
import numpy as np

from cueing import validation
from cueing.errors import InputError
from cueing.perception import presets
from cueing.perception.blocks import Delay, LinearPart, Threshold


@dataclass(frozen=True)
class CanalParams:
    """Parameters of one semicircular canal.

    Parameters
    ----------
    a : float
        Slow pole of the torsion pendulum [rad/s]. Gum 1973: nominal 0.0625 (lateral canal),
        0.04 < a < 0.2.
    b : float
        Fast pole [rad/s]. Gum 1973: nominal 10, 4 < b < 300. Must exceed ``a``.
    adaptation_time_constant : float
        Time constant of the adaptation operator tau s / (tau s + 1) [s]. Gum 1973: 30 s
        (Young & Oman); 0 means no adaptation.
    delay : float
        Central processing delay [s]. Gum 1973: 0.3 s.
    threshold : float
        Threshold on the perceived angular velocity [rad/s]. Gum 1973: about 2 deg/s.
    gain : float or None
        K of K / ((s + a)(s + b)). None: chosen so that perceived / actual angular velocity has
        magnitude 1 at 1 rad/s (the issue's normalisation of the seed model).
    """

    a: float = 0.0625
    b: float = 10.0
    adaptation_time_constant: float = 30.0
    delay: float = 0.3
    threshold: float = float(np.radians(2.0))
    gain: float | None = None

    def __post_init__(self):
        a = validation.positive(self.a, "a")
        b = validation.positive(self.b, "b")
        if a >= b:
            raise InputError(f"a: expected a < b (slow pole below fast pole, Gum 1973), got a = {a!r} >= b = {b!r}")
        validation.positive(self.adaptation_time_constant, "adaptation_time_constant", allow_zero=True)
        validation.positive(self.delay, "delay", allow_zero=True)
        validation.positive(self.threshold, "threshold", allow_zero=True)
        if self.gain is not None:
            validation.positive(self.gain, "gain")

    @property
    def effective_gain(self) -> float:
        """K actually used [1/s] (see ``gain``)."""
        if self.gain is not None:
            return float(self.gain)
        s = 1j
        tau = self.adaptation_time_constant
        adaptation = tau * s / (tau * s + 1) if tau > 0 else 1.0
        # |K s^2/((s+a)(s+b)) * adaptation / s| = 1 at s = j (velocity form, per unit K).
        unit = abs(s / ((s + self.a) * (s + self.b)) * adaptation)
        return 1.0 / unit

    @classmethod
    def preset(cls, name: str = presets.GUM1973, axis: str = "yaw") -> "CanalParams":
        """Preset values for a canal sensing rotation about ``axis`` (roll, pitch or yaw).

        ``"gum1973"``: the seed's lateral-canal values on every axis. ``"reid-nahon"``:
        tau_L roll 6.1, pitch 5.3, yaw 10.2 s, tau_S 0.1 s, tau_a 30 s (the form
        tau_a tau_L s^2 / ((tau_a s+1)(tau_L s+1)(tau_S s+1)) maps to a = 1/tau_L, b = 1/tau_S,
        K = b), no delay, thresholds 2.04 / 2.07 / 1.5 deg/s (Benson et al. 1989), literature.md
        section 2.
        """
        presets.check(name)
        if axis not in ("roll", "pitch", "yaw"):
            raise InputError(f"axis: expected 'roll', 'pitch' or 'yaw', got {axis!r}")
        if name == presets.GUM1973:
            return cls()
        tau_l = {"roll": 6.1, "pitch": 5.3, "yaw": 10.2}[axis]
        threshold_deg = {"roll": 2.04, "pitch": 2.07, "yaw": 1.5}[axis]
        return cls(a=1.0 / tau_l, b=10.0, adaptation_time_constant=30.0, delay=0.0,
                   threshold=float(np.radians(threshold_deg)), gain=10.0)


@dataclass(frozen=True, eq=False)
class CanalResponse:
    """Response of :meth:`SemicircularCanal.simulate` (shape (T,) each).

    Attributes
    ----------
    t : ndarray
        Time [s].
    cupula : ndarray
        Cupula deflection K / ((s + a)(s + b)) times the angular acceleration, in angular-velocity
        equivalent units [rad/s].
    perceived_angular_velocity : ndarray
        After adaptation, delay and threshold [rad/s].
    """

    t: np.ndarray
    cupula: np.ndarray
    perceived_angular_velocity: np.ndarray


class SemicircularCanal:
    """One semicircular canal (Gum 1973, Section II, Figure 9).

    Parameters
    ----------
    params : CanalParams, optional
        Defaults to the seed values (``CanalParams.preset("gum1973")``).
    preset : str, optional
        Preset name instead of ``params``.

    Notes
    -----
    cupula / alpha = K / ((s + a)(s + b)); perceived = tau s / (tau s + 1) * cupula, then a pure
    delay and a dead-zone threshold. With an angular-velocity input the perceived / actual ratio is
    K tau s^2 / ((s + a)(s + b)(tau s + 1)) (the seed's Figure 25 form).

    References
    ----------
    Gum, D. R. (1973). Modeling of the human force and motion-sensing mechanisms. AFHRL-TR-72-54,
    Section II. Young, L. R. & Oman, C. M. (1969). Model for vestibular adaptation to horizontal
    rotation. Aerospace Medicine 40, 1076-1080.
    """

    input_names = ("angular_acceleration",)
    output_names = ("cupula", "perceived_angular_velocity")

    def __init__(self, params: CanalParams | None = None, preset: str | None = None):
        params = presets.resolve(params, preset, CanalParams)
        self.params = params
        self.delay = params.delay
        self.threshold = params.threshold
        self._linear = LinearPart(self.linear_system())
        self._delay = Delay(params.delay)
        self._threshold = Threshold(params.threshold)

    def with_params(self, **changes) -> "SemicircularCanal":
        return SemicircularCanal(replace(self.params, **changes))

    def linear_system(self) -> control.StateSpace:
        """Linear part (no delay, no threshold): ``angular_acceleration`` [rad/s^2] ->
        ``cupula``, ``perceived_angular_velocity`` [rad/s].

        States: cupula deflection and its rate (companion form of K / ((s+a)(s+b))), then the
        adaptation state (the low-pass part that tau s / (tau s + 1) = 1 - 1 / (tau s + 1) removes).
        """
        p = self.params
        k = p.effective_gain
        tau = p.adaptation_time_constant
        # x1 = cupula, x2 = d(cupula)/dt: x1'' + (a + b) x1' + a b x1 = K alpha.
        a_mech = np.array([[0.0, 1.0], [-p.a * p.b, -(p.a + p.b)]])
        b_mech = np.array([[0.0], [k]])
        if tau > 0:
            # x3' = (x1 - x3) / tau; perceived = x1 - x3.
            A = np.zeros((3, 3))
            A[:2, :2] = a_mech
            A[2, 0], A[2, 2] = 1.0 / tau, -1.0 / tau
            B = np.vstack([b_mech, [[0.0]]])
            C = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, -1.0]])
        else:
            A, B = a_mech, b_mech
            C = np.array([[1.0, 0.0], [1.0, 0.0]])
        return control.StateSpace(A, B, C, np.zeros((2, 1)), inputs=list(self.input_names),
                                  outputs=list(self.output_names), name="semicircular_canal")

    def simulate(self, t, u) -> CanalResponse:
        """Response to the angular acceleration ``u`` (shape (T,)) [rad/s^2] on the times ``t`` [s].

        Starts adapted to steady rotation (zero acceleration before ``t[0]``).
        """
        t, dt = validation.time_base(t)
        u = validation.signal(u, t.size, None, "u")
        y = self._linear.simulate(u[:, None], dt, initial=[0.0])
        perceived = self._threshold.apply(self._delay.apply(y[:, 1], dt))
        return CanalResponse(t=t, cupula=y[:, 0], perceived_angular_velocity=perceived)

    def perceive(self, angular_acceleration: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(linear, perceived) angular velocity [rad/s] for validated input; used by the pilot."""
        # The steady past of an acceleration is zero: rotating steadily, the canal has adapted.
        linear = self._linear.simulate(angular_acceleration[:, None], dt, outputs=["perceived_angular_velocity"],
                                       initial=[0.0])[:, 0]
        return linear, self._threshold.apply(self._delay.apply(linear, dt))
