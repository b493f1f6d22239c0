"""Exceptions of ``spline_plant``: one root, :class:`PlantError`, with specific subclasses."""

from __future__ import annotations

from spline_msgs_py.scenario import ScenarioError

__all__ = ["PlantError", "ModelError", "PlantConfigError"]


class PlantError(Exception):
    """Root of every exception raised by ``spline_plant``."""


class ModelError(PlantError, ValueError):
    """A plant model cannot be built or stepped with the given parameters or inputs
    (a ``ValueError`` too, so ``except ValueError`` catches it)."""


class PlantConfigError(PlantError, ScenarioError):
    """The scenario's ``plant`` section is invalid; the message starts with the field's path
    (also a :class:`~spline_msgs_py.scenario.ScenarioError`)."""
