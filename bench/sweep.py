#!/usr/bin/env python3
"""What sweeps cost: steps/s of one scalar closed loop on each engine, and the parallel
efficiency of ``spline_stack.sweep.run_sweep`` from 1 to 2 workers.

Run: ``.venv/bin/python bench/sweep.py [--quick] [--repeats N] [--duration S] [--runs N]
[--sections loop,sweep]``. Every figure is the median over the timed repeats with its range
(``bench/_timing.py``).

Loop section
------------
One scenario (default ``intro_spline_adaptive``: scalar plant ``xdot = cos x + u``, adaptive
1-D cubic spline ``f_hat``, gradient law with box projection, sinusoid reference, dt = 1 ms),
shortened to ``--duration`` seconds, run on

- the compiled fast path, :func:`spline_stack.fastloop.fast_path` (``FastRun.run``; the first
  call, which compiles or loads the cached kernel, is a warm-up and not timed; it is reported
  on its own line);
- the generic engine, :func:`spline_stack.closed_loop.simulate` (pure Python / numpy, the
  reference engine);
- python-control on the same loop: ``bench/step.py``'s ``python_control_loop`` (the same plant
  step, law, projection and dt), one fused ``nlsys`` through ``input_output_response``
  (python-control's fastest construction there; ``--interconnect`` adds the two-system one).

Each is checked against the generic engine first (max abs difference of state and command).
steps/s per core: the runs are single-threaded, so this is steps per second of wall time and,
next to it, per second of this process's CPU time.

There is no batched variant (many runs in one kernel call): the per-run cost outside the kernel
(parse, build, metrics: the ``run_one`` row printed here) already exceeds the kernel's time.

Sweep section
-------------
A spec of ``--runs`` Monte Carlo runs of the shortened scenario (``lam`` and ``plant.x0``
drawn) through :func:`spline_stack.sweep.run_sweep` with ``LocalEngine`` and with Dask
``workers=1`` and ``workers=2`` (embedded ``LocalCluster``). Two figures:

- end to end: ``run_sweep`` as a user calls it (cluster start, worker imports, runs, files,
  no plots); efficiency ``T(1 worker) / (2 T(2 workers))``;
- steady state: the engine's ``map`` over all runs inside an engine already started and warmed
  by one pass over the same runs (no start-up, no imports); same efficiency.

The rows say whether ``run_scenario`` used the compiled path for these runs.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import Timing, header, measure, measure_alternating  # noqa: E402

TOLERANCE = 1e-9


def _scenario(name: str, duration: float):
    from spline_stack.scenario import load_scenario

    scn = load_scenario(name)
    if duration < scn.duration:
        scn = scn.replace(duration=duration, settle_time=min(scn.settle_time, duration / 2))
    return scn


def _generic(scn):
    from spline_stack.closed_loop import simulate

    plant, ctl, ref = scn.build_plant(), scn.build_controller(), scn.build_reference()
    return simulate(plant, ctl, ref, duration=scn.duration, dt=scn.dt, x0=scn.x0(plant), substeps=scn.substeps)


def run_scenario_uses_fast_path(name: str, duration: float) -> bool:
    """Whether ``spline_stack.simulate.run_scenario`` takes the compiled path for this scenario."""
    from spline_stack import fastloop

    return fastloop.fast_path(_scenario(name, duration)) is not None


def bench_loop(name: str, duration: float, repeats: int, interconnect: bool) -> None:
    import control as ct

    from spline_stack import fastloop
    from step import python_control_loop

    scn = _scenario(name, duration)
    n_steps = int(round(scn.duration / scn.dt))
    horizon = f"{n_steps + 1} samples ({n_steps} steps), {scn.duration:g} s simulated at dt = {scn.dt:g} s"
    print(f"\n## {name}: steps/s of one closed loop, per engine")
    print(f"(one repeat = one run: {horizon}; substeps {scn.substeps}; the rows alternate within each repeat)")

    fast = fastloop.fast_path(scn)
    if fast is None:
        print(f"the fast path does not take {name} (numba missing or SPLINE_STACK_NO_NUMBA set?)")
    ref = _generic(scn)
    cases = {}
    checks = []
    if fast is not None:
        t0 = time.perf_counter()
        r = fast()
        first = time.perf_counter() - t0
        checks.append(("compiled fast path", r.x[:, 0], r.u[:, 0]))
        cases["compiled fast path (fastloop)"] = fast.run
    cases["generic engine (closed_loop.simulate)"] = lambda: _generic(scn)
    constructions = [("python-control, one fused nlsys", True)]
    if interconnect:
        constructions.append(("python-control, interconnect(plant, controller)", False))
    for label, fused in constructions:
        system, T, U, X0, nx, _ = python_control_loop(scn, fused=fused)
        out = ct.input_output_response(system, T, U, X0)
        checks.append((label, out.outputs[0], out.outputs[nx]))
        cases[label] = (lambda fused=fused: ct.input_output_response(*python_control_loop(scn, fused=fused)[:4]))
    print("| engine | max abs diff state | max abs diff command | equal (tol 1e-09) |")
    print("|---|---|---|---|")
    for label, x, u in checks:
        dx = float(np.max(np.abs(x - ref.x[:, 0])))
        du = float(np.max(np.abs(u - ref.u[:, 0])))
        same = dx <= TOLERANCE and du <= TOLERANCE
        print(f"| {label} | {dx:.1e} | {du:.1e} | {'yes' if same else 'NO'} |")
    if fast is not None:
        print(f"\nfirst call of the compiled path in this process (kernel compiled, or loaded from numba's "
              f"cache, then run): {first:.3f} s")
    t = measure_alternating(cases, repeats=repeats, warmup=1, horizon=horizon)
    print(f"\n({repeats} repeats after 1 warm-up; load1 at start {next(iter(t.values())).load1:.2f})")
    print("| engine | wall per run [s] | steps/s (wall) | CPU per run [s] | steps/s per CPU-s | vs generic (CPU) |")
    print("|---|---|---|---|---|---|")
    gen_cpu = t["generic engine (closed_loop.simulate)"].cpu_median
    for label, tm in t.items():
        rate = [n_steps / s for s in tm.seconds]
        crate = [n_steps / s for s in tm.cpu_seconds if s > 0]
        print(f"| {label} | {tm.cell(digits=4)} | {_rate_cell(rate)} | {tm.cpu_cell(digits=4)} | "
              f"{_rate_cell(crate)} | {gen_cpu / tm.cpu_median:.1f}x |", flush=True)

    # what one sweep run costs besides the loop
    from spline_stack.simulate import run_scenario, scenario_metrics
    from spline_stack.scenario import parse_scenario

    data = _short_data(name, duration)

    def row():
        s = parse_scenario(data, name)
        return scenario_metrics(s, run_scenario(s))

    tm = measure(row, repeats=repeats, warmup=1, horizon=horizon, label="run_one")
    print(f"\none sweep run as run_one does it (parse + run_scenario + metrics; run_scenario "
          f"{'uses' if run_scenario_uses_fast_path(name, duration) else 'does not use'} the fast path): "
          f"{tm.cell(digits=3)} s wall, CPU {tm.cpu_cell(digits=3)} s")
    if fast is not None:
        def outside():
            s = parse_scenario(data, name)
            run = fastloop.fast_path(s)
            return scenario_metrics(s, _shell_result(run))

        tm = measure(outside, repeats=repeats, warmup=1, horizon=horizon, label="outside")
        print(f"the same without the loop (parse, build, recognise, reference on the grid, metrics on a "
              f"run's arrays): {tm.cell(digits=3)} s wall, CPU {tm.cpu_cell(digits=3)} s")


def _shell_result(run):
    """A SimResult of the right shape without running the loop (zeros), for timing what is
    outside the kernel."""
    from spline_controller.protocols import evaluate_reference
    from spline_plant.engine import sample_times
    from spline_stack.closed_loop import SimResult

    t = sample_times(run.duration, run.dt)
    R = evaluate_reference(run.reference, t)
    z = np.zeros((len(t), 1))
    return SimResult(t=t, x=z, u=z, y=z, yd=R[:, :, 0], e=z - R[:, :, 0], states=run.plant.states,
                     inputs=run.plant.inputs, outputs=run.plant.outputs, extras={"f_hat": z[:, 0], "g_hat": z[:, 0]})


def _short_data(name: str, duration: float) -> dict:
    """The scenario file's data with ``timing.duration`` (and ``settle_time``) shortened."""
    from spline_msgs_py.scenario import read_yaml, scenario_path

    data = dict(read_yaml(scenario_path(name)))
    data["timing"] = {**data["timing"], "duration": duration}
    data["settle_time"] = min(float(data.get("settle_time", duration)), duration / 2)
    return data


def _rate_cell(rates: list[float]) -> str:
    if not rates:
        return "n/a"
    med = float(np.median(rates))
    return f"{med:,.0f} [{min(rates):,.0f}-{max(rates):,.0f}]"


def _spec(name: str, duration: float, runs: int, folder: Path):
    import yaml

    from spline_stack.sweep import parse_spec

    data = _short_data(name, duration)
    data["name"] = f"{name}_short"
    path = folder / f"{name}_short.yaml"
    path.write_text(yaml.safe_dump(data))
    return parse_spec({"scenario": path.name, "samples": runs, "seed": 3,
                       "vary": {"controller.params.lam": {"uniform": [0.5, 2.0]},
                                "plant.x0.0": {"uniform": [-1.0, 1.0]}}}, "bench", base=folder)


def bench_sweep(name: str, duration: float, runs: int, repeats: int) -> None:
    from spline_stack.sweep import DaskEngine, LocalEngine, dask_available, run_sweep
    from spline_stack.sweep.runs import metric_columns

    print(f"\n## run_sweep: {runs} runs of {name} shortened to {duration:g} s, LocalEngine and Dask 1 and 2 workers")
    print(f"(run_scenario {'uses' if run_scenario_uses_fast_path(name, duration) else 'does not use'} the compiled fast path "
          "for these runs; no plots)")
    if not dask_available():
        print("Dask distributed is not installed: only the LocalEngine row")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        spec = _spec(name, duration, runs, folder)
        metrics = metric_columns(spec)
        count = iter(range(10**6))

        def end_to_end(engine_factory):
            def go():
                out = folder / f"out{next(count)}"
                run_sweep(spec, out, plots=False, engine=engine_factory())
            return go

        Dask = DaskEngine
        cases = {"LocalEngine": end_to_end(LocalEngine)}
        if dask_available():
            cases["Dask, 1 worker"] = end_to_end(lambda: Dask(workers=1))
            cases["Dask, 2 workers"] = end_to_end(lambda: Dask(workers=2))
        t = measure_alternating(cases, repeats=repeats, warmup=0, horizon=f"{runs} runs")
        print(f"\nend to end (run_sweep: engine start, runs, runs.csv, summary.json); {repeats} repeats, "
              f"no warm-up; load1 at start {t['LocalEngine'].load1:.2f}")
        _sweep_table(t, runs)

        if not dask_available():
            return
        # Each repeat starts an engine, runs one run in every worker (imports, numba's cache),
        # then times one map over the runs.
        from spline_stack.sweep.runs import run_one

        def warmed_map(n):
            eng = LocalEngine() if n == 0 else Dask(workers=n)
            with eng:
                if n == 0:
                    run_one(spec, 0, metrics)
                else:
                    eng._client.run(run_one, spec, 0, metrics)  # every worker, outside the timing
                t0, c0 = time.perf_counter(), time.process_time()
                list(eng.map(spec, range(runs), metrics))
                return time.perf_counter() - t0, time.process_time() - c0

        load = os.getloadavg()[0]
        samples = {label: [] for label in ("LocalEngine", "Dask, 1 worker", "Dask, 2 workers")}
        for _ in range(repeats):
            for label, n in (("LocalEngine", 0), ("Dask, 1 worker", 1), ("Dask, 2 workers", 2)):
                samples[label].append(warmed_map(n))
        steady = {label: Timing(label, f"{runs} runs", tuple(w for w, _ in v), 0, load, tuple(c for _, c in v))
                  for label, v in samples.items()}
        print(f"\nsteady state (engine.map over the runs in a started engine whose workers each ran one run "
              f"first); {repeats} repeats; load1 at start {load:.2f}")
        _sweep_table(steady, runs)


def _sweep_table(t, runs: int) -> None:
    print("| engine | wall [s] | runs/s | efficiency T1 / (2 T2) |")
    print("|---|---|---|---|")
    t1 = t.get("Dask, 1 worker")
    t2 = t.get("Dask, 2 workers")
    for label, tm in t.items():
        eff = ""
        if label == "Dask, 2 workers" and t1 is not None:
            eff = f"{t1.median / (2 * tm.median):.2f} [{min(t1.seconds) / (2 * max(tm.seconds)):.2f}-" \
                  f"{max(t1.seconds) / (2 * min(tm.seconds)):.2f}]"
        print(f"| {label} | {tm.cell(digits=2)} | {runs / tm.median:.1f} | {eff} |", flush=True)
    if t1 is not None and t2 is not None:
        print("(efficiency: medians; in brackets the extremes the repeats allow)")


SECTIONS = ("loop", "sweep")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="few repeats, short runs (a smoke test, not figures)")
    ap.add_argument("--repeats", type=int, help="timed repeats per figure (default 5; --quick: 1)")
    ap.add_argument("--scenario", default="intro_spline_adaptive", help="a scalar_tracking scenario")
    ap.add_argument("--duration", type=float, help="simulated seconds of the loop runs (default 20; --quick: 2)")
    ap.add_argument("--sweep-duration", type=float, help="simulated seconds of each sweep run (default 10; --quick: 1)")
    ap.add_argument("--runs", type=int, help="runs in the sweep spec (default 16; --quick: 4)")
    ap.add_argument("--interconnect", action="store_true", help="also time python-control's interconnect construction")
    ap.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {','.join(SECTIONS)}")
    args = ap.parse_args()
    repeats = args.repeats or (1 if args.quick else 5)
    duration = args.duration or (2.0 if args.quick else 20.0)
    sweep_duration = args.sweep_duration or (1.0 if args.quick else 10.0)
    runs = args.runs or (4 if args.quick else 16)
    wanted = {s.strip() for s in args.sections.split(",")}
    from spline_stack import fastloop

    header("bench/sweep.py", f"numba fast path: {fastloop.numba_enabled()}; "
           f"run_scenario takes it: {run_scenario_uses_fast_path(args.scenario, duration)}")
    if "loop" in wanted:
        bench_loop(args.scenario, duration, repeats, args.interconnect)
    if "sweep" in wanted:
        bench_sweep(args.scenario, sweep_duration, runs, repeats)


if __name__ == "__main__":
    main()
