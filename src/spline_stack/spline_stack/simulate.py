"""In-process runs: ``spline-stack simulate`` (closed-loop scenarios and the offline fit)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from spline_controller.bspline import UniformBSplineBasis, fit_interpolate, fit_lstsq
from spline_controller.builders.common import build_basis, check_fit_size
from spline_msgs_py.scenario import ScenarioError, check_keys, number, section

from . import plots
from .closed_loop import SimResult, simulate
from .fastloop import fast_path
from .metrics import parameter_metrics, tracking_metrics
from .reports import report, tracked_outputs
from .scenario import Scenario

__all__ = ["run_scenario", "write_outputs", "run_fit", "ProgressBar"]


class ProgressBar:
    """A dependency-free text progress bar on stderr (shown for runs longer than ~1 s)."""

    def __init__(self, label: str, enabled: bool = True, width: int = 30) -> None:
        self.label, self.enabled, self.width = label, enabled, width
        self._t0 = time.monotonic()
        self._last = -1

    def __call__(self, k: int, n: int) -> None:
        if not self.enabled:
            return
        pct = int(100 * k / max(n, 1))
        if pct == self._last or (time.monotonic() - self._t0 < 1.0 and k < n):
            return
        self._last = pct
        fill = self.width * pct // 100
        sys.stderr.write(f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {pct:3d}%")
        if k >= n:
            sys.stderr.write(f"  {time.monotonic() - self._t0:.1f} s\n")
        sys.stderr.flush()


def run_scenario(scn: Scenario, *, progress: bool = False, integrator: str = "rk4") -> SimResult:
    """Simulate a closed-loop scenario in one process."""
    plant = scn.build_plant()
    reference = scn.build_reference()
    controller = scn.build_controller()
    if reference.n_outputs != plant.n_outputs:
        raise ScenarioError("reference.outputs", f"has {reference.n_outputs} outputs, the plant {plant.n_outputs}")
    bar = ProgressBar(scn.name, enabled=progress)
    fast = fast_path(scn, plant=plant, controller=controller, reference=reference) if integrator == "rk4" else None
    if fast is not None:  # the compiled loop of the same arithmetic (spline_stack.fastloop)
        res = fast(bar, track_parameters=True)
    else:
        pert = scn.plant.perturbations(plant, scn.dt) if scn.plant is not None else None
        res = simulate(plant, controller, reference, duration=scn.duration, dt=scn.dt, x0=scn.x0(plant),
                       substeps=scn.substeps, integrator=integrator, progress=bar, perturbations=pert,
                       track_parameters=True)
    diag = getattr(controller, "diagnostics", None)
    res.extras["_diagnostics"] = diag() if diag else {}  # type: ignore[assignment]
    return res


def scenario_metrics(scn: Scenario, res: SimResult) -> dict[str, Any]:
    m = tracking_metrics(res.t, res.e, res.u, scn.settle_time, output_names=res.outputs.names,
                         input_names=res.inputs.names, states=res.x, state_names=res.states.names,
                         tracked=tracked_outputs(scn))
    m["scenario"] = scn.name
    m["dt"] = scn.dt
    m["duration"] = scn.duration
    m.update(parameter_metrics(res.theta_max_abs, res.theta_final))
    diag = res.extras.get("_diagnostics")
    if isinstance(diag, dict):
        m["controller_diagnostics"] = diag
    return m


def write_outputs(scn: Scenario, res: SimResult, out: Path) -> dict[str, Any]:
    """metrics.json, trajectories.npz and PNG plots into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    metrics = scenario_metrics(scn, res)
    res.extras = {k: v for k, v in res.extras.items() if not k.startswith("_")}
    title0 = f"{scn.name} ({', '.join(scn.figures)})" if scn.figures else scn.name
    metrics.update(report(scn, res, scn.build_plant(), out, title0))
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    res.to_npz(str(out / "trajectories.npz"))
    title = f"{scn.name} ({', '.join(scn.figures)})" if scn.figures else scn.name
    plots.plot_tracking(out / "tracking.png", res.t, res.y, res.yd, res.outputs.names, res.outputs.units, title)
    plots.plot_inputs(out / "inputs.png", res.t, res.u, res.inputs.names, res.inputs.units, f"{scn.name}: inputs")
    plots.plot_states(out / "states.png", res.t, res.x, res.states.names, res.states.units, f"{scn.name}: states")
    return metrics


def run_fit(scn: Scenario, out: Path) -> dict[str, Any]:
    """The offline fit of Fig 2.2: interpolation (2.6) and least squares."""
    spec = scn.doc.section("fit")
    if not spec:
        raise ScenarioError("fit", "missing")
    check_keys(spec, {"function", "basis", "samples"}, "fit")
    fn = section(spec, "function", "fit")
    check_keys(fn, {"type", "amplitude", "frequency"}, "fit.function")
    if fn.get("type") != "cosine":
        raise ScenarioError("fit.function.type", "only 'cosine' is supported")
    amp = number(fn.get("amplitude", 1.0), "fit.function.amplitude")
    w = number(fn.get("frequency", 1.0), "fit.function.frequency")
    basis = build_basis(section(spec, "basis", "fit"), "fit.basis")
    if not isinstance(basis, UniformBSplineBasis):
        raise ScenarioError("fit.basis", "the fit scenario takes a 1-D basis")
    m = int(number(spec.get("samples", 200), "fit.samples", positive=True, integer=True))
    check_fit_size(m, basis.size, "fit.samples", "fit.basis.n")  # before the matrices are allocated

    def f(x):
        return amp * np.cos(w * np.asarray(x))

    nodes = basis.interpolation_nodes()
    theta_i = fit_interpolate(basis, nodes, f(nodes))
    xs = np.linspace(basis.a, basis.b, m)
    theta_ls = fit_lstsq(basis, xs, f(xs))
    xe = np.linspace(basis.a, basis.b, 2001)
    B = basis.design_matrix(xe)
    err_i = B @ theta_i - f(xe)
    err_ls = B @ theta_ls - f(xe)
    out.mkdir(parents=True, exist_ok=True)
    metrics = {
        "scenario": scn.name,
        "n_coefficients": basis.size,
        "interpolation_nodes": nodes.tolist(),
        "theta_interpolation": theta_i.tolist(),
        "theta_lstsq": theta_ls.tolist(),
        "max_abs_error_interpolation": float(np.max(np.abs(err_i))),
        "rms_error_interpolation": float(np.sqrt(np.mean(err_i**2))),
        "max_abs_error_lstsq": float(np.max(np.abs(err_ls))),
        "rms_error_lstsq": float(np.sqrt(np.mean(err_ls**2))),
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    np.savez_compressed(out / "fit.npz", x=xe, f=f(xe), fhat_interp=B @ theta_i, fhat_lstsq=B @ theta_ls, basis=B)
    plots.plot_fit(out / "fit.png", xe, f(xe), B @ theta_ls, B,
                   f"{scn.name}: cos 2x and its 8-coefficient cubic spline (least squares)")
    return metrics


def simulate_to(scn: Scenario, out: Path, *, progress: bool = True) -> dict[str, Any]:
    if scn.kind == "fit":
        return run_fit(scn, out)
    res = run_scenario(scn, progress=progress and scn.duration / scn.dt > 20000)
    return write_outputs(scn, res, out)
