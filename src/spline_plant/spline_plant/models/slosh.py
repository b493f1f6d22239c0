"""Spacecraft fuel-slosh plants (seed Chapter 3 and Section 5.2): registry and re-exports.

Scenario-facing names (``make_model(name, **params)``):

=====================  ==========================================  =====================  ====================
name                   seed                                        inputs                 outputs
=====================  ==========================================  =====================  ====================
``slosh_siso``         Sec. 3.1, (3.4)-(3.17)                      ``F_T``                ``theta``
``slosh_mimo_full``    Sec. 3.2, (3.18)-(3.29)                     ``F_T, M``             ``v_z, theta``
``slosh_mimo_reduced`` (3.30)-(3.36), ``v_x(t)`` exogenous         ``F_T, M``             ``v_z, theta``
``slosh_gimbal``       Sec. 5.2, (5.62)-(5.69) (reduced order)     ``delta, F_T, M``      ``v_z, theta, psi``
``slosh_gimbal_full``  Sec. 5.2, (5.54)-(5.60)                     ``delta, F_T, M``      ``v_z, theta, psi``
``slosh_multimass``    Sec. 3.3, (3.42)-(3.47), ``N`` modes        ``delta, F_T, M``      ``v_z, theta, psi_1``
=====================  ==========================================  =====================  ====================

Keyword parameters: any field of :class:`SloshParams` (``m, I, m_f, I_f, b, d, a, F_L, eps``)
plus the model's options (``damped``; ``v_x, v_x0``; ``p``; ``n_modes, modes, m0, h0, I0, order``).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ..engine import ControlAffinePlant
from .slosh_body import (
    DEFAULT_GIMBAL_P,
    SloshBodyModel,
    SloshGimbal,
    SloshMIMOFull,
    SloshMIMOReduced,
    SloshMultiMass,
)
from .slosh_params import CYLINDER_XI, MultiMassParams, SloshMode, SloshParams, default_modes, modes_from_dicts
from .slosh_siso import SloshSISO, closed_forms

__all__ = [
    "MODELS",
    "MODEL_OPTIONS",
    "make_model",
    "SloshParams",
    "SloshMode",
    "MultiMassParams",
    "default_modes",
    "CYLINDER_XI",
    "DEFAULT_GIMBAL_P",
    "SloshSISO",
    "SloshBodyModel",
    "SloshMIMOFull",
    "SloshMIMOReduced",
    "SloshGimbal",
    "SloshMultiMass",
    "closed_forms",
]

_PARAM_FIELDS = frozenset(f.name for f in dataclasses.fields(SloshParams))

#: Model-specific keyword options accepted by each factory (besides the SloshParams fields).
MODEL_OPTIONS: dict[str, frozenset[str]] = {
    "slosh_siso": frozenset({"damped"}),
    "slosh_mimo_full": frozenset(),
    "slosh_mimo_reduced": frozenset({"v_x", "v_x0"}),
    "slosh_gimbal": frozenset({"p", "v_x", "v_x0"}),
    "slosh_gimbal_full": frozenset({"p"}),
    "slosh_multimass": frozenset({"n_modes", "modes", "m0", "h0", "I0", "p", "order", "v_x", "v_x0"}),
}


def _split(name: str, kw: dict[str, Any]) -> tuple[SloshParams, dict[str, Any]]:
    unknown = set(kw) - _PARAM_FIELDS - MODEL_OPTIONS[name]
    if unknown:
        raise ValueError(
            f"{name}: unknown parameter(s) {sorted(unknown)}; allowed: "
            f"{sorted(_PARAM_FIELDS | MODEL_OPTIONS[name])}"
        )
    params = SloshParams(**{k: v for k, v in kw.items() if k in _PARAM_FIELDS})
    return params, {k: v for k, v in kw.items() if k not in _PARAM_FIELDS}


def _siso(**kw: Any) -> ControlAffinePlant:
    params, opt = _split("slosh_siso", kw)
    return SloshSISO(params, **opt)


def _mimo_full(**kw: Any) -> ControlAffinePlant:
    params, _ = _split("slosh_mimo_full", kw)
    return SloshMIMOFull(params)


def _mimo_reduced(**kw: Any) -> ControlAffinePlant:
    params, opt = _split("slosh_mimo_reduced", kw)
    return SloshMIMOReduced(params, **opt)


def _gimbal(**kw: Any) -> ControlAffinePlant:
    params, opt = _split("slosh_gimbal", kw)
    return SloshGimbal(params, order="reduced", **opt)


def _gimbal_full(**kw: Any) -> ControlAffinePlant:
    params, opt = _split("slosh_gimbal_full", kw)
    return SloshGimbal(params, order="full", **opt)


def _multimass(**kw: Any) -> ControlAffinePlant:
    params, opt = _split("slosh_multimass", kw)
    modes = opt.get("modes")
    if modes is not None and not all(isinstance(md, SloshMode) for md in modes):
        opt["modes"] = modes_from_dicts(modes)
    return SloshMultiMass(params, **opt)


MODELS: dict[str, Callable[..., ControlAffinePlant]] = {
    "slosh_siso": _siso,
    "slosh_mimo_full": _mimo_full,
    "slosh_mimo_reduced": _mimo_reduced,
    "slosh_gimbal": _gimbal,
    "slosh_gimbal_full": _gimbal_full,
    "slosh_multimass": _multimass,
}


def make_model(name: str, **params: Any) -> ControlAffinePlant:
    """Build the slosh model ``name`` (``ValueError`` naming an unknown model or parameter)."""
    try:
        factory = MODELS[name]
    except KeyError:
        raise ValueError(f"model: unknown slosh model {name!r}; known: {sorted(MODELS)}") from None
    return factory(**params)
