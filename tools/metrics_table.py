#!/usr/bin/env python3
"""Print a Markdown metrics table for shipped scenarios (runs ``simulate`` in-process).

usage: tools/metrics_table.py [PREFIX ...]   e.g. intro adaptive_fg
"""
import sys

from spline_stack.scenario import list_scenarios, load_scenario
from spline_stack.simulate import run_scenario, scenario_metrics


def fmt(v):
    return "–" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))


def main() -> None:
    prefixes = sys.argv[1:] or [""]
    print("| scenario | rms e | max abs e | rms e settled | max abs e settled | max abs u |")
    print("|---|---|---|---|---|---|")
    for name in list_scenarios():
        if not any(name.startswith(p) for p in prefixes):
            continue
        scn = load_scenario(name)
        if scn.kind != "closed_loop":
            continue
        m = scenario_metrics(scn, run_scenario(scn))
        cols = [", ".join(fmt(v) for v in m[k]) for k in ("rms_e", "max_abs_e", "rms_e_settled", "max_abs_e_settled", "max_abs_u")]
        print(f"| {name} | " + " | ".join(cols) + " |", flush=True)


if __name__ == "__main__":
    main()
