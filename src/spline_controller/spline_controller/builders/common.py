"""Builders of bases and function estimates (fixed numbers, prior-knowledge functions, splines)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from spline_msgs_py.description import PlantDescription
from spline_msgs_py.scenario import check_keys, choice, number, numbers, section
from spline_msgs_py.validate import check_samples, max_samples

from ..adaptation import DEADZONE_KINDS, AdaptiveSpline
from ..bspline import TensorBSplineBasis, UniformBSplineBasis, fit_lstsq
from ..errors import ControllerConfigError
from ..nominal import scalar_functions

__all__ = ["build_basis", "build_approximator", "check_fit_size"]


def check_fit_size(samples: int, size: int, samples_field: str, n_field: str) -> None:
    """An offline fit's matrices (the collocation matrix, ``size x size``; the design matrix with
    its ridge rows, ``(samples + size) x size``) within the sample limit
    (:func:`spline_msgs_py.validate.max_samples` values), checked before they are allocated;
    :class:`ControllerConfigError` naming ``n_field`` when the basis alone is too large, else
    ``samples_field``."""
    max_samples()  # a bad limit names its variable
    for name, rows in ((n_field, size), (samples_field, samples + size)):
        try:
            check_samples(name, float(rows) * float(size), f"matrix values ({rows} rows x {size} coefficients)")
        except ValueError as exc:
            raise ControllerConfigError(name, str(exc).partition(": ")[2]) from None


def build_basis(spec: Mapping[str, Any], field: str) -> UniformBSplineBasis | TensorBSplineBasis:
    """``{domain: [a, b], n: 5, k: 4}`` (1-D) or ``{axes: [{domain, n, k}, ...]}`` (tensor)."""
    if not isinstance(spec, Mapping):
        raise ControllerConfigError(field, f"expected a mapping with domain and n (or axes), got {spec!r}")
    if "axes" in spec:
        axes = spec["axes"]
        if not isinstance(axes, list) or not axes:
            raise ControllerConfigError(f"{field}.axes", "expected a non-empty list")
        parts = [build_basis(a, f"{field}.axes[{i}]") for i, a in enumerate(axes)]
        try:
            return TensorBSplineBasis(parts)
        except ValueError as exc:  # the tensor product is past the coefficient limit
            raise ControllerConfigError(field, str(exc)) from None
    dom = numbers(section(spec, "domain", field), f"{field}.domain", 2)
    n = int(number(section(spec, "n", field), f"{field}.n", positive=True, integer=True))
    k = int(number(spec.get("k", 4), f"{field}.k", positive=True, integer=True))
    try:
        return UniformBSplineBasis(dom[0], dom[1], n, k)
    except ValueError as exc:
        raise ControllerConfigError(field, str(exc)) from None


_APPROX_KEYS = {"type", "value", "amplitude", "frequency", "domain", "n", "k", "axes", "theta0",
                "gamma", "lower", "upper", "sigma", "nu", "d0", "deadzone", "fit", "adapt"}


def build_approximator(spec: Any, field: str, plant: PlantDescription | None = None, fit_target: str = "drift"):
    """A fixed or adaptive function estimate.

    - a number, or ``{type: constant, value}``;
    - ``{type: cosine, amplitude, frequency}``: ``amplitude cos(frequency x)`` (prior knowledge);
    - ``{type: spline, domain, n, k, theta0, gamma, lower, upper, sigma, nu, d0, deadzone, fit}``:
      an :class:`AdaptiveSpline` (``sigma``: sigma-modification, ``nu``: e-modification,
      ``d0``: dead-zone size, ``deadzone``: ``smooth`` (default) or ``switch``; see
      :meth:`AdaptiveSpline.adapt`). ``fit: {samples: 200}`` fits it offline by least squares to the
      nominal drift (``fit_target='drift'``) or input gain (``'gain'``) of the plant's
      description on the domain (:func:`spline_controller.nominal.scalar_functions`).
    """
    if isinstance(spec, (int, float, str)) and not isinstance(spec, bool):
        return number(spec, field)
    if not isinstance(spec, Mapping):
        raise ControllerConfigError(field, f"expected a number or a mapping, got {spec!r}")
    check_keys(spec, _APPROX_KEYS, field)
    kind = section(spec, "type", field)
    if kind == "constant":
        return number(section(spec, "value", field), f"{field}.value")
    if kind == "cosine":
        amp = number(section(spec, "amplitude", field), f"{field}.amplitude")
        w = number(spec.get("frequency", 1.0), f"{field}.frequency")
        return lambda x: amp * math.cos(w * x)
    if kind != "spline":
        raise ControllerConfigError(f"{field}.type", f"unknown {kind!r} (constant, cosine, spline)")
    basis = build_basis(spec, field)
    theta0: Any = spec.get("theta0", 0.0)
    theta0 = number(theta0, f"{field}.theta0") if not isinstance(theta0, list) else numbers(theta0, f"{field}.theta0")
    fit = spec.get("fit")
    if fit is not None:
        check_keys(fit, {"samples", "ridge"}, f"{field}.fit")
        if plant is None or not isinstance(basis, UniformBSplineBasis):
            raise ControllerConfigError(f"{field}.fit", "offline fitting needs a 1-D basis and a scalar plant")
        m = int(number(fit.get("samples", 200), f"{field}.fit.samples", positive=True, integer=True))
        check_fit_size(m, basis.size, f"{field}.fit.samples", f"{field}.n")
        xs = np.linspace(basis.a, basis.b, m)
        f_fun, g_fun = scalar_functions(plant, f"{field}.fit")
        fun = f_fun if fit_target == "drift" else g_fun
        theta0 = fit_lstsq(basis, xs, [fun(float(x)) for x in xs],
                           ridge=number(fit.get("ridge", 0.0), f"{field}.fit.ridge", nonneg=True))
    gamma = number(spec.get("gamma", 1.0), f"{field}.gamma", positive=True)
    lower = number(spec["lower"], f"{field}.lower") if "lower" in spec else -math.inf
    upper = number(spec["upper"], f"{field}.upper") if "upper" in spec else math.inf
    sigma = number(spec.get("sigma", 0.0), f"{field}.sigma", nonneg=True)
    nu = number(spec.get("nu", 0.0), f"{field}.nu", nonneg=True)
    d0 = number(spec.get("d0", 0.0), f"{field}.d0", nonneg=True)
    deadzone = choice(spec, "deadzone", "smooth", DEADZONE_KINDS, field)
    try:
        return AdaptiveSpline(basis, theta0, gamma, lower=lower, upper=upper, sigma=sigma, nu=nu, d0=d0,
                              deadzone=deadzone)
    except ValueError as exc:
        raise ControllerConfigError(field, str(exc)) from None
