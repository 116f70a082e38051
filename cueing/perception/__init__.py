"""Human sensor models of Gum 1973: semicircular canal, otolith, neck muscle spindle, seat pressure,
and the whole pilot built from them."""

from cueing.perception.canal import CanalParams, CanalResponse, SemicircularCanal
from cueing.perception.head_model import HeadBlocks
from cueing.perception.neck import NeckMuscleSpindle, NeckParams, NeckResponse
from cueing.perception.otolith import Otolith, OtolithParams, OtolithResponse
from cueing.perception.pilot import CHANNELS, MOTION_INPUTS, REST, UNITS, Perception, Pilot, PilotParams
from cueing.perception.presets import GUM1973, PRESETS, REID_NAHON
from cueing.perception.seat_pressure import SeatPressure, SeatPressureParams, SeatPressureResponse

__all__ = [
    "CHANNELS", "GUM1973", "MOTION_INPUTS", "PRESETS", "REID_NAHON", "REST", "UNITS",
    "CanalParams", "CanalResponse", "HeadBlocks", "NeckMuscleSpindle", "NeckParams", "NeckResponse",
    "Otolith", "OtolithParams", "OtolithResponse", "Perception", "Pilot", "PilotParams",
    "SeatPressure", "SeatPressureParams", "SeatPressureResponse", "SemicircularCanal",
]
