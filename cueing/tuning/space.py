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
``<r>.gain``       0.1 .. 1.0       rotational channels roll, pitch, yaw [-]
``<r>.hp_omega``   0.2 .. 5 rad/s
``<r>.hp_zeta``    0.5 .. 1.5
``<r>.hp_omega_b`` 0 .. 2 rad/s
``<r>.limit``      0.05 .. 1 rad/s  input limit on the scaled rate
``tilt.gain``      0 .. 1           tilt coordination [-]
``tilt.lp_omega``  0.3 .. 5 rad/s   its 2nd-order low-pass
``tilt.lp_zeta``   0.5 .. 1.5
``tilt.rate_limit`` 0.25 deg/s .. the pilot's canal threshold (2 deg/s for gum1973)
``tilt.angle_limit`` fixed          [rad]
=================  ===============  ==========================================================

The tilt-rate constraint of the issue ("the tilt rate below the rotation threshold") is met by
construction: the tilt channel's rate limit is what bounds its rate, and its upper bound is the
smallest canal threshold of the pilot. Bounds or a fixed value above that threshold are an
:class:`~cueing.errors.InputError`, so no tuned filter can tilt faster than the pilot can feel.
(The rotational channels' own rates are *intended* cues, judged by the perception error.)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cueing.errors import InputError
from cueing.washout import ClassicalParams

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
    cat["tilt.gain"] = (0.0, inf, (0.0, 1.0), "-")
    cat["tilt.lp_omega"] = (0.0, inf, (0.3, 5.0), "rad/s")
    cat["tilt.lp_zeta"] = (0.0, inf, (0.5, 1.5), "-")
    cat["tilt.rate_limit"] = (0.0, inf, (_MIN_TILT_RATE, None), "rad/s")  # upper: canal threshold
    cat["tilt.angle_limit"] = (0.0, math.pi / 2, None, "rad")
    return cat


CATALOGUE = _catalogue()
#: Every parameter name, in the order of the search vector.
NAMES = tuple(CATALOGUE)
#: Parameters that must be strictly positive (the others may be zero).
_STRICT = {n for n in NAMES if n.split(".")[1] in ("limit", "hp_omega", "hp_zeta", "lp_omega", "lp_zeta",
                                                     "rate_limit", "angle_limit")}


def _check_name(name, what: str) -> str:
    if name not in CATALOGUE:
        raise InputError(f"{what}: unknown parameter {name!r}; expected one of {', '.join(NAMES)}")
    return name


def _physical(name: str, value, what: str) -> float:
    lo, hi, _, unit = CATALOGUE[name]
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} {name}: expected a number [{unit}], got {value!r}") from None
    strict = name in _STRICT
    if not math.isfinite(v) or v < lo or (strict and v == lo) or v > hi or (name == "tilt.angle_limit" and v >= hi):
        rng = f"{'>' if strict else '>='} {lo:g}" + ("" if hi == math.inf else f" and < {hi:g}")
        raise InputError(f"{what} {name}: expected a finite value {rng} [{unit}], got {value!r}")
    return v


def get(params: ClassicalParams, name: str) -> float:
    channel, field = name.split(".")
    return float(getattr(getattr(params, channel), field))


def with_values(params: ClassicalParams, values: dict) -> ClassicalParams:
    """``params`` with the named parameters replaced (one ``dataclasses.replace`` per channel)."""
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
    start : ClassicalParams, optional
        Where the search starts and what the fixed-by-default parameters are taken from (default
        ``ClassicalParams()``). The start is also the first member of the initial population
        (projected into the bounds).
    tilt_rate_max : float, optional
        Largest tilt rate [rad/s] a tuned filter may command: the pilot's smallest canal threshold
        (see :meth:`for_pilot`). Default 2 deg/s (gum1973).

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
        if not isinstance(start, ClassicalParams):
            raise InputError(f"start: expected ClassicalParams, got {type(start).__name__}")
        bounds = dict(bounds or {})
        fixed = dict(fixed or {})
        for name in bounds:
            _check_name(name, "bounds")
        for name in fixed:
            _check_name(name, "fixed")
        both = sorted(set(bounds) & set(fixed))
        if both:
            raise InputError(f"fixed: {both[0]} is also given bounds; give it either a value or bounds")
        self.tilt_rate_max = float(tilt_rate_max)
        free_bounds = {}
        for name, (lo_phys, hi_phys, default, unit) in CATALOGUE.items():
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
            lo, hi = _physical(name, lo, "bounds"), _physical(name, hi, "bounds")
            if lo > hi:
                raise InputError(f"bounds {name}: lower bound {lo:g} is above the upper bound {hi:g} [{unit}]; "
                                 "no parameter set lies inside")
            free_bounds[name] = (lo, hi)
        for name, value in fixed.items():
            fixed[name] = _physical(name, value, "fixed")
        rate = fixed.get("tilt.rate_limit", free_bounds.get("tilt.rate_limit", (0, get(start, "tilt.rate_limit")))[1])
        if rate > self.tilt_rate_max * (1 + 1e-12):
            raise InputError(f"tilt.rate_limit: expected at most the pilot's rotation threshold "
                             f"{math.degrees(self.tilt_rate_max):.3g} deg/s ({self.tilt_rate_max:.6g} rad/s), got "
                             f"{rate:.6g} rad/s; a faster tilt is felt as rotation")
        # Order free names as NAMES does, so the search vector is stable.
        self.free = tuple(n for n in NAMES if n in free_bounds)
        if not self.free:
            raise InputError("bounds, fixed: every parameter is fixed; nothing to tune")
        self.lower = np.array([free_bounds[n][0] for n in self.free])
        self.upper = np.array([free_bounds[n][1] for n in self.free])
        self.fixed = fixed
        try:
            self.start = with_values(start, fixed)
        except InputError as error:
            raise InputError(f"fixed: {error}") from None
        # The fixed-by-default tilt rate (when it is neither bounded nor fixed) must obey the constraint.
        if "tilt.rate_limit" not in self.free and "tilt.rate_limit" not in fixed:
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

    def params(self, x) -> ClassicalParams:
        """The washout parameters of the search vector ``x`` (free values in :attr:`free` order)."""
        x = np.asarray(x, dtype=float)
        return with_values(self.start, dict(zip(self.free, x.tolist())))

    def vector(self, params: ClassicalParams) -> np.ndarray:
        return np.array([get(params, n) for n in self.free])

    def x0(self) -> np.ndarray:
        """The start parameters projected into the bounds."""
        return np.clip(self.vector(self.start), self.lower, self.upper)

    def conservative(self) -> np.ndarray:
        """The parameter set inside the bounds that moves the platform least.

        Gains and input limits at their lower bounds; high-pass break frequencies and dampings at
        their upper bounds (less travel for the same input: a sustained step asks
        f / hp_omega^2 and washes out faster with ``hp_omega_b``); the tilt channel at its smallest
        gain, slowest low-pass and rate limit and its smallest angle limit. A maneuver this set
        cannot keep inside the envelope is taken as one that no set within the bounds can (the
        washout's travel is monotone in each of these parameters for the step-like inputs that
        exhaust an envelope; a proof for every input it is not).
        """
        out = []
        for name, lo, hi in zip(self.free, self.lower, self.upper):
            field = name.split(".")[1]
            if field in ("hp_omega", "hp_zeta", "hp_omega_b"):
                out.append(hi)
            elif name in ("tilt.lp_zeta",):
                out.append(hi)
            else:  # gains, limits, lp_omega, rate_limit, angle_limit
                out.append(lo)
        return np.array(out)

    def unit(self, x) -> np.ndarray:
        """``x`` scaled to the unit cube (fixed-width parameters map to 0)."""
        span = self.upper - self.lower
        return np.where(span > 0, (np.asarray(x) - self.lower) / np.where(span > 0, span, 1.0), 0.0)

    def scale(self, u) -> np.ndarray:
        return self.lower + np.asarray(u) * (self.upper - self.lower)

    def as_dict(self) -> dict:
        return {"free": {n: [float(lo), float(hi)] for n, lo, hi in zip(self.free, self.lower, self.upper)},
                "fixed": {n: float(v) for n, v in sorted(self.fixed.items())},
                "tilt_rate_max": self.tilt_rate_max, "start": self.start.to_dict()}

    def at_bounds(self, x, rtol: float = 0.01) -> dict:
        """``{name: "lower" | "upper"}`` for the free parameters of ``x`` within ``rtol`` of the span of a bound."""
        out = {}
        for name, v, lo, hi in zip(self.free, np.asarray(x), self.lower, self.upper):
            span = hi - lo
            if span > 0 and v <= lo + rtol * span:
                out[name] = "lower"
            elif span > 0 and v >= hi - rtol * span:
                out[name] = "upper"
        return out
