"""Seat pressure: the half-body / buttocks / seat model and its pressure perception (Gum 1973)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from cueing import validation
from cueing.errors import InputError
from cueing.perception import presets
from cueing.perception.blocks import Delay, LinearPart, Threshold


@dataclass(frozen=True)
class SeatPressureParams:
    """Parameters of the body/buttocks/seat model under one ischial tuberosity.

    Parameters
    ----------
    body_mass : float
        M_b, half the body mass on the seat [kg]. Gum 1973: 28 kg.
    flesh_stiffness : float
        K_b [N/m]. Gum 1973: 3.17e4 (linearised over 340-780 N body weight).
    flesh_damping : float
        B_b [N s/m]. Gum 1973: 840.
    cushion_stiffness : float
        K_s [N/m]. Gum 1973: 1.21e4.
    cushion_damping : float
        B_s [N s/m]. Gum 1973: 1680.
    contact_area : float
        Area under one tuberosity [m^2]. Gum 1973 Appendix C: 0.0128 m^2 for both tuberosities,
        so 0.0064.
    tuberosity_share : float
        Share of the half body's load, and of every change of it, that the tuberosity carries [-].
        Gum 1973 Appendix C: 175 of the 550-N seat weight at 1 g, and in proportion to the load
        factor (525 N at 3 g, 90 N at 0.51 g); the rest of the buttocks carries the remainder.
        (Section II's "over forty times the average buttocks pressure of approximately 700 N/m^2",
        above 28 kPa, does not agree with the table's 13.7 kPa; the table is used, as the
        thresholds' reference and the seat's pressures come from it.)
    seated_pressure : float
        Tuberosity pressure of the pilot sitting at 1 g [Pa]. Gum 1973 Appendix C: 13.7e3
        (175 N on 0.0128 m^2); the reference of the relative thresholds. The body model gives
        the same: ``body_mass * g / load_area`` = 13.65e3.
    delay : float
        Perception latency [s]. Gum 1973 (after Strughold): 35-100 ms; default 0.07 s, mid-range.
    adaptation_time_constant : float
        Fast adaptation tau s / (tau s + 1) [s]. Gum 1973: "around one second".
    stress_threshold : float
        Relative discrimination threshold when stressing [-]. Gum 1973: 3.4 %.
    destress_threshold : float
        Relative discrimination threshold when destressing [-]. Gum 1973: 6.5 %.
    """

    body_mass: float = 28.0
    flesh_stiffness: float = 3.17e4
    flesh_damping: float = 840.0
    cushion_stiffness: float = 1.21e4
    cushion_damping: float = 1680.0
    contact_area: float = 0.0128 / 2.0
    tuberosity_share: float = 175.0 / 550.0
    seated_pressure: float = 13.7e3
    delay: float = 0.07
    adaptation_time_constant: float = 1.0
    stress_threshold: float = 0.034
    destress_threshold: float = 0.065

    def __post_init__(self):
        for name in ("body_mass", "flesh_stiffness", "flesh_damping", "cushion_stiffness", "cushion_damping",
                     "contact_area", "seated_pressure", "adaptation_time_constant"):
            validation.positive(getattr(self, name), name)
        validation.positive(self.delay, "delay", allow_zero=True)
        for name in ("stress_threshold", "destress_threshold"):
            value = validation.positive(getattr(self, name), name, allow_zero=True)
            if value >= 1.0:
                raise InputError(f"{name}: expected a fraction of the seated load below 1, got {value!r}")
        share = validation.positive(self.tuberosity_share, "tuberosity_share")
        if share > 1.0:
            raise InputError(f"tuberosity_share: expected a fraction of the half body's load, at most 1, "
                             f"got {share!r}")

    @property
    def load_area(self) -> float:
        """Area that turns a change of the half body's load into tuberosity pressure [m^2]:
        ``contact_area / tuberosity_share`` (0.0201 m^2 for the seed), so pressure = load / load_area.

        It is also what converts an applied tuberosity pressure (a sustained-force seat) into the
        load change it stands for: the seat's 13.7 kPa per g (Appendix C) then reads as the 1 g of
        body weight it imitates, against the thresholds relative to the same seated pressure.
        """
        return self.contact_area / self.tuberosity_share

    @property
    def thresholds(self) -> tuple[float, float]:
        """(stressing, destressing) thresholds on the perceived pressure [Pa]."""
        return self.stress_threshold * self.seated_pressure, self.destress_threshold * self.seated_pressure

    @classmethod
    def preset(cls, name: str = presets.GUM1973) -> "SeatPressureParams":
        """The seed's values; the literature set has no seat model, so ``"reid-nahon"`` uses them too."""
        presets.check(name)
        return cls()


@dataclass(frozen=True, eq=False)
class SeatPressureResponse:
    """Response of :meth:`SeatPressure.simulate` (shape (T,) each, down positive).

    Attributes: ``t`` [s], ``body_displacement`` X_b [m], ``seat_displacement`` X_s [m],
    ``compression`` X_b - X_s [m], ``pressure`` on the tuberosity area [Pa], ``perceived_pressure``
    after delay, adaptation and threshold [Pa].
    """

    t: np.ndarray
    body_displacement: np.ndarray
    seat_displacement: np.ndarray
    compression: np.ndarray
    pressure: np.ndarray
    perceived_pressure: np.ndarray


class SeatPressure:
    """Body seat-pressure sensing under one tuberosity (Gum 1973, Figures 16, 20, 21).

    Notes
    -----
    With f the change of load on the tuberosity [N] (Gum 1973, Section II)::

        f = M_b X_b'' + B_b (X_b' - X_s') + K_b (X_b - X_s)
        0 = -K_b (X_b - X_s) + K_s X_s - B_b (X_b' - X_s') + B_s X_s'

    the seat node is massless, so X_s is a first-order state. The pressure is the force the flesh
    passes to the seat, K_b (X_b - X_s) + B_b (X_b' - X_s') = K_s X_s + B_s X_s'; the tuberosity
    carries its share of it (Appendix C: 175 of 550 N) on its contact area, so the pressure is that
    force over :attr:`SeatPressureParams.load_area`. Perception: delay, adaptation
    tau s / (tau s + 1), then the offset threshold favouring stressing (a dead zone of 3.4 % of
    the seated pressure upward and 6.5 % downward).

    References
    ----------
    Gum 1973, Section II (body pressure sensing) and Appendix C; Strughold, H. (1949). The
    mechanoreceptors of skin and muscles under flying conditions.
    """

    input_names = ("force",)
    output_names = ("body_displacement", "seat_displacement", "compression", "pressure", "perceived_pressure")

    def __init__(self, params: SeatPressureParams | None = None, preset: str | None = None):
        params = presets.resolve(params, preset, SeatPressureParams)
        self.params = params
        self.delay = params.delay
        self.threshold = params.thresholds
        self._linear = LinearPart(self.linear_system())
        self._delay = Delay(params.delay)
        self._threshold = Threshold(*params.thresholds)

    def linear_system(self) -> control.StateSpace:
        """Linear part (no delay, no threshold): ``force`` [N] -> displacements [m], ``pressure`` [Pa]
        and ``perceived_pressure`` (adapted, [Pa]).

        States: X_b, X_b', X_s, and the adaptation low-pass state of the pressure.
        """
        p = self.params
        mb, kb, bb, ks, bs = p.body_mass, p.flesh_stiffness, p.flesh_damping, p.cushion_stiffness, p.cushion_damping
        tau, area = p.adaptation_time_constant, p.load_area
        # X_s' = (K_b X_b + B_b X_b' - (K_b + K_s) X_s) / (B_b + B_s), a row over [X_b, X_b', X_s].
        xs_dot = np.array([kb, bb, -(kb + ks)]) / (bb + bs)
        # Transmitted force K_s X_s + B_s X_s'.
        force_row = np.array([0.0, 0.0, ks]) + bs * xs_dot
        pressure_row = np.append(force_row / area, 0.0)
        A = np.zeros((4, 4))
        # M_b X_b'' = f - (K_b (X_b - X_s) + B_b (X_b' - X_s')) = f - transmitted force.
        A[0, 1] = 1.0
        A[1, :3] = -force_row / mb
        A[2, :3] = xs_dot
        A[3, :] = pressure_row / tau
        A[3, 3] = -1.0 / tau
        B = np.array([[0.0], [1.0 / mb], [0.0], [0.0]])
        C = np.array([
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [1.0, 0.0, -1.0, 0.0],
            pressure_row,
            pressure_row - np.array([0.0, 0.0, 0.0, 1.0]),
        ])
        return control.StateSpace(A, B, C, np.zeros((5, 1)), inputs=list(self.input_names),
                                  outputs=list(self.output_names), name="seat_pressure")

    def simulate(self, t, u) -> SeatPressureResponse:
        """Response to the change of tuberosity load ``u`` (shape (T,)) [N] on the times ``t`` [s]."""
        t, dt = validation.time_base(t)
        u = validation.signal(u, t.size, None, "u")
        y = self._linear.simulate(u[:, None], dt)
        perceived = self._threshold.apply(self._delay.apply(y[:, 4], dt))
        return SeatPressureResponse(t=t, body_displacement=y[:, 0], seat_displacement=y[:, 1], compression=y[:, 2],
                                    pressure=y[:, 3], perceived_pressure=perceived)

    def perceive(self, force: np.ndarray, dt: float, initial: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(linear, perceived) pressure [Pa] for a validated load change; used by the pilot.
        ``initial``: the load change of the steady past (default the first sample)."""
        past = None if initial is None else [initial]
        linear = self._linear.simulate(force[:, None], dt, outputs=["perceived_pressure"], initial=past)[:, 0]
        return linear, self._threshold.apply(self._delay.apply(linear, dt))
