"""Scenario builder for the Chapter 6 aircraft controller (``controller.type: aircraft_jet_inverse``).

A row of :data:`spline_controller.builders.CONTROLLER_BUILDERS`. The plant must be
``aircraft_linear``: the builder reads its matrices, jet channels, angle-of-attack mapping, jet
trim deflection and the jets' map from the plant's description (the controller's nominal model),
and designs ``K`` and ``P`` (LQR ``Q = I5``, ``R = I3``; ``P`` solves (6.33)) as in Sec 6.3.2
(:func:`aircraft_design`, shared with the reference model so that the two cannot disagree).

The reference model (6.24) is the scenario's reference (``reference.type:
aircraft_reference_model``, :func:`build_aircraft_reference_model`): the controller reads ``x_m``
and ``xdot_m`` from it (``reference.order`` 1) and recovers ``r_vec = B^+ (xdot_m - A_m x_m)``.

Parameters (``controller.params``), all optional::

    compensation: adaptive          # adaptive | exact | none
    adapt: true                     # false: the *_frozen twins
    v_eta: true                     # robustifying term (6.47) on the compensated channels
    epsilon: 20                     # eps of (6.47) [deg] (floor of eps_i(t) = max(eps, beta^T Omega))
    rho: 0.001                      # rho of (6.47), in the unit of s = e^T P B_i
    error_unit: deg                 # unit of e in s_i: deg (the seed's numbers) or rad (the state's)
    law_signs: derived              # derived | seed_printed
    freeze: at_limit                # saturation rule: at_limit | always | never
    spline: {n_v: 8, n_alpha_N: 2, u_domain: [0, 25], n_u: 10, n_alpha_s: 7, k: 4,
             theta0_N: 1, theta0_s: 1, gamma_N: 300, gamma_s: 300, lower_N: -20, upper_N: 40,
             lower_s: 0, upper_s: 30, kappa_min: 1,
             beta0: [0, 0, 0, 0], gamma_beta: [...], beta_lower: [...], beta_upper: [...]}
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from spline_msgs_py.description import PlantDescription
from spline_msgs_py.scenario import ScenarioError, check_keys, choice, flag, number, numbers, section

from ..config import BuildContext
from ..controllers.aircraft import (
    DEG_PER_RAD,
    AircraftControlParams,
    AircraftJetController,
    JetEnvelope,
    JetInverseCompensator,
    JetSplineSpec,
    zoh_reference_model,
)
from ..design.lqr import LQRDesign, design_lqr
from ..nominal import NominalJet
from ..errors import ControllerConfigError
from ..references import ReferenceModel
from .references import sinusoid_output

__all__ = ["aircraft_design", "build_aircraft_jet_inverse", "build_aircraft_reference_model"]

_KEYS = {"compensation", "adapt", "v_eta", "epsilon", "rho", "error_unit", "law_signs", "freeze", "spline"}
_REF_KEYS = {"type", "order", "command", "gains", "x_m0"}


def aircraft_design(plant: PlantDescription, field: str = "controller.type") -> LQRDesign:
    """The Sec 6.3.2 design for an ``aircraft_linear`` plant: LQR ``K`` (``Q = I5``, ``R = I3``),
    ``A_m = A - B K`` and ``P`` of (6.33), from the plant's nominal ``A``, ``B``.

    The one place ``K`` is designed: the controller (6.50) and the reference model (6.24) both
    call it. ``field`` names the scenario field blamed when the plant is not the aircraft.
    """
    if not all(k in plant.nominal for k in ("A", "B", "seed_x_m0", "alpha_trim_deg")):
        raise ControllerConfigError(field, "needs the aircraft_linear plant")
    return design_lqr(np.array(plant.get("A"), dtype=float), np.array(plant.get("B"), dtype=float))


def build_aircraft_reference_model(spec: Mapping[str, Any], plant: PlantDescription, dt: float,
                                   field: str) -> ReferenceModel:
    """``reference.type: aircraft_reference_model``: the sampled reference model (6.24).

    ::

        reference:
          type: aircraft_reference_model
          order: 1                      # x_m and xdot_m (the controller needs both)
          command: {terms: [{amplitude: 3.7, omega: 1.0}]}   # scalar r(t) [deg], as a sinusoids output
          gains: [1, 1, 1]              # r_vec(t) = gains * r(t)
          x_m0: seed                    # "seed" (Sec 6.3.3's x_m0, plant convention) or 5 numbers

    The outputs are the plant's five states ``alpha, q, beta, p, r``: ``x_m[k+1] = Phi x_m[k] +
    Gamma r_vec[k]`` with the ZOH-matched ``Phi = A_d - B_d K``, ``Gamma = B_d`` over ``dt``
    (:func:`~..controllers.aircraft.zoh_reference_model`), ``K`` from :func:`aircraft_design`.
    """
    check_keys(spec, _REF_KEYS, field)
    design = aircraft_design(plant, f"{field}.type")
    if tuple(plant.outputs.names) != tuple(plant.states.names):
        raise ControllerConfigError(f"{field}.type", "aircraft_reference_model needs a plant whose outputs are its "
                                    f"states {list(plant.states.names)}, got outputs {list(plant.outputs.names)}")
    order = int(number(spec.get("order", 2), f"{field}.order", nonneg=True, integer=True))  # the section default
    if order > 1:
        raise ControllerConfigError(f"{field}.order", f"must be 0 or 1 (x_m, xdot_m), got {order}")
    command = sinusoid_output(section(spec, "command", field), 0, f"{field}.command")
    gains = numbers(spec.get("gains", [1.0, 1.0, 1.0]), f"{field}.gains", 3)
    xm0_spec = spec.get("x_m0", "seed")
    if xm0_spec == "seed":
        x_m0 = np.array(plant.get("seed_x_m0"), dtype=float)
    else:
        x_m0 = np.array(numbers(xm0_spec, f"{field}.x_m0", 5))
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ControllerConfigError("timing.dt", f"the sampled reference model needs dt > 0, got {dt!r}")
    Phi, Gam = zoh_reference_model(design.A, design.B, design.K, dt)
    return ReferenceModel(Phi, Gam, design.A_m, design.B, x_m0, command, gains, dt, order)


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
    design = aircraft_design(plant)
    if ctx.reference_type not in ("", "aircraft_reference_model"):
        raise ControllerConfigError("reference.type", "aircraft_jet_inverse tracks the reference model: needs "
                                    f"aircraft_reference_model, got {ctx.reference_type!r}")
    if ctx.reference_order < 1:
        raise ControllerConfigError("reference.order", "aircraft_jet_inverse needs order 1 (x_m and xdot_m of the "
                                    f"reference model), got {ctx.reference_order}")
    jet_channels = tuple(int(i) for i in plant.get("jet_channels", ()))
    comp = choice(params, "compensation", "adaptive", ("adaptive", "exact", "none"), field)
    law_signs = choice(params, "law_signs", "derived", ("derived", "seed_printed"), field)
    freeze = choice(params, "freeze", "at_limit", ("at_limit", "always", "never"), field)
    unit = choice(params, "error_unit", "deg", ("deg", "rad"), field)
    state_unit = str(plant.get("alpha_state_unit", "rad"))
    error_scale = 1.0 if unit == state_unit else (DEG_PER_RAD if unit == "deg" else 1.0 / DEG_PER_RAD)
    alpha_scale = DEG_PER_RAD if state_unit == "rad" else 1.0
    try:
        cp = AircraftControlParams(
            A=design.A, B=design.B, K=design.K, P=design.P_633,
            jet_channels=jet_channels, compensation=comp,  # type: ignore[arg-type]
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
