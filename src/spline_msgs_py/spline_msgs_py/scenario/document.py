"""A scenario document: the sections every node shares, typed; the others kept for their owners.

The top level of a scenario file::

    name: intro_spline_adaptive
    description: ...
    figures: ["Fig 2.4"]
    kind: closed_loop            # or "fit" (an offline spline fit)
    plant: {...}                 # read by the plant package (spline_plant.config)
    reference: {...}             # read by the controller package (spline_controller.config)
    controller: {...}            # read by the controller package
    timing: {dt: 0.001, duration: 100, substeps: 1}
    settle_time: 50
    realtime: {rate_hz: 1000, command_timeout: 0.02, safe_command: [0.0]}

:class:`ScenarioDocument` validates the top level and the shared sections (``timing``,
``realtime``, ``settle_time``) once. The sections that belong to one package (``plant``,
``reference``, ``controller``, ``fit``) are handed to that package's parser as copies through
:meth:`ScenarioDocument.section`; nothing else reads them.
"""
from __future__ import annotations

import copy
import dataclasses
import os
from collections.abc import Iterable, Mapping
from typing import Any

import yaml

from .fields import ScenarioError, check_keys, integer, number, numbers
from .files import read_yaml, scenario_path
from ..validate import (
    MAX_RATE_HZ, MAX_SAMPLES_ENV, MAX_SUBSTEPS, MAX_TIMEOUT, MIN_RATE_HZ, check_samples, max_samples,
)

__all__ = ["Timing", "Realtime", "ScenarioDocument", "parse_document", "load_document", "OWNED_SECTIONS",
           "check_run_size"]

#: Sections parsed by the package that owns them.
OWNED_SECTIONS = ("plant", "reference", "controller", "fit")
_TOP = {"name", "description", "figures", "kind", "timing", "settle_time", "realtime", "notes",
        "twin_of", *OWNED_SECTIONS}


@dataclasses.dataclass(frozen=True)
class Timing:
    """``timing``: sample period ``dt`` [s], run length ``duration`` [s] (a multiple of ``dt``) and
    RK4 ``substeps`` per sample."""

    dt: float
    duration: float
    substeps: int = 1

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.dt)


@dataclasses.dataclass(frozen=True)
class Realtime:
    """``realtime``: loop rate [Hz] (1/86400 .. 100 000; default ``1 / timing.dt`` brought into that
    range), and optional defaults for the plant's ``command_timeout`` [s] (at most 86 400) and
    ``safe_command`` (None: the node's own default)."""

    rate_hz: float
    command_timeout: float | None = None
    safe_command: tuple[float, ...] | None = None


@dataclasses.dataclass(frozen=True)
class ScenarioDocument:
    """A validated scenario file. ``timing`` is None for ``kind: fit``."""

    name: str
    description: str
    figures: tuple[str, ...]
    kind: str
    timing: Timing | None
    settle_time: float
    realtime: Realtime | None
    source: str
    _data: Mapping[str, Any] = dataclasses.field(repr=False, compare=False)

    def has(self, name: str) -> bool:
        return name in self._data

    def section(self, name: str) -> Any:
        """A copy of section ``name`` for its owner's parser (``{}`` when absent)."""
        if name not in OWNED_SECTIONS:
            raise KeyError(f"{name!r} is not a section parsed by its owner ({OWNED_SECTIONS})")
        return copy.deepcopy(self._data.get(name, {}))

    def replace(self, **changes: Any) -> ScenarioDocument:
        """A new validated document with ``dt``, ``duration``, ``substeps`` (of ``timing``) or
        ``settle_time`` changed (e.g. a shorter run of the same scenario). A ``settle_time`` that
        no longer fits a shorter ``duration`` becomes half of it unless given."""
        unknown = set(changes) - {"dt", "duration", "substeps", "settle_time"}
        if unknown:
            raise TypeError(f"replace: unknown field(s) {sorted(unknown)}")
        data = copy.deepcopy(dict(self._data))
        timing = dict(data.get("timing") or {})
        timing.update({k: v for k, v in changes.items() if k != "settle_time"})
        data["timing"] = timing
        if "settle_time" in changes:
            data["settle_time"] = changes["settle_time"]
        elif "duration" in changes and self.settle_time >= float(changes["duration"]):
            data["settle_time"] = float(changes["duration"]) / 2  # the old one no longer fits the shorter run
        return parse_document(data, self.source)

    def to_yaml(self) -> str:
        """The document as YAML (stored in recordings)."""
        return yaml.safe_dump(copy.deepcopy(dict(self._data)), sort_keys=False)


def _timing(spec: Any) -> Timing:
    check_keys(spec, {"dt", "duration", "substeps"}, "timing")
    for key in ("dt", "duration"):
        if key not in spec:
            raise ScenarioError(f"timing.{key}", "missing")
    dt = number(spec["dt"], "timing.dt", positive=True)
    duration = number(spec["duration"], "timing.duration", positive=True)
    substeps = integer(spec.get("substeps", 1), "timing.substeps", positive=True)
    check_run_size(duration, dt, substeps)
    n = round(duration / dt)
    if abs(n * dt - duration) > 1e-9 * max(1.0, duration):
        raise ScenarioError("timing.duration", f"must be a multiple of timing.dt={dt}")
    return Timing(dt, duration, substeps)


def check_run_size(duration: float, dt: float, substeps: int = 1, field: str = "timing.duration") -> int:
    """The samples ``duration / dt + 1`` of a run, checked against the sample limit
    (:func:`spline_msgs_py.validate.max_samples`) before anything is allocated, and ``substeps``
    against :data:`~spline_msgs_py.validate.MAX_SUBSTEPS`; :class:`ScenarioError` naming ``field``
    (or ``timing.substeps``)."""
    if substeps > MAX_SUBSTEPS:
        raise ScenarioError("timing.substeps", f"must be <= {MAX_SUBSTEPS}, got {substeps}")
    max_samples()  # a bad limit names its variable
    try:
        samples = check_samples(field, duration / dt + 1.0, f"samples at dt={dt:g}")
    except ValueError as exc:
        raise ScenarioError(field, str(exc).partition(": ")[2]) from None
    steps, limit = (samples - 1) * substeps, STEPS_PER_SAMPLE_LIMIT * max_samples()
    if steps > limit:
        raise ScenarioError("timing.substeps", f"{samples - 1} samples x {substeps} substeps = {steps} RK4 steps, "
                            f"more than {STEPS_PER_SAMPLE_LIMIT} x the sample limit ({limit}; raise it with "
                            f"{MAX_SAMPLES_ENV} or --max-samples)")
    return samples


#: RK4 steps (samples x substeps) a run may take, per sample of the sample limit.
STEPS_PER_SAMPLE_LIMIT = 10


def _within(v: float, field: str, low: float, high: float) -> float:
    if not low <= v <= high:
        raise ScenarioError(field, f"must be in [{low:g}, {high:g}], got {v:g}")
    return v


def _realtime(spec: Any, dt: float) -> Realtime:
    spec = spec or {}
    check_keys(spec, {"rate_hz", "command_timeout", "safe_command"}, "realtime")
    timeout = spec.get("command_timeout")
    safe = spec.get("safe_command")
    return Realtime(
        _within(number(spec["rate_hz"], "realtime.rate_hz", positive=True), "realtime.rate_hz", MIN_RATE_HZ,
                MAX_RATE_HZ) if "rate_hz" in spec else min(max(1.0 / dt, MIN_RATE_HZ), MAX_RATE_HZ),
        None if timeout is None else _within(number(timeout, "realtime.command_timeout", positive=True),
                                             "realtime.command_timeout", 0.0, MAX_TIMEOUT),
        None if safe is None else tuple(numbers(safe, "realtime.safe_command")),
    )


def parse_document(data: Any, source: str = "<memory>") -> ScenarioDocument:
    """Validate parsed YAML (raises :class:`ScenarioError` naming the field)."""
    if not isinstance(data, Mapping):
        raise ScenarioError("<file>", "a scenario must be a YAML mapping")
    check_keys(data, _TOP, "")
    name = data.get("name")
    if name is None:
        raise ScenarioError("name", "missing")
    if not isinstance(name, str) or not name.replace("_", "").isalnum():
        raise ScenarioError("name", f"must be an identifier, got {name!r}")
    kind = data.get("kind", "closed_loop")
    if kind not in ("closed_loop", "fit"):
        raise ScenarioError("kind", f"must be closed_loop or fit, got {kind!r}")
    figures = data.get("figures", [])
    if not isinstance(figures, list) or not all(isinstance(f, str) for f in figures):
        raise ScenarioError("figures", "expected a list of strings")
    description = str(data.get("description", ""))
    frozen = copy.deepcopy(dict(data))
    if kind == "fit":
        return ScenarioDocument(name, description, tuple(figures), kind, None, 0.0, None, source, frozen)
    for key in ("plant", "reference", "controller", "timing"):
        if key not in data:
            raise ScenarioError(key, "missing")
    timing = _timing(data["timing"])
    settle = number(data.get("settle_time", 0.0), "settle_time", nonneg=True)
    if settle >= timing.duration:
        raise ScenarioError("settle_time", f"must be < timing.duration={timing.duration}")
    realtime = _realtime(data.get("realtime"), timing.dt)
    return ScenarioDocument(name, description, tuple(figures), kind, timing, settle, realtime, source, frozen)


def load_document(name_or_path: str, extra: Iterable[str | os.PathLike[str]] = ()) -> ScenarioDocument:
    """Find (see :mod:`.files`), read and validate a scenario file."""
    path = scenario_path(name_or_path, extra)
    return parse_document(read_yaml(path), str(path))
