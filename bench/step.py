#!/usr/bin/env python3
"""Per-step costs: approximator evaluate + update for d = 1..4; whole scalar scenarios in our
engine against python-control running the same loop; controller updates of the slosh and
aircraft designs.

Run: ``.venv/bin/python bench/step.py [--quick] [--repeats N] [--peer-repeats N] [--peer-scenarios A,B]
[--sections approximator,peer,controllers]``.
Every figure is the median over the timed repeats with its range (``bench/_timing.py``).

The same loop in python-control
-------------------------------
Each peer scenario is loaded with the project's scenario loader and its plant, reference and
controller are built by the project's builders, as ``spline_stack.simulate.run_scenario`` builds
them. The python-control side then runs exactly that loop as discrete-time
``NonlinearIOSystem`` s (``dt`` = the scenario's ``dt``) with ``input_output_response`` over the
scenario's sample grid:

- plant: state update ``x_{k+1} = plant.step(t_k, x_k, u_k, dt / substeps, substeps)``, the
  RK4-with-zero-order-hold step the closed loop takes (``spline_stack.closed_loop.simulate``); output: the
  state, which is what the engine hands the controller;
- controller: state = the adaptive estimates ``theta_f`` (and ``theta_g``); output
  ``u_k = (-lam e_k - theta_f^T phi_f(x_k) + yd_dot_k) / g_hat(x_k)``; state update: the
  gradient law's explicit Euler step ``theta + dt Gamma phi signal`` (``signal = e`` for f,
  ``e u`` for g) projected onto the scenario's box ``[lower, upper]``, with the regressor
  ``phi`` of the scenario's B-spline basis;
- inputs: ``y_d`` and ``yd_dot`` on the sample grid, from the scenario's reference.

Two python-control constructions are timed: plant and controller as two systems joined by
``interconnect`` (python-control's idiom; it resolves the static signals by iterating the
output functions every step), and both fused into one discrete-time system (one output and one
update evaluation per step: python-control's simulation loop alone). python-control's system
form computes the output and the state update in separate functions, so the command is
evaluated in both (once more per step than in our controller, more often under
``interconnect``); that is part of what is timed. Before timing, each trajectory is checked
against ours (state and command, max abs difference).
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import header, measure_alternating  # noqa: E402

from spline_controller import _kernels  # noqa: E402
from spline_controller.adaptation import AdaptiveSpline  # noqa: E402
from spline_controller.bspline import TensorBSplineBasis, UniformBSplineBasis  # noqa: E402

#: largest admitted max abs difference between python-control's trajectory and ours
PEER_TOLERANCE = 1e-9


# -- approximator ----------------------------------------------------------------------------
def bench_approximator(repeats: int, calls: int) -> None:
    print(f"\n## Approximator evaluate + gradient update: µs per call, median [min-max] over {repeats} repeats")
    print(f"(one repeat = {calls} calls of f_hat(x) then adapt_gradient on 256 cycled random points in [-1, 1]^d; "
          "the two columns alternate within each repeat)")
    print("| d | per input | coefficients | nnz | compiled kernel | CPU | pure numpy | CPU |")
    print("|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    kernels = (_kernels.tensor_sparse, _kernels.sparse_dot, _kernels.sparse_step)
    try:
        for d in (1, 2, 3, 4):
            for m in (8, 12, 16):
                n = m - 3  # cubic: n + k - 1 = m functions
                basis = TensorBSplineBasis([UniformBSplineBasis(-1.0, 1.0, n, 4) for _ in range(d)])
                approx = AdaptiveSpline(basis if d > 1 else basis.bases[0], 0.0, 10.0, lower=-5, upper=5)
                xs = rng.uniform(-1, 1, (256, d))

                def block(use_kernel: bool) -> None:
                    _kernels.tensor_sparse, _kernels.sparse_dot, _kernels.sparse_step = (
                        kernels if use_kernel else (None, None, None))
                    for i in range(calls):
                        approx(xs[i & 255])
                        approx.adapt_gradient(1e-3, 0.1)

                t = measure_alternating({"kernel": lambda: block(True), "numpy": lambda: block(False)},
                                        repeats=repeats, warmup=1, horizon=f"{calls} calls")
                scale = 1e6 / calls
                tk, tn = t["kernel"], t["numpy"]
                k_txt = (f"{tk.cell(scale)} | {tk.cpu_cell(scale)}" if (kernels[0] is not None or d == 1)
                         else "n/a | n/a")
                print(f"| {d} | {m} | {basis.size} | {basis.nnz} | {k_txt} | {tn.cell(scale)} | {tn.cpu_cell(scale)} |",
                      flush=True)
    finally:
        _kernels.tensor_sparse, _kernels.sparse_dot, _kernels.sparse_step = kernels
    print("(d = 1 runs the same contiguous-slice code in both columns and for every m)")


# -- the same loop in python-control ---------------------------------------------------------
class _Estimate:
    """One term of the scalar law as python-control state: an adaptive spline (its estimates are
    controller states) or a fixed function / constant."""

    def __init__(self, name: str, approx, offset: int) -> None:
        self.name, self.offset = name, offset
        if isinstance(approx, AdaptiveSpline):
            if approx.basis.d != 1:
                raise ValueError(f"{name}: the scalar law takes a 1-D basis")
            self.basis = approx.basis.bases[0]
            self.size = approx.size
            self.theta0, self.gamma = approx.theta, approx.gamma.copy()
            self.lower, self.upper = approx.lower.copy(), approx.upper.copy()
            self.fixed: Callable[[float], float] | None = None
        else:
            self.size = 0
            self.theta0 = np.zeros(0)
            self.fixed = (lambda x, f=approx: float(f(x))) if callable(approx) else (lambda x, c=float(approx): c)

    def value(self, z: np.ndarray, x: float) -> tuple[float, slice | None, np.ndarray | None]:
        """``theta^T phi(x)`` with the controller state ``z``; the slice of ``z`` and ``phi``."""
        if self.fixed is not None:
            return self.fixed(x), None, None
        start, v = self.basis.sparse(x)
        phi = np.array(v)
        sl = slice(self.offset + start, self.offset + start + len(v))
        return float(z[sl] @ phi), sl, phi

    def update(self, z_new: np.ndarray, z: np.ndarray, sl: slice | None, phi: np.ndarray | None,
               gain: float) -> None:
        """Gradient law: ``theta[sl] + gain Gamma phi`` projected onto the box (in ``z_new``)."""
        if sl is None:
            return
        j = slice(sl.start - self.offset, sl.stop - self.offset)
        z_new[sl] = np.clip(z[sl] + gain * self.gamma[j] * phi, self.lower[j], self.upper[j])


def python_control_loop(scn, *, fused: bool):
    """The scenario's closed loop as python-control discrete-time systems.

    Returns ``(system, T, U, X0, n_plant_states, box)``: the first four are the arguments of
    ``control.input_output_response``; the system's outputs are the plant state then the
    command, its states the plant state then the estimates; ``box`` lists ``(offset, size,
    lower, upper)`` of each adaptive estimate among the controller states.
    """
    import control as ct

    from spline_plant.description import describe
    from spline_controller.controllers import ScalarTrackingController
    from spline_plant.engine import sample_times
    from spline_controller.protocols import evaluate_reference

    plant = scn.build_plant()
    reference = scn.build_reference()
    ctl = scn.build_controller(describe(plant))
    if not isinstance(ctl, ScalarTrackingController):
        raise ValueError(f"{scn.name}: the python-control loop is written for scalar_tracking controllers")
    ctl.reset()
    dt, substeps = scn.dt, scn.substeps
    h = dt / substeps
    lam, adapt = ctl.lam, ctl.adapt
    est_f = _Estimate("f_hat", ctl.f_hat, 0)
    est_g = _Estimate("g_hat", ctl.g_hat, est_f.size)
    nz = est_f.size + est_g.size
    nx = plant.n_states

    def law(z, x, yd, yd_dot):
        e = x - yd
        fh, sf, pf = est_f.value(z, x)
        gh, sg, pg = est_g.value(z, x)
        return (-lam * e - fh + yd_dot) / gh, e, (sf, pf, sg, pg)

    def adapt_step(z, u, e, reg):
        z_new = z.copy()
        if adapt:
            sf, pf, sg, pg = reg
            est_f.update(z_new, z, sf, pf, dt * e)
            est_g.update(z_new, z, sg, pg, dt * (e * u))
        return z_new

    def ctl_out(t, z, w, params):
        return np.array([law(z, float(w[0]), float(w[nx]), float(w[nx + 1]))[0]])

    def ctl_update(t, z, w, params):
        u, e, reg = law(z, float(w[0]), float(w[nx]), float(w[nx + 1]))
        return adapt_step(z, u, e, reg)

    def plant_update(t, x, u, params):
        return plant.step(float(t), x, u, h, substeps)

    states = list(plant.states.names)
    theta_names = [f"{e.name}[{i}]" for e in (est_f, est_g) for i in range(e.size)]
    ref_names = ["y_d", "yd_dot"]
    if fused:
        def loop_out(t, s, w, params):
            x = s[:nx]
            u, _, _ = law(s[nx:], float(x[0]), float(w[0]), float(w[1]))
            return np.concatenate([x, [u]])

        def loop_update(t, s, w, params):
            x, z = s[:nx], s[nx:]
            u, e, reg = law(z, float(x[0]), float(w[0]), float(w[1]))
            return np.concatenate([plant.step(float(t), x, np.array([u]), h, substeps), adapt_step(z, u, e, reg)])

        system = ct.nlsys(loop_update, loop_out, states=states + theta_names, inputs=ref_names,
                          outputs=states + ["u"], dt=dt, name="closed_loop")
    else:
        p_sys = ct.nlsys(plant_update, None, states=states, inputs=list(plant.inputs.names), outputs=states,
                         dt=dt, name="plant")
        c_sys = ct.nlsys(ctl_update if nz else None, ctl_out, states=theta_names, inputs=states + ref_names,
                         outputs=list(plant.inputs.names), dt=dt, name="controller")
        system = ct.interconnect([p_sys, c_sys], inputs=ref_names, outputs=states + list(plant.inputs.names),
                                 name="closed_loop")
    T = sample_times(scn.duration, dt)
    R = evaluate_reference(reference, T)
    U = np.vstack([R[:, 0, 0], R[:, 0, 1]])
    X0 = np.concatenate([scn.x0(plant), est_f.theta0, est_g.theta0])
    box = [(e.offset, e.size, e.lower, e.upper) for e in (est_f, est_g) if e.size]
    return system, T, U, X0, nx, box


def bench_peer(name: str, repeats: int, duration: float | None = None) -> bool:
    """Our engine vs python-control on the same loop (``duration`` shortens the scenario);
    returns whether both trajectories agree."""

    import control as ct

    from spline_stack.scenario import load_scenario
    from spline_stack.simulate import run_scenario

    scn = load_scenario(name)
    if duration is not None and duration < scn.duration:
        scn = scn.replace(duration=duration, settle_time=min(scn.settle_time, duration / 2))
    n_steps = int(round(scn.duration / scn.dt))
    horizon = f"{n_steps + 1} samples ({n_steps} steps), {scn.duration:g} s simulated at dt = {scn.dt:g} s"
    print(f"\n## {name}: our engine vs python-control on the same loop")
    print(f"(one repeat = the whole scenario: {horizon}; substeps {scn.substeps}; "
          "plant, law, projection and step as described in the module docstring)")

    ours = run_scenario(scn)
    cases = {"ours": (lambda: run_scenario(scn))}
    checks = []
    for fused in (False, True):
        label = "python-control, one fused nlsys" if fused else "python-control, interconnect(plant, controller)"
        system, T, U, X0, nx, box = python_control_loop(scn, fused=fused)
        r = ct.input_output_response(system, T, U, X0)
        dx = float(np.max(np.abs(r.outputs[:nx].T - ours.x)))
        du = float(np.max(np.abs(r.outputs[nx:].T - ours.u)))
        theta = r.states[nx:]
        at_bound = np.zeros(theta.shape[1], dtype=bool)
        for off, size, lo, hi in box:
            th = theta[off:off + size]
            at_bound |= np.any((th <= lo[:, None]) | (th >= hi[:, None]), axis=0)
        checks.append((label, dx, du, int(at_bound.sum())))

        def run(fused=fused):
            # as run_scenario(scn): from the scenario (build, reference on the grid) to the trajectory
            return ct.input_output_response(*python_control_loop(scn, fused=fused)[:4])

        cases[label] = run
    print("| python-control construction | max abs diff state | max abs diff command | "
          f"samples with an estimate on its box | equal (tol {PEER_TOLERANCE:g}) |")
    print("|---|---|---|---|---|")
    ok = True
    for label, dx, du, nb in checks:
        same = dx <= PEER_TOLERANCE and du <= PEER_TOLERANCE
        ok &= same
        print(f"| {label} | {dx:.1e} | {du:.1e} | {nb} of {len(ours.t)} | {'yes' if same else 'NO'} |")
    if not ok:
        print("the trajectories differ: the timings below do not compare the same loop")
    t = measure_alternating(cases, repeats=repeats, warmup=1, horizon=horizon)
    med_ours = t["ours"].median
    print(f"\n(the three alternate within each repeat; {repeats} repeats after 1 warm-up; "
          f"load1 at start {t['ours'].load1:.2f})")
    cpu_ours = t["ours"].cpu_median
    print("| loop | wall time per run [s] | IQR [s] | CPU time per run [s] | µs per step (wall) | "
          "wall / ours | CPU / ours |")
    print("|---|---|---|---|---|---|---|")
    for label, tm in t.items():
        name_ = "spline-stack engine (run_scenario)" if label == "ours" else label
        print(f"| {name_} | {tm.cell(digits=2)} | {tm.iqr_cell(digits=2)} | {tm.cpu_cell(digits=2)} | "
              f"{tm.median / n_steps * 1e6:.1f} | {tm.median / med_ours:.2f} | {tm.cpu_median / cpu_ours:.2f} |",
              flush=True)
    return ok


# -- controller updates ----------------------------------------------------------------------
CONTROLLER_SCENARIOS = {  # scenario -> goal µs per controller update
    "slosh_siso_sin": 100.0,
    "slosh_gimbal_track": 250.0,
    "aircraft_nl_one_comp": 200.0,
    "aircraft_nl_all_comp": 200.0,
}


def bench_controllers(repeats: int, horizon: float) -> None:
    """µs per controller.update, replaying a closed-loop run of each scenario (bench/slosh_step.py)."""
    from slosh_step import bench

    print(f"\n## Controller update: µs per call, median [min-max] over {repeats} repeats")
    print(f"(one repeat = reset() then update() on every sample of a recorded {horizon:g} s closed-loop run)")
    print("| scenario | model | updates per repeat | µs per update | IQR µs | CPU µs per update | goal µs |")
    print("|---|---|---|---|---|---|---|")
    for name, goal in CONTROLLER_SCENARIOS.items():
        t, n, model = bench(name, horizon, repeats)
        s = 1e6 / n
        print(f"| {name} | {model} | {n} | {t.cell(s, 1)} | {t.iqr_cell(s, 1)} | {t.cpu_cell(s, 1)} | {goal:.0f} |",
              flush=True)


SECTIONS = ("approximator", "peer", "controllers")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="few repeats and short blocks (a smoke test, not figures)")
    ap.add_argument("--repeats", type=int, help="timed repeats per figure (default 9; --quick: 2)")
    ap.add_argument("--peer-repeats", type=int,
                    help="timed repeats of the python-control comparison (default 5; --quick: 1)")
    ap.add_argument("--peer-scenarios", default="intro_spline_adaptive,adaptive_fg_slow",
                    help="comma-separated scalar_tracking scenarios run against python-control")
    ap.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {','.join(SECTIONS)}")
    args = ap.parse_args()
    repeats = args.repeats or (2 if args.quick else 9)
    peer_repeats = args.peer_repeats or (1 if args.quick else 5)
    wanted = {s.strip() for s in args.sections.split(",")}
    header("bench/step.py", f"numba kernel: {_kernels.HAVE_NUMBA}")
    ok = True
    if "approximator" in wanted:
        bench_approximator(repeats, 200 if args.quick else 2000)
    if "peer" in wanted:
        for name in (s.strip() for s in args.peer_scenarios.split(",") if s.strip()):
            ok &= bench_peer(name, peer_repeats, 5.0 if args.quick else None)
    if "controllers" in wanted:
        bench_controllers(repeats, 5.0 if args.quick else 20.0)
    if not ok:
        sys.exit("python-control's trajectory differs from ours (see the tables above)")


if __name__ == "__main__":
    main()
