"""Factories of the fuel-slosh models for the model registry (:data:`spline_plant.models.MODELS`).

Each factory takes keyword parameters: any field of :class:`~.params.SloshParams` plus the
options :data:`MODEL_OPTIONS` lists for its model; anything else is a ``ValueError`` naming the
allowed keys.
"""
from __future__ import annotations

import dataclasses
from typing import Any

from .body import SloshGimbal, SloshMIMOFull, SloshMIMOReduced, SloshMultiMass
from .params import SloshMode, SloshParams, modes_from_dicts
from .siso import SloshSISO

__all__ = [
    "MODEL_OPTIONS",
    "make_slosh_siso",
    "make_slosh_mimo_full",
    "make_slosh_mimo_reduced",
    "make_slosh_gimbal",
    "make_slosh_gimbal_full",
    "make_slosh_multimass",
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


def make_slosh_siso(**kw: Any) -> SloshSISO:
    """``slosh_siso``: :class:`SloshSISO` (option ``damped``)."""
    params, opt = _split("slosh_siso", kw)
    return SloshSISO(params, **opt)


def make_slosh_mimo_full(**kw: Any) -> SloshMIMOFull:
    """``slosh_mimo_full``: :class:`SloshMIMOFull` (no options)."""
    params, _ = _split("slosh_mimo_full", kw)
    return SloshMIMOFull(params)


def make_slosh_mimo_reduced(**kw: Any) -> SloshMIMOReduced:
    """``slosh_mimo_reduced``: :class:`SloshMIMOReduced` (options ``v_x, v_x0``)."""
    params, opt = _split("slosh_mimo_reduced", kw)
    return SloshMIMOReduced(params, **opt)


def make_slosh_gimbal(**kw: Any) -> SloshGimbal:
    """``slosh_gimbal``: reduced-order :class:`SloshGimbal` (options ``p, v_x, v_x0``)."""
    params, opt = _split("slosh_gimbal", kw)
    return SloshGimbal(params, order="reduced", **opt)


def make_slosh_gimbal_full(**kw: Any) -> SloshGimbal:
    """``slosh_gimbal_full``: full-order :class:`SloshGimbal` (option ``p``)."""
    params, opt = _split("slosh_gimbal_full", kw)
    return SloshGimbal(params, order="full", **opt)


def make_slosh_multimass(**kw: Any) -> SloshMultiMass:
    """``slosh_multimass``: :class:`SloshMultiMass` (``modes`` may be YAML-style dicts)."""
    params, opt = _split("slosh_multimass", kw)
    modes = opt.get("modes")
    if modes is not None and not all(isinstance(md, SloshMode) for md in modes):
        opt["modes"] = modes_from_dicts(modes)
    return SloshMultiMass(params, **opt)
