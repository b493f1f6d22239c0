"""The description a plant gives of itself (:class:`spline_msgs_py.description.PlantDescription`).

``nominal`` carries, as plain data, what a controller designed for this plant may assume:

- every field of the model's parameter dataclass (``params``), e.g. the scalar example's
  ``f_amp, f_freq, g0, g1``, the slosh models' ``F_L, d, ...``, the aircraft's
  ``alpha_trim_deg, alpha_state_unit, jet_u_trim, jet_channels``;
- the matrices and constants the model exposes: ``A``, ``B`` (linear models), ``p`` (gimbal
  position), ``jet_channels``;
- ``seed_x0``, ``seed_x_m0`` for models with the seed's initial states;
- ``v_x_law``: ``[v_x0, a_x]`` of the reduced slosh models' prescribed ``v_x(t) = v_x0 + a_x t``;
- ``jet``: a synthetic-jet map's constants (``v_min, v_max, alpha_l, alpha_h``, the blend
  coefficients ``a0, a1, b0, b1`` of ``a(alpha) = a0 + a1 alpha``, ``b(alpha) = b0 + b1 alpha``,
  and ``low_offset, low_gain, high_offset, high_gain, high_freq`` of ``f_l``, ``f_h``).
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from spline_msgs_py.description import PlantDescription

from .engine import ControlAffinePlant

__all__ = ["describe"]

_EXPOSED = ("A", "B", "p", "jet_channels")


def _jet(jet: Any) -> dict[str, Any]:
    p = jet.params
    a0, a1, b0, b1 = p.blend_coefficients
    return {"v_min": float(jet.v_min), "v_max": float(jet.v_max), "alpha_l": float(jet.alpha_l),
            "alpha_h": float(jet.alpha_h), "a0": a0, "a1": a1, "b0": b0, "b1": b1,
            "low_offset": p.low_offset, "low_gain": p.low_gain, "high_offset": p.high_offset,
            "high_gain": p.high_gain, "high_freq": p.high_freq}


def _linear_law(fun: Any) -> list[float] | None:
    """``[v0, a]`` if ``fun(t) = v0 + a t`` (checked on a few times), else None."""
    v0, a = float(fun(0.0)), float(fun(1.0)) - float(fun(0.0))
    ts = np.array([0.5, 2.0, 10.0, 100.0])
    values = np.array([float(fun(t)) for t in ts])
    return [v0, a] if np.allclose(values, v0 + a * ts, rtol=1e-12, atol=1e-12) else None


def describe(plant: ControlAffinePlant, model: str | None = None) -> PlantDescription:
    """The description of ``plant``, built from the scenario model called ``model`` (default:
    the class name)."""
    nominal: dict[str, Any] = {}
    params = getattr(plant, "params", None)
    if params is not None and dataclasses.is_dataclass(params):
        nominal.update({k: v for k, v in dataclasses.asdict(params).items() if k != "jet"})
    for attr in _EXPOSED:
        if hasattr(plant, attr):
            nominal[attr] = np.asarray(getattr(plant, attr)).tolist()
    seed = getattr(plant, "seed_initial_states", None)
    if callable(seed):
        x0, x_m0 = seed()
        nominal["seed_x0"], nominal["seed_x_m0"] = np.asarray(x0).tolist(), np.asarray(x_m0).tolist()
    jet = getattr(plant, "jet", None)
    if jet is not None:
        nominal["jet"] = _jet(jet)
    v_x = getattr(plant, "v_x_of_t", None)
    if callable(v_x):
        law = _linear_law(v_x)
        if law is not None:
            nominal["v_x_law"] = law
    return PlantDescription(model or type(plant).__name__, plant.states, plant.inputs, plant.outputs,
                            tuple(np.asarray(plant.default_x0(), float)), nominal)
