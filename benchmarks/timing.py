"""Timing helpers shared by the benchmark modules (never used by tests)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Result:
    """One benchmark figure.

    Attributes
    ----------
    name : str
        What was measured, e.g. ``"Pilot.perceive 60 s @ 100 Hz"``.
    value : float
        The figure, in ``unit``.
    unit : str
        ``"ms"``, ``"us"``, ``"s"`` or a ratio.
    target : float or None
        The figure the issue asks for (same unit), or None.
    detail : str
        Anything else worth printing (percentiles, sizes).
    """

    name: str
    value: float
    unit: str
    target: float | None = None
    detail: str = ""

    @property
    def meets_target(self) -> bool | None:
        return None if self.target is None else bool(self.value <= self.target)


def durations_s(fn, repeat: int, warmup: int = 3) -> np.ndarray:
    """Wall-clock durations [s] of ``repeat`` calls of ``fn()`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeat)
    for i in range(repeat):
        start = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - start
    return out


def summary(durations: np.ndarray, scale: float) -> str:
    """``median / p99 / max`` of ``durations`` [s] multiplied by ``scale`` (1e3 for ms, 1e6 for us)."""
    d = np.asarray(durations) * scale
    return f"median {np.median(d):.3g}, p99 {np.percentile(d, 99):.3g}, max {d.max():.3g} (n={d.size})"
