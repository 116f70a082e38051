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
