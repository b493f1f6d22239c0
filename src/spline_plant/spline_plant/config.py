"""The typed ``plant`` section of a scenario: which model, its parameters, its initial state,
and optionally seeded measurement noise and an input disturbance (:mod:`spline_plant.noise`).

::

    plant: {model: scalar_affine, params: {f_amp: 1.0}, x0: [0.0]}
    plant:
      model: scalar_affine
      noise: {state: {kind: uniform, bound: 0.05, seed: 3}}       # added to the measured state
      disturbance: {input: {kind: sine, amplitude: 0.2, omega: 0.5}}  # added to the applied input

Kinds and their fields: ``uniform`` (``bound``, ``seed``), ``gaussian`` (``std``, ``seed``),
``sine`` (``amplitude``, ``omega`` [rad/s], ``phase`` [rad], default 0), ``constant``
(``value``). A size is one number (every component) or one per state (``noise.state``) or per
input (``disturbance.input``).
"""
from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from spline_msgs_py.scenario import ScenarioError, check_keys, integer, number, numbers, section

from .description import describe
from .engine import ControlAffinePlant
from .errors import PlantConfigError
from .models import make_model
from .noise import INPUT_STREAM, NOISE_KINDS, STATE_STREAM, Perturbations, SignalNoise

__all__ = ["PlantConfig"]


_SIZE_KEY = {"uniform": "bound", "gaussian": "std", "sine": "amplitude", "constant": "value"}


@dataclasses.dataclass(frozen=True)
class NoiseSpec:
    """One parsed noise or disturbance signal; the component count is checked against the plant
    by :meth:`PlantConfig.perturbations`."""

    kind: str
    size: tuple[float, ...]
    seed: int = 0
    omega: float = 0.0
    phase: float = 0.0
    field: str = ""

    @classmethod
    def parse(cls, spec: Any, field: str) -> NoiseSpec:
        if not isinstance(spec, Mapping):
            raise PlantConfigError(field, f"expected a mapping, got {spec!r}")
        kind = section(spec, "kind", field)
        if kind not in NOISE_KINDS:
            raise PlantConfigError(f"{field}.kind", f"must be one of {list(NOISE_KINDS)}, got {kind!r}")
        key = _SIZE_KEY[kind]
        allowed = {"kind", key} | ({"seed"} if kind in ("uniform", "gaussian") else set()) | (
            {"omega", "phase"} if kind == "sine" else set())
        check_keys(spec, allowed, field)
        raw = section(spec, key, field)
        size = tuple(numbers(raw, f"{field}.{key}"))
        for i, v in enumerate(size):
            if kind != "constant" and v < 0:
                name = f"{field}.{key}" if not isinstance(raw, list) else f"{field}.{key}[{i}]"
                raise PlantConfigError(name, f"must be >= 0, got {v}")
        seed = integer(section(spec, "seed", field), f"{field}.seed", nonneg=True) if "seed" in allowed else 0
        omega = number(section(spec, "omega", field), f"{field}.omega") if kind == "sine" else 0.0
        phase = number(spec.get("phase", 0.0), f"{field}.phase") if kind == "sine" else 0.0
        return cls(kind, size, seed, omega, phase, field)

    def build(self, n: int, stream: int, what: str) -> SignalNoise:
        size = self.size
        if len(size) == 1:
            size = size * n
        elif len(size) != n:
            raise PlantConfigError(f"{self.field}.{_SIZE_KEY[self.kind]}",
                                   f"expected 1 number or {n}, one per {what}; got {len(size)}")
        return SignalNoise(self.kind, size, self.seed, self.omega, self.phase, stream)


def _check_magnitudes(value: Any, field: str) -> None:
    """Every number in ``value`` (nested mappings and lists) passes :func:`number`, naming its path;
    the model's own checks (when it is built) come after."""
    if isinstance(value, Mapping):
        for k, v in value.items():
            _check_magnitudes(v, f"{field}.{k}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_magnitudes(v, f"{field}[{i}]")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        number(value, field)


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """``model`` (a name of :data:`spline_plant.models.MODELS`), ``params`` (keyword arguments of
    its factory), ``x0`` (None: the model's default initial state), and the optional measurement
    noise ``noise.state`` and input disturbance ``disturbance.input``."""

    model: str
    params: Mapping[str, Any]
    x0: tuple[float, ...] | None = None
    noise: NoiseSpec | None = None
    disturbance: NoiseSpec | None = None

    @classmethod
    def parse(cls, spec: Any, field: str = "plant") -> PlantConfig:
        """Check the section (every number of ``params`` finite and of a sane magnitude, see
        :func:`spline_msgs_py.scenario.number`; the model checks the rest when it is built)."""
        check_keys(spec, {"model", "params", "x0", "noise", "disturbance"}, field)
        if "model" not in spec:
            raise PlantConfigError(f"{field}.model", "missing")
        params = spec.get("params") or {}
        if not isinstance(params, Mapping):
            raise PlantConfigError(f"{field}.params", "expected a mapping")
        _check_magnitudes(params, f"{field}.params")
        x0 = spec.get("x0")
        signals: dict[str, NoiseSpec | None] = {}
        for key, sub in (("noise", "state"), ("disturbance", "input")):
            sec = spec.get(key)
            if sec is None:
                signals[key] = None
                continue
            check_keys(sec, {sub}, f"{field}.{key}")
            signals[key] = NoiseSpec.parse(section(sec, sub, f"{field}.{key}"), f"{field}.{key}.{sub}")
        return cls(str(spec["model"]), copy.deepcopy(dict(params)),
                   None if x0 is None else tuple(numbers(x0, f"{field}.x0")),
                   signals["noise"], signals["disturbance"])

    def perturbations(self, plant: ControlAffinePlant, dt: float) -> Perturbations | None:
        """The plant's measurement noise and input disturbance at period ``dt``; None if it has
        neither (the run is then exactly the unperturbed one)."""
        if self.noise is None and self.disturbance is None:
            return None
        return Perturbations(
            None if self.noise is None else self.noise.build(plant.n_states, STATE_STREAM, "state"),
            None if self.disturbance is None else self.disturbance.build(plant.n_inputs, INPUT_STREAM, "input"),
            float(dt))

    def build(self, field: str = "plant") -> ControlAffinePlant:
        """A new plant model (the simulator's truth model)."""
        try:
            return make_model(self.model, **copy.deepcopy(dict(self.params)))
        except ScenarioError:
            raise
        except (ValueError, ArithmeticError) as exc:  # ArithmeticError: parameters too far apart to combine
            problem = str(exc) if isinstance(exc, ValueError) else f"out of range ({exc})"
            raise PlantConfigError(field, problem) from None

    def initial_state(self, plant: ControlAffinePlant, field: str = "plant") -> np.ndarray:
        if self.x0 is None:
            return plant.default_x0()
        if len(self.x0) != plant.n_states:
            raise PlantConfigError(f"{field}.x0", f"expected {plant.n_states} numbers, got {len(self.x0)}")
        return np.array(self.x0)

    def describe(self) -> Any:
        """The :class:`~spline_msgs_py.description.PlantDescription` of this plant."""
        return describe(self.build(), self.model)
