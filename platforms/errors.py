"""Errors of the hardware side.

``platforms`` imports nothing from ``cueing``, so it keeps its own small hierarchy;
``cueing.errors`` derives its :class:`~cueing.errors.InputError` and
:class:`~cueing.errors.SolverError` from these, so ``except platforms.errors.InputError`` (or
plain ``ValueError``) catches bad input from either side.
"""


class PlatformError(Exception):
    """Base class of every error raised on purpose by ``platforms``."""


class InputError(PlatformError, ValueError):
    """A geometry, limit, pose or file is malformed or outside its physical range."""


class SolverError(PlatformError, RuntimeError):
    """An iterative solver (e.g. forward kinematics) did not converge; nothing unconverged is returned."""
