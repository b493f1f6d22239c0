"""The typed ``reference`` and ``controller`` sections of a scenario.

::

    reference: {type: sinusoids, order: 1, outputs: [...]}
    controller: {type: scalar_tracking, params: {lam: 1.0, ...}}

The type-specific contents (``outputs``, ``params``) are read by the builder of that type
(:mod:`spline_controller.builders`), the only reader of its part of the file.
"""
from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from typing import Any

from spline_msgs_py.scenario import integer
from spline_msgs_py.validate import MAX_ORDER
from .errors import ControllerConfigError

__all__ = ["ReferenceConfig", "ControllerConfig", "BuildContext"]


def _type_and_body(spec: Any, field: str) -> tuple[str, dict[str, Any]]:
    if not isinstance(spec, Mapping):
        raise ControllerConfigError(field, f"expected a mapping, got {type(spec).__name__}")
    if "type" not in spec:
        raise ControllerConfigError(f"{field}.type", "missing")
    return str(spec["type"]), copy.deepcopy(dict(spec))


@dataclasses.dataclass(frozen=True)
class ReferenceConfig:
    """``type``, ``order`` (derivatives of each output the reference provides, default 2) and the
    whole section for the type's builder (``spec``)."""

    type: str
    order: int
    spec: Mapping[str, Any]

    @classmethod
    def parse(cls, spec: Any, field: str = "reference") -> ReferenceConfig:
        kind, body = _type_and_body(spec, field)
        order = integer(body.get("order", 2), f"{field}.order", nonneg=True, maximum=MAX_ORDER)  # derivatives given
        return cls(kind, order, body)


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """``type`` and ``params`` (for the type's builder)."""

    type: str
    params: Mapping[str, Any]

    @classmethod
    def parse(cls, spec: Any, field: str = "controller") -> ControllerConfig:
        kind, body = _type_and_body(spec, field)
        extra = set(body) - {"type", "params"}
        if extra:
            raise ControllerConfigError(f"{field}.{sorted(extra)[0]}", "unknown field (allowed: ['params', 'type'])")
        params = body.get("params") or {}
        if not isinstance(params, Mapping):
            raise ControllerConfigError(f"{field}.params", f"expected a mapping, got {type(params).__name__}")
        return cls(kind, dict(params))


@dataclasses.dataclass(frozen=True)
class BuildContext:
    """What a controller builder may know of the rest of the scenario: the reference's order and
    type (``""``: not known, e.g. a controller built on its own)."""

    reference_order: int = 2
    reference_type: str = ""
