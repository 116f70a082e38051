"""Otolith: perceived specific force along one head axis (Gum 1973, after Young & Meiry)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from cueing import validation
from cueing.errors import InputError
from cueing.motion import STANDARD_GRAVITY
from cueing.perception import presets
from cueing.perception.blocks import Delay, LinearPart, Threshold


@dataclass(frozen=True)
class OtolithParams:
    """Parameters of the otolith along one axis.

    Parameters
    ----------
    a : float
        Slow pole of the overdamped spring-mass-dashpot [rad/s]. Gum 1973: 0.19.
    b : float
        Fast pole [rad/s]. Gum 1973: 1.5. Must exceed ``a``.
    lead_time_constant : float
        Neural lead (tau_L s + 1) on the displacement [s]. Young & Meiry: 13.2 s (zero at
        0.076 rad/s); Gum 1973 names the lead without its value.
    dc_gain : float
        Perceived / actual specific force at DC [-]. 1 for the seed model (the issue's
        normalisation); 0.4 in Young & Meiry's form as Reid & Nahon use it.
    delay : float
        Processing delay [s]. None in Gum 1973's otolith model (Figure 10): 0.
    threshold : float
        Threshold on the perceived specific force [m/s^2] (the output's units: a stimulus
        threshold times ``dc_gain``). Gum 1973: about 0.005 g.
    """

    a: float = 0.19
    b: float = 1.5
    lead_time_constant: float = 13.2
    dc_gain: float = 1.0
    delay: float = 0.0
    threshold: float = 0.005 * STANDARD_GRAVITY

    def __post_init__(self):
        a = validation.positive(self.a, "a")
        b = validation.positive(self.b, "b")
        if a >= b:
            raise InputError(f"a: expected a < b (slow pole below fast pole, Gum 1973), got a = {a!r} >= b = {b!r}")
        validation.positive(self.lead_time_constant, "lead_time_constant", allow_zero=True)
        validation.positive(self.dc_gain, "dc_gain")
        validation.positive(self.delay, "delay", allow_zero=True)
        validation.positive(self.threshold, "threshold", allow_zero=True)

    @classmethod
    def preset(cls, name: str = presets.GUM1973, axis: str = "y") -> "OtolithParams":
        """Preset values along head ``axis`` (x, y or z).

        ``"gum1973"``: the seed's values on every axis. ``"reid-nahon"``: Young & Meiry's
        0.4 (13.2 s + 1) / ((5.33 s + 1)(0.66 s + 1)) and the thresholds of Benson et al. 1986
        (x 0.063, y 0.057, z 0.154 m/s^2), literature.md section 2. Benson's are thresholds of
        the stimulus; the dead zone acts on the perceived output, whose DC gain is 0.4, so the
        preset's threshold is 0.4 times Benson's: a sustained stimulus at Benson's threshold
        reaches it (at his value itself the threshold would be 2.5 times his).
        """
        presets.check(name)
        if axis not in ("x", "y", "z"):
            raise InputError(f"axis: expected 'x', 'y' or 'z', got {axis!r}")
        if name == presets.GUM1973:
            return cls()
        dc_gain = 0.4
        stimulus_threshold = {"x": 0.063, "y": 0.057, "z": 0.154}[axis]
        return cls(a=1.0 / 5.33, b=1.0 / 0.66, lead_time_constant=13.2, dc_gain=dc_gain,
                   threshold=dc_gain * stimulus_threshold)


@dataclass(frozen=True, eq=False)
class OtolithResponse:
    """Response of :meth:`Otolith.simulate` (shape (T,) each).

    Attributes
    ----------
    t : ndarray
        Time [s].
    displacement : ndarray
        Otolith displacement, scaled to specific-force units (its DC value equals the input) [m/s^2].
    perceived_specific_force : ndarray
        After the neural lead, delay and threshold [m/s^2].
    """

    t: np.ndarray
    displacement: np.ndarray
    perceived_specific_force: np.ndarray


class Otolith:
    """The utricular otolith along one axis (Gum 1973, Section II, Figure 10).

    Notes
    -----
    displacement / f = a b / ((s + a)(s + b)) (unit DC gain, so the displacement reads in m/s^2);
    perceived = dc_gain (tau_L s + 1) * displacement, then the delay and a dead-zone threshold.
    The utricle's longitudinal axis is tilted up about 30 deg from head x (Gum 1973); the three
    axes of :class:`~cueing.perception.pilot.Pilot` share these dynamics, so the tilt does not
    change the perceived vector and the pilot works in head axes.

    References
    ----------
    Gum 1973, Section II. Young, L. R. & Meiry, J. L. (1968). A revised dynamic otolith model.
    Aerospace Medicine 39, 606-608.
    """

    input_names = ("specific_force",)
    output_names = ("displacement", "perceived_specific_force")

    def __init__(self, params: OtolithParams | None = None, preset: str | None = None):
        params = presets.resolve(params, preset, OtolithParams)
        self.params = params
        self.delay = params.delay
        self.threshold = params.threshold
        self._linear = LinearPart(self.linear_system())
        self._delay = Delay(params.delay)
        self._threshold = Threshold(params.threshold)

    def linear_system(self) -> control.StateSpace:
        """Linear part: ``specific_force`` [m/s^2] -> ``displacement``, ``perceived_specific_force`` [m/s^2].

        States: displacement and its rate; perceived = dc_gain (displacement + tau_L rate).
        """
        p = self.params
        ab = p.a * p.b
        A = np.array([[0.0, 1.0], [-ab, -(p.a + p.b)]])
        B = np.array([[0.0], [ab]])
        C = np.array([[1.0, 0.0], [p.dc_gain, p.dc_gain * p.lead_time_constant]])
        return control.StateSpace(A, B, C, np.zeros((2, 1)), inputs=list(self.input_names),
                                  outputs=list(self.output_names), name="otolith")

    def simulate(self, t, u) -> OtolithResponse:
        """Response to the specific force ``u`` (shape (T,)) [m/s^2] on the times ``t`` [s]."""
        t, dt = validation.time_base(t)
        u = validation.signal(u, t.size, None, "u")
        y = self._linear.simulate(u[:, None], dt)
        perceived = self._threshold.apply(self._delay.apply(y[:, 1], dt))
        return OtolithResponse(t=t, displacement=y[:, 0], perceived_specific_force=perceived)

    def perceive(self, specific_force: np.ndarray, dt: float,
                 initial: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(linear, perceived) specific force [m/s^2] for validated input; used by the pilot.
        ``initial``: the input of the steady past (default the first sample)."""
        past = None if initial is None else [initial]
        linear = self._linear.simulate(specific_force[:, None], dt, outputs=["perceived_specific_force"],
                                       initial=past)[:, 0]
        return linear, self._threshold.apply(self._delay.apply(linear, dt))
