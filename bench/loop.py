#!/usr/bin/env python3
"""The node loop as real processes: realtime at 1 kHz and at 100 Hz (``--seconds`` of wall time
each) and lockstep throughput.

Prints, per run: state-to-command latency measured by the plant (p50, p99, max; every sample,
late commands included: the time from sending ``x_k`` to receiving the command tagged ``t_k``),
deadline misses, lockstep steps per second, and the CPU time each process spent per step
(``cpu_s_run`` / steps: from the node's first sample to its end, so start-up is excluded; the
sum over the four processes is what one step costs the machine). Figures depend on what else
runs on the host, so each run also reports the 1-min load average at its start, the share of
the CPUs other processes used during it (``/proc/stat`` busy time minus this run's processes)
and the share the hypervisor stole from the virtual CPUs (``/proc/stat`` steal; no scheduling
policy inside the guest helps against that).

Run: ``.venv/bin/python bench/loop.py [--seconds 20] [--lockstep-steps 5000]
[--scenario intro_spline_adaptive] [--runs rt1000,rt100,lockstep] [--realtime-priority P]``.
``--realtime-priority P`` (needs root or CAP_SYS_NICE) runs the realtime runs with SCHED_FIFO
(see ``spline_stack.launch``); it is off by default. Uses its own ``ROS_DOMAIN_ID`` (230-232)
unless one is set, so it does not talk to tests running on the same host.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import random
import shlex
import sys
import tempfile
import time
from pathlib import Path

from spline_plant.scenario import load_scenario
from spline_stack.launch import launch

ORDER = ("plant", "controller", "reference", "recorder")


def _cpu_times() -> tuple[float, float]:
    """(busy, steal) CPU seconds of the whole machine so far (all CPUs): busy = user + nice +
    system + irq + softirq; steal = time the hypervisor ran something else on our virtual CPUs."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    hz = os.sysconf("SC_CLK_TCK")
    return (v[0] + v[1] + v[2] + v[5] + v[6]) / hz, v[7] / hz


def run(label: str, scn_name: str, *, mode: str, rate: float, steps: int, dt: float, bag: Path,
        priority: int) -> dict:
    kw = {"realtime_priority": priority} if priority and mode == "realtime" else {}
    load = os.getloadavg()[0]
    (b0, s0), w0, c0 = _cpu_times(), time.monotonic(), time.process_time()
    res = launch(scn_name, mode=mode, rate_hz=rate, duration=round(steps * dt, 9), bag=bag, **kw)
    wall = time.monotonic() - w0
    ours = sum(v for v in res["cpu_s"].values() if v) + time.process_time() - c0
    b1, s1 = _cpu_times()
    ncpu = wall * (os.cpu_count() or 1)
    foreign = max(0.0, (b1 - b0 - ours) / ncpu)
    steal = max(0.0, (s1 - s0) / ncpu)
    p = res["plant"] or {}
    n = max(p.get("steps", 0), 1)
    run_cpu = res.get("cpu_run_s") or {}
    return {"label": label, "plant": p, "load1": load, "foreign": foreign, "steal": steal,
            "cpu_us_per_step": {k: (run_cpu.get(k) or float("nan")) / n * 1e6 for k in ORDER}}


def row(r: dict) -> str:
    p = r["plant"]
    nan = float("nan")
    cpu = r["cpu_us_per_step"]
    steps = p.get("steps", 0)
    miss = p.get("deadline_misses", 0)
    sps = f"{p.get('steps_per_s', 0):.0f}" if r["label"] == "lockstep" else "-"
    return (f"| {r['label']} | {r['load1']:.2f} / {100 * r['foreign']:.0f}% / {100 * r['steal']:.0f}% | {steps} | "
            f"{p.get('latency_ms_p50', nan):.3f} | {p.get('latency_ms_p99', nan):.3f} | "
            f"{p.get('latency_ms_max', nan):.3f} | {miss} ({100 * miss / max(steps, 1):.2f}%) | {sps} | "
            + " / ".join(f"{cpu[k]:.0f}" for k in ORDER) + f" (sum {sum(cpu.values()):.0f}) |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="wall time of each realtime run")
    ap.add_argument("--lockstep-steps", type=int, default=5000)
    ap.add_argument("--scenario", default="intro_spline_adaptive")
    ap.add_argument("--runs", default="rt1000,rt100,lockstep", help="comma-separated subset of rt1000,rt100,lockstep")
    ap.add_argument("--realtime-priority", type=int, default=0,
                    help="SCHED_FIFO base priority for the realtime runs (0 = off, the default)")
    ap.add_argument("--json", metavar="FILE", help="also write the raw results there")
    args = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(230, 232)))
    scn = load_scenario(args.scenario)
    prio = f", realtime priority {args.realtime_priority}" if args.realtime_priority else ""
    print(f"# bench/loop.py on {platform.node()} {platform.machine()}, {os.cpu_count()} cpu, "
          f"scenario {scn.name} (dt = {scn.dt} s), loopback Cyclone DDS{prio}")
    print(f"# command: {shlex.join([sys.executable] + sys.argv)}")
    print("| run | load1 / others' CPU / steal | steps | latency p50 [ms] | p99 [ms] | max [ms] | deadline misses | "
          "steps/s | CPU us/step plant / controller / reference / recorder |")
    print("|---|---|---|---|---|---|---|---|---|")
    wanted = {s.strip() for s in args.runs.split(",") if s.strip()}
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for rate in (1000.0, 100.0):
            if f"rt{rate:.0f}" not in wanted:
                continue
            r = run(f"realtime {rate:.0f} Hz", scn.name, mode="realtime", rate=rate,
                    steps=int(round(args.seconds * rate)), dt=scn.dt, bag=Path(tmp) / f"rt{int(rate)}",
                    priority=args.realtime_priority)
            results.append(r)
            print(row(r), flush=True)
        if "lockstep" in wanted:
            r = run("lockstep", scn.name, mode="lockstep", rate=0.0, steps=args.lockstep_steps, dt=scn.dt,
                    bag=Path(tmp) / "lockstep", priority=0)
            results.append(r)
            print(row(r), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
