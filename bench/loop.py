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

Both backends (real rclpy with Fast DDS, the Cyclone adapter) run alternately, run by run, so
they meet the same load; every figure is the median over ``--repeat`` runs with its range.

Run: ``.venv/bin/python bench/loop.py [--seconds 10] [--repeat 3] [--lockstep-steps 5000]
[--backends rclpy,cyclone] [--scenario intro_spline_adaptive] [--runs rt1000,rt100,lockstep]
[--realtime-priority P]``.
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

from spline_stack.launch import launch
from spline_stack.scenario import load_scenario

ORDER = ("plant", "controller", "reference", "recorder")


def _cpu_times() -> tuple[float, float]:
    """(busy, steal) CPU seconds of the whole machine so far (all CPUs): busy = user + nice +
    system + irq + softirq; steal = time the hypervisor ran something else on our virtual CPUs."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    hz = os.sysconf("SC_CLK_TCK")
    return (v[0] + v[1] + v[2] + v[5] + v[6]) / hz, v[7] / hz


def run(label: str, scn_name: str, *, mode: str, rate: float, steps: int, dt: float, bag: Path,
        priority: int, backend: str) -> dict:
    kw = {"realtime_priority": priority} if priority and mode == "realtime" else {}
    load = os.getloadavg()[0]
    (b0, s0), w0, c0 = _cpu_times(), time.monotonic(), time.process_time()
    res = launch(scn_name, mode=mode, rate_hz=rate, duration=round(steps * dt, 9), bag=bag, backend=backend, **kw)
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


def _med(values: list[float]) -> str:
    """``median [min-max]`` over the repeats (the spread, never a best run)."""
    v = sorted(x for x in values if x == x)
    if not v:
        return "nan"
    med = v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])
    fmt = (lambda x: f"{x:.3f}") if med < 10 else (lambda x: f"{x:.0f}")
    return fmt(med) if len(v) == 1 else f"{fmt(med)} [{fmt(v[0])}-{fmt(v[-1])}]"


def row(label: str, backend: str, runs: list[dict]) -> str:
    nan = float("nan")
    ps = [r["plant"] for r in runs]
    miss_pct = [100 * p.get("deadline_misses", 0) / max(p.get("steps", 0), 1) for p in ps]
    sps = _med([p.get("steps_per_s", nan) for p in ps]) if label == "lockstep" else "-"
    cpu = {k: _med([r["cpu_us_per_step"][k] for r in runs]) for k in ORDER}
    total = _med([sum(r["cpu_us_per_step"].values()) for r in runs])
    env = _med([r["load1"] for r in runs]) + " / " + _med([100 * r["foreign"] for r in runs]) + "%"
    return (f"| {label} | {backend} | {len(runs)} | {env} | {ps[0].get('steps', 0)} | "
            f"{_med([p.get('latency_ms_p50', nan) for p in ps])} | {_med([p.get('latency_ms_p99', nan) for p in ps])} | "
            f"{_med([p.get('latency_ms_max', nan) for p in ps])} | {_med(miss_pct)} | {sps} | "
            + " / ".join(cpu[k] for k in ORDER) + f" (sum {total}) |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="wall time of each realtime run")
    ap.add_argument("--lockstep-steps", type=int, default=5000)
    ap.add_argument("--scenario", default="intro_spline_adaptive")
    ap.add_argument("--runs", default="rt1000,rt100,lockstep", help="comma-separated subset of rt1000,rt100,lockstep")
    ap.add_argument("--backends", default="rclpy,cyclone",
                    help="comma-separated backends, run alternately under the same load (rclpy, cyclone)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per (run, backend); medians and ranges are printed")
    ap.add_argument("--realtime-priority", type=int, default=0,
                    help="SCHED_FIFO base priority for the realtime runs (0 = off, the default)")
    ap.add_argument("--json", metavar="FILE", help="also write the raw results there")
    args = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(230, 232)))
    scn = load_scenario(args.scenario)
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    prio = f", realtime priority {args.realtime_priority}" if args.realtime_priority else ""
    print(f"# bench/loop.py on {platform.node()} {platform.machine()}, {os.cpu_count()} cpu, "
          f"scenario {scn.name} (dt = {scn.dt} s), loopback, backends {', '.join(backends)}{prio}")
    print(f"# command: {shlex.join([sys.executable] + sys.argv)}")
    print("# each cell: median [min-max] over the repeats; backends alternate run by run (same load)")
    print("| run | backend | runs | load1 / others' CPU | steps | latency p50 [ms] | p99 [ms] | max [ms] | "
          "deadline misses [%] | steps/s | CPU us/step plant / controller / reference / recorder |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    wanted = [w for w in ("rt1000", "rt100", "lockstep") if w in {s.strip() for s in args.runs.split(",")}]
    raw: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for which in wanted:
            rate = {"rt1000": 1000.0, "rt100": 100.0}.get(which, 0.0)
            label = f"realtime {rate:.0f} Hz" if rate else "lockstep"
            runs: dict[str, list[dict]] = {b: [] for b in backends}
            for i in range(args.repeat):
                for b in backends:
                    bag = Path(tmp) / f"{which}_{b}_{i}"
                    if rate:
                        r = run(label, scn.name, mode="realtime", rate=rate, steps=int(round(args.seconds * rate)),
                                dt=scn.dt, bag=bag, priority=args.realtime_priority, backend=b)
                    else:
                        r = run(label, scn.name, mode="lockstep", rate=0.0, steps=args.lockstep_steps, dt=scn.dt,
                                bag=bag, priority=0, backend=b)
                    r["backend"] = b
                    runs[b].append(r)
                    raw.append(r)
            for b in backends:
                print(row(label, b, runs[b]), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(raw, indent=1))


if __name__ == "__main__":
    main()
