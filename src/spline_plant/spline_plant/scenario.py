"""Scenario files: load and validate (errors name the field); build the plant.

The controller and reference are built by :mod:`spline_controller.builders` (that package
depends on this one, not the reverse).

A scenario is a YAML file (see ``scenarios/*.yaml``)::

    name: intro_spline_adaptive
    description: ...
    figures: ["Fig 2.4"]
    kind: closed_loop            # or "fit" (offline spline fit, Fig 2.2)
    plant: {model: scalar_affine, params: {}, x0: [0.0]}
    reference: {type: sinusoids, order: 1, outputs: [{terms: [{amplitude: pi, omega: 0.2, phase: pi/2}]}]}
    controller: {type: scalar_tracking, params: {...}}
    timing: {dt: 0.001, duration: 100, substeps: 1}
    settle_time: 50
    realtime: {rate_hz: 1000}

Numbers may be written as small arithmetic expressions of ``pi`` (``2*pi/180``).
"""
from __future__ import annotations

import ast
import copy
import dataclasses
import math
import operator
from collections.abc import Callable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "ScenarioError",
    "Scenario",
    "load_scenario",
    "parse_scenario",
    "list_scenarios",
    "scenario_path",
    "number",
    "numbers",
    "section",
    "check_keys",
]


class ScenarioError(ValueError):
    """A scenario file is malformed; the message starts with the dotted path of the field."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


_OPS: dict[type, Callable[..., float]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
    ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos,
}


def _eval_expr(node: ast.AST) -> float:
    if isinstance(node, ast.Expression):
        return _eval_expr(node.body)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id == "pi":
        return math.pi
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_eval_expr(node.left), _eval_expr(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_eval_expr(node.operand))
    raise ValueError("only numbers, pi and + - * / ** are allowed")


def number(value: Any, field: str, *, positive: bool = False, nonneg: bool = False,
           integer: bool = False) -> float:
    """Parse a scenario number (or ``pi`` expression); ``ScenarioError`` naming ``field``."""
    if isinstance(value, bool) or value is None:
        raise ScenarioError(field, f"expected a number, got {value!r}")
    if isinstance(value, str):
        try:
            v = _eval_expr(ast.parse(value, mode="eval"))
        except (SyntaxError, ValueError, ZeroDivisionError) as exc:
            raise ScenarioError(field, f"cannot read {value!r} as a number ({exc})") from None
    elif isinstance(value, (int, float)):
        v = float(value)
    else:
        raise ScenarioError(field, f"expected a number, got {type(value).__name__}")
    if not math.isfinite(v):
        raise ScenarioError(field, f"must be finite, got {v}")
    if positive and v <= 0:
        raise ScenarioError(field, f"must be > 0, got {v}")
    if nonneg and v < 0:
        raise ScenarioError(field, f"must be >= 0, got {v}")
    if integer and v != int(v):
        raise ScenarioError(field, f"must be an integer, got {v}")
    return v


def numbers(value: Any, field: str, length: int | None = None) -> list[float]:
    if isinstance(value, (int, float, str)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(field, f"expected a list of numbers, got {value!r}")
    out = [number(v, f"{field}[{i}]") for i, v in enumerate(value)]
    if length is not None and len(out) != length:
        raise ScenarioError(field, f"expected {length} numbers, got {len(out)}")
    return out


def section(d: Mapping[str, Any], key: str, field: str, *, required: bool = True,
            default: Any = None) -> Any:
    if not isinstance(d, Mapping):
        raise ScenarioError(field, f"expected a mapping, got {type(d).__name__}")
    if key not in d:
        if required:
            raise ScenarioError(f"{field}.{key}" if field else key, "missing")
        return copy.deepcopy(default)
    return d[key]


def check_keys(d: Mapping[str, Any], allowed: set[str], field: str) -> None:
    if not isinstance(d, Mapping):
        raise ScenarioError(field, f"expected a mapping, got {type(d).__name__}")
    for k in d:
        if k not in allowed:
            raise ScenarioError(f"{field}.{k}" if field else str(k), f"unknown field (allowed: {sorted(allowed)})")


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``raw`` keeps the parsed YAML for builders and recordings."""

    name: str
    description: str
    figures: tuple[str, ...]
    kind: str
    dt: float
    duration: float
    substeps: int
    settle_time: float
    rate_hz: float
    raw: dict[str, Any]
    source: str

    @property
    def plant_spec(self) -> dict[str, Any]:
        return self.raw.get("plant", {})

    def build_plant(self):  # -> ControlAffinePlant
        from spline_plant.models import make_model

        spec = self.plant_spec
        params = section(spec, "params", "plant", required=False, default={}) or {}
        if not isinstance(params, Mapping):
            raise ScenarioError("plant.params", "expected a mapping")
        try:
            return make_model(str(section(spec, "model", "plant")), **params)
        except ScenarioError:
            raise
        except ValueError as exc:
            raise ScenarioError("plant", str(exc)) from None

    def x0(self, plant) -> np.ndarray:
        v = self.plant_spec.get("x0")
        if v is None:
            return plant.default_x0()
        return np.array(numbers(v, "plant.x0", plant.n_states))

_TOP = {"name", "description", "figures", "kind", "plant", "reference", "controller", "timing",
        "settle_time", "realtime", "fit", "notes", "twin_of"}


def parse_scenario(data: Any, source: str = "<memory>") -> Scenario:
    """Validate parsed YAML and return a :class:`Scenario` (raises :class:`ScenarioError`)."""
    if not isinstance(data, Mapping):
        raise ScenarioError("<file>", "a scenario must be a YAML mapping")
    check_keys(data, _TOP, "")
    name = section(data, "name", "")
    if not isinstance(name, str) or not name.replace("_", "").isalnum():
        raise ScenarioError("name", f"must be an identifier, got {name!r}")
    kind = data.get("kind", "closed_loop")
    if kind not in ("closed_loop", "fit"):
        raise ScenarioError("kind", f"must be closed_loop or fit, got {kind!r}")
    figures = data.get("figures", [])
    if not isinstance(figures, list) or not all(isinstance(f, str) for f in figures):
        raise ScenarioError("figures", "expected a list of strings")
    if kind == "fit":
        return Scenario(name, str(data.get("description", "")), tuple(figures), kind, 0.0, 0.0, 1, 0.0,
                        0.0, dict(data), source)
    for key in ("plant", "reference", "controller", "timing"):
        section(data, key, "")
    timing = data["timing"]
    check_keys(timing, {"dt", "duration", "substeps"}, "timing")
    dt = number(section(timing, "dt", "timing"), "timing.dt", positive=True)
    duration = number(section(timing, "duration", "timing"), "timing.duration", positive=True)
    n = round(duration / dt)
    if abs(n * dt - duration) > 1e-9 * max(1.0, duration):
        raise ScenarioError("timing.duration", f"must be a multiple of timing.dt={dt}")
    substeps = int(number(timing.get("substeps", 1), "timing.substeps", positive=True, integer=True))
    settle = number(data.get("settle_time", 0.0), "settle_time", nonneg=True)
    if settle >= duration:
        raise ScenarioError("settle_time", f"must be < timing.duration={duration}")
    rt = data.get("realtime", {}) or {}
    check_keys(rt, {"rate_hz", "command_timeout", "safe_command"}, "realtime")
    rate = number(rt.get("rate_hz", 1.0 / dt), "realtime.rate_hz", positive=True)
    plant = data["plant"]
    check_keys(plant, {"model", "params", "x0"}, "plant")
    check_keys(data["controller"], {"type", "params"}, "controller")
    return Scenario(name, str(data.get("description", "")), tuple(figures), kind, dt, duration,
                    substeps, settle, rate, dict(data), source)


def _scenario_dir() -> Path:
    """The shipped scenarios (package data of ``spline_stack``, found at run time; this module
    does not import it)."""
    try:
        return Path(str(resources.files("spline_stack") / "scenarios"))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "spline_stack" / "spline_stack" / "scenarios"


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in _scenario_dir().glob("*.yaml"))


def scenario_path(name_or_path: str) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.exists():
            raise ScenarioError("<file>", f"no such scenario file: {p}")
        return p
    q = _scenario_dir() / f"{name_or_path}.yaml"
    if not q.exists():
        raise ScenarioError("<name>", f"no shipped scenario {name_or_path!r}; see `spline-stack scenarios`")
    return q


def load_scenario(name_or_path: str) -> Scenario:
    """Load a shipped scenario by name, or a YAML file by path."""
    path = scenario_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError("<file>", f"{path}: not valid YAML: {exc}") from None
    return parse_scenario(data, str(path))


