"""Scenario builder for the Chapter 6 aircraft controller (``controller.type: aircraft_jet_inverse``).

A row of :data:`spline_controller.builders.CONTROLLER_BUILDERS`. The plant must be
``aircraft_linear``: the builder reads its matrices, jet channels, angle-of-attack mapping, jet
trim deflection and the jets' map from the plant's description (the controller's nominal model),
and designs ``K`` and ``P`` (LQR ``Q = I5``, ``R = I3``; ``P`` solves (6.33)) as in Sec 6.3.2.

Parameters (``controller.params``), all optional::

    compensation: adaptive          # adaptive | exact | none
    adapt: true                     # false: the *_frozen twins
    v_eta: true                     # robustifying term (6.47) on the compensated channels
    epsilon: 20                     # eps of (6.47) [deg] (floor of eps_i(t) = max(eps, beta^T Omega))
    rho: 0.001                      # rho of (6.47), in the unit of s = e^T P B_i
    error_unit: deg                 # unit of e in s_i: deg (the seed's numbers) or rad (the state's)
    reference_gains: [1, 1, 1]      # r_vec(t) = gains * r(t), r(t) the scenario's scalar reference
    x_m0: seed                      # "seed" (Sec 6.3.3's x_m0 in the plant's convention) or 5 numbers
    law_signs: derived              # derived | seed_printed
    freeze: at_limit                # saturation rule: at_limit | always | never
    spline: {n_v: 8, n_alpha_N: 2, u_domain: [0, 25], n_u: 10, n_alpha_s: 7, k: 4,
             theta0_N: 1, theta0_s: 1, gamma_N: 300, gamma_s: 300, lower_N: -20, upper_N: 40,
             lower_s: 0, upper_s: 30, kappa_min: 1,
             beta0: [0, 0, 0, 0], gamma_beta: [...], beta_lower: [...], beta_upper: [...]}
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from spline_msgs_py.description import PlantDescription
from spline_msgs_py.scenario import ScenarioError, check_keys, choice, flag, number, numbers

from ..config import BuildContext
from ..controllers.aircraft import (
    DEG_PER_RAD,
    AircraftControlParams,
    AircraftJetController,
    JetEnvelope,
    JetInverseCompensator,
    JetSplineSpec,
)
from ..design.lqr import design_lqr
from ..nominal import NominalJet
from ..errors import ControllerConfigError

__all__ = ["build_aircraft_jet_inverse"]

_KEYS = {"compensation", "adapt", "v_eta", "epsilon", "rho", "error_unit", "reference_gains", "x_m0",
         "law_signs", "freeze", "spline"}
_SPLINE_INT = {"n_v", "n_alpha_N", "n_u", "n_alpha_s", "k"}
_SPLINE_NUM = {"theta0_N", "theta0_s", "gamma_N", "gamma_s", "lower_N", "upper_N", "lower_s",
               "upper_s", "kappa_min"}
_SPLINE_VEC = {"u_domain": 2, "beta0": 4, "gamma_beta": 4, "beta_lower": 4, "beta_upper": 4}


def _spline_spec(spec: Any, field: str) -> JetSplineSpec:
    if spec is None:
        return JetSplineSpec()
    check_keys(spec, _SPLINE_INT | _SPLINE_NUM | set(_SPLINE_VEC), field)
    kw: dict[str, Any] = {}
    for k, v in spec.items():
        f = f"{field}.{k}"
        if k in _SPLINE_INT:
            kw[k] = int(number(v, f, positive=True, integer=True))
        elif k in _SPLINE_NUM:
            kw[k] = number(v, f)
        else:
            kw[k] = tuple(numbers(v, f, _SPLINE_VEC[k]))
    try:
        return JetSplineSpec(**kw)
    except ValueError as exc:
        name = str(exc).split(":", 1)[0]
        raise ControllerConfigError(f"{field}.{name}" if name in kw else field, str(exc)) from None


def build_aircraft_jet_inverse(params: Mapping[str, Any], plant: PlantDescription, ctx: BuildContext,
                               field: str) -> AircraftJetController:
    """:class:`AircraftJetController` for an ``aircraft_linear`` plant from ``controller.params``."""
    check_keys(params, _KEYS, field)
    if not all(k in plant.nominal for k in ("A", "B", "seed_x_m0", "alpha_trim_deg")):
        raise ControllerConfigError("controller.type", "aircraft_jet_inverse needs the aircraft_linear plant")
    jet_channels = tuple(int(i) for i in plant.get("jet_channels", ()))
    comp = choice(params, "compensation", "adaptive", ("adaptive", "exact", "none"), field)
    law_signs = choice(params, "law_signs", "derived", ("derived", "seed_printed"), field)
    freeze = choice(params, "freeze", "at_limit", ("at_limit", "always", "never"), field)
    unit = choice(params, "error_unit", "deg", ("deg", "rad"), field)
    state_unit = str(plant.get("alpha_state_unit", "rad"))
    error_scale = 1.0 if unit == state_unit else (DEG_PER_RAD if unit == "deg" else 1.0 / DEG_PER_RAD)
    alpha_scale = DEG_PER_RAD if state_unit == "rad" else 1.0
    xm0_spec = params.get("x_m0", "seed")
    if xm0_spec == "seed":
        x_m0 = np.array(plant.get("seed_x_m0"), dtype=float)
    else:
        x_m0 = np.array(numbers(xm0_spec, f"{field}.x_m0", 5))
    gains = numbers(params.get("reference_gains", [1.0, 1.0, 1.0]), f"{field}.reference_gains", 3)
    A, B = np.array(plant.get("A"), dtype=float), np.array(plant.get("B"), dtype=float)
    design = design_lqr(A, B)
    try:
        cp = AircraftControlParams(
            A=A, B=B, K=design.K, P=design.P_633, x_m0=x_m0,
            reference_gains=np.array(gains), jet_channels=jet_channels, compensation=comp,  # type: ignore[arg-type]
            adapt=flag(params, "adapt", True, field), v_eta=flag(params, "v_eta", True, field),
            epsilon=number(params.get("epsilon", 20.0), f"{field}.epsilon", nonneg=True),
            rho=number(params.get("rho", 0.001), f"{field}.rho", positive=True),
            error_scale=error_scale, alpha_trim_deg=float(plant.get("alpha_trim_deg", 5.0)), alpha_scale=alpha_scale,
            u_trim=float(plant.get("jet_u_trim", 0.0)),
        )
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ControllerConfigError(field, str(exc)) from None
    spec = _spline_spec(params.get("spline"), f"{field}.spline")
    comps = None
    exact = None
    if jet_channels:
        jet = NominalJet(plant.get("jet") or {})
        if comp == "adaptive":
            env = JetEnvelope.from_jet(jet)
            comps = {i: JetInverseCompensator(env, spec, law_signs=law_signs, freeze=freeze)  # type: ignore[arg-type]
                     for i in jet_channels}
        elif comp == "exact":
            exact = jet.inverse_scalar
    return AircraftJetController(cp, comps, exact_inverse=exact)
