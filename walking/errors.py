"""The project's error hierarchy."""

from __future__ import annotations


class WalkingError(Exception):
    """Root of every error this package raises on purpose."""


class ParameterError(WalkingError, ValueError):
    """A parameter value is outside its declared range or of the wrong type."""


class ModelError(WalkingError):
    """The robot model could not be loaded or is not what the controller expects."""


class QPError(WalkingError):
    """The whole-body QP produced no usable solution.

    Attributes:
        status: proxsuite's status name (or "NON_FINITE" for a NaN/inf solution).
    """

    def __init__(self, status: str, message: str = "") -> None:
        super().__init__(f"QP failed: {status}{': ' + message if message else ''}")
        self.status = status


class TaskError(WalkingError):
    """A task of one's own (walking.tasks.Task) returned rows the QP cannot take."""
