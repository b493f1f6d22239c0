"""Drawing of the seed's figures for ``spline-stack figures`` (matplotlib, Agg canvas, no pyplot).

Every drawer takes a :class:`~spline_stack.figures.SeedFigure` (what to draw: its scenarios,
signal names, time window), the runs it needs (``{scenario name: Run}``) and the PNG path.
Signals are looked up by name (``result.outputs.names``, ``result.states.names``, the
controller's logged extras), never by position, so a plant that gains outputs or reorders its
states still draws the same curves. A name that is missing from a run is skipped; a figure with
nothing left to draw raises :class:`ValueError` naming the signals.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["DRAWERS", "reference_model_state", "named_column", "deflection_name"]

DPI = 100


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path, title: str) -> None:
    import textwrap  # noqa: PLC0415

    width = int(fig.get_size_inches()[0] * 14)  # characters per line at fontsize 10
    fig.suptitle(textwrap.fill(title, width), fontsize=10)
    fig.tight_layout()
    fig.savefig(str(path), format="png")


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit and unit != "1" else name


# -- signals by name -------------------------------------------------------------------------
def named_column(result: Any, group: str, name: str) -> FloatArray | None:
    """Column ``name`` of ``result.y`` / ``result.yd`` / ``result.x`` / ``result.u`` (``group`` is
    ``"outputs"``, ``"reference"``, ``"states"`` or ``"inputs"``), or None if the run has no such
    signal."""
    sig = {"outputs": result.outputs, "reference": result.outputs, "states": result.states,
           "inputs": result.inputs}[group]
    if name not in sig.names:
        return None
    data = {"outputs": result.y, "reference": result.yd, "states": result.x, "inputs": result.u}[group]
    return np.asarray(data, dtype=float)[:, sig.names.index(name)]


def _unit(result: Any, group: str, name: str) -> str:
    sig = {"outputs": result.outputs, "reference": result.outputs, "states": result.states,
           "inputs": result.inputs}[group]
    return sig.units[sig.names.index(name)] if name in sig.names else ""


def reference_model_state(result: Any, name: str) -> FloatArray | None:
    """The aircraft reference-model state ``x_m`` called ``name``: the logged ``x_m_<name>``, or,
    for a plant whose outputs are the states, the reference column of that output."""
    ex = result.extras
    if f"x_m_{name}" in ex:
        return np.asarray(ex[f"x_m_{name}"], dtype=float)
    if name in result.outputs.names and name in result.states.names:
        return named_column(result, "reference", name)
    return None


def deflection_name(input_name: str) -> str:
    """Deflection a plant input drives: ``v_delta_e`` (a jet drive) -> ``delta_e``."""
    return input_name[2:] if input_name.startswith("v_") else input_name


def _pick(available: Sequence[str], wanted: Sequence[str]) -> list[str]:
    """``wanted`` names present in ``available`` (all of ``available`` if ``wanted`` is empty)."""
    return [n for n in wanted if n in available] if wanted else list(available)


def _window(t: FloatArray, t_max: float | None) -> NDArray[np.bool_]:
    return t <= t_max if t_max is not None else np.ones(t.shape, dtype=bool)


def _nothing(fig_spec: Any, what: str) -> ValueError:
    return ValueError(f"{fig_spec.name}: signals {list(fig_spec.signals)} ({what}) not in the run(s) "
                      f"{list(fig_spec.scenarios)}")


# -- drawers -----------------------------------------------------------------------------------
def draw_tracking(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Top: desired (solid) and output (dashed) per output and scenario; bottom: ``e = y - y_d``
    (Figs 1.1, 1.2, 2.4 and the output responses 5.4, 5.9, 5.10)."""
    cols = [(s, n) for s in spec.scenarios for n in _pick(runs[s].result.outputs.names, spec.signals)]
    if not cols:
        raise _nothing(spec, "outputs")
    fig = _figure(6.5 * len(cols), 5.6)
    for c, (scn, name) in enumerate(cols):
        res = runs[scn].result
        t = np.asarray(res.t)
        w = _window(t, spec.t_max)
        y, yd = named_column(res, "outputs", name), named_column(res, "reference", name)
        a1 = fig.add_subplot(2, len(cols), c + 1)
        a1.plot(t[w], yd[w], "-", label=f"{name}_d (desired)")
        a1.plot(t[w], y[w], "--", label=f"{name} (output)")
        a1.set_ylabel(_label(name, _unit(res, "outputs", name)))
        a1.set_title(scn, fontsize=9)
        a1.legend(loc="upper right", fontsize=8)
        a1.grid(True, alpha=0.3)
        a2 = fig.add_subplot(2, len(cols), len(cols) + c + 1, sharex=a1)
        a2.plot(t[w], (y - yd)[w], color="tab:red")
        a2.set_ylabel(f"e = {name} - {name}_d")
        a2.set_xlabel("t [s]")
        a2.grid(True, alpha=0.3)
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def draw_error(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Tracking error ``y - y_d`` of the named outputs, one axes per scenario and output
    (Figs 5.1, 5.2, 5.7)."""
    rows = [(s, n) for s in spec.scenarios for n in _pick(runs[s].result.outputs.names, spec.signals)]
    if not rows:
        raise _nothing(spec, "outputs")
    fig = _figure(8, 2.3 * len(rows) + 0.8)
    for r, (scn, name) in enumerate(rows):
        res = runs[scn].result
        t = np.asarray(res.t)
        w = _window(t, spec.t_max)
        e = named_column(res, "outputs", name) - named_column(res, "reference", name)
        a = fig.add_subplot(len(rows), 1, r + 1)
        a.plot(t[w], e[w])
        a.set_ylabel(f"{name} - {name}_d [{_unit(res, 'outputs', name)}]", fontsize=8)
        if r == 0 or rows[r - 1][0] != scn:
            a.set_title(scn, fontsize=9)
        a.grid(True, alpha=0.3)
    a.set_xlabel("t [s]")
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def _stack(spec: Any, runs: Mapping[str, Any], path: Path, group: str) -> None:
    rows = [(s, n) for s in spec.scenarios for n in _pick(getattr(runs[s].result, group).names, spec.signals)]
    if not rows:
        raise _nothing(spec, group)
    fig = _figure(8, 2.1 * len(rows) + 0.8)
    for r, (scn, name) in enumerate(rows):
        res = runs[scn].result
        t = np.asarray(res.t)
        w = _window(t, spec.t_max)
        a = fig.add_subplot(len(rows), 1, r + 1)
        a.plot(t[w], named_column(res, group, name)[w])
        a.set_ylabel(_label(name, _unit(res, group, name)), fontsize=8)
        if r == 0 or rows[r - 1][0] != scn:
            a.set_title(scn, fontsize=9)
        a.grid(True, alpha=0.3)
    a.set_xlabel("t [s]")
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def draw_states(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Named states against time, one axes each (Figs 5.5, 5.8, 6.10)."""
    _stack(spec, runs, path, "states")


def draw_inputs(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Named plant inputs against time, one axes each (Figs 5.3, 5.11)."""
    _stack(spec, runs, path, "inputs")


def draw_state_errors(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Aircraft state tracking errors ``x - x_m`` of the named states on one axes per scenario
    (Figs 6.2-6.5)."""
    fig = _figure(8, 3.2 * len(spec.scenarios) + 0.6)
    drawn = 0
    for r, scn in enumerate(spec.scenarios):
        res = runs[scn].result
        t = np.asarray(res.t)
        w = _window(t, spec.t_max)
        a = fig.add_subplot(len(spec.scenarios), 1, r + 1)
        for name in _pick(res.states.names, spec.signals):
            xm = reference_model_state(res, name)
            if xm is None:
                continue
            a.plot(t[w], (named_column(res, "states", name) - xm)[w], label=f"{name} - {name}_m")
            drawn += 1
        a.set_ylabel("x - x_m [rad, rad/s]", fontsize=8)
        a.set_title(scn, fontsize=9)
        a.legend(ncol=5, fontsize=7, loc="upper right")
        a.grid(True, alpha=0.3)
    a.set_xlabel("t [s]")
    if not drawn:
        raise _nothing(spec, "states with a logged reference model x_m")
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def draw_controls(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Aircraft control signals (Fig 6.6): per input, left the deflection the airframe received
    (solid) and the desired ``u_d`` (dashed) [deg]; right the command sent (jet drive [V^2] on
    jet channels, the deflection itself elsewhere)."""
    from .aircraft_report import applied_deflections  # noqa: PLC0415

    scn = spec.scenarios[0]
    run = runs[scn]
    res = run.result
    names = _pick(res.inputs.names, spec.signals)
    if not names:
        raise _nothing(spec, "inputs")
    applied = applied_deflections(run.build_plant(), res)
    t = np.asarray(res.t)
    w = _window(t, spec.t_max)
    fig = _figure(11, 2.4 * len(names) + 0.8)
    for r, name in enumerate(names):
        i = res.inputs.names.index(name)
        defl = deflection_name(name)
        a = fig.add_subplot(len(names), 2, 2 * r + 1)
        a.plot(t[w], applied[w, i], label=f"{defl} applied")
        ud = res.extras.get(f"u_d_{defl}")
        if ud is not None:
            a.plot(t[w], np.asarray(ud, dtype=float)[w], "--", label=f"{defl} desired u_d")
        a.set_ylabel(f"{defl} [deg]", fontsize=8)
        a.legend(fontsize=7, loc="upper right")
        a.grid(True, alpha=0.3)
        b = fig.add_subplot(len(names), 2, 2 * r + 2)
        b.plot(t[w], named_column(res, "inputs", name)[w], color="tab:green")
        b.set_ylabel(_label(f"command {name}", _unit(res, "inputs", name)), fontsize=8)
        b.grid(True, alpha=0.3)
    a.set_xlabel("t [s]")
    b.set_xlabel("t [s]")
    _save(fig, path, f"Fig {spec.number}: {spec.plotted} ({scn})")


def _model_tracking_pair(spec: Any, res: Any, name: str) -> tuple[FloatArray, FloatArray]:
    x = named_column(res, "states", name)
    xm = reference_model_state(res, name)
    if x is None or xm is None:
        raise _nothing(spec, "state and its logged reference model x_m")
    return x, xm


def _model_figure(spec: Any, runs: Mapping[str, Any], path: Path, draw_pair, *, zero_line: bool) -> None:
    """One axes over the figure's time window; ``draw_pair(axes, t, x, x_m, name, unit)`` draws
    each named state against its reference model."""
    scn = spec.scenarios[0]
    res = runs[scn].result
    t = np.asarray(res.t)
    w = _window(t, spec.t_max)
    fig = _figure(8, 4)
    a = fig.add_subplot(1, 1, 1)
    for name in spec.signals:
        x, xm = _model_tracking_pair(spec, res, name)
        draw_pair(a, t[w], x[w], xm[w], name, _unit(res, "states", name))
    if zero_line:
        a.axhline(0.0, color="k", lw=0.5)
    a.set_xlabel("t [s]")
    a.legend(fontsize=8, loc="upper right")
    a.grid(True, alpha=0.3)
    _save(fig, path, f"Fig {spec.number}: {spec.plotted} ({scn})")


def draw_model_tracking(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Fig 6.7: the named state (solid) and the reference model's (dotted) on one axes."""
    def pair(a, t, x, xm, name, unit):
        a.plot(t, x, "-", label=f"{name} (output)")
        a.plot(t, xm, ":", lw=2, label=f"{name}_m (reference model)")
        a.set_ylabel(_label(name, unit))

    _model_figure(spec, runs, path, pair, zero_line=False)


def draw_model_error(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Fig 6.8: ``x - x_m`` of the named state over the figure's time window."""
    def pair(a, t, x, xm, name, unit):
        a.plot(t, x - xm, label=f"{name} - {name}_m")
        a.set_ylabel(f"{name} - {name}_m [{unit}]")

    _model_figure(spec, runs, path, pair, zero_line=True)


def draw_overlay(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Fig 6.9: the named state of every scenario on one axes (first solid, the others dotted),
    with the first run's reference model in grey."""
    fig = _figure(9, 4.5)
    a = fig.add_subplot(1, 1, 1)
    name = spec.signals[0]
    styles = ("-", ":", "--", "-.")
    for k, scn in enumerate(spec.scenarios):
        res = runs[scn].result
        t = np.asarray(res.t)
        w = _window(t, spec.t_max)
        x = named_column(res, "states", name)
        if x is None:
            raise _nothing(spec, "states")
        label = spec.labels[k] if k < len(spec.labels) else scn
        a.plot(t[w], x[w], styles[k % len(styles)], lw=1.6 if k else 1.2, label=f"{label} ({scn})")
        if k == 0:
            xm = reference_model_state(res, name)
            if xm is not None:
                a.plot(t[w], xm[w], color="0.6", lw=0.8, label=f"{name}_m (reference model)")
    a.set_xlabel("t [s]")
    a.set_ylabel(_label(name, _unit(runs[spec.scenarios[0]].result, "states", name)))
    a.legend(fontsize=8, loc="upper right")
    a.grid(True, alpha=0.3)
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def draw_fit(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Fig 2.2: ``f`` solid and the least-squares spline dashed on top; the basis below."""
    d = runs[spec.scenarios[0]].arrays
    fig = _figure(8, 6)
    a1 = fig.add_subplot(2, 1, 1)
    a1.plot(d["x"], d["f"], "-", label="f(x) = cos 2x")
    a1.plot(d["x"], d["fhat_lstsq"], "--", label="f_hat(x; theta), least squares")
    a1.plot(d["x"], d["fhat_interp"], ":", label="f_hat(x; theta), interpolation (2.6)")
    a1.legend(fontsize=8)
    a1.grid(True, alpha=0.3)
    a2 = fig.add_subplot(2, 1, 2, sharex=a1)
    B = np.asarray(d["basis"])
    for j in range(B.shape[1]):
        a2.plot(d["x"], B[:, j], label=f"phi_{j + 1}")
    a2.set_xlabel("x")
    a2.legend(ncol=8, fontsize=7)
    a2.grid(True, alpha=0.3)
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def g4(x: FloatArray) -> FloatArray:
    """The cubic cardinal B-spline (2.2), order 4 (degree 3), support [0, 4]."""
    x = np.asarray(x, dtype=float)
    pieces = [
        x**3 / 6,
        -(x**3) / 2 + 2 * x**2 - 2 * x + 4 / 6,
        x**3 / 2 - 4 * x**2 + 10 * x - 44 / 6,
        -(x**3) / 6 + 2 * x**2 - 8 * x + 64 / 6,
    ]
    out = np.zeros_like(x)
    for i, p in enumerate(pieces):
        sel = (x >= i) & ((x < i + 1) if i < 3 else (x <= 4))
        out = np.where(sel, p, out)
    return out


def draw_cardinal_basis(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Fig 2.1: the translates ``g_4(x - j)`` of (2.2) on [0, n] (solid) and the project's
    :class:`UniformBSplineBasis` on the same knots (dotted, on top)."""
    d = runs[spec.sources[0]].arrays
    fig = _figure(8, 4)
    a = fig.add_subplot(1, 1, 1)
    for j, col in zip(d["j"], d["closed_form"].T):
        a.plot(d["x"], col, "-", label=f"g_4(x - ({int(j)}))")
    a.plot(d["x"], d["basis"], "k:", lw=1.0)
    a.plot(d["x"], d["closed_form"].sum(axis=1), "k--", lw=0.8, label="sum")
    a.set_xlabel("x")
    a.legend(ncol=5, fontsize=7)
    a.grid(True, alpha=0.3)
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def draw_jet_profile(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Fig 4.6: ``f(v, alpha)`` against ``v`` for several angles of attack."""
    d = runs[spec.sources[0]].arrays
    fig = _figure(8, 4.5)
    a = fig.add_subplot(1, 1, 1)
    for alpha, col in zip(d["alpha"], d["f"].T):
        a.plot(d["v"], col, label=f"alpha = {alpha:g} deg")
    a.set_xlabel("v [V^2]")
    a.set_ylabel("f(v, alpha) [deg]")
    a.legend(fontsize=8)
    a.grid(True, alpha=0.3)
    _save(fig, path, f"Fig {spec.number}: {spec.plotted}")


def draw_phase_portrait(spec: Any, runs: Mapping[str, Any], path: Path) -> None:
    """Figs 3.4, 3.6: :func:`spline_stack.zero_dynamics_plots.plot_zero_dynamics_phase_portrait`."""
    from .zero_dynamics_plots import plot_zero_dynamics_phase_portrait  # noqa: PLC0415

    plot_zero_dynamics_phase_portrait(spec.model, str(path))


DRAWERS: dict[str, Callable[[Any, Mapping[str, Any], Path], None]] = {
    "tracking": draw_tracking,
    "error": draw_error,
    "states": draw_states,
    "inputs": draw_inputs,
    "state_errors": draw_state_errors,
    "controls": draw_controls,
    "model_tracking": draw_model_tracking,
    "model_error": draw_model_error,
    "overlay": draw_overlay,
    "fit": draw_fit,
    "cardinal_basis": draw_cardinal_basis,
    "jet_profile": draw_jet_profile,
    "phase_portrait": draw_phase_portrait,
}
