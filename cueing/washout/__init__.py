"""Washout filters: the classical (Reid & Nahon) filter, the safety limiter every filter ends in.

The washout protocol: ``reset()``, ``step(t, specific_force, angular_velocity,
angular_acceleration=None) -> command`` for the real-time loop and ``run(motion) -> PoseTrajectory``
for whole maneuvers, with the same answer.
"""

from cueing.washout.classical import (ClassicalParams, ClassicalWashout, RotationalChannel, SeatCommand,
                                      TiltChannel, TranslationalChannel, WashoutCommand)
from cueing.washout.limiter import SafetyLimiter

__all__ = ["ClassicalParams", "ClassicalWashout", "RotationalChannel", "SafetyLimiter", "SeatCommand",
           "TiltChannel", "TranslationalChannel", "WashoutCommand"]
