"""Timing shared by the bench scripts: warm-up runs, then N timed repeats of one callable;
the median and the spread over the repeats (never a best run), the horizon of one repeat and the
machine it ran on.

Usage::

    from _timing import header, measure

    header("bench/x.py")                      # machine, load average at start, command line
    t = measure(fn, repeats=7, warmup=1, horizon="100001 steps, 100 s simulated")
    print(t.line())                           # horizon, median [min-max], IQR, CPU, repeats, load
    print(t.cell(scale=1e6 / 2000))           # wall "median [min-max]" per call, in µs
    print(t.cpu_cell(scale=1e6 / 2000))       # the same for the CPU time

:func:`measure_alternating` times several callables in turn within each repeat, so that they
meet the same load on a shared machine.
"""
from __future__ import annotations

import dataclasses
import os
import platform
import shlex
import statistics
import sys
import time
from collections.abc import Callable, Mapping

import numpy as np

__all__ = ["Timing", "machine", "header", "measure", "measure_alternating"]


def _load1() -> float:
    return os.getloadavg()[0]


def machine() -> str:
    """Host name, architecture, CPU count, load averages (1, 5, 15 min) now, Python, numpy."""
    la = os.getloadavg()
    return (f"{platform.node()} {platform.machine()}, {os.cpu_count()} cpu, "
            f"load average {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}, "
            f"Python {platform.python_version()}, numpy {np.__version__}")


def header(script: str, extra: str = "") -> None:
    """Print the machine (with the load average at start) and the command line."""
    print(f"# {script} on {machine()}{'; ' + extra if extra else ''}")
    print(f"# command: {shlex.join([os.path.relpath(sys.executable)] + sys.argv)}")
    print("# timings: median [min-max] over the timed repeats, after warm-up runs; never a best run. "
          "Wall time unless marked CPU (this process's CPU time, time.process_time)")


@dataclasses.dataclass(frozen=True)
class Timing:
    """Wall times [s] of the timed repeats of one callable, and the CPU time this process used
    in each (``time.process_time``: on a shared machine it moves less with the load than the
    wall time, which includes the time other processes held the CPU).

    ``horizon`` says what one repeat does (steps, simulated seconds, calls); ``load1`` is the
    1-min load average when the first warm-up started.
    """

    label: str
    horizon: str
    seconds: tuple[float, ...]
    warmup: int
    load1: float
    cpu_seconds: tuple[float, ...] = ()

    @property
    def repeats(self) -> int:
        return len(self.seconds)

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)

    @property
    def min(self) -> float:
        return min(self.seconds)

    @property
    def max(self) -> float:
        return max(self.seconds)

    @property
    def cpu_median(self) -> float:
        return statistics.median(self.cpu_seconds) if self.cpu_seconds else float("nan")

    def iqr(self) -> tuple[float, float]:
        """First and third quartiles (numpy's default linear interpolation)."""
        q1, q3 = np.percentile(self.seconds, [25, 75])
        return float(q1), float(q3)

    def cell(self, scale: float = 1.0, digits: int | None = None) -> str:
        """``median [min-max]`` of ``seconds * scale`` (e.g. ``scale = 1e6 / calls`` for µs per call)."""
        fmt = _formatter(self.median * scale, digits)
        return f"{fmt(self.median * scale)} [{fmt(self.min * scale)}-{fmt(self.max * scale)}]"

    def cpu_cell(self, scale: float = 1.0, digits: int | None = None) -> str:
        """``median [min-max]`` of the CPU times, ``* scale``."""
        if not self.cpu_seconds:
            return "n/a"
        fmt = _formatter(self.cpu_median * scale, digits)
        return (f"{fmt(self.cpu_median * scale)} [{fmt(min(self.cpu_seconds) * scale)}-"
                f"{fmt(max(self.cpu_seconds) * scale)}]")

    def iqr_cell(self, scale: float = 1.0, digits: int | None = None) -> str:
        """``q1-q3`` of ``seconds * scale``."""
        fmt = _formatter(self.median * scale, digits)
        q1, q3 = self.iqr()
        return f"{fmt(q1 * scale)}-{fmt(q3 * scale)}"

    def line(self, scale: float = 1.0, unit: str = "s", digits: int | None = None) -> str:
        """One line: label, horizon, wall median [min-max] and IQR, CPU median [min-max], repeats,
        load at start."""
        return (f"{self.label}: one repeat = {self.horizon}; wall median [min-max] {self.cell(scale, digits)} "
                f"{unit}, IQR {self.iqr_cell(scale, digits)} {unit}; CPU {self.cpu_cell(scale, digits)} {unit}; "
                f"{self.repeats} repeats after {self.warmup} warm-up; load1 at start {self.load1:.2f}")


def _formatter(typical: float, digits: int | None) -> Callable[[float], str]:
    if digits is None:
        digits = 3 if abs(typical) < 1 else (2 if abs(typical) < 100 else 0)
    return lambda v: f"{v:.{digits}f}"


def measure(fn: Callable[[], object], *, repeats: int, warmup: int = 1, horizon: str, label: str = "") -> Timing:
    """Call ``fn`` ``warmup`` times untimed, then ``repeats`` times timed (``perf_counter`` and
    ``process_time``)."""
    return measure_alternating({label: fn}, repeats=repeats, warmup=warmup, horizon=horizon)[label]


def measure_alternating(fns: Mapping[str, Callable[[], object]], *, repeats: int, warmup: int = 1,
                        horizon: str | Mapping[str, str]) -> dict[str, Timing]:
    """Like :func:`measure` for several callables, called in turn within each repeat (and each
    warm-up round), so a change of load on the machine affects them alike.

    ``horizon``: one string for all, or one per label.
    """
    if repeats < 1 or warmup < 0:
        raise ValueError(f"repeats: need >= 1 (got {repeats}); warmup: need >= 0 (got {warmup})")
    load = _load1()
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    wall: dict[str, list[float]] = {k: [] for k in fns}
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    clock, cpu_clock = time.perf_counter, time.process_time
    for _ in range(repeats):
        for k, fn in fns.items():
            c0, t0 = cpu_clock(), clock()
            fn()
            t1, c1 = clock(), cpu_clock()
            wall[k].append(t1 - t0)
            cpu[k].append(c1 - c0)
    hz = (lambda k: horizon) if isinstance(horizon, str) else (lambda k: horizon[k])
    return {k: Timing(k, hz(k), tuple(wall[k]), warmup, load, tuple(cpu[k])) for k in fns}
