#!/usr/bin/env python3
"""Aircraft (Ch 6) controller: µs per ``update`` of the compensated scenarios; metrics table.

Run::

    .venv/bin/python bench/aircraft_step.py [--repeats N] [--duration S]  # timing (goal: <= 200 µs per update)
    .venv/bin/python bench/aircraft_step.py --metrics  # ||x - x_m|| table of every aircraft scenario
    .venv/bin/python bench/aircraft_step.py --departures  # aircraft_nl_one_comp with the seed's literal choices

Timing: each scenario is simulated once (which also compiles the numba kernels); the recorded
states and references are then replayed through the controller: one timed repeat is ``reset()``
then ``update(t, dt, x, r)`` on every sample (the same inputs the closed loop saw), and its wall
time divided by the number of updates is the cost per update. One untimed warm-up repeat comes
first. Printed: median [min-max] and IQR over the repeats (``bench/_timing.py``). The plant is
not part of the measurement.
"""
from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import header  # noqa: E402
from slosh_step import bench as time_updates  # noqa: E402  (replay of a recorded closed loop)

from spline_controller.controllers.aircraft import HAVE_NUMBA_KERNEL  # noqa: E402
from spline_stack.aircraft_report import aircraft_metrics  # noqa: E402
from spline_stack.scenario import list_scenarios, load_scenario, parse_scenario, scenario_path  # noqa: E402
from spline_stack.simulate import run_scenario  # noqa: E402

COMPENSATED = ("aircraft_nl_one_comp", "aircraft_nl_one_comp_no_veta", "aircraft_regulation",
               "aircraft_nl_all_comp", "aircraft_nl_one_exact")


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
    ap.add_argument("--repeats", type=int, default=9, help="timed repeats per scenario (default 9)")
    ap.add_argument("--departures", action="store_true", help="aircraft_nl_one_comp with the seed's literal choices")
    args = ap.parse_args()
    header("bench/aircraft_step.py", f"numba kernel: {HAVE_NUMBA_KERNEL}")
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
    print(f"\n## Controller update: µs per call, median [min-max] over {args.repeats} repeats")
    print(f"(one repeat = reset() then update() on every sample of a recorded {args.duration:g} s closed-loop run)")
    print("| scenario | updates per repeat | µs per update | IQR µs | CPU µs per update |")
    print("|---|---|---|---|---|")
    meds = []
    for name in COMPENSATED:
        t, n, _ = time_updates(name, args.duration, args.repeats)
        s = 1e6 / n
        meds.append(t.median * s)
        print(f"| {name} | {n} | {t.cell(s, 1)} | {t.iqr_cell(s, 1)} | {t.cpu_cell(s, 1)} |", flush=True)
    print(f"worst median {max(meds):.1f} µs (goal <= 200 µs): {'OK' if max(meds) <= 200 else 'OVER'}")


if __name__ == "__main__":
    main()
