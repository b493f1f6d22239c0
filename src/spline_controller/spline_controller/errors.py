"""Exceptions of ``spline_controller``: one root, :class:`ControllerError`, with specific subclasses."""

from __future__ import annotations

from spline_msgs_py.scenario import ScenarioError

__all__ = ["ControllerError", "ControllerConfigError", "NominalModelError"]


class ControllerError(Exception):
    """Root of every exception raised by ``spline_controller``."""


class ControllerConfigError(ControllerError, ScenarioError):
    """A ``controller`` or ``reference`` section is invalid; the message starts with the field's
    path (also a :class:`~spline_msgs_py.scenario.ScenarioError`, hence a ``ValueError``)."""


class NominalModelError(ControllerConfigError):
    """The plant's description lacks what the configured controller needs of its nominal model."""
