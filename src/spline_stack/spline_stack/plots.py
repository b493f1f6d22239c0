"""PNG plots in the layout of the seed's figures (matplotlib, Agg backend)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_tracking", "plot_inputs", "plot_states", "plot_fit"]


def _figure(figsize: tuple[float, float]):
    """A figure on the Agg canvas, without pyplot (cheaper to import, no global figure list)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


MAX_POINTS = 4000
"""Longest line drawn: longer signals are drawn as their min/max envelope over buckets."""


def _thin(t, *columns):
    """``t`` and ``columns`` reduced to at most about :data:`MAX_POINTS` points each: in every
    bucket of consecutive samples, the minimum and the maximum of the first column (in time
    order), so peaks and the envelope of fast oscillations stay visible. Short signals are
    returned unchanged."""
    t = np.asarray(t)
    n = len(t)
    if n <= MAX_POINTS or not columns:
        return (t, *columns)
    size = -(-n // (MAX_POINTS // 2))
    full = n // size * size
    ref = np.asarray(columns[0], dtype=float)
    finite = np.isfinite(ref[:full]).reshape(-1, size)
    blocks = ref[:full].reshape(-1, size)
    lo = np.argmin(np.where(finite, blocks, np.inf), axis=1)
    hi = np.argmax(np.where(finite, blocks, -np.inf), axis=1)
    base = np.arange(blocks.shape[0]) * size
    idx = np.sort(np.stack([base + lo, base + hi], axis=1), axis=1).ravel()
    idx = np.concatenate([idx, np.arange(full, n)])
    return (t[idx], *(np.asarray(c)[idx] for c in columns))


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit and unit != "1" else name


def plot_tracking(path: Path, t, y, yd, names, units, title: str) -> None:
    """Top: y_d solid and y dashed per output; bottom: e = y - y_d (Figs 1.1, 1.2, 2.4, 5.x)."""
    p = y.shape[1]
    fig = _figure((7 * p, 6))
    axes = fig.subplots(2, p, squeeze=False, sharex=True)
    for i in range(p):
        ax = axes[0, i]
        ax.plot(*_thin(t, yd[:, i]), "-", label=f"desired {names[i]}_d")
        ax.plot(*_thin(t, y[:, i]), "--", label=f"output {names[i]}")
        ax.set_ylabel(_label(names[i], units[i]))
        ax.legend(loc="upper right")
        ax.grid(True, alpha=0.3)
        axes[1, i].plot(*_thin(t, y[:, i] - yd[:, i]))
        axes[1, i].set_ylabel(f"e = {names[i]} - {names[i]}_d")
        axes[1, i].set_xlabel("t [s]")
        axes[1, i].grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _stack(path: Path, t, v, names, units, title: str) -> None:
    m = v.shape[1]
    fig = _figure((8, 2.2 * m + 0.8))
    axes = fig.subplots(m, 1, squeeze=False, sharex=True)
    for i in range(m):
        axes[i, 0].plot(*_thin(t, v[:, i]))
        axes[i, 0].set_ylabel(_label(names[i], units[i]))
        axes[i, 0].grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_inputs(path: Path, t, u, names, units, title: str) -> None:
    """Control signals (Fig 5.3 style)."""
    _stack(path, t, u, names, units, title)


def plot_states(path: Path, t, x, names, units, title: str) -> None:
    """Every state (Figs 5.4, 5.5 style)."""
    _stack(path, t, x, names, units, title)


def plot_fit(path: Path, x, f, fhat, basis_values, title: str) -> None:
    """Fig 2.2: f solid, f_hat dashed on top; the basis functions below."""
    fig = _figure((8, 6))
    (a1, a2) = fig.subplots(2, 1, sharex=True)
    a1.plot(x, f, "-", label="f(x)")
    a1.plot(x, fhat, "--", label="f_hat(x; theta)")
    a1.legend()
    a1.grid(True, alpha=0.3)
    for j in range(basis_values.shape[1]):
        a2.plot(x, basis_values[:, j], label=f"phi_{j + 1}")
    a2.plot(x, np.sum(basis_values, axis=1), "k:", label="sum")
    a2.set_xlabel("x")
    a2.legend(ncol=5, fontsize=7)
    a2.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_aircraft(out: Path, sig: dict, state_names, input_names, title: str) -> None:
    """Figs 6.2-6.8 of one run: state errors x - x_m; deflections u with u_d dashed and the jet
    drive; alpha against alpha_m; alpha - alpha_m over the first 8 s."""
    t = sig["t"]
    fig = _figure((8, 4))
    ax = fig.subplots()
    for i, n in enumerate(state_names):
        ax.plot(*_thin(t, sig["e"][:, i]), label=f"{n} - {n}_m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("x - x_m [rad, rad/s]")
    ax.legend(ncol=5, fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{title}: state tracking errors (Figs 6.2-6.5, 6.10)")
    fig.tight_layout()
    fig.savefig(out / "state_errors.png", dpi=110)

    m = len(input_names)
    fig = _figure((11, 2.4 * m + 0.8))
    axes = fig.subplots(m, 2, squeeze=False, sharex=True)
    for i, n in enumerate(input_names):
        a = axes[i, 0]
        if "u" in sig:
            a.plot(*_thin(t, sig["u"][:, i]), label=f"{n} applied")
        a.plot(*_thin(t, sig["u_d"][:, i]), "--", label=f"{n} desired u_d")
        a.set_ylabel(f"{n} [deg]")
        a.legend(fontsize=7)
        a.grid(True, alpha=0.3)
        axes[i, 1].plot(*_thin(t, sig["command"][:, i]))
        axes[i, 1].set_ylabel(f"command {n}")
        axes[i, 1].grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: deflections and jet drives (Fig 6.6)")
    fig.tight_layout()
    fig.savefig(out / "controls.png", dpi=110)

    fig = _figure((8, 6))
    (a1, a2) = fig.subplots(2, 1)
    a1.plot(*_thin(t, sig["alpha_m"]), "-", label="alpha_m (reference model)")
    a1.plot(*_thin(t, sig["alpha"]), "--", label="alpha")
    a1.set_ylabel("alpha [rad]")
    a1.legend()
    a1.grid(True, alpha=0.3)
    a1.set_title(f"{title}: alpha tracking (Fig 6.7)")
    early = t <= 8.0
    a2.plot(*_thin(t[early], (sig["alpha"] - sig["alpha_m"])[early]))
    a2.set_xlabel("t [s]")
    a2.set_ylabel("alpha - alpha_m [rad]")
    a2.grid(True, alpha=0.3)
    a2.set_title("first 8 s (Fig 6.8)")
    fig.tight_layout()
    fig.savefig(out / "alpha.png", dpi=110)
