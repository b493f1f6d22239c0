"""What a sweep writes: ``runs.csv``, ``summary.json`` and the plots.

``runs.csv`` grows one row per completed run (flushed at once, so an interrupted sweep loses only
the runs in flight) and is rewritten in run order, atomically, when the sweep ends. Numbers are
written with ``repr`` (the shortest string that reads back as the same float), so equal results
give equal files, byte for byte. Empty cells are missing values (a failed run's metrics).
"""
from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import StackError

__all__ = ["SweepResultsError", "RunsFile", "read_runs", "summarise", "QUANTILES"]

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


class SweepResultsError(StackError):
    """An output folder that cannot be written or resumed (another sweep's ``runs.csv``)."""


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)
    return str(v)


def read_runs(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """Header and rows of a ``runs.csv`` (cells as strings)."""
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            return [], []
        rows = [dict(zip(header, r)) for r in reader if len(r) == len(header)]
    return header, rows


class RunsFile:
    """``DIR/runs.csv`` opened for appending; :meth:`finish` sorts it by run."""

    def __init__(self, path: Path, header: Sequence[str], *, resume: bool) -> None:
        self.path = path
        self.header = list(header)
        self.done: dict[int, dict[str, str]] = {}
        if path.exists():
            if not resume:
                raise SweepResultsError(f"{path} exists: pass --resume to continue that sweep, or choose another --out")
            old_header, rows = read_runs(path)
            if old_header and old_header != self.header:
                raise SweepResultsError(f"{path}: written by a different sweep (columns differ); "
                                        "choose another --out")
            for r in rows:
                try:
                    self.done[int(r["run"])] = r
                except (KeyError, ValueError):
                    continue  # a torn last line of an interrupted sweep: that run is done again
            # rewrite without a torn tail before appending
            self._write_all(self.done.values())
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._write_all([])
        self._f = path.open("a", newline="", encoding="utf-8")
        self._w = csv.writer(self._f)

    def _write_all(self, rows) -> None:
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(self.header)
            for r in sorted(rows, key=lambda r: int(r["run"])):
                w.writerow([r.get(c, "") for c in self.header])
        os.replace(tmp, self.path)

    def append(self, row: Mapping[str, Any]) -> None:
        cells = [_cell(row.get(c)) for c in self.header]
        self._w.writerow(cells)
        self._f.flush()
        self.done[int(row["run"])] = dict(zip(self.header, cells))

    def finish(self) -> list[dict[str, str]]:
        """Close, rewrite in run order; the rows."""
        self._f.close()
        self._write_all(self.done.values())
        return [self.done[k] for k in sorted(self.done)]

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()


def _float(s: str) -> float:
    try:
        return float(s) if s != "" else math.nan
    except ValueError:
        return math.nan


def summarise(rows: Sequence[Mapping[str, str]], metrics: Sequence[str], *, scenario: str,
              vary: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """Status counts, and quantiles of each metric over the ``ok`` runs."""
    counts = {s: 0 for s in ("ok", "failed", "diverged")}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    ok = [r for r in rows if r["status"] == "ok"]
    out: dict[str, Any] = {"scenario": scenario, "seed": seed, "runs": len(rows), "status": counts,
                           "vary": dict(vary), "quantiles": list(QUANTILES), "metrics": {}}
    for c in metrics:
        v = np.array([_float(r[c]) for r in ok], dtype=float)
        v = v[np.isfinite(v)]
        if not len(v):
            out["metrics"][c] = {"count": 0}
            continue
        q = np.quantile(v, QUANTILES)
        out["metrics"][c] = {"count": int(len(v)), "mean": float(v.mean()), "std": float(v.std()),
                             "min": float(q[0]), "q05": float(q[1]), "q25": float(q[2]), "median": float(q[3]),
                             "q75": float(q[4]), "q95": float(q[5]), "max": float(q[6])}
    failed = [r for r in rows if r["status"] != "ok"]
    out["not_ok"] = [{"run": int(r["run"]), "status": r["status"], "error": r.get("error", "")} for r in failed[:20]]
    return out
