"""Pneumatic sustained-force seat (Gum 1973, Appendix C).

A seat pan of 14 air compartments and two tuberosity pressure blocks lifted by air pistons. The
simulator cab sits at 1 g, so the pilot's seat weight (550 N) is always carried by the seat; the
seat *redistributes* it: the blocks carry ``175 N x load_g`` under the ischial tuberosities (the
sensed force is taken proportional to the tuberosity pressure, as in the seed) and the compartments
carry the rest. A lateral specific force shifts load between the left and right halves and tilts
the seat plane.

Three layers, each usable on its own:

* :meth:`SustainedForceSeat.allocate` -- static allocation of forces and pressures for a commanded
  sustained load (vectorised over time), clipped to the range of operation and reported.
* :meth:`SustainedForceSeat.simulate` -- the pneumatic dynamics: each of the 16 chambers (14
  compartments, 2 block pistons) is a fixed gas volume filled from the supply and vented to the
  atmosphere through a proportional valve (compressible orifice flow, choked and unchoked), driven
  by a saturated proportional pressure controller toward the pressure ``allocate`` asks for.
* :meth:`SustainedForceSeat.linear_system` -- the small-signal first-order model of
  command -> tuberosity pressure around the 1-g operating point, for an MPC washout to embed.

Axes: x forward, y right, z down (seat-plane lowering is positive down, tilt is a roll angle,
positive right side down). SI units inside; the load is in g at this edge and named ``load_g``.

This module imports nothing from ``cueing``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, fields

import numpy as np

from platforms.errors import InputError
from platforms.numbers import float_array, is_real

__all__ = [
    "SeatParams",
    "SeatAllocation",
    "OperatingRange",
    "ChamberTimeConstants",
    "SeatResponse",
    "SustainedForceSeat",
    "orifice_mass_flow",
    "COMPARTMENT_IDS",
    "CHAMBER_NAMES",
]

#: Compartment numbers in the order of every (..., 14) array (seed Figure 48 numbering).
COMPARTMENT_IDS: tuple[int, ...] = tuple(range(1, 15))
#: Chamber order of every (..., 16) array: compartments 1-14, then the left and right block pistons.
CHAMBER_NAMES: tuple[str, ...] = tuple(f"compartment_{i}" for i in COMPARTMENT_IDS) + (
    "block_left", "block_right")

# --------------------------------------------------------------------------------------------------
# Orifice flow (textbook compressible flow through a restriction)
# --------------------------------------------------------------------------------------------------

def _critical_ratio(gamma: float) -> float:
    """Critical pressure ratio p_down/p_up at which the flow chokes, (2/(g+1))^(g/(g-1))."""
    return (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))


def _mass_flux(p_up, p_down, temperature, gas_constant, gamma, laminar_ratio=0.999):
    """Mass flow per unit effective area [kg/(s m^2)] from ``p_up`` to ``p_down`` (>= 0).

    Zero when ``p_down >= p_up``. For pressure ratios above ``laminar_ratio`` the unchoked law
    (whose slope is infinite at ratio 1) is replaced by the straight line through zero that meets
    it at ``laminar_ratio``; this keeps the flow finite-slope as a chamber settles at the pressure
    it vents to, and changes the flow by less than the law's own uncertainty there.
    """
    p_up = np.asarray(p_up, dtype=float)
    p_down = np.asarray(p_down, dtype=float)
    rt = gas_constant * temperature
    b = _critical_ratio(gamma)
    c_choked = math.sqrt(gamma / rt * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (gamma - 1.0)))
    c_sub = math.sqrt(2.0 * gamma / (rt * (gamma - 1.0)))
    e1, e2 = 2.0 / gamma, (gamma + 1.0) / gamma
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.clip(np.where(p_up > 0.0, p_down / p_up, 1.0), 0.0, 1.0)
    r_l = laminar_ratio
    g_l = c_sub * math.sqrt(r_l ** e1 - r_l ** e2)
    r_sub = np.minimum(r, r_l)
    g_sub = c_sub * np.sqrt(np.maximum(r_sub ** e1 - r_sub ** e2, 0.0))
    g_sub = np.where(r > r_l, g_l * (1.0 - r) / (1.0 - r_l), g_sub)
    return np.where(r <= b, c_choked, g_sub) * np.maximum(p_up, 0.0)


def orifice_mass_flow(effective_area, p_upstream, p_downstream, temperature=293.15,
                      gas_constant=287.05, heat_capacity_ratio=1.4):
    """Mass flow of a gas through an orifice, choked or unchoked (vectorised).

    Parameters
    ----------
    effective_area : float or array_like
        Discharge coefficient times geometric area, C_d A [m^2], >= 0.
    p_upstream, p_downstream : float or array_like
        Absolute pressures [Pa] up- and downstream (broadcast together).
    temperature : float
        Upstream stagnation temperature T [K].
    gas_constant : float
        Specific gas constant R [J/(kg K)] (air 287.05).
    heat_capacity_ratio : float
        gamma = c_p / c_v (air 1.4).

    Returns
    -------
    ndarray
        Mass flow [kg/s] from upstream to downstream; zero when ``p_downstream >= p_upstream``.

    Notes
    -----
    With r = p_d / p_u and the critical ratio b = (2/(gamma+1))^(gamma/(gamma-1)) (0.528 for air)::

        r <= b (choked):   mdot = C_d A p_u sqrt(gamma/(R T) (2/(gamma+1))^((gamma+1)/(gamma-1)))
        r >  b:            mdot = C_d A p_u sqrt(2 gamma/((gamma-1) R T) (r^(2/gamma) - r^((gamma+1)/gamma)))

    For air the choked law is the familiar mdot = 0.0404 C_d A p_u / sqrt(T) (SI). Above
    r = 0.999 the unchoked law is continued linearly to zero at r = 1 (see ``_mass_flux``).

    References
    ----------
    Textbook compressible flow through a restriction, e.g. J. D. Anderson, *Modern Compressible
    Flow*, ch. 5; B. W. Andersen, *The Analysis and Design of Pneumatic Systems* (1967), ch. 2.
    """
    area = np.asarray(effective_area, dtype=float)
    if np.any(~np.isfinite(area)) or np.any(area < 0):
        raise InputError(f"effective_area: expected finite values >= 0 m^2, got {effective_area!r}")
    for name, value in (("p_upstream", p_upstream), ("p_downstream", p_downstream)):
        v = np.asarray(value, dtype=float)
        if np.any(~np.isfinite(v)) or np.any(v < 0):
            raise InputError(f"{name}: expected finite absolute pressures >= 0 Pa, got {value!r}")
    return area * _mass_flux(p_upstream, p_downstream, temperature, gas_constant, heat_capacity_ratio)


#: Bounds of :meth:`SustainedForceSeat.simulate`'s integration: the smallest ``max_step`` [s] (a
#: tenth of the 10-us reference steps; 1e-300 never returned) and the most sub-steps of one call
#: (78 us each here, so about 2.6 min: a 2e5-s command at 1e5-s samples asked for 2e7, 26 min).
MIN_MAX_STEP = 1e-6
MAX_SUBSTEPS = 2_000_000

# --------------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------------

# Default compartment layout (see SeatParams). Origin: midpoint between the tuberosity blocks on the
# seat plane; x forward, y right. Contact area = exposed top surface in contact with the seated pilot.
#                     1        2        3        4        5       6       7       8       9      10      11      12      13      14
_AREA = (0.0020, 0.0045, 0.0045, 0.0020, 0.0040, 0.0040, 0.0030, 0.0080, 0.0080, 0.0030, 0.0030, 0.0080, 0.0080, 0.0030)
_X = (-0.05, -0.07, -0.07, -0.05, 0.00, 0.00, 0.09, 0.09, 0.09, 0.09, 0.19, 0.19, 0.19, 0.19)
_Y = (-0.13, -0.0375, 0.0375, 0.13, -0.125, 0.125, -0.115, -0.06, 0.06, 0.115, -0.115, -0.06, 0.06, 0.115)
_VOLUME = (6.0e-5, 2.7e-4, 2.7e-4, 6.0e-5, 2.4e-4, 2.4e-4, 9.0e-5, 4.8e-4, 4.8e-4, 9.0e-5, 9.0e-5, 4.8e-4, 4.8e-4, 9.0e-5)


@dataclass(frozen=True)
class SeatParams:
    """Physical parameters of the sustained-force seat (SI units).

    Seed values are marked [seed]; everything else is a documented engineering assumption
    [assumed] chosen to be plausible for a pneumatic seat pan, and can be overridden.

    Attributes
    ----------
    body_seat_weight : float
        Weight of the pilot carried by the seat pan at 1 g, W [N]. 550 N [seed, Appendix C table:
        175 + 375 = 525 + 25 = 90 + 460]. It matches the half-body mass M_b = 28 kg of the seed's
        body/buttocks/seat model (2 x 28 x 9.81 = 549 N).
    tuberosity_force_1g : float
        Force the two blocks carry at 1 g, F_t1 [N]; the blocks carry F_t1 x load_g. 175 N
        [seed, table row 1 g].
    tuberosity_area : float
        Contact area of both tuberosity blocks together, A_t [m^2]. 0.0128 [seed]. Each block is a
        0.08 m x 0.08 m square.
    compartment_area : tuple of 14 float
        Seat-contact area of compartments 1-14 [m^2]; sum A_r = 0.0650 [seed] (the seed's
        "total - tuberosity" area). Layout [assumed, after seed Figure 48], in rows rear to front:
        2, 3 sloped-top rectangles 0.06 x 0.075 m (0.0045 each) at the rear centre; 1, 4 irregular
        wedges on top of 5, 6 (0.0020 each) at the rear corners; 5, 6 small rectangles 0.08 x 0.05 m
        (0.0040) outboard of the blocks; 8, 9 and 12, 13 equal rectangles 0.10 x 0.08 m (0.0080)
        under the thighs; 7, 10, 11, 14 wedges 0.10 x 0.03 m (0.0030) on the outer edges of
        8, 9, 12, 13 (side bolsters). Sum 0.0650.
    compartment_x : tuple of 14 float
        Forward position of each compartment's contact centroid [m] from the block midpoint
        [assumed, layout above]. Documentation and pitch extensions only; not used by the model.
    compartment_y : tuple of 14 float
        Lateral position of each contact centroid [m], right positive, nonzero: y < 0 is the left
        half [assumed, layout above; seat contact patch about 0.30 m wide].
    compartment_volume : tuple of 14 float
        Air volume of each compartment [m^3] (footprint x 0.06 m for rectangles, 0.03 m mean for
        wedges) [assumed]. Held constant: the volume change as the seat plane moves a few cm is
        neglected in the gas dynamics.
    tuberosity_spacing : float
        Lateral distance between the two block centres, s [m] (the ischial tuberosities).
        0.12 m [assumed; adult inter-tuberosity distance is roughly 0.10-0.14 m].
    com_height : float
        Height of the centre of mass of the seated body above the seat plane, h [m], for the
        lateral moment balance. 0.20 m [assumed; the h of the pilot model's lateral load transfer
        (``cueing.perception.PilotParams.seat_lateral_transfer`` = 2 M_b h / s), so that the seat's
        lateral g moves as much load between the tuberosities as a vehicle's: one body, one h].
    cushion_stiffness : float
        Aircraft seat-cushion spring constant per half-body, K_s [N/m]; the seat plane lowers by
        (load_g - 1) (W/2) / K_s to reproduce the aircraft cushion's deflection. 1.21e4 N/m [seed,
        body pressure sensing section, linearised over 340-780 N body weight].
    piston_area : float
        Bore area of each block piston, A_p [m^2]. 1.9635e-3 (50 mm bore) [assumed]. Single-acting
        lift chamber; no bias spring [seed]; block weight and friction neglected.
    piston_volume : float
        Air volume of each piston chamber and its line [m^3]; 8.84e-5 (50 mm bore x 45 mm) [assumed].
    block_stroke_up : float
        Block travel available above its 1-g position [m]. 0.03 [assumed].
    block_stroke_down : float
        Block travel available below its 1-g position [m]. 0.06 [assumed].
    supply_pressure : float
        Absolute supply pressure p_s [Pa]; 4.0e5 (about 3 bar gauge, regulated line) [assumed].
    atmospheric_pressure : float
        Absolute ambient pressure p_a [Pa]; 101325 [ISO standard atmosphere].
    temperature : float
        Supply and chamber gas temperature T [K]; 293.15 [assumed].
    gas_constant : float
        Specific gas constant of air R [J/(kg K)]; 287.05 [textbook].
    heat_capacity_ratio : float
        gamma of air; 1.4 [textbook]. Sets the critical pressure ratio 0.528.
    polytropic_index : float
        n in the chamber law dp/dt = n R T mdot / V; 1.2 [assumed, between isothermal 1 and
        adiabatic 1.4, as common in pneumatic servo models, Richer & Hurmuzlu 2000].
    discharge_coefficient : float
        C_d of every valve port; 0.6 [textbook sharp-edged orifice].
    block_fill_diameter, block_vent_diameter : float
        Fully open port diameters of each block valve, supply -> chamber and chamber -> atmosphere
        [m]. 1.0 mm and 1.71 mm [assumed]; the vent port is sized so that the small-signal fill and
        vent time constants are equal at the 1-g operating point.
    compartment_fill_diameter, compartment_vent_diameter : float
        The same for each compartment valve [m]; 1.0 mm and 2.8 mm [assumed, vent sized for about
        equal fill and vent rates at the 1-g compartment pressure].
    block_pressure_band : float
        Proportional band of the block pressure controller [Pa]: the valve is fully open for a
        pressure error of this size or more. 40e3 [assumed; gives a 79 ms time constant].
    compartment_pressure_band : float
        Proportional band of the compartment pressure controllers [Pa]; 4e3 [assumed].
    """

    body_seat_weight: float = 550.0
    tuberosity_force_1g: float = 175.0
    tuberosity_area: float = 0.0128
    compartment_area: tuple = _AREA
    compartment_x: tuple = _X
    compartment_y: tuple = _Y
    compartment_volume: tuple = _VOLUME
    tuberosity_spacing: float = 0.12
    com_height: float = 0.20
    cushion_stiffness: float = 1.21e4
    piston_area: float = math.pi / 4.0 * 0.05 ** 2
    piston_volume: float = math.pi / 4.0 * 0.05 ** 2 * 0.045
    block_stroke_up: float = 0.03
    block_stroke_down: float = 0.06
    supply_pressure: float = 4.0e5
    atmospheric_pressure: float = 101325.0
    temperature: float = 293.15
    gas_constant: float = 287.05
    heat_capacity_ratio: float = 1.4
    polytropic_index: float = 1.2
    discharge_coefficient: float = 0.6
    block_fill_diameter: float = 1.0e-3
    block_vent_diameter: float = 1.71e-3
    compartment_fill_diameter: float = 1.0e-3
    compartment_vent_diameter: float = 2.8e-3
    block_pressure_band: float = 40e3
    compartment_pressure_band: float = 4e3

    _TUPLES = ("compartment_area", "compartment_x", "compartment_y", "compartment_volume")

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in self._TUPLES:
                arr = np.asarray(value, dtype=float) if _is_numeric_seq(value) else None
                if arr is None or arr.shape != (14,):
                    raise InputError(f"{f.name}: expected 14 numbers (compartments 1-14), got {value!r}")
                if not np.all(np.isfinite(arr)):
                    raise InputError(f"{f.name}: expected finite values, got {value!r}")
                object.__setattr__(self, f.name, tuple(float(v) for v in arr))
                continue
            if not is_real(value):
                raise InputError(f"{f.name}: expected a number, got {value!r}")
            if not _finite(value) or value <= 0:
                raise InputError(f"{f.name}: expected a finite value > 0, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for name in ("compartment_area", "compartment_volume"):
            if min(getattr(self, name)) <= 0:
                raise InputError(f"{name}: expected every value > 0, got {getattr(self, name)!r}")
        y = np.asarray(self.compartment_y)
        if np.any(y == 0) or not (np.any(y < 0) and np.any(y > 0)):
            raise InputError("compartment_y: expected nonzero positions with compartments on both "
                             f"sides (y < 0 left, y > 0 right), got {self.compartment_y!r}")
        if self.supply_pressure <= self.atmospheric_pressure:
            raise InputError(f"supply_pressure: expected an absolute pressure above atmospheric_pressure "
                             f"({self.atmospheric_pressure:g} Pa), got {self.supply_pressure:g} Pa")
        if self.heat_capacity_ratio <= 1.0:
            raise InputError(f"heat_capacity_ratio: expected > 1, got {self.heat_capacity_ratio!r}")
        if self.polytropic_index < 1.0:
            raise InputError(f"polytropic_index: expected >= 1, got {self.polytropic_index!r}")
        if self.tuberosity_force_1g >= self.body_seat_weight:
            raise InputError(f"tuberosity_force_1g: expected less than body_seat_weight "
                             f"({self.body_seat_weight:g} N), got {self.tuberosity_force_1g:g} N")

    # derived quantities -------------------------------------------------------------------------
    @property
    def rest_area(self) -> float:
        """Total seat-contact area of the 14 compartments, A_r [m^2] (0.0650 by default)."""
        return float(sum(self.compartment_area))

    @property
    def tuberosity_pressure_1g(self) -> float:
        """Mean tuberosity pressure at 1 g, F_t1 / A_t [Pa] (13.7 kPa by default)."""
        return self.tuberosity_force_1g / self.tuberosity_area

    @property
    def sink_per_g(self) -> float:
        """Seat-plane lowering per g of load, (W/2)/K_s [m/g] (22.7 mm/g by default)."""
        return 0.5 * self.body_seat_weight / self.cushion_stiffness


def _is_numeric_seq(value) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return False
    return True


# --------------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SeatAllocation:
    """Static force and pressure allocation for a commanded sustained load.

    Every field has the shape of the command, ``()`` or ``(T,)``, with a trailing axis where noted.
    Pressures are gauge (above atmospheric).

    Attributes
    ----------
    command_load_g, command_lateral_g : ndarray
        The load and lateral specific force asked for [g].
    load_g, lateral_g : ndarray
        What is allocated after clipping to the range of operation [g].
    clipped : ndarray of bool
        True where the command was outside the range of operation and was clipped.
    tuberosity_force, rest_force : ndarray
        Force carried by both blocks / by all compartments [N].
    tuberosity_pressure, rest_pressure : ndarray
        Mean contact pressure on the blocks, F_t / A_t, and on the compartments, F_r / A_r [Pa].
    block_forces : ndarray, (..., 2)
        Left and right block force [N].
    compartment_pressures : ndarray, (..., 14)
        Gauge pressure of compartments 1-14 [Pa] (= their contact pressure).
    piston_pressures : ndarray, (..., 2)
        Gauge pressure in the left and right block pistons, F_block / A_p [Pa].
    seat_lowering : ndarray
        Seat-plane lowering from its 1-g position [m], positive down.
    seat_tilt : ndarray
        Seat-plane roll [rad], positive right side down.
    block_positions : ndarray, (..., 2)
        Left and right block height change from the 1-g position [m], positive down.
    """

    command_load_g: np.ndarray
    command_lateral_g: np.ndarray
    load_g: np.ndarray
    lateral_g: np.ndarray
    clipped: np.ndarray
    tuberosity_force: np.ndarray
    rest_force: np.ndarray
    tuberosity_pressure: np.ndarray
    rest_pressure: np.ndarray
    block_forces: np.ndarray
    compartment_pressures: np.ndarray
    piston_pressures: np.ndarray
    seat_lowering: np.ndarray
    seat_tilt: np.ndarray
    block_positions: np.ndarray

    @property
    def left_block_force(self) -> np.ndarray:
        """Left block force [N]."""
        return self.block_forces[..., 0]

    @property
    def right_block_force(self) -> np.ndarray:
        """Right block force [N]."""
        return self.block_forces[..., 1]


@dataclass(frozen=True)
class OperatingRange:
    """Range of sustained load [g] the seat can allocate with no lateral force.

    Attributes
    ----------
    min_load_g, max_load_g : float
        Physical limits: outside them some constraint of the model is violated [g].
    lower_limit, upper_limit : str
        The constraint that sets each limit.
    uniform_load_g : float
        Load at which the tuberosity pressure equals the surrounding pressure,
        W A_t / ((A_t + A_r) F_t1) [g] (0.517 by default). Below it the pressure pattern is the
        inverse of any real seated pattern (tuberosities lighter than the surroundings).
    bounds : dict
        Every constraint's bound [g], for inspection.
    """

    min_load_g: float
    max_load_g: float
    lower_limit: str
    upper_limit: str
    uniform_load_g: float
    bounds: dict = field(default_factory=dict)

    @property
    def cue_range_g(self) -> tuple[float, float]:
        """(uniform_load_g, max_load_g): the range in which the cue keeps a realistic pattern [g]."""
        return (self.uniform_load_g, self.max_load_g)


@dataclass(frozen=True)
class ChamberTimeConstants:
    """Small-signal time constants of the 16 chambers at an operating point.

    Attributes
    ----------
    fill, vent : ndarray, (16,)
        Time constant [s] for a small pressure rise (valve to supply) and fall (valve to
        atmosphere), chamber order :data:`CHAMBER_NAMES`.
    """

    fill: np.ndarray
    vent: np.ndarray


@dataclass(frozen=True)
class SeatResponse:
    """Time response of the pneumatic seat (time-major, gauge pressures).

    Attributes
    ----------
    t : ndarray, (T,)
        Time [s].
    reference : SeatAllocation
        The static allocation of the (clipped) command at every sample, shapes (T,) / (T, k).
    compartment_pressures : ndarray, (T, 14)
        Gauge pressures of compartments 1-14 [Pa].
    piston_pressures : ndarray, (T, 2)
        Gauge pressures of the left and right block pistons [Pa].
    block_forces : ndarray, (T, 2)
        Left and right block forces on the tuberosities [N].
    tuberosity_force : ndarray, (T,)
        Sum of the block forces [N].
    tuberosity_pressure : ndarray, (T,)
        Felt tuberosity pressure, tuberosity_force / A_t [Pa].
    felt_load_g, felt_lateral_g : ndarray, (T,)
        The load and lateral force [g] that the block forces represent.
    seat_lowering, seat_tilt : ndarray, (T,)
        Seat-plane lowering [m, down] and roll [rad] belonging to the felt load (quasi-static).
    valve_opening : ndarray, (T, 16)
        Controller valve command in [-1, 1] (+ to supply, - to atmosphere), chamber order
        :data:`CHAMBER_NAMES`.
    clipped : ndarray of bool, (T,)
        Where the command was clipped to the range of operation.
    """

    t: np.ndarray
    reference: SeatAllocation
    compartment_pressures: np.ndarray
    piston_pressures: np.ndarray
    block_forces: np.ndarray
    tuberosity_force: np.ndarray
    tuberosity_pressure: np.ndarray
    felt_load_g: np.ndarray
    felt_lateral_g: np.ndarray
    seat_lowering: np.ndarray
    seat_tilt: np.ndarray
    valve_opening: np.ndarray
    clipped: np.ndarray


# --------------------------------------------------------------------------------------------------
# The seat
# --------------------------------------------------------------------------------------------------

class SustainedForceSeat:
    """Pneumatic sustained-force seat pan: 14 air compartments and two tuberosity pressure blocks.

    Parameters
    ----------
    params : SeatParams, optional
        Physical parameters; defaults reproduce the seed's Appendix C table.

    Notes
    -----
    **Static allocation.** The cab stays at 1 g, so the seat's normal force stays the pilot's seat
    weight W (W cos(tilt) when the seat plane is tilted). For a commanded load n [g] and lateral
    specific force n_y [g]::

        F_left  = F_t1 (n/2 + n_y h / s)          block forces: the aircraft's side loads
        F_right = F_t1 (n/2 - n_y h / s)          (W n/2 +- W n_y h/s) scaled by F_t1 / W
        tilt    = -atan2(n_y, n)                  seat plane along the aircraft's force vector
        F_rest  = W cos(tilt) - F_left - F_right  compartments carry the remainder
        sum_i y_i N_i = W h sin(tilt)             body moment balance on the tilted seat

    The left/right block shift is the seed's lateral excitation ("a lateral force shifts the body
    mass from side to side", body pressure sensing section) as a moment balance of the seated mass
    with its centre of mass at h above the seat, reacted at the tuberosities s apart. Positive n_y
    (specific force to the right) loads the left half and lowers the left side (tilt < 0). The
    compartments carry a uniform gauge pressure per half (p_L, p_R), solved from the rest force and
    the rest moment; with n_y = 0 all compartments share p_r = F_rest / A_r, the seed's case.
    The seat plane lowers by (n - 1)(W/2)/K_s, the aircraft cushion's deflection; the blocks move
    with it and with the tilt, z_block = lowering + y_block sin(tilt) (y_block = -+s/2).

    **Range of operation** (see :meth:`operating_range`). Upper limit: the compartments run out of
    load (F_rest = 0, zero gauge pressure) at n = W / F_t1 = 3.14 g; piston supply pressure
    (6.7 g) and block stroke (3.6 g) do not bind by default. Lower limit: a block cannot pull the
    pilot down (F >= 0), so n >= 0 g; stroke (-0.3 g) does not bind. Between 0 and
    W A_t / ((A_t + A_r) F_t1) = 0.517 g the tuberosity pressure is below the surrounding pressure,
    a pattern never felt in flight. So the model supports the reading **"about 0.5 g to +3 g"** of
    the seed's "about -0.5 g to +3 g": the seed's own third table row (0.51 g, uniform 7.1 kPa) is
    that lower limit, and a seat pan that can only push, with the total force fixed at 550 N by the
    cab's 1 g, cannot produce a negative g (that would need the seat to pull the pilot off it).
    The minus sign is most likely an OCR artefact like the "_" in the table's first row.
    Commands outside the physical range are **clipped and reported** (``clipped``), not rejected,
    so a washout in a real-time loop keeps running; the load is clipped first, then the lateral
    force is scaled down until every constraint holds.

    **Pneumatics.** Each chamber i is a fixed volume V_i at absolute pressure p_i with the
    polytropic law p / rho^n = const, so with m = rho V::

        dp_i/dt = n (p_i / rho_i) mdot_i / V_i = n R T mdot_i / V_i

    taking the chamber temperature at T (the Richer & Hurmuzlu form with one index n). The valve
    opening u_i = sat((p_ref,i - p_i) / band_i) in [-1, 1] connects the chamber to the supply
    (u > 0, mdot = u C_d A_fill Psi(p_s, p_i)) or to the atmosphere (u < 0,
    mdot = u C_d A_vent Psi(p_i, p_a)), Psi the orifice flux of :func:`orifice_mass_flow`. With
    R_i(p) = n R T C_d A Psi / V_i (the full-open pressure rate)::

        dp_i/dt = R_i(p_i) sat((p_ref,i - p_i) / band_i)

    A large error saturates the valve: the pressure slews at R_i (choked fill from the supply is a
    constant rate). A small error gives first order with time constant tau_i = band_i / R_i(p_ref,i)
    -- the small-signal model (the slope of R_i does not enter because it multiplies a zero error).
    The integrator freezes R_i over each sub-step and integrates the rest exactly (ramp to the band
    edge, then exponential): exact for the small-signal case and for choked slews, stable for any
    step, and it never overshoots p_ref, so pressures stay within [p_a, p_s].

    References
    ----------
    .. [1] Gum, D. R. (1973). *Modeling of the human force and motion-sensing mechanisms*.
       AFHRL-TR-72-54, Appendix C (sustained force simulation seat) and the body pressure sensing
       section (K_s, M_b, lateral load shift).
    .. [2] Richer, E., & Hurmuzlu, Y. (2000). A high performance pneumatic force actuator system:
       Part I. *J. Dyn. Sys., Meas., Control* 122(3), 416-425 (chamber pressure equation).
    .. [3] Andersen, B. W. (1967). *The Analysis and Design of Pneumatic Systems*. Wiley
       (orifice flow).
    """

    def __init__(self, params: SeatParams | None = None):
        if params is None:
            params = SeatParams()
        if not isinstance(params, SeatParams):
            raise InputError(f"params: expected a SeatParams, got {type(params).__name__}")
        self.params = params
        p = params
        self._area = np.asarray(p.compartment_area)
        self._y = np.asarray(p.compartment_y)
        self._left = self._y < 0
        self._area_left = float(self._area[self._left].sum())
        self._area_right = float(self._area[~self._left].sum())
        self._moment_left = float((self._area * self._y)[self._left].sum())    # < 0
        self._moment_right = float((self._area * self._y)[~self._left].sum())  # > 0
        volume = np.concatenate([np.asarray(p.compartment_volume), [p.piston_volume] * 2])
        cd = p.discharge_coefficient
        a_fill = np.array([p.compartment_fill_diameter] * 14 + [p.block_fill_diameter] * 2)
        a_vent = np.array([p.compartment_vent_diameter] * 14 + [p.block_vent_diameter] * 2)
        a_fill = cd * math.pi / 4.0 * a_fill ** 2
        a_vent = cd * math.pi / 4.0 * a_vent ** 2
        nrt = p.polytropic_index * p.gas_constant * p.temperature
        self._k_fill = nrt * a_fill / volume    # R_fill = k_fill * Psi(p_s, p)   [Pa/s per kg/(s m^2)]
        self._k_vent = nrt * a_vent / volume
        self._band = np.array([p.compartment_pressure_band] * 14 + [p.block_pressure_band] * 2)
        # Figures of the 1-g operating point, computed on first use: a tune asks for them once per
        # maneuver and candidate (about 0.4 ms each time, 3 % of a candidate).
        self._tau_1g = None
        self._rest_forces = None

    # ---------------------------------------------------------------------------------------------
    # static allocation
    # ---------------------------------------------------------------------------------------------
    def _core(self, n, ny):
        """Unclipped allocation (arrays broadcast); returns a dict of arrays."""
        p = self.params
        w, ft1, h, s = p.body_seat_weight, p.tuberosity_force_1g, p.com_height, p.tuberosity_spacing
        f_left = ft1 * (0.5 * n + ny * h / s)
        f_right = ft1 * (0.5 * n - ny * h / s)
        tilt = -np.arctan2(ny, n)
        f_rest = w * np.cos(tilt) - f_left - f_right
        m_rest = w * h * np.sin(tilt) - 0.5 * s * (f_right - f_left)
        a_l, a_r, m_l, m_r = self._area_left, self._area_right, self._moment_left, self._moment_right
        det = a_l * m_r - a_r * m_l
        p_left = (f_rest * m_r - a_r * m_rest) / det
        p_right = (a_l * m_rest - m_l * f_rest) / det
        lowering = (n - 1.0) * p.sink_per_g
        z_left = lowering - 0.5 * s * np.sin(tilt)    # z = lowering + y sin(tilt), y_left = -s/2
        z_right = lowering + 0.5 * s * np.sin(tilt)
        return dict(f_left=f_left, f_right=f_right, tilt=tilt, f_rest=f_rest, p_left=p_left,
                    p_right=p_right, lowering=lowering, z_left=z_left, z_right=z_right)

    def _feasible(self, c, tol=1e-9):
        """Boolean array: every constraint of the model holds for allocation ``c``."""
        p = self.params
        f_max = (p.supply_pressure - p.atmospheric_pressure) * p.piston_area
        p_max = p.supply_pressure - p.atmospheric_pressure
        ok = np.ones(np.shape(c["f_left"]), dtype=bool)
        for f in (c["f_left"], c["f_right"]):
            ok &= (f >= -tol) & (f <= f_max + tol)
        for q in (c["p_left"], c["p_right"]):
            ok &= (q >= -tol) & (q <= p_max + tol)
        for z in (c["z_left"], c["z_right"]):
            ok &= (z >= -p.block_stroke_up - tol) & (z <= p.block_stroke_down + tol)
        return ok

    def operating_range(self) -> OperatingRange:
        """Range of sustained load the seat can allocate with no lateral force.

        Returns
        -------
        OperatingRange
            Physical limits with the binding constraints, the uniform-pressure load and every bound.

        Notes
        -----
        With n_y = 0 every constraint is linear in n::

            block force >= 0                 n >= 0
            block stroke (up)                n >= 1 - stroke_up / sink_per_g
            compartment pressure <= supply   n >= (W - (p_s - p_a) A_r) / F_t1
            compartment pressure >= 0 gauge  n <= W / F_t1                     (rest force >= 0)
            piston pressure <= supply        n <= 2 (p_s - p_a) A_p / F_t1
            block stroke (down)              n <= 1 + stroke_down / sink_per_g

        Defaults: 0 g (block force) to 3.14 g (rest force); uniform pressure at 0.517 g. See the
        class Notes for the reading of the seed's "about -0.5 g to +3 g" this supports
        ("about 0.5 g to 3 g").

        References
        ----------
        Gum (1973), Appendix C, the performance-range table.
        """
        p = self.params
        w, ft1 = p.body_seat_weight, p.tuberosity_force_1g
        dp = p.supply_pressure - p.atmospheric_pressure
        lower = {
            "block force >= 0 (a block cannot pull)": 0.0,
            "block stroke up": 1.0 - p.block_stroke_up / p.sink_per_g,
            "compartment pressure <= supply": (w - dp * p.rest_area) / ft1,
        }
        upper = {
            "rest force >= 0 (compartment pressure >= 0 gauge)": w / ft1,
            "piston pressure <= supply": 2.0 * dp * p.piston_area / ft1,
            "block stroke down": 1.0 + p.block_stroke_down / p.sink_per_g,
        }
        lo_name = max(lower, key=lower.get)
        hi_name = min(upper, key=upper.get)
        if lower[lo_name] > upper[hi_name]:
            raise InputError(f"params: the constraints leave no range of operation "
                             f"({lo_name} {lower[lo_name]:.3g} g > {hi_name} {upper[hi_name]:.3g} g)")
        uniform = w * p.tuberosity_area / ((p.tuberosity_area + p.rest_area) * ft1)
        return OperatingRange(min_load_g=float(lower[lo_name]), max_load_g=float(upper[hi_name]),
                              lower_limit=lo_name, upper_limit=hi_name, uniform_load_g=float(uniform),
                              bounds={**lower, **upper})

    def allocate(self, load_g, lateral_g=0.0) -> SeatAllocation:
        """Static allocation of forces and pressures for a commanded sustained load.

        Parameters
        ----------
        load_g : float or array_like, () or (T,)
            Commanded sustained load factor along the seat normal [g] (1 = sitting still).
        lateral_g : float or array_like, () or (T,)
            Commanded lateral specific force [g], positive to the right (loads the left half).
            Broadcast against ``load_g``.

        Returns
        -------
        SeatAllocation
            Forces [N], pressures [Pa gauge], seat-plane lowering [m] and tilt [rad]; commands
            outside the range of operation are clipped and flagged in ``clipped``.

        Raises
        ------
        InputError
            Non-finite values, more than one dimension, or shapes that do not broadcast.

        Notes
        -----
        See the class Notes for the equations. With no lateral force the seed's table follows:
        F_t = F_t1 n, F_r = W - F_t1 n, p_t = F_t / A_t, p_r = F_r / A_r
        (1 g: 175 / 375 N, 13.7 / 5.8 kPa; 3 g: 525 / 25 N, 41.0 / 0.38 kPa; 0.517 g: 90 / 460 N,
        7.07 / 7.07 kPa).

        References
        ----------
        Gum (1973), Appendix C.
        """
        n = _as_command(load_g, "load_g")
        ny = _as_command(lateral_g, "lateral_g")
        try:
            n, ny = np.broadcast_arrays(n, ny)
        except ValueError:
            raise InputError(f"lateral_g: expected a scalar or the shape of load_g {np.shape(n)}, "
                             f"got shape {np.shape(ny)}") from None
        n = np.array(n, dtype=float)
        ny = np.array(ny, dtype=float)
        rng = self.operating_range()
        n_c = np.clip(n, rng.min_load_g, rng.max_load_g)
        ny_c = ny.copy()
        c = self._core(n_c, ny_c)
        bad = ~self._feasible(c)
        if np.any(bad):
            # scale the lateral force down by bisection (n_y = 0 is feasible inside the range)
            nb, nyb = n_c[bad], ny[bad]
            lo, hi = np.zeros(nb.shape), np.ones(nb.shape)
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                ok = self._feasible(self._core(nb, mid * nyb))
                lo = np.where(ok, mid, lo)
                hi = np.where(ok, hi, mid)
            ny_c[bad] = lo * nyb
            c = self._core(n_c, ny_c)
        clipped = (n_c != n) | (ny_c != ny)
        p = self.params
        f_t = c["f_left"] + c["f_right"]
        left = self._left
        comp = np.where(left, c["p_left"][..., None], c["p_right"][..., None])
        blocks = np.stack([c["f_left"], c["f_right"]], axis=-1)
        return SeatAllocation(
            command_load_g=n, command_lateral_g=ny, load_g=n_c, lateral_g=ny_c, clipped=clipped,
            tuberosity_force=f_t, rest_force=c["f_rest"],
            tuberosity_pressure=f_t / p.tuberosity_area, rest_pressure=c["f_rest"] / p.rest_area,
            block_forces=blocks, compartment_pressures=comp, piston_pressures=blocks / p.piston_area,
            seat_lowering=c["lowering"], seat_tilt=c["tilt"],
            block_positions=np.stack([c["z_left"], c["z_right"]], axis=-1))

    # ---------------------------------------------------------------------------------------------
    # pneumatics
    # ---------------------------------------------------------------------------------------------
    def _rates(self, p, fill):
        """Full-open pressure rate R(p) [Pa/s] of every chamber, toward supply or atmosphere."""
        q = self.params
        p_up = np.where(fill, q.supply_pressure, p)
        p_down = np.where(fill, p, q.atmospheric_pressure)
        flux = _mass_flux(p_up, p_down, q.temperature, q.gas_constant, q.heat_capacity_ratio)
        return np.where(fill, self._k_fill, self._k_vent) * flux

    def time_constants(self, load_g: float = 1.0) -> ChamberTimeConstants:
        """Small-signal time constants of all 16 chambers at a static load.

        Parameters
        ----------
        load_g : float
            Operating point [g] (no lateral force); must lie inside the range of operation.

        Returns
        -------
        ChamberTimeConstants
            ``fill`` and ``vent`` time constants [s], (16,), order :data:`CHAMBER_NAMES`.

        Notes
        -----
        tau = band / R(p0), R(p0) = n R T C_d A Psi / V the full-open pressure rate at the
        operating pressure p0 (supply -> chamber for ``fill``, chamber -> atmosphere for ``vent``):
        the linearisation of dp/dt = R(p) sat((p_ref - p)/band) at p = p_ref = p0.
        """
        p0 = self._reference_pressures(_operating_point(self, load_g, "load_g"))
        r_fill = self._rates(p0, True)
        r_vent = self._rates(p0, False)
        with np.errstate(divide="ignore"):
            return ChamberTimeConstants(fill=self._band / r_fill, vent=self._band / r_vent)

    @property
    def time_constant(self) -> float:
        """Small-signal time constant [s] of command -> tuberosity pressure at 1 g.

        The block piston's fill and vent rate constants averaged, tau = 2 / (1/tau_fill +
        1/tau_vent) (they are equal within 0.2 % with the default valve sizes): the time constant
        of :meth:`linear_system`.
        """
        if self._tau_1g is None:
            self._tau_1g = self._block_tau(1.0)
        return self._tau_1g

    @property
    def rest_block_forces(self) -> np.ndarray:
        """Block forces [N] (left, right) of the static allocation at 1 g with no lateral force:
        ``allocate(1.0, 0.0).block_forces``, computed once (read-only)."""
        if self._rest_forces is None:
            forces = self.allocate(1.0, 0.0).block_forces
            forces.setflags(write=False)
            self._rest_forces = forces
        return self._rest_forces

    def _block_tau(self, load_g):
        tc = self.time_constants(load_g)
        return float(2.0 / (1.0 / tc.fill[14] + 1.0 / tc.vent[14]))

    def linear_system(self, load_g: float = 1.0):
        """Linearised model of command -> tuberosity pressure around a static operating point.

        Parameters
        ----------
        load_g : float
            Operating point [g], default 1 g (no lateral force).

        Returns
        -------
        control.StateSpace
            One state ``piston_pressure`` (deviation of the block-piston gauge pressure [Pa]),
            input ``load_g_command`` (deviation [g]), outputs ``tuberosity_pressure`` [Pa] and
            ``tuberosity_force`` [N] (deviations from their values at ``load_g``). Continuous time;
            discretise with ``.sample(dt)``.

        Notes
        -----
        Both block pistons move together with no lateral force; their reference is
        p_ref = F_t1 n / (2 A_p). Linearising dp/dt = R(p) sat((p_ref - p)/band) at p = p_ref::

            d(dp)/dt = (k dn - dp) / tau,   k = F_t1 / (2 A_p)  [Pa/g],  tau = band / R(p0)
            tuberosity_pressure = (2 A_p / A_t) dp,   tuberosity_force = 2 A_p dp

        so the DC gain is F_t1 / A_t (13.7 kPa/g) and the pole is -1/tau, tau the mean of the fill
        and vent time constants (:attr:`time_constant`, 79 ms by default). Valid for pressure
        errors inside the controller's proportional band (about +-0.9 g for the blocks); larger
        steps are slew-limited and slower than this model.

        Away from 1 g the small-signal response depends on its direction, and the one time
        constant matches neither: filling takes 79 ms at every load, venting 156 ms at 0.25 g and
        46 ms at 3 g (63 % of a 0.02-g step: 79 ms measured at 2.5 g against the model's 62 ms,
        140 ms at 0.3 g against 101 ms). At 1 g the two agree within 1 %; the evaluation and the
        MPC use 1 g.
        """
        import control

        p = self.params
        tau = self._block_tau(load_g)
        k = p.tuberosity_force_1g / (2.0 * p.piston_area)
        a = np.array([[-1.0 / tau]])
        b = np.array([[k / tau]])
        c = np.array([[2.0 * p.piston_area / p.tuberosity_area], [2.0 * p.piston_area]])
        d = np.zeros((2, 1))
        return control.ss(a, b, c, d, inputs=["load_g_command"],
                          outputs=["tuberosity_pressure", "tuberosity_force"],
                          states=["piston_pressure"], name="sustained_force_seat")

    def _reference_pressures(self, alloc: SeatAllocation) -> np.ndarray:
        """Absolute chamber reference pressures (..., 16) from an allocation."""
        q = self.params
        gauge = np.concatenate([alloc.compartment_pressures, alloc.piston_pressures], axis=-1)
        # clamp rounding residue (|x| < 1e-6 Pa) at the constraint boundaries
        return q.atmospheric_pressure + np.clip(gauge, 0.0, q.supply_pressure - q.atmospheric_pressure)

    def _step(self, p, p_ref, h):
        """Advance absolute pressures ``p`` (16,) by ``h`` seconds toward ``p_ref`` (frozen R)."""
        e = p_ref - p
        rate = self._rates(p, e >= 0.0)
        a = np.abs(e)
        band = self._band
        safe = np.maximum(rate, 1e-300)
        t_sat = np.clip((a - band) / safe, 0.0, h)          # time spent at full opening
        a1 = a - rate * t_sat                                  # error left after the ramp
        a2 = a1 * np.exp(-(rate / band) * (h - t_sat))         # exact exponential inside the band
        return p_ref - np.sign(e) * a2

    def simulate(self, t, command_load_g, lateral_g=None, max_step: float = 0.01) -> SeatResponse:
        """Pneumatic time response to a commanded sustained load.

        Parameters
        ----------
        t : array_like, (T,)
            Uniformly spaced, increasing times [s], T >= 2.
        command_load_g : array_like, (T,)
            Commanded load [g], held constant from each sample to the next (zero-order hold).
        lateral_g : array_like, (T,), optional
            Commanded lateral specific force [g] (positive right); zero if omitted.
        max_step : float
            Largest integration sub-step [s]; each sample interval is split into
            ceil(dt / max_step) equal sub-steps. The default 10 ms suits the blocks (79 ms) but
            not the compartments (5-44 ms): on a 1-to-3 g step their pressures are about 10 %
            off (546 Pa on a 5.4-kPa swing) against 10-us steps, the blocks' about 1 %; use
            1 ms or less where the compartments matter.

        Returns
        -------
        SeatResponse
            Chamber pressures, block forces, felt tuberosity pressure and seat-plane motion.
            Starts in the steady state of the first command.

        Raises
        ------
        InputError
            ``t`` not 1-D, not finite, not increasing or not uniform; commands of the wrong shape or
            not finite; ``max_step`` below :data:`MIN_MAX_STEP`, or more sub-steps in all than
            :data:`MAX_SUBSTEPS`.

        Notes
        -----
        dp_i/dt = R_i(p_i) sat((p_ref,i - p_i) / band_i) per chamber (class Notes), integrated with
        R_i frozen over each sub-step and the rest exactly. ``felt_load_g`` = block force sum /
        F_t1; ``felt_lateral_g`` = (F_left - F_right) s / (2 h F_t1); the seat-plane lowering and
        tilt are the static geometry of that felt load (the compartments' inflation volume is not
        modelled).
        """
        t = _as_time(t)
        n = _as_series(command_load_g, "command_load_g", t.shape)
        ny = np.zeros_like(t) if lateral_g is None else _as_series(lateral_g, "lateral_g", t.shape)
        if not (isinstance(max_step, (int, float)) and _finite(max_step) and max_step >= MIN_MAX_STEP):
            raise InputError(f"max_step: expected a finite number >= {MIN_MAX_STEP:g} s, got {max_step!r}")
        dt = float(t[1] - t[0])
        m = max(1, int(math.ceil(dt / max_step - 1e-9)))
        if m * (t.size - 1) > MAX_SUBSTEPS:
            raise InputError(f"max_step: expected at most {MAX_SUBSTEPS:.0e} sub-steps in all, got {m} per sample of "
                             f"{dt:g} s over {t.size - 1} samples ({float(m) * (t.size - 1):.2g}); take a larger "
                             f"max_step or a shorter command")
        ref = self.allocate(n, ny)
        p_ref = self._reference_pressures(ref)
        h = dt / m
        out = np.empty_like(p_ref)
        pk = p_ref[0].copy()
        out[0] = pk
        step = self._step
        for k in range(t.size - 1):
            rk = p_ref[k]
            for _ in range(m):
                pk = step(pk, rk, h)
            out[k + 1] = pk
        q = self.params
        gauge = out - q.atmospheric_pressure
        opening = np.clip((p_ref - out) / self._band, -1.0, 1.0)
        pistons = gauge[:, 14:]
        forces = pistons * q.piston_area
        f_t = forces.sum(axis=1)
        felt_n = f_t / q.tuberosity_force_1g
        felt_ny = (forces[:, 0] - forces[:, 1]) * q.tuberosity_spacing / (
            2.0 * q.com_height * q.tuberosity_force_1g)
        return SeatResponse(
            t=t, reference=ref, compartment_pressures=gauge[:, :14], piston_pressures=pistons,
            block_forces=forces, tuberosity_force=f_t, tuberosity_pressure=f_t / q.tuberosity_area,
            felt_load_g=felt_n, felt_lateral_g=felt_ny, seat_lowering=(felt_n - 1.0) * q.sink_per_g,
            seat_tilt=-np.arctan2(felt_ny, felt_n), valve_opening=opening, clipped=ref.clipped)


# --------------------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------------------

def _as_command(value, name):
    arr = float_array(value, name, "a number or a 1-D array of numbers [g]")
    if arr.ndim > 1:
        raise InputError(f"{name}: expected a scalar or shape (T,), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected finite values [g], got NaN or inf")
    return arr


def _as_series(value, name, shape):
    arr = _as_command(value, name)
    if arr.shape != shape:
        raise InputError(f"{name}: expected shape {shape} (same as t), got shape {arr.shape}")
    return arr


def _as_time(t):
    t = float_array(t, "t", "a 1-D array of times [s]")
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"t: expected shape (T,) with T >= 2, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise InputError("t: expected finite times, got NaN or inf")
    d = np.diff(t)
    if np.any(d <= 0):
        raise InputError("t: expected strictly increasing times")
    if np.max(np.abs(d - d[0])) > 1e-6 * d[0]:
        raise InputError(f"t: expected uniform spacing, got steps from {d.min():.6g} to {d.max():.6g} s")
    return t


def _finite(value) -> bool:
    """Whether a number is finite: ``math.isfinite``, but False for an int no float holds (on
    which ``math.isfinite`` raises OverflowError)."""
    return abs(value) <= sys.float_info.max


def _operating_point(seat, load_g, name):
    if not is_real(load_g) or not _finite(load_g):
        raise InputError(f"{name}: expected a finite number [g], got {load_g!r}")
    rng = seat.operating_range()
    if not rng.min_load_g <= load_g <= rng.max_load_g:
        raise InputError(f"{name}: expected an operating point within [{rng.min_load_g:.3g}, "
                         f"{rng.max_load_g:.3g}] g, got {load_g!r}")
    return seat.allocate(float(load_g))
