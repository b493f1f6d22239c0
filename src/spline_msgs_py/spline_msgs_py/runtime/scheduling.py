"""Optional Linux real-time scheduling for a node process (either backend; no DDS import).

Off unless asked for (``realtime_priority`` node parameter, ``spline_stack.launch.launch(...,
realtime_priority=P)``, ``bench/loop.py --realtime-priority P``): tests and CI never need it. A node asks once, at start-up, after the
middleware exists, so its threads -- the executor's and the DDS receive/event threads, which
sit on the state -> command path too -- are all switched; threads started later inherit the
policy from the thread that starts them.

``SCHED_FIFO`` needs root or ``CAP_SYS_NICE`` (or an ``RLIMIT_RTPRIO`` grant). Linux throttles
real-time threads to ``kernel.sched_rt_runtime_us`` per ``sched_rt_period_us`` (95% by
default), so a runaway loop cannot take the whole machine. Same-priority ``SCHED_FIFO`` threads
do not preempt each other: give the process that must answer fastest the highest priority
(``launch`` does: controller > plant > reference; the recorder stays at normal priority).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

__all__ = ["parse_cpu_list", "set_realtime_priority"]


def parse_cpu_list(text: str) -> tuple[int, ...]:
    """``"0,1"`` or ``"0-3,6"`` -> CPU indices; ``""`` -> ``()`` (no pinning).

    Raises
    ------
    ValueError
        If an entry is not a non-negative integer or range (the message names ``cpu_affinity``).
    """
    cpus: list[int] = []
    for part in filter(None, (p.strip() for p in str(text).split(","))):
        lo, _, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi or lo)
        except ValueError:
            raise ValueError(f"cpu_affinity: {part!r} is not a CPU index or range like 0-3") from None
        if a < 0 or b < a:
            raise ValueError(f"cpu_affinity: {part!r} is not a CPU index or range like 0-3")
        cpus.extend(range(a, b + 1))
    return tuple(sorted(set(cpus)))


def _thread_ids() -> list[int]:
    try:
        return sorted(int(t) for t in os.listdir("/proc/self/task"))
    except OSError:  # no procfs: the calling thread only
        return [0]


def set_realtime_priority(priority: int, cpus: Sequence[int] = ()) -> str:
    """Switch every thread of this process to ``SCHED_FIFO`` at ``priority``; optionally pin them.

    Parameters
    ----------
    priority : int
        1 (lowest) to 99; 0 leaves the scheduling policy alone (only ``cpus`` is applied).
    cpus : sequence of int
        CPU indices for ``sched_setaffinity`` of every thread; empty = no pinning.

    Returns
    -------
    str
        What was done, e.g. ``"SCHED_FIFO 12 on 7 threads, CPUs (1,)"``.

    Raises
    ------
    ValueError
        If ``priority`` is outside [0, 99] or ``cpus`` names a CPU this process may not use.
    PermissionError
        If the process may not use ``SCHED_FIFO`` (not root, no ``CAP_SYS_NICE``).
    OSError
        If the platform has no ``sched_setscheduler`` (not Linux).
    """
    priority = int(priority)
    if not 0 <= priority <= 99:
        raise ValueError(f"realtime_priority: must be 0 (off) or 1..99, got {priority}")
    cpus = tuple(int(c) for c in cpus)
    if not hasattr(os, "sched_setscheduler"):
        raise OSError("realtime_priority: sched_setscheduler is not available on this platform")
    if cpus:
        allowed = os.sched_getaffinity(0)
        if not set(cpus) <= allowed:
            raise ValueError(f"cpu_affinity: CPUs {sorted(set(cpus) - allowed)} not available "
                             f"(this process may use {sorted(allowed)})")
    tids = _thread_ids()
    for tid in tids:
        try:
            if priority:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            if cpus:
                os.sched_setaffinity(tid, cpus)
        except ProcessLookupError:  # the thread ended meanwhile
            continue
    what = f"SCHED_FIFO {priority}" if priority else "normal scheduling"
    return f"{what} on {len(tids)} threads" + (f", CPUs {cpus}" if cpus else "")
