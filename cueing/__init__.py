"""cueing: motion cueing for simulator motion platforms.

Human sensor models (Gum 1973) to judge what a pilot feels, washout filters to decide how a motion
platform spends its stroke, and the tools to score and tune them.

The names below are imported on first use (PEP 562): the sensor models import python-control,
SciPy's signal and statistics modules and matplotlib, 2 s of a command's start-up that ``cueing
--help`` does not need, and that a Ctrl-C during it turned into a traceback before the command's
own handling began.
"""

import importlib
import importlib.util

from cueing.errors import CueingError, InputError, SolverError

__version__ = "0.1.0"

#: Public name -> the module that defines it, imported when the name is first used.
_LAZY = {"STANDARD_GRAVITY": "cueing.motion", "HeadMotion": "cueing.motion", "Perception": "cueing.perception",
         "Pilot": "cueing.perception", "PilotParams": "cueing.perception"}

__all__ = ["STANDARD_GRAVITY", "CueingError", "HeadMotion", "InputError", "Perception", "Pilot",
           "PilotParams", "SolverError", "__version__"]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        # A submodule (``cueing.motion`` after ``import cueing``), as the eager imports made them.
        if not name.startswith("_") and importlib.util.find_spec(f"cueing.{name}") is not None:
            return importlib.import_module(f"cueing.{name}")
        raise AttributeError(f"module 'cueing' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once: later uses find it without this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
