"""Runs one timer and reports when its callbacks ran.

Usage: rt_timer_probe.py --period 0.001 --count 1000 [--stall-at K --stall-ms X]
Prints ``STATS {json}`` with the callback start times [ns, steady clock], the timer's
``missed`` / ``calls`` and the executor's wake-up margin, then exits 0.  With --stall-at,
callback K busy-waits X ms (a controller that once overruns its period).
"""

from __future__ import annotations

import json
import sys
import time

from procs import args_after

from spline_msgs_py import runtime


def main() -> int:
    argv = runtime.remove_ros_args(sys.argv)
    period = float(args_after(argv, "--period", "0.001"))
    count = int(args_after(argv, "--count", "1000"))
    stall_at = int(args_after(argv, "--stall-at", "0"))
    stall_ms = float(args_after(argv, "--stall-ms", "0"))
    runtime.init(sys.argv)
    node = runtime.Node("timer_probe")
    stamps: list[int] = []
    missed_at: list[int] = []
    timer = None

    def tick() -> None:
        stamps.append(time.monotonic_ns())
        missed_at.append(timer.missed)
        if len(stamps) == stall_at:
            end = time.monotonic_ns() + int(stall_ms * 1e6)
            while time.monotonic_ns() < end:
                pass

    timer = node.create_timer(period, tick)
    start = timer.next_deadline_ns - timer.timer_period_ns
    runtime.spin_until(node, lambda: len(stamps) >= count, timeout_sec=count * period * 5 + 5)
    stats = {"start_ns": start, "period_ns": timer.timer_period_ns, "stamps": stamps, "missed": timer.missed,
             "missed_at": missed_at, "calls": timer.calls,
             "margin_ns": runtime.get_global_executor().wakeup_margin_ns}
    print("STATS", json.dumps(stats), flush=True)
    node.destroy_node()
    runtime.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
