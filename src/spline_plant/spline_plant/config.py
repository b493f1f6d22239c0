"""The typed ``plant`` section of a scenario: which model, its parameters, its initial state.

::

    plant: {model: scalar_affine, params: {f_amp: 1.0}, x0: [0.0]}
"""
from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from spline_msgs_py.scenario import ScenarioError, check_keys, numbers

from .description import describe
from .engine import ControlAffinePlant
from .errors import PlantConfigError
from .models import make_model

__all__ = ["PlantConfig"]


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """``model`` (a name of :data:`spline_plant.models.MODELS`), ``params`` (keyword arguments of
    its factory) and ``x0`` (None: the model's default initial state)."""

    model: str
    params: Mapping[str, Any]
    x0: tuple[float, ...] | None = None

    @classmethod
    def parse(cls, spec: Any, field: str = "plant") -> PlantConfig:
        check_keys(spec, {"model", "params", "x0"}, field)
        if "model" not in spec:
            raise PlantConfigError(f"{field}.model", "missing")
        params = spec.get("params") or {}
        if not isinstance(params, Mapping):
            raise PlantConfigError(f"{field}.params", "expected a mapping")
        x0 = spec.get("x0")
        return cls(str(spec["model"]), copy.deepcopy(dict(params)),
                   None if x0 is None else tuple(numbers(x0, f"{field}.x0")))

    def build(self, field: str = "plant") -> ControlAffinePlant:
        """A new plant model (the simulator's truth model)."""
        try:
            return make_model(self.model, **copy.deepcopy(dict(self.params)))
        except ScenarioError:
            raise
        except ValueError as exc:
            raise PlantConfigError(field, str(exc)) from None

    def initial_state(self, plant: ControlAffinePlant, field: str = "plant") -> np.ndarray:
        if self.x0 is None:
            return plant.default_x0()
        if len(self.x0) != plant.n_states:
            raise PlantConfigError(f"{field}.x0", f"expected {plant.n_states} numbers, got {len(self.x0)}")
        return np.array(self.x0)

    def describe(self) -> Any:
        """The :class:`~spline_msgs_py.description.PlantDescription` of this plant."""
        return describe(self.build(), self.model)
