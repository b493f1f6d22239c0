#!/usr/bin/env python3
"""The node loop as real processes: realtime at 1 kHz and at 100 Hz (20 s of wall time each) and
lockstep throughput.

Prints, per run: state-to-command latency measured by the plant (p50, p99, max), deadline
misses, CPU seconds per process, and for lockstep the steps per second.
Run: ``.venv/bin/python bench/loop.py [--seconds 20] [--scenario intro_spline_adaptive]``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from pathlib import Path

from spline_plant.scenario import load_scenario
from spline_stack.launch import launch


def row(label: str, res: dict, wall: float) -> str:
    p = res["plant"] or {}
    cpu = res["cpu_s"]
    cpu_txt = ", ".join(f"{k} {v / wall * 100:.0f}%" for k, v in cpu.items() if v is not None)
    return (f"| {label} | {p.get('steps', 0)} | {p.get('latency_ms_p50', float('nan')):.3f} | "
            f"{p.get('latency_ms_p99', float('nan')):.3f} | {p.get('latency_ms_max', float('nan')):.3f} | "
            f"{p.get('deadline_misses', 0)} ({100 * p.get('deadline_misses', 0) / max(p.get('steps', 1), 1):.2f}%) | "
            f"{p.get('steps_per_s', 0):.0f} | {cpu_txt} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=20.0, help="wall time of each realtime run")
    ap.add_argument("--lockstep-steps", type=int, default=5000)
    ap.add_argument("--scenario", default="intro_spline_adaptive")
    args = ap.parse_args()
    scn = load_scenario(args.scenario)
    print(f"# bench/loop.py on {platform.node()} {platform.machine()}, {os.cpu_count()} cpu, "
          f"scenario {scn.name} (dt = {scn.dt} s), loopback Cyclone DDS")
    print("| run | steps | latency p50 [ms] | p99 [ms] | max [ms] | deadline misses | steps/s | CPU per process |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for rate in (1000.0, 100.0):
            steps = int(round(args.seconds * rate))
            res = launch(scn.name, mode="realtime", rate_hz=rate, duration=round(steps * scn.dt, 9),
                         bag=Path(tmp) / f"rt{int(rate)}")
            print(row(f"realtime {rate:.0f} Hz", res, (res["plant"] or {}).get("wall_s", args.seconds)), flush=True)
        res = launch(scn.name, mode="lockstep", duration=round(args.lockstep_steps * scn.dt, 9),
                     bag=Path(tmp) / "lockstep")
        print(row("lockstep", res, (res["plant"] or {}).get("wall_s", 1.0)), flush=True)
        print("\nraw:", json.dumps({k: res[k] for k in ("plant", "cpu_s")}))


if __name__ == "__main__":
    main()
