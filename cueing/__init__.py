"""cueing: motion cueing for simulator motion platforms.

Human sensor models (Gum 1973) to judge what a pilot feels, washout filters to decide how a motion
platform spends its stroke, and the tools to score and tune them.
"""

from cueing.errors import CueingError, InputError, SolverError
from cueing.motion import STANDARD_GRAVITY, HeadMotion
from cueing.perception import Perception, Pilot, PilotParams

__version__ = "0.1.0"

__all__ = ["STANDARD_GRAVITY", "CueingError", "HeadMotion", "InputError", "Perception", "Pilot",
           "PilotParams", "SolverError", "__version__"]
