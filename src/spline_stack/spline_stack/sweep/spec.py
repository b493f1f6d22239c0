"""Sweep specifications: which scenario, how many runs, which fields vary and how.

A spec is a small YAML document::

    scenario: intro_spline_adaptive        # a shipped name or a path
    samples: 64                            # Monte Carlo draws, or ``grid``
    seed: 7
    vary:                                  # dotted paths into the scenario; integers index lists
      controller.params.f_hat.gamma: {uniform: [10, 100]}
      plant.x0.0: {uniform: [-2, 2]}
      # also {normal: [mean, std]}, {choice: [a, b, c]}, {grid: [v1, v2, ...]}

A path names a value written in the scenario file, or a field the file leaves at its default
(``plant.params.m_f``): then its parent must be written, and the scenario must accept the field
(checked at start-up by building run 0). Every error names the spec key
(``vary.plant.x0.7: ...``).

Draws are a function of ``(seed, run)`` only: run ``i`` uses
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``, drawing the varied paths in
the order the spec lists them; the seeds of the plant's noise and disturbance become the run's
own seed (:meth:`SweepSpec.run_seed`), so each run sees its own noise sequence. The same spec gives the same values whatever the engine, the
worker count or the order in which runs complete.
"""
from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from spline_msgs_py.scenario import ScenarioError, number, read_yaml, scenario_path

from ..errors import StackError

__all__ = ["SweepSpecError", "Variation", "SweepSpec", "parse_spec", "load_spec", "apply_values",
           "get_path", "MAX_RUNS"]

MAX_RUNS = 1_000_000
"""Largest number of runs a spec may ask for (a grid's product included)."""

DISTRIBUTIONS = ("uniform", "normal", "choice", "grid")


class SweepSpecError(StackError, ScenarioError):
    """A sweep spec is malformed; the message starts with the spec key (``vary.plant.x0.0``)."""


@dataclasses.dataclass(frozen=True)
class Variation:
    """One varied path: ``kind`` in :data:`DISTRIBUTIONS` and its arguments."""

    path: str
    kind: str
    args: tuple[Any, ...]

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "normal":
            return float(rng.normal(self.args[0], self.args[1]))
        if self.kind == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        raise AssertionError(f"{self.kind} is not drawn at random")


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep.

    Attributes
    ----------
    scenario : str
        The name or path as written in the spec.
    scenario_data : dict
        The scenario file's parsed YAML (sent to the workers, so a remote cluster needs no files).
    runs : int
        Number of runs (``samples``, or the grid's product).
    grid : bool
        ``samples: grid``: the runs are the Cartesian product of the ``grid`` lists, first path
        slowest.
    seed : int
    vary : tuple of Variation
    """

    scenario: str
    scenario_data: dict[str, Any]
    runs: int
    grid: bool
    seed: int
    vary: tuple[Variation, ...]
    source: str = "<memory>"

    @property
    def paths(self) -> list[str]:
        return [v.path for v in self.vary]

    def run_seed(self, run: int) -> int:
        """The seed of run ``run``: a 32-bit integer from ``SeedSequence(seed, spawn_key=(run,))``
        (exact as a scenario number, which is read as a float)."""
        return int(np.random.SeedSequence(self.seed, spawn_key=(run,)).generate_state(1, dtype=np.uint32)[0])

    def values(self, run: int) -> list[Any]:
        """The varied values of run ``run``, in the spec's order."""
        if not 0 <= run < self.runs:
            raise IndexError(f"run {run} outside 0..{self.runs - 1}")
        if self.grid:
            sizes = [len(v.args) for v in self.vary]
            idx = np.unravel_index(run, sizes)
            return [v.args[int(i)] for v, i in zip(self.vary, idx)]
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(run,)))
        return [v.draw(rng) for v in self.vary]

    def scenario_for(self, run: int) -> dict[str, Any]:
        """The scenario document of run ``run``: a fresh copy with the varied values set, and
        every seed of the plant's noise and disturbance (``plant.noise.state.seed``...) set to
        :meth:`run_seed` unless the spec varies it."""
        paths, values = list(self.paths), list(self.values(run))
        plant = self.scenario_data.get("plant")
        if isinstance(plant, Mapping):
            for section in ("noise", "disturbance"):
                sub = plant.get(section)
                if not isinstance(sub, Mapping):
                    continue
                for key, spec in sub.items():
                    path = f"plant.{section}.{key}.seed"
                    if isinstance(spec, Mapping) and "seed" in spec and path not in paths:
                        paths.append(path)
                        values.append(self.run_seed(run))
        return apply_values(self.scenario_data, paths, values)


def _split(path: str) -> list[str | int]:
    return [int(p) if p.lstrip("-").isdigit() else p for p in path.split(".")]


def get_path(data: Any, path: str) -> Any:
    """The value at dotted ``path`` (integers index lists); :class:`KeyError` naming the first
    missing part."""
    node = data
    done: list[str] = []
    for part in _split(path):
        if isinstance(node, Mapping) and not isinstance(part, int) and part in node:
            node = node[part]
        elif isinstance(node, Mapping) and isinstance(part, int) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            node = node[part]
        else:
            where = ".".join(done) or "the scenario"
            if isinstance(node, Mapping):
                have = f"keys: {', '.join(map(str, node))}"
            elif isinstance(node, list):
                have = f"a list of {len(node)}"
            else:
                have = f"a {type(node).__name__}"
            raise KeyError(f"{part!r} not in {where} ({have})")
        done.append(str(part))
    return node


def apply_values(data: Mapping[str, Any], paths: Sequence[str], values: Sequence[Any]) -> dict[str, Any]:
    """A copy of ``data`` with each ``paths[i]`` set to ``values[i]``.

    The copy goes through JSON so that YAML aliases (``*anchor``) become independent objects:
    setting one path never changes another.
    """
    out = json.loads(json.dumps(data))
    for path, value in zip(paths, values):
        parts = _split(path)
        parent = get_path(out, ".".join(map(str, parts[:-1]))) if len(parts) > 1 else out
        parent[parts[-1]] = value
    return out


def _numeric_pair(value: Any, field: str, *, positive_second: bool = False) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise SweepSpecError(field, f"expected two numbers, got {value!r}")
    try:
        a = number(value[0], f"{field}[0]")
        b = number(value[1], f"{field}[1]")
    except ScenarioError as exc:
        raise SweepSpecError(exc.field, exc.problem) from None
    if positive_second and b < 0:
        raise SweepSpecError(f"{field}[1]", f"the standard deviation must be >= 0, got {b}")
    return a, b


def _variation(path: str, spec: Any, current: Any) -> Variation:
    field = f"vary.{path}"
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise SweepSpecError(field, f"expected one of {{{', '.join(f'{d}: ...' for d in DISTRIBUTIONS)}}}, got {spec!r}")
    ((kind, arg),) = spec.items()
    if kind not in DISTRIBUTIONS:
        raise SweepSpecError(f"{field}.{kind}", f"unknown distribution (one of {', '.join(DISTRIBUTIONS)})")
    if isinstance(current, (Mapping, list)):
        raise SweepSpecError(field, f"names a {'mapping' if isinstance(current, Mapping) else 'list'}, "
                             "not a value; vary one of its fields")
    if kind == "uniform":
        a, b = _numeric_pair(arg, f"{field}.uniform")
        if not a <= b:
            raise SweepSpecError(f"{field}.uniform", f"needs low <= high, got [{a}, {b}]")
        return Variation(path, kind, (a, b))
    if kind == "normal":
        return Variation(path, kind, _numeric_pair(arg, f"{field}.normal", positive_second=True))
    if not isinstance(arg, list) or not arg:
        raise SweepSpecError(f"{field}.{kind}", f"expected a non-empty list of values, got {arg!r}")
    for i, v in enumerate(arg):
        if isinstance(v, (Mapping, list)) or v is None:
            raise SweepSpecError(f"{field}.{kind}[{i}]", f"expected a plain value, got {v!r}")
        if isinstance(v, float) and not math.isfinite(v):
            raise SweepSpecError(f"{field}.{kind}[{i}]", f"must be finite, got {v}")
    return Variation(path, kind, tuple(arg))


def parse_spec(data: Any, source: str = "<memory>", *, base: Path | None = None) -> SweepSpec:
    """Validate a parsed spec; :class:`SweepSpecError` names the key at fault.

    ``base`` is the folder relative scenario paths are resolved against (the spec's folder).
    """
    if not isinstance(data, Mapping):
        raise SweepSpecError("<spec>", f"expected a mapping, got {type(data).__name__}")
    allowed = {"scenario", "samples", "seed", "vary"}
    for k in data:
        if k not in allowed:
            raise SweepSpecError(str(k), f"unknown key (allowed: {', '.join(sorted(allowed))})")
    if "scenario" not in data or not isinstance(data["scenario"], str) or not data["scenario"]:
        raise SweepSpecError("scenario", f"expected a scenario name or path, got {data.get('scenario')!r}")
    name = data["scenario"]
    try:
        path = scenario_path(name)
    except ScenarioError:
        if base is not None and (base / name).is_file():
            path = base / name
        else:
            raise SweepSpecError("scenario", f"no scenario {name!r} (a shipped name or a .yaml path; "
                                 "see `spline-stack scenarios`)") from None
    try:
        scenario_data = read_yaml(path)
    except ScenarioError as exc:
        raise SweepSpecError("scenario", exc.problem) from None
    if not isinstance(scenario_data, Mapping):
        raise SweepSpecError("scenario", f"{path}: not a scenario mapping")
    seed_v = data.get("seed", 0)
    if isinstance(seed_v, bool) or not isinstance(seed_v, int) or seed_v < 0:
        raise SweepSpecError("seed", f"expected an integer >= 0, got {seed_v!r}")
    vary_v = data.get("vary", {})
    if not isinstance(vary_v, Mapping):
        raise SweepSpecError("vary", f"expected a mapping of paths to distributions, got {vary_v!r}")
    vary = []
    absent = []
    for p, spec in vary_v.items():
        if not isinstance(p, str) or not p:
            raise SweepSpecError(f"vary.{p}", "a path is a dotted string")
        try:
            current = get_path(scenario_data, p)
        except KeyError as exc:
            current = _absent_field(scenario_data, p, name, exc)
            absent.append(p)
        vary.append(_variation(p, spec, current))
    samples = data.get("samples", 1)
    kinds = {v.kind for v in vary}
    if samples == "grid":
        if not vary:
            raise SweepSpecError("samples", "grid needs at least one varied path")
        not_grid = [v.path for v in vary if v.kind != "grid"]
        if not_grid:
            raise SweepSpecError(f"vary.{not_grid[0]}", "samples: grid takes only {grid: [...]} variations")
        runs = math.prod(len(v.args) for v in vary)
        grid = True
    else:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise SweepSpecError("samples", f"expected an integer >= 1 or 'grid', got {samples!r}")
        if "grid" in kinds:
            path = next(v.path for v in vary if v.kind == "grid")
            raise SweepSpecError(f"vary.{path}", "a grid variation needs samples: grid")
        runs, grid = samples, False
    if runs > MAX_RUNS:
        raise SweepSpecError("samples", f"{runs} runs is more than the limit of {MAX_RUNS}")
    spec_ = SweepSpec(name, dict(scenario_data), runs, grid, int(seed_v), tuple(vary), source)
    for p in absent:
        _probe(spec_, p)
    return spec_


def _absent_field(data: Any, path: str, name: str, exc: KeyError) -> None:
    """A path whose last key is not written in the scenario: admitted when its parent is a
    mapping (a model parameter left at its default, say); :func:`_probe` then checks that the
    scenario accepts the field."""
    parts = path.split(".")
    try:
        parent = get_path(data, ".".join(parts[:-1])) if len(parts) > 1 else data
    except KeyError as exc2:
        raise SweepSpecError(f"vary.{path}", f"not a path of scenario {name!r}: {exc2.args[0]}") from None
    if not isinstance(parent, Mapping) or parts[-1].lstrip("-").isdigit():
        raise SweepSpecError(f"vary.{path}", f"not a path of scenario {name!r}: {exc.args[0]}")
    return None


def _probe(spec: SweepSpec, path: str) -> None:
    """Build run 0's scenario with only ``path`` varied: a field the scenario does not know fails
    here, at start-up, instead of failing every run."""
    from ..scenario import parse_scenario

    i = spec.paths.index(path)
    doc = apply_values(spec.scenario_data, [path], [spec.values(0)[i]])
    try:
        scn = parse_scenario(doc, spec.scenario)
        if scn.kind == "closed_loop":
            scn.build_plant()
            scn.build_controller()
    except (ScenarioError, ValueError, TypeError, KeyError) as exc:
        raise SweepSpecError(f"vary.{path}", f"not written in scenario {spec.scenario!r}, "
                             f"and the scenario does not accept it: {exc}") from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a spec file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepSpecError("<file>", f"{p}: cannot read ({exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SweepSpecError("<file>", f"{p}: not valid YAML: {exc}") from None
    return parse_spec(data, str(p), base=p.parent)
