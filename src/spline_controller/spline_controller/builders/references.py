"""Builders of the references (``reference.type``: sinusoids, constant, smooth_steps).

A per-output reference (``sinusoids``) marks an output that is only reported, not tracked, with
``tracked: false`` on its row (``outputs[i].tracked``, default true): its row is a placeholder
that the controller may ignore and the metrics leave out. The reference model of the aircraft
(``aircraft_reference_model``) is built in :mod:`.aircraft`.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from spline_msgs_py.scenario import check_keys, number, numbers, section

from ..errors import ControllerConfigError
from ..references import ConstantReference, MultiReference, SinusoidSum, SinusoidTerm, SmoothStep

__all__ = ["build_sinusoids", "build_constant", "build_smooth_steps", "sinusoid_output"]


def sinusoid_output(spec: Mapping[str, Any], order: int, field: str, *, allow_tracked: bool = False) -> SinusoidSum:
    """One scalar sum of sinusoids: ``{terms: [{amplitude, omega, phase, kind}], offset}`` (and
    ``tracked`` when ``allow_tracked``)."""
    check_keys(spec, {"terms", "offset"} | ({"tracked"} if allow_tracked else set()), field)
    tracked = spec.get("tracked", True)
    if not isinstance(tracked, bool):
        raise ControllerConfigError(f"{field}.tracked", f"expected true or false, got {tracked!r}")
    terms_spec = section(spec, "terms", field, required=False, default=[])
    if not isinstance(terms_spec, list):
        raise ControllerConfigError(f"{field}.terms", "expected a list")
    terms = []
    for i, ts in enumerate(terms_spec):
        f = f"{field}.terms[{i}]"
        check_keys(ts, {"amplitude", "omega", "phase", "kind"}, f)
        kind = ts.get("kind", "sin")
        if kind not in ("sin", "cos"):
            raise ControllerConfigError(f"{f}.kind", f"must be sin or cos, got {kind!r}")
        phase = number(ts.get("phase", 0.0), f"{f}.phase") + (math.pi / 2 if kind == "cos" else 0.0)
        terms.append(SinusoidTerm(number(section(ts, "amplitude", f), f"{f}.amplitude"),
                                  number(section(ts, "omega", f), f"{f}.omega"), phase))
    return SinusoidSum(terms, number(spec.get("offset", 0.0), f"{field}.offset"), order=order, tracked=tracked)


def _order(spec: Mapping[str, Any], field: str) -> int:
    """``order``: how many derivatives of the reference are given (default 2)."""
    return int(number(spec.get("order", 2), f"{field}.order", nonneg=True, integer=True))


def _order_and_outputs(spec: Mapping[str, Any], field: str) -> tuple[int, list[Any]]:
    """``order`` and the non-empty ``outputs`` list of a per-output reference."""
    check_keys(spec, {"type", "order", "outputs"}, field)
    order = _order(spec, field)
    outs = section(spec, "outputs", field)
    if not isinstance(outs, list) or not outs:
        raise ControllerConfigError(f"{field}.outputs", "expected a non-empty list")
    return order, outs


def _combined(parts: list[Any]):
    """One output's reference as is; several stacked into a :class:`MultiReference`."""
    return parts[0] if len(parts) == 1 else MultiReference(parts)


def build_sinusoids(spec: Mapping[str, Any], field: str):
    order, outs = _order_and_outputs(spec, field)
    parts = [sinusoid_output(o, order, f"{field}.outputs[{i}]", allow_tracked=True) for i, o in enumerate(outs)]
    if not any(p.tracked[0] for p in parts):
        raise ControllerConfigError(f"{field}.outputs", "every output is marked tracked: false; track at least one")
    return _combined(parts)


def build_constant(spec: Mapping[str, Any], field: str):
    check_keys(spec, {"type", "order", "values"}, field)
    order = _order(spec, field)
    return ConstantReference(numbers(section(spec, "values", field), f"{field}.values"), order=order)


def build_smooth_steps(spec: Mapping[str, Any], field: str):
    order, outs = _order_and_outputs(spec, field)
    parts = []
    for i, o in enumerate(outs):
        f = f"{field}.outputs[{i}]"
        check_keys(o, {"from", "to", "start", "duration"}, f)
        parts.append(SmoothStep(number(o.get("from", 0.0), f"{f}.from"), number(section(o, "to", f), f"{f}.to"),
                                number(o.get("start", 0.0), f"{f}.start"),
                                number(section(o, "duration", f), f"{f}.duration", positive=True), order=order))
    return _combined(parts)
