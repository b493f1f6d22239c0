#!/usr/bin/env python3
"""Median cost of one slosh-controller update (µs), on the states of a real closed-loop run.

Run: ``.venv/bin/python bench/slosh_step.py [--quick] [SCENARIO ...]``
(default: ``slosh_siso_sin``, ``slosh_gimbal_track``, ``slosh_multimass_robust`` and the seed-law
demonstration ``slosh_siso_seed_sin``; goals 100 µs for the SISO and 250 µs for the gimbal design).

Method: the scenario is simulated once (shortened to ``--horizon`` seconds) to record the
states and references the controller really sees; then ``controller.update`` is replayed on them
(after ``reset()``, adaptation on, so the laws run) in blocks of 100 calls, and the median block
time / 100 is printed. Numba's one-off compilation is excluded by a warm-up pass.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import time

import numpy as np

from spline_controller import _kernels
from spline_controller.builders import build_controller, build_reference
from spline_plant.engine import evaluate_reference, simulate
from spline_plant.scenario import load_scenario

GOALS_US = {"slosh_siso_adaptive": 100.0, "slosh_gimbal_adaptive": 250.0}


def machine() -> str:
    return (f"{platform.node()} {platform.machine()} {os.cpu_count()} cpu, Python {platform.python_version()}, "
            f"numpy {np.__version__}, numba kernel: {_kernels.HAVE_NUMBA}")


def bench(name: str, horizon: float, repeats: int) -> tuple[float, float, str]:
    scn = load_scenario(name)
    scn = dataclasses.replace(scn, duration=min(scn.duration, horizon))
    plant = scn.build_plant()
    ref = build_reference(scn)
    ctl = build_controller(scn, plant)
    res = simulate(plant, ctl, ref, duration=scn.duration, dt=scn.dt, x0=scn.x0(plant))
    R = evaluate_reference(ref, res.t)
    X = res.x
    dt = scn.dt
    block = 100
    times = []
    for rep in range(repeats + 1):  # the first pass warms up (numba compilation, caches)
        ctl.reset()
        for k0 in range(0, len(res.t) - block, block):
            t0 = time.perf_counter()
            for k in range(k0, k0 + block):
                ctl.update(float(res.t[k]), dt, X[k], R[k])
            if rep:
                times.append((time.perf_counter() - t0) / block * 1e6)
    model = str(scn.plant_spec.get("model"))
    return statistics.median(times), float(np.percentile(times, 90)), model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("scenarios", nargs="*", default=["slosh_siso_sin", "slosh_gimbal_track", "slosh_multimass_robust",
                                                       "slosh_siso_seed_sin"])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--horizon", type=float, default=20.0, help="seconds of closed loop to replay")
    args = ap.parse_args()
    print(f"# bench/slosh_step.py on {machine()}")
    print("| scenario | model | controller | median µs/update | p90 µs | goal µs |")
    print("|---|---|---|---|---|---|")
    for name in args.scenarios:
        med, p90, model = bench(name, args.horizon, 1 if args.quick else 3)
        kind = load_scenario(name).raw["controller"]["type"]
        goal = GOALS_US.get(kind)
        print(f"| {name} | {model} | {kind} | {med:.1f} | {p90:.1f} | {f'{goal:.0f}' if goal else '- (demo)'} |")


if __name__ == "__main__":
    main()
