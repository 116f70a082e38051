"""Perception error: what the pilot feels in the simulator against what they would feel in the vehicle."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from cueing import toml_io, validation
from cueing.errors import InputError
from cueing.perception import CHANNELS, Perception, Pilot


@dataclass(frozen=True)
class CostWeights(toml_io.TomlParams):
    """Weight of each perceived channel in the total cost [-] (default 1 each; 0 ignores a channel)."""

    canal_roll: float = 1.0
    canal_pitch: float = 1.0
    canal_yaw: float = 1.0
    otolith_x: float = 1.0
    otolith_y: float = 1.0
    otolith_z: float = 1.0
    neck: float = 1.0
    seat_left: float = 1.0
    seat_right: float = 1.0

    def __post_init__(self):
        for f in fields(self):
            validation.positive(getattr(self, f.name), f.name, allow_zero=True)

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in CHANNELS])



@dataclass(frozen=True)
class ChannelCost:
    """Figures of one channel; errors in units of the channel's threshold.

    Attributes
    ----------
    name, unit : str
    threshold : float
        The threshold that one error unit stands for (the positive, i.e. more sensitive, side), in
        ``unit``.
    rms, peak : float
        RMS and peak of (simulator - vehicle) / threshold [-].
    false_cue_fraction : float
        Fraction of the time the simulator cue is above threshold while the vehicle's is absent
        or in the opposite direction.
    missing_cue_fraction : float
        Fraction of the time the vehicle cue is above threshold and the simulator's is not.
    weight, contribution : float
        The weight and weight * mean square error, this channel's term of the total (the terms add up to it).
    """

    name: str
    unit: str
    threshold: float
    rms: float
    peak: float
    false_cue_fraction: float
    missing_cue_fraction: float
    weight: float
    contribution: float


@dataclass(frozen=True)
class CostReport:
    """Total and per-channel perception error of one run."""

    total: float
    channels: dict

    def table(self) -> str:
        """A fixed-width table, one channel a line; its last column, ``of total``, is each channel's term
        of the total (weight x mean square; not a fraction: the terms add up to the total)."""
        lines = [f"{'channel':<11} {'rms':>8} {'peak':>8} {'false %':>8} {'missing %':>9} {'of total':>10}",
                 "-" * 59]
        for c in self.channels.values():
            lines.append(f"{c.name:<11} {c.rms:8.3f} {c.peak:8.2f} {100 * c.false_cue_fraction:8.1f} "
                         f"{100 * c.missing_cue_fraction:9.1f} {c.contribution:10.4g}")
        lines.append(f"{'total':<11} {'':>8} {'':>8} {'':>8} {'':>9} {self.total:10.4g}")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {"total": self.total, "channels": {k: vars(v) for k, v in self.channels.items()}}


class PerceptionError:
    """Compare two perceptions channel by channel, in threshold units.

    Parameters
    ----------
    pilot : Pilot, optional
        The pilot model whose thresholds scale the errors (default ``Pilot()``).
    weights : CostWeights, optional

    Notes
    -----
    Per channel c with threshold th_c, e_c(t) = (p_sim(t) - p_veh(t)) / th_c on the perceived
    (delayed, thresholded) signals; the total is sum_c w_c mean_t(e_c^2). A simulator that
    reproduces the vehicle exactly costs zero, and so does any motion that stays below every
    threshold in both (the dead zones pass nothing). Cues are judged on the change from sitting
    still (``Perception.rest``).
    """

    def __init__(self, pilot: Pilot | None = None, weights: CostWeights | None = None):
        self.pilot = Pilot() if pilot is None else pilot
        if not isinstance(self.pilot, Pilot):
            raise InputError(f"pilot: expected Pilot or None, got {type(self.pilot).__name__}")
        self.weights = CostWeights() if weights is None else weights
        if not isinstance(self.weights, CostWeights):
            raise InputError(f"weights: expected CostWeights, got {type(self.weights).__name__}")
        self._w = self.weights.as_array()
        self._th = np.array([self.pilot.thresholds[name][0] for name in CHANNELS])
        if (self._th <= 0).any():
            name = CHANNELS[int(np.argmax(self._th <= 0))]
            raise InputError(f"pilot: channel {name} has a zero threshold; the error has no unit to be measured in")

    def __call__(self, vehicle: Perception, simulator: Perception) -> CostReport:
        """Cost of ``simulator`` against ``vehicle`` (same time base)."""
        for name, p in (("vehicle", vehicle), ("simulator", simulator)):
            if not isinstance(p, Perception):
                raise InputError(f"{name}: expected Perception, got {type(p).__name__}")
            # The errors are in this pilot's thresholds: another pilot's perception (another model
            # or preset) would be scored silently in the wrong units (3.4x on a reid-nahon pair).
            if p.origin is not None and p.origin[0] != self.pilot.params:
                raise InputError(f"{name}: expected a perception by this cost's pilot (its thresholds are the "
                                 f"errors' units), got one by a pilot with other parameters")
        if vehicle.t.shape != simulator.t.shape or not np.allclose(vehicle.t, simulator.t, rtol=0, atol=1e-9):
            raise InputError("simulator: expected the vehicle's time base; resample explicitly")
        rest = np.array([vehicle.rest[name] for name in CHANNELS])
        veh = vehicle.perceived - rest
        sim = simulator.perceived - rest
        e = (sim - veh) / self._th
        mean_square = np.mean(e**2, axis=0)
        peak = np.max(np.abs(e), axis=0)
        sim_on, veh_on = sim != 0.0, veh != 0.0
        false = np.mean(sim_on & (sim * veh <= 0.0), axis=0)
        missing = np.mean(veh_on & ~sim_on, axis=0)
        contributions = self._w * mean_square
        channels = {
            name: ChannelCost(name=name, unit=vehicle.units[name], threshold=float(self._th[i]),
                              rms=float(np.sqrt(mean_square[i])), peak=float(peak[i]),
                              false_cue_fraction=float(false[i]), missing_cue_fraction=float(missing[i]),
                              weight=float(self._w[i]), contribution=float(contributions[i]))
            for i, name in enumerate(CHANNELS)
        }
        return CostReport(total=float(contributions.sum()), channels=channels)
