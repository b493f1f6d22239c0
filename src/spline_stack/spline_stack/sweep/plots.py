"""Sweep figures: each metric's histogram, each metric against each varied path, the worst runs.

Metrics are grouped by family (``hist_rms_e_settled.png`` holds one panel per output).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["plot_sweep", "plot_worst"]


def _families(metrics: Sequence[str]) -> dict[str, list[str]]:
    fam: dict[str, list[str]] = {}
    for c in metrics:
        fam.setdefault(c.split(".", 1)[0], []).append(c)
    return fam


def _values(rows: Sequence[Mapping[str, str]], col: str) -> np.ndarray:
    out = []
    for r in rows:
        try:
            out.append(float(r[col]) if r[col] != "" else np.nan)
        except ValueError:
            out.append(np.nan)
    return np.array(out, dtype=float)


def _grid(n: int):
    import matplotlib.pyplot as plt

    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes.flat


def plot_sweep(out: Path, rows: Sequence[Mapping[str, str]], metrics: Sequence[str], paths: Sequence[str],
               title: str) -> list[Path]:
    """Histograms and scatter plots of the ``ok`` runs into ``out``; the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] == "ok"]
    written: list[Path] = []
    for fam, cols in _families(metrics).items():
        cols = [c for c in cols if np.isfinite(_values(ok, c)).any()]
        if not cols:
            continue
        fig, axes = _grid(len(cols))
        for ax, c in zip(axes, cols):
            v = _values(ok, c)
            ax.hist(v[np.isfinite(v)], bins=min(30, max(5, len(v) // 3)), color="tab:blue", alpha=0.8)
            ax.set_xlabel(c)
            ax.set_ylabel("runs")
        fig.suptitle(f"{title}: {fam} over {len(ok)} runs")
        fig.tight_layout()
        p = out / f"hist_{fam}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        written.append(p)
    main = [c for c in metrics if c.startswith(("rms_e_settled.", "max_abs_u.", "max_abs_theta"))]
    main = [c for c in main if np.isfinite(_values(ok, c)).any()]
    for path in paths:
        x = _values(ok, path)
        if not np.isfinite(x).any() or not main:
            continue
        fig, axes = _grid(len(main))
        for ax, c in zip(axes, main):
            ax.plot(x, _values(ok, c), "o", ms=3, alpha=0.7)
            ax.set_xlabel(path)
            ax.set_ylabel(c)
        fig.suptitle(f"{title}: metrics against {path}")
        fig.tight_layout()
        p = out / f"vs_{path.replace('.', '_')}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        written.append(p)
    return written


def plot_worst(path: Path, results: Sequence[tuple[int, float, object]], metric: str, title: str) -> None:
    """Tracking error of the worst runs (``(run, metric value, SimResult)``), one panel per output."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_out = results[0][2].e.shape[1]
    fig, axes = plt.subplots(n_out, 1, figsize=(8, 2.4 * n_out + 0.6), squeeze=False, sharex=True)
    for run, value, res in results:
        for i in range(n_out):
            axes[i, 0].plot(res.t, res.e[:, i], lw=0.9, label=f"run {run}: {metric} = {value:.3g}")
    for i, name in enumerate(results[0][2].outputs.names):
        axes[i, 0].set_ylabel(f"e_{name} [{results[0][2].outputs.units[i]}]")
        axes[i, 0].grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{title}: the {len(results)} worst runs by {metric}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
