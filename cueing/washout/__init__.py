"""Washout filters: the classical (Reid & Nahon) filter, the model-predictive one, and the safety
limiter every filter ends in.

The washout protocol: ``reset()``, ``step(t, specific_force, angular_velocity,
angular_acceleration=None) -> command`` for the real-time loop and ``run(motion) -> PoseTrajectory``
for whole maneuvers, with the same answer.
"""

from cueing.washout.classical import (ClassicalParams, ClassicalWashout, RotationalChannel, SeatCommand,
                                      TiltChannel, TranslationalChannel, WashoutCommand)
from cueing.washout.limiter import SafetyLimiter
from cueing.washout.mpc import MPCStats, MPCWashout, MPCWeights
from cueing.washout.optimal import (NotCausalError, OptimalMotion, OptimalProblem, OptimalResult, optimal_after,
                                    optimal_motion)

__all__ = ["ClassicalParams", "ClassicalWashout", "MPCStats", "MPCWashout", "MPCWeights", "NotCausalError",
           "OptimalMotion", "OptimalProblem", "OptimalResult", "RotationalChannel", "SafetyLimiter", "SeatCommand",
           "optimal_after", "optimal_motion",
           "TiltChannel", "TranslationalChannel", "WashoutCommand"]
