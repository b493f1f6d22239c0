#!/usr/bin/env python3
"""Whole-process times: ``spline-stack simulate`` against a python-control process on the same loop.

Each repeat starts every command once, in turn (so they meet the same load), and records its
wall time and its CPU time (user + system of the child, from ``resource.getrusage``). Printed:
median [min-max] over the repeats.

- ``spline-stack simulate SCENARIO --quiet``: load, simulate (the compiled loop where the
  scenario has one), ``metrics.json``, ``trajectories.npz`` and three PNG plots;
- the same work without the files: ``run_scenario`` + ``scenario_metrics`` only;
- python-control: ``bench/step.py``'s ``python_control_loop(scn, fused=True)`` (the same plant,
  law, projection and dt, one ``nlsys``) and ``input_output_response``; no files.

usage: bench/process.py [--scenario intro_spline_adaptive] [--repeats 5]
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import header  # noqa: E402

HERE = Path(__file__).resolve().parent
PY = sys.executable


def _commands(scenario: str, out: str) -> dict[str, list[str]]:
    core = ("from spline_stack.scenario import load_scenario; from spline_stack.simulate import run_scenario, "
            f"scenario_metrics; s = load_scenario({scenario!r}); scenario_metrics(s, run_scenario(s))")
    peer = (f"import sys; sys.path.insert(0, {str(HERE)!r}); import control as ct; from step import python_control_loop; "
            f"from spline_stack.scenario import load_scenario; s = load_scenario({scenario!r}); "
            "ct.input_output_response(*python_control_loop(s, fused=True)[:4])")
    return {
        f"spline-stack simulate {scenario} (files and plots)": [PY, "-m", "spline_stack.cli", "simulate", scenario,
                                                                 "--quiet", "--out", out],
        "run_scenario + scenario_metrics (no files)": [PY, "-c", core],
        "python-control, fused nlsys, input_output_response": [PY, "-c", peer],
    }


def _run(cmd: list[str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _cell(v: list[float]) -> str:
    return f"{statistics.median(v):.2f} [{min(v):.2f}-{max(v):.2f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="intro_spline_adaptive")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    header("bench/process.py")
    with tempfile.TemporaryDirectory() as tmp:
        cmds = _commands(args.scenario, os.path.join(tmp, "out"))
        for cmd in cmds.values():  # warm-up: numba's cache, the OS file cache
            _run(cmd)
        times: dict[str, tuple[list[float], list[float]]] = {k: ([], []) for k in cmds}
        for _ in range(args.repeats):
            for name, cmd in cmds.items():
                w, c = _run(cmd)
                times[name][0].append(w)
                times[name][1].append(c)
    print(f"# {args.repeats} repeats, each command once per repeat in turn; median [min-max]; load at end "
          f"{os.getloadavg()[0]:.2f}")
    print("| process | wall [s] | CPU [s] |")
    print("|---|---|---|")
    for name, (w, c) in times.items():
        print(f"| {name} | {_cell(w)} | {_cell(c)} |")


if __name__ == "__main__":
    main()
