"""Builders that turn typed scenario sections into references and controllers.

Each builder reads its own part of the file (``controller.params`` or the ``reference``
section), names the field of any error, and returns a pure-numerics object. A controller
builder is given the plant's description (:class:`spline_msgs_py.description.PlantDescription`):
the names, units and nominal data of the plant, never the simulator's model. The tables below
list every type; a new controller family adds its builder module and one row.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from spline_msgs_py.description import PlantDescription

from ..config import BuildContext, ControllerConfig, ReferenceConfig
from ..errors import ControllerConfigError
from .aircraft import build_aircraft_jet_inverse, build_aircraft_reference_model
from .common import build_approximator, build_basis
from .references import build_constant, build_sinusoids, build_smooth_steps
from .scalar import build_scalar_tracking
from .slosh import build_gimbal_adaptive, build_seed_siso, build_siso_adaptive, build_tilt_free_reference

__all__ = ["build_basis", "build_approximator", "build_reference", "build_controller",
           "CONTROLLER_BUILDERS", "REFERENCE_BUILDERS", "PLANT_REFERENCE_BUILDERS"]

#: ``reference.type`` -> builder(section, field).
REFERENCE_BUILDERS: dict[str, Callable[..., Any]] = {
    "sinusoids": build_sinusoids,
    "constant": build_constant,
    "smooth_steps": build_smooth_steps,
}

#: ``reference.type`` -> builder(section, plant description, dt, field): references that are
#: designed from the plant (a reference model sampled at the plant's period ``dt``).
PLANT_REFERENCE_BUILDERS: dict[str, Callable[..., Any]] = {
    "aircraft_reference_model": build_aircraft_reference_model,
    "slosh_tilt_free": build_tilt_free_reference,
}

#: ``controller.type`` -> builder(params, plant description, context, field).
CONTROLLER_BUILDERS: dict[str, Callable[..., Any]] = {
    "scalar_tracking": build_scalar_tracking,
    "slosh_siso_adaptive": build_siso_adaptive,
    "slosh_gimbal_adaptive": build_gimbal_adaptive,
    "slosh_siso_seed": build_seed_siso,
    "aircraft_jet_inverse": build_aircraft_jet_inverse,
}


def build_reference(cfg: ReferenceConfig, plant: PlantDescription | None = None, dt: float | None = None):
    """The reference of a ``reference`` section (``reference.type`` picks the builder).

    ``plant`` (the plant's description) and ``dt`` (``timing.dt``) are needed by the types of
    :data:`PLANT_REFERENCE_BUILDERS` only.
    """
    if cfg.type in PLANT_REFERENCE_BUILDERS:
        if plant is None or dt is None:
            raise ControllerConfigError("reference.type", f"{cfg.type!r} is built from the plant's description and "
                                        "timing.dt; none given")
        return PLANT_REFERENCE_BUILDERS[cfg.type](dict(cfg.spec), plant, dt, "reference")
    try:
        builder = REFERENCE_BUILDERS[cfg.type]
    except KeyError:
        known = sorted(REFERENCE_BUILDERS) + sorted(PLANT_REFERENCE_BUILDERS)
        raise ControllerConfigError("reference.type", f"unknown {cfg.type!r}; known: {known}") from None
    return builder(dict(cfg.spec), "reference")


def build_controller(cfg: ControllerConfig, plant: PlantDescription, ctx: BuildContext | None = None):
    """The controller of a ``controller`` section for the described plant."""
    try:
        builder = CONTROLLER_BUILDERS[cfg.type]
    except KeyError:
        raise ControllerConfigError("controller.type", f"unknown {cfg.type!r}; known: {sorted(CONTROLLER_BUILDERS)}") from None
    return builder(dict(cfg.params), plant, ctx or BuildContext(), "controller.params")
