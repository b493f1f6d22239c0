"""Plant models. ``make_model(name, **params)`` builds one by its scenario-facing name.

One folder (or module) per system: :mod:`.scalar` (Sections 1.1 and 2.2), :mod:`.aircraft`
(Sec. 6.3.1, Chapter 4) and :mod:`.slosh` (spacecraft with fuel slosh, Chapter 3, Sec. 5.2).
:data:`MODELS` lists every name with its factory; ``make_model`` looks the name up there.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..engine import ControlAffinePlant
from ..errors import ModelError
from .aircraft import make_aircraft_linear
from .scalar import make_scalar_affine
from .slosh import MODEL_OPTIONS as SLOSH_MODEL_OPTIONS
from .slosh import make_slosh_gimbal, make_slosh_gimbal_full, make_slosh_mimo_full, make_slosh_mimo_reduced
from .slosh import make_slosh_multimass, make_slosh_siso

#: Model name -> factory taking the model's keyword parameters.
MODELS: dict[str, Callable[..., ControlAffinePlant]] = {
    "scalar_affine": make_scalar_affine,
    "aircraft_linear": make_aircraft_linear,
    "slosh_siso": make_slosh_siso,
    "slosh_mimo_full": make_slosh_mimo_full,
    "slosh_mimo_reduced": make_slosh_mimo_reduced,
    "slosh_gimbal": make_slosh_gimbal,
    "slosh_gimbal_full": make_slosh_gimbal_full,
    "slosh_multimass": make_slosh_multimass,
}

#: The fuel-slosh entries of :data:`MODELS`.
SLOSH_MODELS: dict[str, Callable[..., ControlAffinePlant]] = {name: MODELS[name] for name in SLOSH_MODEL_OPTIONS}


def make_model(name: str, **params: Any) -> ControlAffinePlant:
    """Build the model called ``name`` with keyword parameters (``ValueError`` naming it)."""
    try:
        factory = MODELS[name]
    except KeyError:
        raise ModelError(f"model: unknown model {name!r}; known: {sorted(MODELS)}") from None
    try:
        return factory(**params)
    except TypeError as exc:  # unknown keyword
        raise ModelError(f"model.params: {exc}") from None


__all__ = ["MODELS", "SLOSH_MODELS", "make_model"]
