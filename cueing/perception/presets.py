"""Preset names shared by the sensor models and the pilot."""

from __future__ import annotations

from cueing.errors import InputError

#: Gum 1973, Section II: the seed report's values on every axis (the project's reference set).
GUM1973 = "gum1973"
#: The literature set used with Reid & Nahon washouts (literature.md section 2).
REID_NAHON = "reid-nahon"

PRESETS = (GUM1973, REID_NAHON)


def check(preset: str, available=PRESETS) -> str:
    """Return ``preset`` if it is one of ``available``, else InputError listing them."""
    if preset not in available:
        raise InputError(f"preset: expected one of {list(available)}, got {preset!r}")
    return preset


def resolve(params, preset, kind):
    """The parameters a sensor model is built with: ``params`` (a ``kind``), or ``kind.preset(preset)``,
    or the seed's values when neither is given; both given is an error."""
    if params is not None and preset is not None:
        raise InputError("params, preset: expected one of them, got both")
    if params is None:
        params = kind.preset(preset or GUM1973)
    if not isinstance(params, kind):
        raise InputError(f"params: expected {kind.__name__}, got {type(params).__name__}")
    return params
