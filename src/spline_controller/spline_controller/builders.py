"""Builders that turn validated scenario sections into references, approximators and controllers.

Each builder takes the section (a mapping), the dotted field path for error messages, and returns
a pure-numerics object. New controller families register here.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from collections.abc import Callable

from spline_plant.scenario import Scenario, ScenarioError, check_keys, number, numbers, section

from .adaptation import AdaptiveSpline
from .bspline import TensorBSplineBasis, UniformBSplineBasis, fit_lstsq
from .controllers import ScalarTrackingController
from .references import ConstantReference, MultiReference, SinusoidSum, SinusoidTerm, SmoothStep

__all__ = ["build_basis", "build_approximator", "build_reference", "build_controller",
           "CONTROLLER_BUILDERS", "REFERENCE_BUILDERS"]

CONTROLLER_BUILDERS: dict[str, Callable[..., Any]] = {}
REFERENCE_BUILDERS: dict[str, Callable[..., Any]] = {}


def build_reference(scn: Scenario):
    """The scenario's reference (``reference.type`` picks the builder)."""
    spec = section(scn.raw, "reference", "")
    kind = str(section(spec, "type", "reference"))
    try:
        builder = REFERENCE_BUILDERS[kind]
    except KeyError:
        raise ScenarioError("reference.type", f"unknown {kind!r}; known: {sorted(REFERENCE_BUILDERS)}") from None
    return builder(spec, "reference")


def build_controller(scn: Scenario, plant):
    """The scenario's controller for ``plant`` (``controller.type`` picks the builder)."""
    spec = section(scn.raw, "controller", "")
    kind = str(section(spec, "type", "controller"))
    try:
        builder = CONTROLLER_BUILDERS[kind]
    except KeyError:
        raise ScenarioError("controller.type", f"unknown {kind!r}; known: {sorted(CONTROLLER_BUILDERS)}") from None
    params = section(spec, "params", "controller", required=False, default={}) or {}
    return builder(params, plant, scn, "controller.params")


# -- references ------------------------------------------------------------------------------
def _sinusoid_output(spec: Mapping[str, Any], order: int, field: str) -> SinusoidSum:
    check_keys(spec, {"terms", "offset"}, field)
    terms_spec = section(spec, "terms", field, required=False, default=[])
    if not isinstance(terms_spec, list):
        raise ScenarioError(f"{field}.terms", "expected a list")
    terms = []
    for i, ts in enumerate(terms_spec):
        f = f"{field}.terms[{i}]"
        check_keys(ts, {"amplitude", "omega", "phase", "kind"}, f)
        kind = ts.get("kind", "sin")
        if kind not in ("sin", "cos"):
            raise ScenarioError(f"{f}.kind", f"must be sin or cos, got {kind!r}")
        phase = number(ts.get("phase", 0.0), f"{f}.phase") + (math.pi / 2 if kind == "cos" else 0.0)
        terms.append(SinusoidTerm(number(section(ts, "amplitude", f), f"{f}.amplitude"),
                                  number(section(ts, "omega", f), f"{f}.omega"), phase))
    return SinusoidSum(terms, number(spec.get("offset", 0.0), f"{field}.offset"), order=order)


def _reference_sinusoids(spec: Mapping[str, Any], field: str):
    check_keys(spec, {"type", "order", "outputs"}, field)
    order = int(number(spec.get("order", 2), f"{field}.order", nonneg=True, integer=True))
    outs = section(spec, "outputs", field)
    if not isinstance(outs, list) or not outs:
        raise ScenarioError(f"{field}.outputs", "expected a non-empty list")
    parts = [_sinusoid_output(o, order, f"{field}.outputs[{i}]") for i, o in enumerate(outs)]
    return parts[0] if len(parts) == 1 else MultiReference(parts)


def _reference_constant(spec: Mapping[str, Any], field: str):
    check_keys(spec, {"type", "order", "values"}, field)
    order = int(number(spec.get("order", 2), f"{field}.order", nonneg=True, integer=True))
    return ConstantReference(numbers(section(spec, "values", field), f"{field}.values"), order=order)


def _reference_smooth_steps(spec: Mapping[str, Any], field: str):
    check_keys(spec, {"type", "order", "outputs"}, field)
    order = int(number(spec.get("order", 2), f"{field}.order", nonneg=True, integer=True))
    outs = section(spec, "outputs", field)
    if not isinstance(outs, list) or not outs:
        raise ScenarioError(f"{field}.outputs", "expected a non-empty list")
    parts = []
    for i, o in enumerate(outs):
        f = f"{field}.outputs[{i}]"
        check_keys(o, {"from", "to", "start", "duration"}, f)
        parts.append(SmoothStep(number(o.get("from", 0.0), f"{f}.from"), number(section(o, "to", f), f"{f}.to"),
                                number(o.get("start", 0.0), f"{f}.start"),
                                number(section(o, "duration", f), f"{f}.duration", positive=True), order=order))
    return parts[0] if len(parts) == 1 else MultiReference(parts)


REFERENCE_BUILDERS.update({
    "sinusoids": _reference_sinusoids,
    "constant": _reference_constant,
    "smooth_steps": _reference_smooth_steps,
})


# -- approximators ---------------------------------------------------------------------------
def build_basis(spec: Mapping[str, Any], field: str) -> UniformBSplineBasis | TensorBSplineBasis:
    """``{domain: [a, b], n: 5, k: 4}`` (1-D) or ``{axes: [{domain, n, k}, ...]}`` (tensor)."""
    if "axes" in spec:
        axes = spec["axes"]
        if not isinstance(axes, list) or not axes:
            raise ScenarioError(f"{field}.axes", "expected a non-empty list")
        return TensorBSplineBasis([build_basis(a, f"{field}.axes[{i}]") for i, a in enumerate(axes)])
    dom = numbers(section(spec, "domain", field), f"{field}.domain", 2)
    n = int(number(section(spec, "n", field), f"{field}.n", positive=True, integer=True))
    k = int(number(spec.get("k", 4), f"{field}.k", positive=True, integer=True))
    try:
        return UniformBSplineBasis(dom[0], dom[1], n, k)
    except ValueError as exc:
        raise ScenarioError(field, str(exc)) from None


_APPROX_KEYS = {"type", "value", "amplitude", "frequency", "domain", "n", "k", "axes", "theta0",
                "gamma", "lower", "upper", "sigma", "fit", "adapt"}


def build_approximator(spec: Any, field: str, plant=None, fit_target: str = "drift"):
    """A fixed or adaptive function estimate.

    - a number, or ``{type: constant, value}``;
    - ``{type: cosine, amplitude, frequency}``: ``amplitude cos(frequency x)`` (prior knowledge);
    - ``{type: spline, domain, n, k, theta0, gamma, lower, upper, sigma, fit}``: an
      :class:`AdaptiveSpline`. ``fit: {samples: 200}`` fits it offline by least squares to the
      plant's true drift (``fit_target='drift'``) or input gain (``'gain'``) on the domain.
    """
    if isinstance(spec, (int, float, str)) and not isinstance(spec, bool):
        return number(spec, field)
    if not isinstance(spec, Mapping):
        raise ScenarioError(field, f"expected a number or a mapping, got {spec!r}")
    check_keys(spec, _APPROX_KEYS, field)
    kind = section(spec, "type", field)
    if kind == "constant":
        return number(section(spec, "value", field), f"{field}.value")
    if kind == "cosine":
        amp = number(section(spec, "amplitude", field), f"{field}.amplitude")
        w = number(spec.get("frequency", 1.0), f"{field}.frequency")
        return lambda x: amp * math.cos(w * x)
    if kind != "spline":
        raise ScenarioError(f"{field}.type", f"unknown {kind!r} (constant, cosine, spline)")
    basis = build_basis(spec, field)
    theta0: Any = spec.get("theta0", 0.0)
    theta0 = number(theta0, f"{field}.theta0") if not isinstance(theta0, list) else numbers(theta0, f"{field}.theta0")
    fit = spec.get("fit")
    if fit is not None:
        check_keys(fit, {"samples", "ridge"}, f"{field}.fit")
        if plant is None or not isinstance(basis, UniformBSplineBasis):
            raise ScenarioError(f"{field}.fit", "offline fitting needs a 1-D basis and a scalar plant")
        m = int(number(fit.get("samples", 200), f"{field}.fit.samples", positive=True, integer=True))
        xs = np.linspace(basis.a, basis.b, m)
        fun = plant.f_fun if fit_target == "drift" else plant.g_fun
        theta0 = fit_lstsq(basis, xs, [fun(float(x)) for x in xs],
                           ridge=number(fit.get("ridge", 0.0), f"{field}.fit.ridge", nonneg=True))
    gamma = number(spec.get("gamma", 1.0), f"{field}.gamma", positive=True)
    lower = number(spec["lower"], f"{field}.lower") if "lower" in spec else -math.inf
    upper = number(spec["upper"], f"{field}.upper") if "upper" in spec else math.inf
    sigma = number(spec.get("sigma", 0.0), f"{field}.sigma", nonneg=True)
    try:
        return AdaptiveSpline(basis, theta0, gamma, lower=lower, upper=upper, sigma=sigma)
    except ValueError as exc:
        raise ScenarioError(field, str(exc)) from None


# -- controllers -----------------------------------------------------------------------------
def _scalar_tracking(params: Mapping[str, Any], plant, scenario, field: str):
    check_keys(params, {"lam", "f_hat", "g_hat", "adapt"}, field)
    lam = number(section(params, "lam", field), f"{field}.lam", positive=True)
    f_hat = build_approximator(params.get("f_hat", 0.0), f"{field}.f_hat", plant, "drift")
    g_hat = build_approximator(params.get("g_hat", 1.0), f"{field}.g_hat", plant, "gain")
    adapt = params.get("adapt", True)
    if not isinstance(adapt, bool):
        raise ScenarioError(f"{field}.adapt", f"expected true or false, got {adapt!r}")
    try:
        return ScalarTrackingController(lam, f_hat, g_hat, adapt=adapt)
    except ValueError as exc:
        raise ScenarioError(field, str(exc)) from None


CONTROLLER_BUILDERS.update({"scalar_tracking": _scalar_tracking})
from . import builders_slosh  # noqa: E402,F401
from . import builders_aircraft  # noqa: E402,F401  (registers aircraft_jet_inverse)
