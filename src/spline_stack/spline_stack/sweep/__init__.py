"""Monte Carlo and grid sweeps of a scenario (``spline-stack sweep``), on Dask or in-process.

See ``docs/sweeps.md``. The pieces: :mod:`.spec` (the spec file and the draws), :mod:`.runs`
(one run and its row), :mod:`.engine` (where runs execute), :mod:`.results` (``runs.csv``,
``summary.json``), :mod:`.plots`.
"""
from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .engine import DaskEngine, LocalEngine, SweepEngineError, dask_available, make_engine
from .results import RunsFile, SweepResultsError, summarise
from .runs import columns, metric_columns, run_trajectory
from .spec import SweepSpec, SweepSpecError, load_spec, parse_spec

__all__ = ["SweepSpec", "SweepSpecError", "SweepEngineError", "SweepResultsError", "load_spec", "parse_spec",
           "run_sweep", "SweepProgress", "LocalEngine", "DaskEngine", "make_engine", "dask_available"]


class SweepProgress:
    """``sweep [#####.....] 32/64  failed 1  diverged 0  ETA 0:12`` on stderr."""

    def __init__(self, total: int, done: int = 0, enabled: bool = True, width: int = 24) -> None:
        self.total, self.done, self.enabled, self.width = total, done, enabled, width
        self.failed = self.diverged = 0
        self._start_done = done
        self._t0 = time.monotonic()

    def __call__(self, status: str) -> None:
        self.done += 1
        if status == "failed":
            self.failed += 1
        elif status == "diverged":
            self.diverged += 1
        if not self.enabled:
            return
        rate = (self.done - self._start_done) / max(time.monotonic() - self._t0, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = "--:--" if not math.isfinite(left) else f"{int(left) // 60}:{int(left) % 60:02d}"
        fill = self.width * self.done // max(self.total, 1)
        sys.stderr.write(f"\rsweep [{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total}  "
                         f"failed {self.failed}  diverged {self.diverged}  ETA {eta} ")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def run_sweep(spec: SweepSpec, out: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, progress: bool = False, plots: bool = True, worst: int = 3,
              engine: LocalEngine | DaskEngine | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Run every run of ``spec`` not yet in ``out/runs.csv``; write the results; the summary.

    ``workers=0`` (or no Dask): in this process. Otherwise Dask: ``scheduler`` an existing
    cluster's address, else an embedded ``LocalCluster`` of ``workers`` processes (default: the
    core count). ``on_row`` is called with each row as it is written.
    """
    out = Path(out)
    metrics = metric_columns(spec)
    header = columns(spec, metrics)
    runs_file = RunsFile(out / "runs.csv", header, resume=resume)
    todo = [r for r in range(spec.runs) if r not in runs_file.done]
    bar = SweepProgress(spec.runs, done=spec.runs - len(todo), enabled=progress)
    t0 = time.monotonic()
    eng = engine if engine is not None else make_engine(workers, scheduler)
    try:
        if todo:
            with eng:
                for _run, row in eng.map(spec, todo, metrics):
                    runs_file.append(row)
                    bar(row["status"])
                    if on_row is not None:
                        on_row(row)
        rows = runs_file.finish()
    finally:
        runs_file.close()
    summary = summarise(rows, metrics, scenario=spec.scenario,
                        vary={v.path: {v.kind: list(v.args)} for v in spec.vary}, seed=spec.seed)
    summary["engine"] = {"name": eng.name, "workers": eng.workers, "runs_this_call": len(todo),
                         "wall_s": round(time.monotonic() - t0, 3)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if plots:
        _plots(spec, out, rows, metrics, worst)
    return summary


def _plots(spec: SweepSpec, out: Path, rows: list[dict[str, str]], metrics: list[str], worst: int) -> None:
    from . import plots

    title = f"sweep of {spec.scenario}"
    plots.plot_sweep(out, rows, metrics, spec.paths, title)
    key = next((c for c in metrics if c.startswith("rms_e_settled.")), None)
    if key is None or worst <= 0:
        return
    scored = []
    for r in rows:
        try:
            v = float(r[key]) if r[key] != "" else math.nan
        except ValueError:
            v = math.nan
        if r["status"] == "diverged":
            v = math.inf
        if r["status"] != "failed" and not math.isnan(v):
            scored.append((v, int(r["run"])))
    scored.sort(key=lambda p: (-p[0], p[1]))
    picked = []
    for v, run in scored[:worst]:
        try:
            picked.append((run, v, run_trajectory(spec, run)))
        except Exception:  # noqa: BLE001 - a worst run that cannot be re-run is left out of the plot
            continue
    if picked:
        plots.plot_worst(out / "worst_runs.png", picked, key, title)
