"""Exception classes of granfault.

Every error the package raises on purpose derives from :class:`GranfaultError`. Bad arguments
are also ``ValueError`` or ``TypeError`` so generic code can catch them the usual way.
The native module raises the same classes (they are created here and handed to it).
"""

__all__ = [
    "GranfaultError", "InstabilityError", "Interrupted", "InvalidParameterError", "InvalidTypeError",
    "RunDirectoryError", "SnapshotError",
]


class GranfaultError(Exception):
    """Base class of every granfault error."""


class InvalidParameterError(GranfaultError, ValueError):
    """A parameter has a value the model cannot use; the message names it and the fix."""


class InvalidTypeError(GranfaultError, TypeError):
    """A parameter has the wrong type or array shape."""


class InstabilityError(GranfaultError, RuntimeError):
    """A run went unstable (non-finite values, excessive overlap, grain escaped, energy books off).

    Attributes ``step``, ``particle`` and ``reason`` (``"non-finite"``, ``"overlap"``,
    ``"escaped"``, or ``"energy"`` for the energy guard of :mod:`granfault.guard`) say where; the
    simulation object keeps the last good state (``restored_step``; None for the energy guard,
    which leaves the state at the step of detection) and everything recorded before the failure.
    """

    def __init__(self, message, step=None, particle=None, reason=None, restored_step=None):
        super().__init__(message)
        self.step = step
        self.particle = particle
        self.reason = reason
        self.restored_step = restored_step


class SnapshotError(GranfaultError, ValueError):
    """A snapshot is corrupted, truncated, or of an unknown format version."""


class RunDirectoryError(GranfaultError):
    """A run directory is damaged, incomplete or cannot be written; the message says what is
    missing, what is intact, and what to do."""


class Interrupted(GranfaultError, KeyboardInterrupt):
    """Ctrl-C during a run; the state is valid at the step where the run stopped."""
