"""The plant description: what a controller may know of the plant it is connected to.

The plant node publishes it once on ``/plant/description`` (``std_msgs/String`` holding JSON;
reliable and transient-local, so a node that starts later still receives it), in the way
``robot_state_publisher`` publishes ``/robot_description``. The controller and reference nodes
build their signal layouts and the controller's nominal model from it, never from the
simulator's model objects.

JSON form::

    {"format": 1, "model": "aircraft_linear",
     "states":  {"names": ["alpha", ...], "units": ["rad", ...]},
     "inputs":  {...}, "outputs": {...},
     "x0": [0.0, ...],
     "nominal": {"A": [[...]], "B": [[...]], "jet": {...}, ...}}

``nominal`` holds plain numbers, lists and mappings only: the parameters and matrices of the
model (see :func:`spline_plant.description.describe` for each family).
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

from .errors import SplineMsgsError
from .signals import Signals, SignalSet

__all__ = ["FORMAT", "DescriptionError", "PlantDescription"]

FORMAT = 1


class DescriptionError(SplineMsgsError, ValueError):
    """A plant description is malformed (the message names the field)."""


def _plain(value: Any, field: str) -> Any:
    """``value`` as JSON data (tuples to lists, numpy scalars and arrays to floats and lists)."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise DescriptionError(f"{field}: not finite ({value})")
        return value
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{field}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{field}[{i}]") for i, v in enumerate(value)]
    raise DescriptionError(f"{field}: {type(value).__name__} is not plain data")


@dataclasses.dataclass(frozen=True)
class PlantDescription(SignalSet):
    """Model name, signal names and units, default initial state and nominal data of a plant."""

    model: str
    states: Signals
    inputs: Signals
    outputs: Signals
    x0: tuple[float, ...]
    nominal: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "x0", tuple(float(v) for v in self.x0))
        if len(self.x0) != len(self.states):
            raise DescriptionError(f"x0: {len(self.x0)} values for {len(self.states)} states")
        object.__setattr__(self, "nominal", _plain(dict(self.nominal), "nominal"))

    def get(self, key: str, default: Any = None) -> Any:
        """A copy of ``nominal[key]`` (``default`` when absent)."""
        return copy.deepcopy(self.nominal.get(key, default))

    def to_json(self) -> str:
        sig = {k: {"names": list(s.names), "units": list(s.units)}
               for k, s in (("states", self.states), ("inputs", self.inputs), ("outputs", self.outputs))}
        return json.dumps({"format": FORMAT, "model": self.model, **sig, "x0": list(self.x0),
                           "nominal": self.nominal}, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> PlantDescription:
        """Parse :meth:`to_json`'s output (:class:`DescriptionError` naming the field)."""
        try:
            data = json.loads(text)
        except (TypeError, ValueError) as exc:
            raise DescriptionError(f"<json>: not valid JSON ({exc})") from None
        if not isinstance(data, dict):
            raise DescriptionError("<json>: expected an object")
        if data.get("format") != FORMAT:
            raise DescriptionError(f"format: expected {FORMAT}, got {data.get('format')!r}")
        try:
            signals = {}
            for key in ("states", "inputs", "outputs"):
                s = data[key]
                signals[key] = Signals(tuple(s["names"]), tuple(s["units"]))
            return cls(str(data["model"]), x0=tuple(data["x0"]), nominal=data.get("nominal", {}), **signals)
        except KeyError as exc:
            raise DescriptionError(f"{exc.args[0]}: missing") from None
        except (TypeError, ValueError) as exc:
            if isinstance(exc, DescriptionError):
                raise
            raise DescriptionError(f"<json>: {exc}") from None
