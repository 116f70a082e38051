"""Error hierarchy of the toolkit.

Every error the toolkit raises on purpose derives from :class:`CueingError`, so a caller can
catch the toolkit's errors apart from programming errors. Messages name the argument, what was
expected and what came, e.g. ``"specific_force: expected shape (T, 3), got (100, 2)"``.

``platforms`` imports nothing from ``cueing``, so the classes are defined in
:mod:`platforms.errors` and are the same objects here: ``except cueing.InputError`` catches bad
input from both packages, and so does plain ``ValueError``.

- ``CueingError``: base of all (``platforms.errors.PlatformError``).
- ``InputError(CueingError, ValueError)``: a user-supplied argument, file or parameter is
  malformed or out of its physical range.
- ``SolverError(CueingError, RuntimeError)``: a numerical solver did not reach a usable answer and
  said so instead of returning garbage.
"""

from platforms.errors import InputError, PlatformError as CueingError, SolverError

#: What the CLI reports without a traceback.
ToolkitError = CueingError

__all__ = ["CueingError", "InputError", "SolverError", "ToolkitError"]
