"""Controller-specific metrics and figures, added to ``metrics.json`` and the plots by both
``simulate`` and ``analyze``, keyed by the scenario's ``controller.type``.

For a recording, the controller's internal signals (e.g. the aircraft reference model ``x_m``)
are not on the wire; :func:`replay_extras` recovers them by re-running the controller offline on
the recorded states and references (the same regression replay as ``replay --controller``).
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from . import plots

__all__ = ["REPORTS", "report", "tracked_outputs"]


def _aircraft(scn, res, plant, out: Path, title: str) -> dict[str, Any]:
    from .aircraft_report import aircraft_metrics, aircraft_plot_signals

    m = aircraft_metrics(res, scn.settle_time)
    sig = aircraft_plot_signals(res, plant)
    plots.plot_aircraft(out, sig, res.states.names, res.inputs.names, title)
    return {"aircraft": m}


REPORTS: dict[str, Callable[..., dict[str, Any]]] = {
    "aircraft_jet_inverse": _aircraft,
}


def report(scn, res, plant, out: Path, title: str) -> dict[str, Any]:
    """Extra metrics (and figures written into ``out``) for the scenario's controller type."""
    fn = REPORTS.get(scn.controller.type if scn.controller else "")
    return fn(scn, res, plant, out, title) if fn else {}


def tracked_outputs(scn) -> list[bool] | None:
    """Which of the plant's outputs the scenario tracks: the reference's ``tracked`` flags
    (``reference.outputs[i].tracked``, default true; every state of the aircraft reference
    model); ``None`` for a scenario without a reference (all outputs count)."""
    if scn.reference is None:
        return None
    flags = getattr(scn.build_reference(), "tracked", None)
    return None if flags is None else [bool(b) for b in flags]


def needs_extras(scn) -> bool:
    return scn.controller is not None and scn.controller.type in REPORTS


def replay_extras(scn, plant, t: np.ndarray, x: np.ndarray, r: np.ndarray) -> dict[str, np.ndarray]:
    """The controller's ``log()`` at every sample, recomputed offline from recorded ``x``, ``r``."""
    ctl = scn.build_controller()
    ctl.reset()
    rows = []
    for k in range(len(t)):
        ctl.update(float(t[k]), scn.dt, x[k], r[k])
        rows.append(ctl.log())
    return {key: np.array([row[key] for row in rows], dtype=float) for key in (rows[0] if rows else ())}
