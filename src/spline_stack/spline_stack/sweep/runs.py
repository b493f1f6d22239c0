"""One run of a sweep, and the table row it becomes.

:func:`run_one` is a pure function of ``(spec, run)``: it builds the run's scenario, simulates it
in-process (:func:`spline_stack.simulate.run_scenario`), and flattens ``metrics.json``'s
fields into columns (``rms_e_settled.y``, ``max_abs_u.u``). It never raises for a bad run: an
exception becomes ``status = failed`` with the error, a non-finite trajectory or metric
``status = diverged``. Engines call it in worker processes; nothing in it depends on the engine.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .spec import SweepSpec

__all__ = ["PER_OUTPUT", "PER_INPUT", "PER_STATE", "SCALARS", "metric_columns", "columns", "run_one",
           "run_trajectory", "STATUSES"]

PER_OUTPUT = ("rms_e", "max_abs_e", "rms_e_settled", "max_abs_e_settled")
PER_INPUT = ("max_abs_u",)
PER_STATE = ("max_abs_x",)
SCALARS = ("max_abs_theta", "theta_norm_final")
STATUSES = ("ok", "failed", "diverged")


def _scenario(spec: SweepSpec, run: int):
    from ..scenario import parse_scenario

    return parse_scenario(spec.scenario_for(run), f"{spec.scenario} (run {run})")


def metric_columns(spec: SweepSpec) -> list[str]:
    """The metric columns of a sweep, from the nominal scenario's signal names (the varied values
    are numbers; they never change which outputs, inputs and states there are)."""
    from ..scenario import parse_scenario

    scn = parse_scenario(spec.scenario_data, spec.scenario)
    plant = scn.build_plant()
    cols = [f"{m}.{n}" for m in PER_OUTPUT for n in plant.outputs.names]
    cols += [f"{m}.{n}" for m in PER_INPUT for n in plant.inputs.names]
    cols += [f"{m}.{n}" for m in PER_STATE for n in plant.states.names]
    return cols + list(SCALARS)


def columns(spec: SweepSpec, metrics: list[str]) -> list[str]:
    """Every column of ``runs.csv``, in order."""
    return ["run", "seed", "status", *spec.paths, *metrics, "error"]


def _flatten(m: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for family, names in ((PER_OUTPUT, m.get("outputs", [])), (PER_INPUT, m.get("inputs", [])),
                          (PER_STATE, m.get("states", []))):
        for key in family:
            for name, v in zip(names, m.get(key) or []):
                out[f"{key}.{name}"] = v
    for key in SCALARS:
        if key in m:
            out[key] = m[key]
    return out


def _finite(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and math.isfinite(v))


def run_one(spec: SweepSpec, run: int, metrics: list[str]) -> dict[str, Any]:
    """The row of run ``run``: ``run``, ``seed``, ``status``, the varied values, the metrics and
    ``error`` (empty when ``ok``)."""
    from ..simulate import run_scenario, scenario_metrics

    values = spec.values(run)
    row: dict[str, Any] = {"run": run, "seed": spec.run_seed(run), "status": "ok",
                           **dict(zip(spec.paths, values)), **{c: None for c in metrics}, "error": ""}
    try:
        scn = _scenario(spec, run)
        with np.errstate(all="ignore"):
            res = run_scenario(scn)
            m = scenario_metrics(scn, res)
    except Exception as exc:  # noqa: BLE001 - a run that raises is a row, never a crash of the sweep
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:500]
        return row
    flat = _flatten(m)
    for c in metrics:
        row[c] = flat.get(c)
    if not np.all(np.isfinite(res.x)) or not np.all(np.isfinite(res.u)) or not all(map(_finite, flat.values())):
        row["status"] = "diverged"
        bad = [c for c in metrics if not _finite(row[c])]
        row["error"] = f"non-finite {'trajectory' if not bad else ', '.join(bad[:4])}"
    return row


def run_trajectory(spec: SweepSpec, run: int):
    """The :class:`~spline_stack.closed_loop.SimResult` of run ``run`` (for the worst-run plots)."""
    from ..simulate import run_scenario

    with np.errstate(all="ignore"):
        return run_scenario(_scenario(spec, run))
