"""The search space of a tune: named, bounded washout parameters, some free, some fixed.

Every parameter of :class:`~cueing.washout.ClassicalParams` has a dotted name,
``"<channel>.<field>"`` (``"surge.gain"``, ``"roll.hp_omega"``, ``"tilt.lp_omega"``, ...), a
physical range (what the washout accepts at all) and a default search range (what a tune explores
unless told otherwise):

=================  ===============  ==========================================================
parameter          default bounds   note
=================  ===============  ==========================================================
``<t>.gain``       0.1 .. 1.0       translational channels surge, sway, heave [-]
``<t>.hp_omega``   0.2 .. 5 rad/s   2nd-order high-pass break frequency
``<t>.hp_zeta``    0.5 .. 1.5       its damping
``<t>.hp_omega_b`` 0 .. 2 rad/s     extra 1st-order high-pass (0 = none)
``<t>.limit``      0.5 .. 10 m/s^2  input limit on the scaled specific force
``<t>.stiffening_excursion`` 0.01 .. 1 m  log scale; the start's ``inf`` (linear) enters at 1 m
``<r>.gain``       0.1 .. 1.0       rotational channels roll, pitch, yaw [-]
``<r>.hp_omega``   0.2 .. 5 rad/s
``<r>.hp_zeta``    0.5 .. 1.5
``<r>.hp_omega_b`` 0 .. 2 rad/s
``<r>.limit``      0.05 .. 1 rad/s  input limit on the scaled rate
``<r>.stiffening_excursion`` 0.005 .. 1 rad  log scale; the start's ``inf`` (linear) enters at 1 rad
``tilt.gain``      0 .. 1           tilt coordination [-]
``tilt.lp_omega``  0.3 .. 5 rad/s   its 2nd-order low-pass
``tilt.lp_zeta``   0.5 .. 1.5
``tilt.rate_limit`` 0.25 deg/s .. the pilot's canal threshold (2 deg/s for gum1973)
``tilt.angle_limit`` fixed          [rad]
``tilt.acceleration_limit`` 0.02 .. 2 rad/s^2  log scale; the start's ``inf`` (none) enters at 2
``tilt.pivot``     0 .. 1           the tilt's centre of rotation: platform centre (0) to head (1)
=================  ===============  ==========================================================

The tilt-rate constraint of the issue ("the tilt rate below the rotation threshold") is met by
construction: the tilt channel's rate limit is what bounds its rate, and its upper bound is the
smallest canal threshold of the pilot. Bounds or a fixed value above that threshold are an
:class:`~cueing.errors.InputError`, so no tuned filter tilts faster than that threshold. That
is a bound on the tilt's rate, not on what the canals make of it: a tilt that reverses at the
limit rate is felt briefly (the canal's response to a change of rate overshoots; a reversal at
2 deg/s is perceived at up to 2.8 deg/s), and the perception error's canal channels score it.
(The rotational channels' own rates are *intended* cues, judged by the perception error.)

The MPC washout's weights (:class:`~cueing.washout.mpc.MPCWeights`) form the second family, with
plain field names, searched on a log scale (they span orders of magnitude):

=====================  ===============  =====================================================
parameter              default bounds   note
=====================  ===============  =====================================================
``position``           10 .. 2000       washout pull on the translation [1/m^2]
``angle``              0.1 .. 50        on roll and pitch [1/rad^2]
``yaw``                1 .. 500         on yaw [1/rad^2]
``velocity``           1 .. 200         on the translational velocity [s^2/m^2]
``angular_velocity``   0.5 .. 50        on the Euler-angle rates [s^2/rad^2]
``effort``             0.005 .. 0.5     on the pose accelerations
``smoothness``         0.003 .. 0.3     on the jerk between blocks
``canal_roll`` ...     fixed            the nine channel weights (the scoring cost's unless
                                        given bounds)
=====================  ===============  =====================================================

Each default range is the default weight divided and multiplied by about ten. The MPC's tilt rate
is bounded by its own constraint (:data:`~cueing.washout.mpc.TILT_RATE_FRACTION` of the canal
threshold), whatever its weights.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cueing.errors import InputError
from cueing.perception import CHANNELS
from cueing.washout import ClassicalParams
from cueing.washout.mpc import MPCWeights

TRANSLATIONS = ("surge", "sway", "heave")
ROTATIONS = ("roll", "pitch", "yaw")

#: Smallest tilt rate limit a tune explores [rad/s].
_MIN_TILT_RATE = math.radians(0.25)


def _catalogue():
    """name -> (physical low, physical high, default bounds or None (fixed), unit)."""
    inf = math.inf
    cat = {}
    for ch in TRANSLATIONS + ROTATIONS:
        unit = "m/s^2" if ch in TRANSLATIONS else "rad/s"
        cat[f"{ch}.gain"] = (0.0, inf, (0.1, 1.0), "-")
        cat[f"{ch}.limit"] = (0.0, inf, (0.5, 10.0) if ch in TRANSLATIONS else (0.05, 1.0), unit)
        cat[f"{ch}.hp_omega"] = (0.0, inf, (0.2, 5.0), "rad/s")
        cat[f"{ch}.hp_zeta"] = (0.0, inf, (0.5, 1.5), "-")
        cat[f"{ch}.hp_omega_b"] = (0.0, inf, (0.0, 2.0), "rad/s")
        # Searched on a log scale; the start's inf (linear) enters at the upper bound.
        cat[f"{ch}.stiffening_excursion"] = (0.0, inf, (0.01, 1.0) if ch in TRANSLATIONS else (0.005, 1.0),
                                             "m" if ch in TRANSLATIONS else "rad")
    cat["tilt.gain"] = (0.0, inf, (0.0, 1.0), "-")
    cat["tilt.lp_omega"] = (0.0, inf, (0.3, 5.0), "rad/s")
    cat["tilt.lp_zeta"] = (0.0, inf, (0.5, 1.5), "-")
    cat["tilt.rate_limit"] = (0.0, inf, (_MIN_TILT_RATE, None), "rad/s")  # upper: canal threshold
    cat["tilt.angle_limit"] = (0.0, math.pi / 2, None, "rad")
    cat["tilt.acceleration_limit"] = (0.0, inf, (0.02, 2.0), "rad/s^2")  # searched on a log scale
    cat["tilt.pivot"] = (0.0, 1.0, (0.0, 1.0), "-")
    return cat


def _mpc_catalogue():
    """MPCWeights field -> (physical low, physical high, default bounds or None (fixed), unit)."""
    inf = math.inf
    cat = {name: (0.0, inf, None, "-") for name in CHANNELS}
    cat.update({"position": (0.0, inf, (10.0, 2000.0), "1/m^2"), "angle": (0.0, inf, (0.1, 50.0), "1/rad^2"),
                "yaw": (0.0, inf, (1.0, 500.0), "1/rad^2"), "velocity": (0.0, inf, (1.0, 200.0), "s^2/m^2"),
                "angular_velocity": (0.0, inf, (0.5, 50.0), "s^2/rad^2"),
                "effort": (0.0, inf, (0.005, 0.5), "s^4/m^2"), "smoothness": (0.0, inf, (0.003, 0.3), "s^6/m^2")})
    return cat


CATALOGUE = _catalogue()
#: Every parameter name, in the order of the search vector.
NAMES = tuple(CATALOGUE)
#: The MPC weights' catalogue and names (the second family).
MPC_CATALOGUE = _mpc_catalogue()
MPC_NAMES = tuple(MPC_CATALOGUE)


@dataclass(frozen=True)
class Family:
    """The parameters of one washout filter as a tune sees them.

    Attributes
    ----------
    name : str
        ``"classical"`` or ``"mpc"`` (what ``cueing tune --filter`` takes).
    params_type : type
        :class:`~cueing.washout.ClassicalParams` or :class:`~cueing.washout.mpc.MPCWeights`.
    catalogue : dict
        ``name -> (physical low, physical high, default bounds or None, unit)``.
    strict : frozenset
        Names that must be strictly positive.
    log_scaled : frozenset
        Names searched on a log scale (their bounds must be positive).
    """

    name: str
    params_type: type
    catalogue: dict
    strict: frozenset
    log_scaled: frozenset

    @property
    def names(self) -> tuple:
        return tuple(self.catalogue)


CLASSICAL = Family("classical", ClassicalParams, CATALOGUE,
                   frozenset(n for n in NAMES if n.split(".")[1] in ("limit", "hp_omega", "hp_zeta", "lp_omega",
                                                                      "lp_zeta", "rate_limit", "angle_limit",
                                                                      "acceleration_limit",
                                                                      "stiffening_excursion")),
                   frozenset({"tilt.acceleration_limit", *(f"{c}.stiffening_excursion" for c in TRANSLATIONS + ROTATIONS)}))
MPC = Family("mpc", MPCWeights, MPC_CATALOGUE, frozenset(), frozenset(MPC_NAMES))
FAMILIES = {f.name: f for f in (CLASSICAL, MPC)}


def family_of(params) -> Family:
    """The family of a parameter set (by its type)."""
    for family in FAMILIES.values():
        if isinstance(params, family.params_type):
            return family
    raise InputError(f"start: expected ClassicalParams or MPCWeights, got {type(params).__name__}")


def family_named(name: str) -> Family:
    """The family of ``cueing tune --filter NAME``."""
    if name not in FAMILIES:
        raise InputError(f"filter: expected one of {', '.join(FAMILIES)}, got {name!r}")
    return FAMILIES[name]


def _check_name(name, what: str, family: Family = CLASSICAL) -> str:
    if name not in family.catalogue:
        raise InputError(f"{what}: unknown parameter {name!r} of the {family.name} washout; expected one of "
                         f"{', '.join(family.names)}")
    return name


#: Parameters whose ``inf`` means "no such limit": a value they may be fixed at (never a bound).
UNLIMITED_AT_INF = frozenset({"tilt.acceleration_limit",
                              *(f"{c}.stiffening_excursion" for c in TRANSLATIONS + ROTATIONS)})


def _physical(name: str, value, what: str, family: Family = CLASSICAL, unlimited: bool = False) -> float:
    """``value`` checked against ``name``'s physical range; ``unlimited``: ``inf`` is accepted for
    the parameters of :data:`UNLIMITED_AT_INF` (a fixed value, never a bound)."""
    lo, hi, _, unit = family.catalogue[name]
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{what} {name}: expected a number [{unit}], got {value!r}") from None
    if unlimited and v == math.inf and name in UNLIMITED_AT_INF:
        return v
    strict = name in family.strict
    if not math.isfinite(v) or v < lo or (strict and v == lo) or v > hi or (name == "tilt.angle_limit" and v >= hi):
        upper = "<" if name == "tilt.angle_limit" else "<="
        rng = f"{'>' if strict else '>='} {lo:g}" + ("" if hi == math.inf else f" and {upper} {hi:g}")
        raise InputError(f"{what} {name}: expected a finite value {rng} [{unit}], got {value!r}")
    return v


def fixable(name: str, value, tilt_rate_max: float, family: Family = CLASSICAL) -> bool:
    """Whether a tune takes ``value`` for ``name`` as a fixed one (``fixed=``, ``--fix``): inside
    its physical range (``inf`` where it means no limit) and, for the tilt rate limit, at most
    ``tilt_rate_max`` (the pilot's canal threshold), as :class:`ParameterSpace` checks them."""
    try:
        v = _physical(name, value, "fixed", family, unlimited=True)
    except InputError:
        return False
    return not (family is CLASSICAL and name == "tilt.rate_limit" and v > tilt_rate_max * (1 + 1e-12))


def get(params, name: str) -> float:
    """The value of parameter ``name`` in ``params`` (ClassicalParams or MPCWeights)."""
    if isinstance(params, MPCWeights):
        return float(getattr(params, name))
    channel, field = name.split(".")
    return float(getattr(getattr(params, channel), field))


def with_values(params, values: dict):
    """``params`` with the named parameters replaced (one ``dataclasses.replace`` per channel)."""
    if isinstance(params, MPCWeights):
        return dataclasses.replace(params, **{name: float(v) for name, v in values.items()})
    by_channel: dict = {}
    for name, value in values.items():
        channel, field = name.split(".")
        by_channel.setdefault(channel, {})[field] = float(value)
    return dataclasses.replace(params, **{ch: dataclasses.replace(getattr(params, ch), **kw)
                                          for ch, kw in by_channel.items()})


class ParameterSpace:
    """Which washout parameters a tune searches, within which bounds; the rest are fixed.

    Parameters
    ----------
    bounds : dict, optional
        ``{name: (lower, upper)}`` overriding the default bounds; naming a parameter that is fixed
        by default (``tilt.angle_limit``) makes it free.
    fixed : dict, optional
        ``{name: value}``: parameters held at a value (SI units), whatever their default bounds.
    start : ClassicalParams or MPCWeights, optional
        Where the search starts and what the fixed-by-default parameters are taken from (default
        ``ClassicalParams()``); its type is the :class:`Family` searched. The start is also the
        first member of the initial population (projected into the bounds).
    tilt_rate_max : float, optional
        Largest tilt rate [rad/s] a tuned classical filter may command: the pilot's smallest canal
        threshold (see :meth:`for_pilot`). Default 2 deg/s (gum1973). (The MPC bounds its own.)

    Raises
    ------
    InputError
        An unknown name (the message lists the valid ones), a name both bounded and fixed, a lower
        bound above its upper bound, a bound or fixed value outside the parameter's physical range
        or a tilt rate limit above ``tilt_rate_max``.
    """

    def __init__(self, bounds: dict | None = None, fixed: dict | None = None, start: ClassicalParams | None = None,
                 tilt_rate_max: float = math.radians(2.0)):
        start = ClassicalParams() if start is None else start
        self.family = family = family_of(start)
        catalogue = family.catalogue
        bounds = dict(bounds or {})
        fixed = dict(fixed or {})
        for name in bounds:
            _check_name(name, "bounds", family)
        for name in fixed:
            _check_name(name, "fixed", family)
        both = sorted(set(bounds) & set(fixed))
        if both:
            raise InputError(f"fixed: {both[0]} is also given bounds; give it either a value or bounds")
        self.tilt_rate_max = float(tilt_rate_max)
        free_bounds = {}
        for name, (lo_phys, hi_phys, default, unit) in catalogue.items():
            if name in fixed:
                continue
            if name in bounds:
                pair = bounds[name]
                try:
                    lo, hi = pair
                except (TypeError, ValueError):
                    raise InputError(f"bounds {name}: expected (lower, upper), got {pair!r}") from None
            elif default is not None:
                lo, hi = default
                if name == "tilt.rate_limit":
                    hi = self.tilt_rate_max
            else:
                continue
            lo, hi = _physical(name, lo, "bounds", family), _physical(name, hi, "bounds", family)
            if lo > hi:
                raise InputError(f"bounds {name}: lower bound {lo:g} is above the upper bound {hi:g} [{unit}]; "
                                 "no parameter set lies inside")
            if name in family.log_scaled and lo <= 0:
                raise InputError(f"bounds {name}: expected a lower bound > 0 (searched on a log scale), got "
                                 f"{lo:g} [{unit}]; fix it at 0 instead to switch the term off")
            free_bounds[name] = (lo, hi)
        for name, value in fixed.items():
            fixed[name] = _physical(name, value, "fixed", family, unlimited=True)
        if family is CLASSICAL:
            rate = fixed.get("tilt.rate_limit",
                             free_bounds.get("tilt.rate_limit", (0, get(start, "tilt.rate_limit")))[1])
            if rate > self.tilt_rate_max * (1 + 1e-12):
                raise InputError(f"tilt.rate_limit: expected at most the pilot's rotation threshold "
                                 f"{math.degrees(self.tilt_rate_max):.3g} deg/s ({self.tilt_rate_max:.6g} rad/s), "
                                 f"got {rate:.6g} rad/s; a faster tilt is felt as rotation")
        # Order free names as the catalogue does, so the search vector is stable.
        self.free = tuple(n for n in family.names if n in free_bounds)
        if not self.free:
            raise InputError("bounds, fixed: every parameter is fixed; nothing to tune")
        self.lower = np.array([free_bounds[n][0] for n in self.free])
        self.upper = np.array([free_bounds[n][1] for n in self.free])
        self.fixed = fixed
        try:
            self.start = with_values(start, fixed)
        except InputError as error:
            raise InputError(f"fixed: {error}") from None
        self._log = np.array([n in family.log_scaled for n in self.free], dtype=bool)
        # The bounds on the search's scale (log10 for the log-scaled parameters).
        self._search_lower, self._search_upper = self._to_search(self.lower), self._to_search(self.upper)
        # The fixed-by-default tilt rate (when it is neither bounded nor fixed) must obey the constraint.
        if family is CLASSICAL and "tilt.rate_limit" not in self.free and "tilt.rate_limit" not in fixed:
            self.start = with_values(self.start, {"tilt.rate_limit": min(get(start, "tilt.rate_limit"),
                                                                         self.tilt_rate_max)})

    @classmethod
    def for_pilot(cls, pilot, **kwargs) -> "ParameterSpace":
        """A space whose tilt rate limit stays below ``pilot``'s smallest canal threshold."""
        th = min(min(pilot.thresholds[f"canal_{a}"]) for a in ("roll", "pitch"))
        return cls(tilt_rate_max=th, **kwargs)

    # ------------------------------------------------------------------ vectors and params
    @property
    def dimension(self) -> int:
        return len(self.free)

    def params(self, x):
        """The washout parameters of the search vector ``x`` (free values in :attr:`free` order)."""
        x = np.asarray(x, dtype=float)
        return with_values(self.start, dict(zip(self.free, x.tolist())))

    def vector(self, params) -> np.ndarray:
        return np.array([get(params, n) for n in self.free])

    def x0(self) -> np.ndarray:
        """The start parameters projected into the bounds."""
        return np.clip(self.vector(self.start), self.lower, self.upper)

    def conservative(self) -> np.ndarray:
        """The parameter set inside the bounds that moves the platform least.

        Gains and input limits at their lower bounds; high-pass break frequencies and dampings at
        their upper bounds (less travel for the same input: a sustained step asks
        f / hp_omega^2 and washes out faster with ``hp_omega_b``); the tilt channel at its smallest
        gain, slowest low-pass, rate and acceleration limits, its smallest angle limit and its pivot
        at the platform's centre (no translation for the tilt). A maneuver this set
        cannot keep inside the envelope is taken as one that no set within the bounds can (the
        washout's travel is monotone in each of these parameters for the step-like inputs that
        exhaust an envelope; a proof for every input it is not). For the MPC: the washout weights
        at their upper bounds, the channel weights at their lower ones (the MPC's constraints keep
        it inside whatever its weights).
        """
        out = []
        for name, lo, hi in zip(self.free, self.lower, self.upper):
            if self.family is MPC:
                out.append(lo if name in CHANNELS else hi)
                continue
            field = name.split(".")[1]
            if field in ("hp_omega", "hp_zeta", "hp_omega_b"):
                out.append(hi)
            elif name in ("tilt.lp_zeta",):
                out.append(hi)
            else:  # gains, limits, lp_omega, rate, acceleration and angle limits, the tilt's pivot
                out.append(lo)
        return np.array(out)

    def _to_search(self, x) -> np.ndarray:
        """``x`` on the search's scale: log10 for the log-scaled parameters (which are positive)."""
        x = np.asarray(x, dtype=float)
        return np.where(self._log, np.log10(np.where(self._log, x, 1.0)), x)

    def unit(self, x) -> np.ndarray:
        """``x`` scaled to the unit cube (fixed-width parameters map to 0; log-scaled ones by log10)."""
        lower, span = self._search_lower, self._search_upper - self._search_lower
        return np.where(span > 0, (self._to_search(x) - lower) / np.where(span > 0, span, 1.0), 0.0)

    def scale(self, u) -> np.ndarray:
        """The inverse of :meth:`unit`."""
        s = self._search_lower + np.asarray(u, dtype=float) * (self._search_upper - self._search_lower)
        return np.where(self._log, 10.0 ** np.where(self._log, s, 0.0), s)

    def as_dict(self) -> dict:
        return {"filter": self.family.name,
                "free": {n: [float(lo), float(hi)] for n, lo, hi in zip(self.free, self.lower, self.upper)},
                "fixed": {n: float(v) for n, v in sorted(self.fixed.items())},
                "tilt_rate_max": self.tilt_rate_max, "start": self.start.to_dict()}

    def at_bounds(self, x, rtol: float = 0.01) -> dict:
        """``{name: "lower" | "upper"}`` for the free parameters of ``x`` within ``rtol`` of the span
        of a bound (the span on the search's scale: log10 for log-scaled parameters)."""
        out = {}
        for name, u, lo, hi in zip(self.free, self.unit(x), self.lower, self.upper):
            if hi > lo and u <= rtol:
                out[name] = "lower"
            elif hi > lo and u >= 1 - rtol:
                out[name] = "upper"
        return out
