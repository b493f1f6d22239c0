#!/usr/bin/env python3
"""Per-step costs: approximator evaluate+update for d = 1..4, and a whole 100 s scenario against
python-control's ``input_output_response`` on the same loop.

Run: ``.venv/bin/python bench/step.py [--quick]``. Prints medians (µs or s) and the machine.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time
import timeit

import numpy as np

from spline_controller import _kernels
from spline_controller.adaptation import AdaptiveSpline
from spline_controller.bspline import TensorBSplineBasis, UniformBSplineBasis


def machine() -> str:
    return f"{platform.node()} {platform.machine()} {os.cpu_count()} cpu, Python {platform.python_version()}, numpy {np.__version__}"


def median_us(fn, number: int, repeat: int) -> float:
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def bench_approximator(quick: bool) -> None:
    print("\n## Approximator evaluate + gradient update (median µs per call)")
    print("| d | per input | coefficients | nnz | compiled kernel | pure numpy |")
    print("|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    kernels = (_kernels.tensor_sparse, _kernels.sparse_dot, _kernels.sparse_step)
    for d in (1, 2, 3, 4):
        for m in (8, 12, 16):
            n = m - 3  # cubic: n + k - 1 = m functions
            basis = TensorBSplineBasis([UniformBSplineBasis(-1.0, 1.0, n, 4) for _ in range(d)])
            approx = AdaptiveSpline(basis if d > 1 else basis.bases[0], 0.0, 10.0, lower=-5, upper=5)
            xs = rng.uniform(-1, 1, (256, d))
            state = {"i": 0}

            def step():
                i = state["i"] = (state["i"] + 1) & 255
                approx(xs[i])
                approx.adapt_gradient(1e-3, 0.1)

            res = []
            for use_kernel in (True, False):
                _kernels.tensor_sparse, _kernels.sparse_dot, _kernels.sparse_step = (
                    kernels if use_kernel else (None, None, None))
                step()
                res.append(median_us(step, 400 if quick else 2000, 5 if quick else 9))
            _kernels.tensor_sparse, _kernels.sparse_dot, _kernels.sparse_step = kernels
            k_txt = f"{res[0]:.2f}" if (kernels[0] is not None or d == 1) else "n/a"
            print(f"| {d} | {m} | {basis.size} | {basis.nnz} | {k_txt} | {res[1]:.2f} |")
    print("(d = 1 uses a dedicated contiguous-slice path in both columns)")


def bench_scenario(quick: bool) -> None:
    import control as ct

    from spline_plant.scenario import load_scenario
    from spline_stack.simulate import run_scenario

    print("\n## intro_spline_adaptive, 100 s at 1 ms (median wall time of 3 runs)")
    scn = load_scenario("intro_spline_adaptive")
    ours = []
    for _ in range(1 if quick else 3):
        t0 = time.perf_counter()
        res = run_scenario(scn)
        ours.append(time.perf_counter() - t0)
    s = res.t >= scn.settle_time
    rms_ours = float(np.sqrt(np.mean(res.e[s] ** 2)))

    # The same loop in python-control: plant + controller + continuous-time gradient law as
    # one nonlinear I/O system with 1 + 8 states, evaluated on the same 1 ms grid.
    p = scn.raw["controller"]["params"]
    lam, gamma = float(p["lam"]), float(p["f_hat"]["gamma"])
    basis = UniformBSplineBasis(-4, 4, 5, 4)

    def updfcn(t, z, u, params):
        x, th = z[0], z[1:]
        yd, yd_dot = math.pi * math.cos(0.2 * t), -0.2 * math.pi * math.sin(0.2 * t)
        e = x - yd
        start, v = basis.sparse(x)
        phi = np.zeros(basis.size)
        phi[start:start + 4] = v
        uc = -lam * e - th @ phi + yd_dot
        return np.concatenate([[math.cos(x) + uc], gamma * e * phi])

    sys_ = ct.nlsys(updfcn, None, states=1 + basis.size, inputs=0, outputs=1 + basis.size, name="loop")
    T = np.linspace(0.0, 100.0, 100001)
    theirs = []
    for _ in range(1 if quick else 3):
        t0 = time.perf_counter()
        r = ct.input_output_response(sys_, T, 0.0, np.zeros(1 + basis.size))
        theirs.append(time.perf_counter() - t0)
    e = r.states[0] - math.pi * np.cos(0.2 * T)
    rms_theirs = float(np.sqrt(np.mean(e[T >= scn.settle_time] ** 2)))
    print("| loop | median wall time [s] | rms_e_settled |")
    print("|---|---|---|")
    print(f"| spline-stack engine (RK4 + ZOH, discrete law) | {statistics.median(ours):.2f} | {rms_ours:.4f} |")
    print(f"| python-control input_output_response (RK45, continuous law) | {statistics.median(theirs):.2f} | {rms_theirs:.4f} |")


CONTROLLER_SCENARIOS = {  # scenario -> goal µs per controller update (issues 4 and 5)
    "slosh_siso_sin": 100.0,
    "slosh_gimbal_track": 250.0,
    "aircraft_nl_one_comp": 200.0,
    "aircraft_nl_all_comp": 200.0,
}


def bench_controllers(quick: bool) -> None:
    """µs per controller.update, replaying a closed-loop run of each scenario (bench/slosh_step.py)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from slosh_step import bench

    print("\n## Controller update (median µs per call, replaying 20 s of closed loop)")
    print("| scenario | model | median µs | p90 µs | goal µs |")
    print("|---|---|---|---|---|")
    for name, goal in CONTROLLER_SCENARIOS.items():
        med, p90, model = bench(name, 5.0 if quick else 20.0, 1 if quick else 3)
        print(f"| {name} | {model} | {med:.1f} | {p90:.1f} | {goal:.0f} |", flush=True)


EXTRA: list = [bench_controllers]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats (for smoke tests)")
    args = ap.parse_args()
    print(f"# bench/step.py on {machine()}; numba kernel: {_kernels.HAVE_NUMBA}")
    bench_approximator(args.quick)
    bench_scenario(args.quick)
    for fn in EXTRA:
        fn(args.quick)


if __name__ == "__main__":
    main()
