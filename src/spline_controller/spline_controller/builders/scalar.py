"""Builder of the scalar tracking controller of Chapters 1 and 2 (``scalar_tracking``)."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from spline_msgs_py.description import PlantDescription
from spline_msgs_py.scenario import check_keys, number, section

from ..config import BuildContext
from ..controllers import ScalarTrackingController
from ..errors import ControllerConfigError
from .common import build_approximator

__all__ = ["build_scalar_tracking"]


def build_scalar_tracking(params: Mapping[str, Any], plant: PlantDescription, ctx: BuildContext, field: str):
    """:class:`ScalarTrackingController` (Ch 1-2) from ``controller.params``."""
    check_keys(params, {"lam", "f_hat", "g_hat", "adapt"}, field)
    lam = number(section(params, "lam", field), f"{field}.lam", positive=True)
    f_hat = build_approximator(params.get("f_hat", 0.0), f"{field}.f_hat", plant, "drift")
    g_hat = build_approximator(params.get("g_hat", 1.0), f"{field}.g_hat", plant, "gain")
    adapt = params.get("adapt", True)
    if not isinstance(adapt, bool):
        raise ControllerConfigError(f"{field}.adapt", f"expected true or false, got {adapt!r}")
    try:
        return ScalarTrackingController(lam, f_hat, g_hat, adapt=adapt)
    except ValueError as exc:
        raise ControllerConfigError(field, str(exc)) from None
