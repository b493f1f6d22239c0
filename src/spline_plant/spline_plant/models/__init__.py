"""Plant models. ``make_model(name, **params)`` builds one by its scenario-facing name.

Every model family adds its factories to :data:`MODELS` below (scalar, aircraft, fuel slosh);
``make_model`` looks the name up there.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..engine import ControlAffinePlant
from .scalar import ScalarAffineParams, ScalarAffinePlant


def _scalar(**params: Any) -> ControlAffinePlant:
    return ScalarAffinePlant(ScalarAffineParams(**params))


MODELS: dict[str, Callable[..., ControlAffinePlant]] = {
    "scalar_affine": _scalar,
}


def make_model(name: str, **params: Any) -> ControlAffinePlant:
    """Build the model called ``name`` with keyword parameters (``ValueError`` naming it)."""
    try:
        factory = MODELS[name]
    except KeyError:
        raise ValueError(f"model: unknown model {name!r}; known: {sorted(MODELS)}") from None
    try:
        return factory(**params)
    except TypeError as exc:  # unknown keyword
        raise ValueError(f"model.params: {exc}") from None


__all__ = ["MODELS", "make_model", "ScalarAffinePlant", "ScalarAffineParams"]

# --- aircraft with synthetic jets (Sec 6.3.1, Ch 4) ---
from .aircraft import AIRCRAFT_A, AIRCRAFT_B, AircraftLinear, AircraftLinearParams, make_aircraft_linear  # noqa: E402
from .synthetic_jet import JetFlag, SyntheticJet, SyntheticJetParams  # noqa: E402

MODELS["aircraft_linear"] = make_aircraft_linear
__all__ += [
    "AIRCRAFT_A", "AIRCRAFT_B", "AircraftLinear", "AircraftLinearParams", "make_aircraft_linear",
    "JetFlag", "SyntheticJet", "SyntheticJetParams",
]

# --- spacecraft with fuel slosh (Ch 3, Sec 5.2) ---
from .slosh import MODELS as SLOSH_MODELS  # noqa: E402
from .slosh import (  # noqa: E402
    SloshGimbal,
    SloshMIMOFull,
    SloshMIMOReduced,
    SloshMode,
    SloshMultiMass,
    SloshParams,
    SloshSISO,
)

MODELS.update(SLOSH_MODELS)
__all__ += [
    "SLOSH_MODELS", "SloshGimbal", "SloshMIMOFull", "SloshMIMOReduced", "SloshMode", "SloshMultiMass",
    "SloshParams", "SloshSISO",
]
