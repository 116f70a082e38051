"""The hardware side: Stewart hexapod kinematics and envelope, platform files, the sustained-force seat.

Imports nothing from ``cueing``.
"""

from platforms.errors import InputError, PlatformError, SolverError
from platforms.loading import (load_platform, platform_from_dict, platform_names, platform_to_dict,
                               platform_to_toml, save_platform)
from platforms.seat import (CHAMBER_NAMES, COMPARTMENT_IDS, ChamberTimeConstants, OperatingRange, SeatAllocation,
                            SeatParams, SeatResponse, SustainedForceSeat, orifice_mass_flow)
from platforms.stewart import (DOF_NAMES, VIOLATION_KINDS, EnvelopeReport, ExcursionLimits, StewartPlatform,
                               Violation, rotation_matrix)
from platforms.trajectory import POSE_NAMES, PoseTrajectory

__all__ = [
    "CHAMBER_NAMES", "COMPARTMENT_IDS", "DOF_NAMES", "POSE_NAMES", "VIOLATION_KINDS", "ChamberTimeConstants",
    "EnvelopeReport", "ExcursionLimits", "InputError", "OperatingRange", "PlatformError", "PoseTrajectory",
    "SeatAllocation", "SeatParams", "SeatResponse", "SolverError", "StewartPlatform", "SustainedForceSeat",
    "Violation", "load_platform", "orifice_mass_flow", "platform_from_dict", "platform_names", "platform_to_dict",
    "platform_to_toml", "rotation_matrix", "save_platform",
]
