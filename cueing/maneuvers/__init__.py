"""The maneuver library: named motions at the pilot's head, ready for perception and washout.

Two families:

- ``seed-*``: the seed report's test inputs (Gum 1973, Section III), :mod:`cueing.maneuvers.seed`;
- ``jsbsim-<aircraft>-*``: real flight data flown on demand in JSBSim (Cessna 172, Boeing 737,
  F-16), :mod:`cueing.maneuvers.flights`.

Usage::

    from cueing import maneuvers
    maneuvers.names()                          # sorted built-in names
    maneuvers.describe("jsbsim-f16-pull-up")   # Maneuver(name, description, source, duration_s)
    motion = maneuvers.load("jsbsim-f16-pull-up")
    motion = maneuvers.load("flight-test.csv")  # a motion CSV log, see cueing.io

Built-in maneuvers are generated once per process and cached (a JSBSim flight takes about
0.05-0.2 s); :class:`~cueing.motion.HeadMotion` arrays are read-only, so sharing is safe.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from cueing.errors import InputError
from cueing.maneuvers import flights, seed
from cueing.motion import HeadMotion


@dataclass(frozen=True)
class Maneuver:
    """One entry of the library.

    Parameters
    ----------
    name : str
        Registry name.
    description : str
        One line: what the input is and what it excites.
    source : str
        Where it comes from (seed figure, or JSBSim aircraft model).
    duration_s : float
        Length [s] (first to last sample).
    build : callable
        ``build() -> HeadMotion``; use :func:`load`, which caches.
    """

    name: str
    description: str
    source: str
    duration_s: float
    build: Callable[[], HeadMotion]


def _seed_entry(name, function, description, figure) -> Maneuver:
    import inspect
    duration = inspect.signature(function).parameters["duration_s"].default
    return Maneuver(name, description, f"Gum 1973 {figure}, cueing.seed_report amplitudes", float(duration), function)


def _flight_entry(flight: flights.Flight) -> Maneuver:
    def build() -> HeadMotion:
        return flights.fly(flight).motion
    return Maneuver(flight.name, flight.description, f"JSBSim {flights.jsbsim_version()} '{flight.condition.aircraft}' model",
                    float(flight.duration_s), build)


_REGISTRY: dict[str, Maneuver] = {
    **{entry[0]: _seed_entry(*entry) for entry in seed.MANEUVERS},
    **{f.name: _flight_entry(f) for f in flights.FLIGHTS},
}


def names() -> list[str]:
    """Sorted names of the built-in maneuvers."""
    return sorted(_REGISTRY)


def registry() -> dict[str, Maneuver]:
    """Every built-in maneuver by name, in :func:`names` order."""
    return {n: _REGISTRY[n] for n in names()}


def describe(name: str) -> Maneuver:
    """The registry entry of ``name`` (description, source, duration); InputError if unknown."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise InputError(f"name: expected one of {', '.join(names())}, got {name!r}") from None


@functools.lru_cache(maxsize=None)
def _built(name: str) -> HeadMotion:
    return _REGISTRY[name].build()


def load(name) -> HeadMotion:
    """The motion of a built-in maneuver, or of a motion CSV log.

    Parameters
    ----------
    name : str or os.PathLike
        A name from :func:`names`, or the path of a motion CSV file (:func:`cueing.io.read_motion`;
        read afresh on every call).

    Returns
    -------
    HeadMotion

    Raises
    ------
    InputError
        Neither a built-in name nor an existing file (the message lists the names), or a malformed
        file.
    SolverError
        JSBSim could not trim or fly the aircraft.
    """
    if isinstance(name, str) and name in _REGISTRY:
        return _built(name)
    if isinstance(name, (str, os.PathLike)):
        path = Path(os.fspath(name))
        if path.is_file() or path.suffix.lower() == ".csv":
            from cueing.io import read_motion
            return read_motion(path)
    raise InputError(f"name: expected a maneuver name ({', '.join(names())}) or the path of a motion "
                     f"CSV file, got {name!r}")


__all__ = ["Maneuver", "describe", "load", "names", "registry"]
