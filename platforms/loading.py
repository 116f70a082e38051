"""Platform definition files (TOML): built-in presets and a user's own files.

File format (version 1; SI units)::

    format = 1                                  # optional, must be 1
    name = "my-hexapod"
    description = "where the numbers come from" # optional
    axes = "x-forward-y-right-z-down"           # optional, this is the default (project axes)

    [geometry]
    base_joints = [[x, y, z], ...]              # (6, 3) [m], base frame
    platform_joints = [[x, y, z], ...]          # (6, 3) [m], platform frame
    neutral_position = [x, y, z]                # (3,) [m], platform origin at neutral, base frame

    [limits]
    leg_min = 1.045                             # [m]
    leg_max = 1.375                             # [m]
    leg_speed_max = 0.5                         # [m/s]
    leg_accel_max = 6.9                         # [m/s^2]

``axes`` may also be ``"x-forward-y-left-z-up"`` (the frame of much published hexapod code, z up
from the base joint plane): the vectors are then converted to project axes by a rotation of 180 deg
about x, ``(x, y, z) -> (x, -y, -z)``, in one place, :func:`_to_project_axes`. The built-in files
store their source tables verbatim in that frame. :func:`platform_to_toml` always writes project
axes.
"""

from __future__ import annotations

import math
import sys
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from platforms.errors import InputError
from platforms.stewart import StewartPlatform

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["load_platform", "platform_names", "platform_from_dict", "platform_to_dict",
           "platform_to_toml", "save_platform", "AXES"]

#: Frames a file may use for its vectors.
PROJECT_AXES = "x-forward-y-right-z-down"
SOURCE_Z_UP = "x-forward-y-left-z-up"
AXES = (PROJECT_AXES, SOURCE_Z_UP)

_FORMAT = 1
_TOP_KEYS = {"format", "name", "description", "axes", "geometry", "limits"}
_GEOMETRY = {"base_joints": (6, 3), "platform_joints": (6, 3), "neutral_position": (3,)}
_LIMITS = ("leg_min", "leg_max", "leg_speed_max", "leg_accel_max")
#: Bounds a platform file's limits must keep: beyond them the file is taken as a unit mistake
#: (millimetres for metres), not a platform; a hexapod's legs move at up to about 1 m/s and 1 g,
#: and no actuator extends to 3 times its retracted length. (Written programmatically, a
#: StewartPlatform takes any: tests switch a limit off with a large one.) Below the
#: PLAUSIBLE_LEAST_ bound a leg could not move a millimetre in a second: no motion platform, and a
#: limit of 1e-300 m/s made the limiter refuse the sample time instead.
PLAUSIBLE_LEG_SPEED = 10.0   # [m/s]
PLAUSIBLE_LEG_ACCEL = 100.0  # [m/s^2]
PLAUSIBLE_LEAST_LEG_SPEED = 1e-3  # [m/s]
PLAUSIBLE_LEAST_LEG_ACCEL = 1e-3  # [m/s^2]
PLAUSIBLE_EXTENSION = 3.0    # leg_max / leg_min
#: The longest leg and the farthest joint from the frames' origins [m] a file may give: the largest
#: hexapods have legs of a few metres; a file in millimetres reads 1000 times that (its legs
#: would be hundreds of metres, and every figure of a run on it absurd).
PLAUSIBLE_SIZE = 20.0


def _data_dir():
    return resources.files("platforms") / "data"


def platform_names() -> tuple[str, ...]:
    """Names of the built-in platform definitions (``platforms/data/*.toml``), sorted."""
    return tuple(sorted(p.name[:-len(".toml")] for p in _data_dir().iterdir() if p.name.endswith(".toml")))


def _to_project_axes(vectors: np.ndarray, axes: str) -> np.ndarray:
    """Vectors (..., 3) written in ``axes`` converted to project axes (x forward, y right, z down).

    The only place a frame conversion happens. ``"x-forward-y-left-z-up"`` -> project axes is a
    rotation of 180 deg about x: ``(x, y, z) -> (x, -y, -z)``. Applied alike to base joints,
    platform joints and the neutral position, it keeps the platform frame parallel to the base frame
    at neutral, so poses need no conversion.
    """
    if axes == PROJECT_AXES:
        return vectors
    if axes == SOURCE_Z_UP:
        return vectors * np.array([1.0, -1.0, -1.0])
    raise AssertionError(axes)  # unreachable: axes validated by the caller


def platform_from_dict(data: dict[str, Any], source: str = "<dict>") -> StewartPlatform:
    """A :class:`~platforms.stewart.StewartPlatform` from the parsed contents of a platform file.

    Parameters
    ----------
    data : dict
        The file's contents (see the module docstring for the layout).
    source : str
        What to call the data in error messages (the file's path).

    Raises
    ------
    InputError
        Naming ``source`` and the key: a missing or unknown key, a wrong shape, a non-numeric or
        out-of-range value.
    """
    def fail(key: str, msg: str):
        raise InputError(f"{source}: {key}: {msg}")

    if not isinstance(data, dict):
        fail("<top>", f"expected a table, got {type(data).__name__}")
    unknown = set(data) - _TOP_KEYS
    if unknown:
        fail(sorted(unknown)[0], f"unknown key (expected keys among {sorted(_TOP_KEYS)})")
    fmt = data.get("format", _FORMAT)
    if fmt != _FORMAT:
        fail("format", f"expected {_FORMAT}, got {fmt!r}")
    if "name" not in data:
        fail("name", "missing key")
    if not isinstance(data["name"], str) or not data["name"]:
        fail("name", f"expected a non-empty string, got {data['name']!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        fail("description", f"expected a string, got {description!r}")
    axes = data.get("axes", PROJECT_AXES)
    if axes not in AXES:
        fail("axes", f"expected one of {list(AXES)}, got {axes!r}")

    kwargs: dict[str, Any] = {"name": data["name"], "description": description}
    for section, keys in (("geometry", tuple(_GEOMETRY)), ("limits", _LIMITS)):
        table = data.get(section)
        if table is None:
            fail(section, "missing table")
        if not isinstance(table, dict):
            fail(section, f"expected a table, got {type(table).__name__}")
        unknown = set(table) - set(keys)
        if unknown:
            fail(f"{section}.{sorted(unknown)[0]}", f"unknown key (expected keys among {list(keys)})")
        for key in keys:
            if key not in table:
                fail(f"{section}.{key}", "missing key")
            value = table[key]
            if section == "geometry":
                shape = _GEOMETRY[key]
                odd = _not_a_number(value)
                if odd is not None:  # NumPy reads true as 1.0
                    fail(f"{section}.{key}", f"expected numbers in shape {shape}, got {odd!r} among them")
                try:
                    a = np.array(value, dtype=float)
                except (TypeError, ValueError, OverflowError):
                    fail(f"{section}.{key}", f"expected numbers in shape {shape}, got {value!r}")
                if a.shape != shape:
                    fail(f"{section}.{key}", f"expected shape {shape}, got {a.shape}")
                kwargs[key] = _to_project_axes(a, axes)
            else:
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    fail(f"{section}.{key}", f"expected a number, got {value!r}")
                if isinstance(value, int) and abs(value) > sys.float_info.max:  # TOML's integers have no bound
                    digits = math.floor(value.bit_length() * math.log10(2)) + 1
                    fail(f"{section}.{key}", f"expected a number a float holds, got an integer of about {digits} digits")
                kwargs[key] = float(value)
    implausible = _implausible_limit(kwargs)
    if implausible:
        fail(*implausible)
    try:
        return StewartPlatform(**kwargs)
    except InputError as exc:
        # The platform names the argument, the key's last component: named as the file has it.
        message = str(exc)
        key = message.split(":", 1)[0]
        section = "geometry" if key in _GEOMETRY else "limits" if key in _LIMITS else None
        message = message if section is None else f"{section}.{message}"
        raise InputError(f"{source}: {message}") from exc


def _not_a_number(value):
    """The first element of a (nested) list that is not an int or a float (a bool, a string, a
    table), None if there is none."""
    for v in value if isinstance(value, list) else [value]:
        odd = _not_a_number(v) if isinstance(v, list) else (
            v if isinstance(v, bool) or not isinstance(v, (int, float)) else None)
        if odd is not None:
            return odd
    return None


def _implausible_limit(limits: dict) -> tuple[str, str] | None:
    """(key, what is wrong) of the first limit or geometry beyond the PLAUSIBLE_ bounds, None if none is."""
    for key, bound, least, unit in (("leg_speed_max", PLAUSIBLE_LEG_SPEED, PLAUSIBLE_LEAST_LEG_SPEED, "m/s"),
                                    ("leg_accel_max", PLAUSIBLE_LEG_ACCEL, PLAUSIBLE_LEAST_LEG_ACCEL, "m/s^2")):
        if limits[key] > bound:
            return f"limits.{key}", f"expected at most {bound:g} {unit} (in metres, not millimetres), got {limits[key]:g}"
        if 0 < limits[key] < least:
            return f"limits.{key}", f"expected at least {least:g} {unit} (a motion platform's legs), got {limits[key]:g}"
    if limits["leg_min"] > 0 and limits["leg_max"] > PLAUSIBLE_EXTENSION * limits["leg_min"]:
        return "limits.leg_max", (f"expected at most {PLAUSIBLE_EXTENSION:g} times leg_min = {limits['leg_min']:g} m "
                                  f"(in metres, not millimetres), got {limits['leg_max']:g} m")
    if limits["leg_max"] > PLAUSIBLE_SIZE:
        return "limits.leg_max", (f"expected at most {PLAUSIBLE_SIZE:g} m (in metres, not millimetres), "
                                  f"got {limits['leg_max']:g}")
    for key in _GEOMETRY:
        far = float(np.abs(limits[key]).max())
        if far > PLAUSIBLE_SIZE:
            return f"geometry.{key}", (f"expected coordinates within {PLAUSIBLE_SIZE:g} m (in metres, not millimetres), "
                                       f"got {far:g}")
    return None


def _read(path: Path | Any, source: str) -> StewartPlatform:
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark (Windows editors) is skipped
    except OSError as exc:
        raise InputError(f"{source}: cannot read the file ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"{source}: expected UTF-8 text ({exc})") from exc
    try:
        data = tomllib.loads(text)
    except ValueError as exc:  # TOMLDecodeError, or an integer of more digits than Python converts (4300)
        raise InputError(f"{source}: not valid TOML ({exc})") from exc
    return platform_from_dict(data, source)


def load_platform(name_or_path: str | Path, argument: str = "name_or_path") -> StewartPlatform:
    """Load a platform definition: a built-in name or the path of a TOML file.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        A name from :func:`platform_names` (e.g. ``"hexapod-1.2m"``), or a path. A ``Path``, or a
        string containing a path separator or ending in ``.toml``, is taken as a path.
    argument : str
        The caller's name for it in the messages (``"platform"`` for a filter's argument).

    Returns
    -------
    StewartPlatform
        In project axes (x forward, y right, z down).

    Raises
    ------
    InputError
        An unknown name (listing the known ones), an unreadable or malformed file (naming the file
        and the key).
    """
    if isinstance(name_or_path, Path):
        return _read(name_or_path, str(name_or_path))
    if not isinstance(name_or_path, str):
        raise InputError(f"{argument}: expected a StewartPlatform, a platform name or a file path, got "
                         f"{type(name_or_path).__name__}")
    s = name_or_path
    if s.endswith(".toml") or "/" in s or "\\" in s:
        return _read(Path(s), s)
    names = platform_names()
    if s not in names:
        raise InputError(f"{argument}: expected a built-in platform {list(names)} or a .toml path, got {s!r}")
    return _read(_data_dir() / f"{s}.toml", f"{s} (platforms/data/{s}.toml)")


def platform_to_dict(platform: StewartPlatform) -> dict[str, Any]:
    """The file contents (a dict, project axes) of ``platform``; inverse of :func:`platform_from_dict`."""
    if not isinstance(platform, StewartPlatform):
        raise InputError(f"platform: expected a StewartPlatform, got {type(platform).__name__}")
    limits = {key: float(getattr(platform, key)) for key in _LIMITS}
    implausible = _implausible_limit({**limits, **{key: getattr(platform, key) for key in _GEOMETRY}})
    if implausible:  # a file load_platform would refuse (say a limit switched off with a large one)
        raise InputError(f"platform: {implausible[0]}: {implausible[1]}; a platform file takes no such value")
    return {
        "format": _FORMAT,
        "name": platform.name,
        "description": platform.description,
        "axes": PROJECT_AXES,
        "geometry": {key: np.asarray(getattr(platform, key)).tolist() for key in _GEOMETRY},
        "limits": limits,
    }


def platform_to_toml(platform: StewartPlatform) -> str:
    """TOML text of ``platform`` (project axes; floats written exactly, so it round-trips)."""
    import tomli_w

    return tomli_w.dumps(platform_to_dict(platform))


def save_platform(platform: StewartPlatform, path: str | Path) -> Path:
    """Write ``platform`` to ``path`` as TOML; returns the path."""
    path = Path(path)
    path.write_text(platform_to_toml(platform), encoding="utf-8")
    return path
