"""Error hierarchy of the toolkit.

Every error the toolkit raises on purpose derives from :class:`CueingError`, so a caller can
catch the toolkit's errors apart from programming errors. Messages name the argument, what was
expected and what came, e.g. ``"specific_force: expected shape (T, 3), got (100, 2)"``.

:class:`InputError` and :class:`SolverError` also derive from their twins in
:mod:`platforms.errors`, so one ``except`` catches bad input from both packages.
"""

from platforms import errors as _platform_errors


class CueingError(Exception):
    """Base class of every error raised on purpose by ``cueing``."""


class InputError(CueingError, _platform_errors.InputError):
    """A user-supplied argument, file or parameter is malformed or out of its physical range."""


class SolverError(CueingError, _platform_errors.SolverError):
    """A numerical solver did not reach a usable answer (and said so instead of returning garbage)."""


#: Every error either package raises on purpose; what the CLI reports without a traceback.
ToolkitError = (CueingError, _platform_errors.PlatformError)
