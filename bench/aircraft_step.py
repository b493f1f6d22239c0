#!/usr/bin/env python3
"""Aircraft (Ch 6) controller: median µs per ``update`` of the compensated scenarios; metrics table.

Run::

    .venv/bin/python bench/aircraft_step.py            # timing (goal: <= 200 µs per update)
    .venv/bin/python bench/aircraft_step.py --metrics  # ||x - x_m|| table of every aircraft scenario
    .venv/bin/python bench/aircraft_step.py --departures  # aircraft_nl_one_comp with the seed's literal choices

Timing: each scenario is simulated once (which also compiles the numba kernels); the recorded
states and references are then replayed through a fresh controller (``reset()`` then
``update(t, dt, x, r)`` per sample, the same inputs the closed loop saw), and every call is
timed with ``perf_counter_ns``. The plant is not part of the measurement.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import os
import platform
import time

import numpy as np
import yaml

from spline_controller.builders import build_controller, build_reference
from spline_controller.controllers.aircraft import HAVE_NUMBA_KERNEL, aircraft_metrics
from spline_plant.engine import evaluate_reference
from spline_plant.scenario import list_scenarios, load_scenario, parse_scenario, scenario_path
from spline_stack.simulate import run_scenario

COMPENSATED = ("aircraft_nl_one_comp", "aircraft_nl_one_comp_no_veta", "aircraft_regulation",
               "aircraft_nl_all_comp", "aircraft_nl_one_exact")


def machine() -> str:
    return (f"{platform.node()} {platform.machine()} {os.cpu_count()} cpu, Python {platform.python_version()}, "
            f"numpy {np.__version__}, numba kernel: {HAVE_NUMBA_KERNEL}")


def time_updates(name: str, duration: float | None) -> tuple[float, float, int]:
    scn = load_scenario(name)
    if duration is not None:
        scn = dataclasses.replace(scn, duration=duration, settle_time=min(scn.settle_time, duration / 2))
    res = run_scenario(scn)
    plant = scn.build_plant()
    ctl = build_controller(scn, plant)
    R = evaluate_reference(build_reference(scn), res.t)
    ctl.reset()
    ns = np.empty(len(res.t))
    clock = time.perf_counter_ns
    for k in range(len(res.t)):
        t0 = clock()
        ctl.update(float(res.t[k]), scn.dt, res.x[k], R[k])
        ns[k] = clock() - t0
    return float(np.median(ns)) / 1e3, float(np.percentile(ns, 99)) / 1e3, len(ns)


#: (label, controller.params overrides, controller.params.spline overrides, plant.params overrides)
DEPARTURES = [
    ("as shipped (derived signs, kappa_min 1, freeze at_limit, rho 0.001, e in deg, u_trim 8)", {}, {}, {}),
    ("literal (6.30): kappa_min = 0", {}, {"kappa_min": 0.0}, {}),
    ("printed signs of (6.29)/(6.30), kappa_min 1", {"law_signs": "seed_printed"}, {}, {}),
    ("printed signs and kappa_min = 0", {"law_signs": "seed_printed"}, {"kappa_min": 0.0}, {}),
    ("freeze on every saturated sample", {"freeze": "always"}, {}, {}),
    ("never freeze", {"freeze": "never"}, {}, {}),
    ("printed rho = 0.00017", {"rho": 0.00017}, {}, {}),
    ("Gamma = 300 for e in rad (and rho in rad)", {"error_unit": "rad"}, {}, {}),
    ("no trim deflection (plant jet_u_trim = 0)", {}, {}, {"jet_u_trim": 0.0}),
    ("exact inverse, no trim deflection", {"compensation": "exact"}, {}, {"jet_u_trim": 0.0}),
    ("frozen (adapt: false)", {"adapt": False}, {}, {}),
]


def departures() -> None:
    base = yaml.safe_load(scenario_path("aircraft_nl_one_comp").read_text())
    print("\n## aircraft_nl_one_comp with one choice changed (60 s, settled from 30 s)")
    print("| variant | RMS ||x-x_m|| | RMS after settle | max after settle | TV of v after settle [V^2/s] |")
    print("|---|---|---|---|---|")
    for label, cp, sp, pp in DEPARTURES:
        raw = copy.deepcopy(base)
        raw["controller"]["params"].update(cp)
        raw["controller"]["params"]["spline"].update(sp)
        raw["plant"]["params"].update(pp)
        scn = parse_scenario(raw, "<departure>")
        res = run_scenario(scn)
        m = aircraft_metrics(res, scn.settle_time)
        late = res.t >= scn.settle_time
        tv = float(np.abs(np.diff(res.u[late, 0])).sum() / (scn.duration - scn.settle_time))
        print(f"| {label} | {m['rms_state_error']:.5f} | {m['rms_state_error_settled']:.5f} | "
              f"{m['max_state_error_settled']:.5f} | {tv:.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--metrics", action="store_true", help="print the ||x - x_m|| table of every aircraft scenario")
    ap.add_argument("--duration", type=float, default=20.0, help="horizon [s] of the timing runs (default 20)")
    ap.add_argument("--departures", action="store_true", help="aircraft_nl_one_comp with the seed's literal choices")
    args = ap.parse_args()
    print(machine())
    if args.departures:
        departures()
        return
    if args.metrics:
        print("\n| scenario | RMS ||x-x_m|| | max | RMS after settle | max after settle | saturated fraction |")
        print("|---|---|---|---|---|---|")
        for name in [n for n in list_scenarios() if n.startswith("aircraft_")]:
            scn = load_scenario(name)
            m = aircraft_metrics(run_scenario(scn), scn.settle_time)
            sat = ", ".join(f"{k.removeprefix('saturated_fraction_')} {v:.2f}" for k, v in m.items()
                            if k.startswith("saturated_fraction_")) or "-"
            print(f"| {name} | {m['rms_state_error']:.5f} | {m['max_state_error']:.5f} | "
                  f"{m['rms_state_error_settled']:.5f} | {m['max_state_error_settled']:.5f} | {sat} |")
        print(f"(rad, rad/s; 2-norm over the 5 states; settle_time {scn.settle_time} s, horizon {scn.duration} s)")
        return
    print(f"\n## Controller update, median µs (replay of a {args.duration:g} s closed-loop run)")
    print("| scenario | median µs | p99 µs | updates |")
    print("|---|---|---|---|")
    meds = []
    for name in COMPENSATED:
        med, p99, n = time_updates(name, args.duration)
        meds.append(med)
        print(f"| {name} | {med:.1f} | {p99:.1f} | {n} |")
    print(f"worst median {max(meds):.1f} µs (goal <= 200 µs): {'OK' if max(meds) <= 200 else 'OVER'}")


if __name__ == "__main__":
    main()
