"""Phase portraits of zero dynamics and the zero-dynamics artifacts of the fuel-slosh models.

``write_zero_dynamics_artifacts(name, out_dir)`` writes the report of
:func:`spline_plant.analysis.zero_dynamics_report` (``<name>_zero_dynamics.json``) and a phase
portrait (``<name>_phase_portrait.png``, like the seed's Figures 3.4 and 3.6) into a directory;
``spline-stack zero-dynamics MODEL --out DIR`` calls it. Drawing uses matplotlib's Agg canvas
(no pyplot).
"""
from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from spline_plant.analysis import ZeroDynamics, zero_dynamics_report
from spline_plant.analysis.slosh_zero_dynamics import REPORT_OUTPUTS, model_point
from spline_plant.models import make_model

__all__ = [
    "PORTRAITS",
    "plot_phase_portrait",
    "plot_zero_dynamics_phase_portrait",
    "write_zero_dynamics_artifacts",
]

_PI = math.pi

#: Portrait axes (two ``eta`` names), their spans and the orbit starts, per slosh model.
PORTRAITS: dict[str, dict[str, Any]] = {
    "slosh_siso": {"axes": ("psi", "theta_f_dot"), "spans": ((-_PI, _PI), (-4.0, 4.0)),
                   "orbits": ((0.5, 0.0), (1.5, 0.0), (2.6, 0.0))},
    "slosh_mimo_full": {"axes": ("psi", "psi_dot"), "spans": ((-_PI, _PI), (-4.0, 4.0)),
                        "orbits": ((1.0, 0.0), (2.6, 0.0), (-0.5, 3.0))},
    "slosh_mimo_reduced": {"axes": ("psi", "psi_dot"), "spans": ((-_PI, _PI), (-4.0, 4.0)),
                           "orbits": ((1.0, 0.0), (2.6, 0.0), (-0.5, 3.0))},
    "slosh_gimbal": {"axes": ("psi", "psi_dot"), "spans": ((-_PI, _PI), (-4.0, 4.0)),
                     "orbits": ((1.0, 0.0), (2.6, 0.0))},
    "slosh_gimbal_full": {"axes": ("psi", "psi_dot"), "spans": ((-_PI, _PI), (-4.0, 4.0)),
                          "orbits": ((1.0, 0.0), (2.6, 0.0))},
    "slosh_multimass": {"axes": ("psi_1", "psi_dot_1"), "spans": ((-_PI, _PI), (-4.0, 4.0)),
                        "orbits": ((1.0, 0.0), (2.6, 0.0))},
}


def plot_phase_portrait(
    zd: ZeroDynamics,
    path: str,
    axes: tuple[str, str] | None = None,
    spans: tuple[tuple[float, float], tuple[float, float]] | None = None,
    *,
    grid: int = 25,
    orbits: Sequence[Sequence[float]] = (),
    t_final: float = 10.0,
    dt: float = 0.05,
    title: str | None = None,
) -> str:
    """Draw a phase portrait of the zero dynamics into a PNG (matplotlib Agg canvas, no pyplot).

    The plane spanned by ``axes`` (two ``eta`` names; default the last two) is sampled on a
    ``grid x grid`` mesh with the other coordinates held at the point's values; the field is shown
    as streamlines coloured by speed, plus RK4 orbits started at ``orbits`` (points in the plane).

    Returns
    -------
    str
        ``path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    names = zd.eta_names
    if len(names) < 2:
        raise ValueError(f"axes: the zero dynamics have dimension {len(names)} < 2; nothing to draw")
    ax_names = tuple(axes) if axes is not None else names[-2:]
    ia, ib = (names.index(a) for a in ax_names)
    eta0 = zd.eta_of(zd.x_ref)
    if spans is None:
        spans = tuple((eta0[i] - 1.0, eta0[i] + 1.0) for i in (ia, ib))  # type: ignore[assignment]
    (a0, a1), (b0, b1) = spans  # type: ignore[misc]
    A = np.linspace(a0, a1, grid)
    B = np.linspace(b0, b1, grid)
    U = np.empty((grid, grid))
    V = np.empty((grid, grid))
    for r, bv in enumerate(B):
        for c, av in enumerate(A):
            e = eta0.copy()
            e[ia], e[ib] = av, bv
            F = zd.vector_field(e)
            U[r, c], V[r, c] = F[ia], F[ib]
    fig = Figure(figsize=(6.4, 4.8), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    speed = np.hypot(U, V)
    ax.streamplot(A, B, U, V, color=speed, cmap="viridis", density=1.2, linewidth=0.8, arrowsize=0.9)
    for start in orbits:
        e = eta0.copy()
        e[ia], e[ib] = start
        _, traj = zd.simulate(e, t_final, dt)
        ax.plot(traj[:, ia], traj[:, ib], "r-", lw=1.2)
        ax.plot([start[0]], [start[1]], "ro", ms=3)
    ax.plot([eta0[ia]], [eta0[ib]], "k+", ms=10, mew=2)
    units = {n: u for n, u in zip(zd.plant.states.names, zd.plant.states.units)}
    ax.set_xlabel(f"{ax_names[0]} [{units[ax_names[0]]}]")
    ax.set_ylabel(f"{ax_names[1]} [{units[ax_names[1]]}]")
    ax.set_xlim(a0, a1)
    ax.set_ylim(b0, b1)
    ax.set_title(title or f"zero dynamics, outputs {', '.join(zd.omap.names)}")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, format="png")
    return path


def plot_zero_dynamics_phase_portrait(
    model_name: str,
    path: str,
    point: ArrayLike | dict[str, float] | None = None,
    *,
    params: dict[str, Any] | None = None,
    t: float = 0.0,
    orbits: Sequence[Sequence[float]] | None = None,
    grid: int = 25,
) -> str:
    """Phase portrait of the zero dynamics of ``model_name`` into the PNG ``path`` (Figures 3.4 / 3.6)."""
    cfg = PORTRAITS[model_name]
    outputs = REPORT_OUTPUTS[model_name]
    mdl = make_model(model_name, **dict(params or {}))
    zd = ZeroDynamics(mdl, model_point(mdl, point), outputs, t=t)
    title = f"{model_name}: zero dynamics (outputs {', '.join(outputs)})"
    return plot_phase_portrait(zd, path, cfg["axes"], cfg["spans"], grid=grid,
                               orbits=cfg["orbits"] if orbits is None else orbits, title=title)


def write_zero_dynamics_artifacts(
    model_name: str,
    out_dir: str,
    point: ArrayLike | dict[str, float] | None = None,
    *,
    params: dict[str, Any] | None = None,
    t: float = 0.0,
    grid: int = 25,
    orbits: Sequence[Sequence[float]] | None = None,
) -> dict[str, Any]:
    """Write ``<model>_zero_dynamics.json`` and ``<model>_phase_portrait.png`` into ``out_dir``.

    ``grid`` and ``orbits`` are passed to :func:`plot_zero_dynamics_phase_portrait`.
    Returns the report with ``files`` (paths written) added.
    """
    os.makedirs(out_dir, exist_ok=True)
    rep = zero_dynamics_report(model_name, point, params=params, t=t)
    png = os.path.join(out_dir, f"{model_name}_phase_portrait.png")
    plot_zero_dynamics_phase_portrait(model_name, png, point, params=params, t=t, grid=grid, orbits=orbits)
    js = os.path.join(out_dir, f"{model_name}_zero_dynamics.json")
    rep["files"] = {"json": js, "png": png}
    with open(js, "w", encoding="utf-8") as fh:
        json.dump(rep, fh, indent=2)
    return rep
