"""Adapter node with ``use_sim_time`` (run with ``SPLINE_STACK_BACKEND=cyclone`` and
``--ros-args -p use_sim_time:=true``): prints its clock whenever ``/clock`` moves it.

Lines: ``READY <now ns>`` (0 with sim time, before any /clock), ``MATCHED`` (a /clock
publisher matched the node's time-source reader), ``NOW <ns>`` after each change of
``get_clock().now()``; spins until SIGINT/SIGTERM.
"""

from __future__ import annotations

import sys

from graph_common import ADAPTER_SIM_NODE

from spline_msgs_py import msg, runtime


def main() -> int:
    runtime.init(sys.argv)
    assert msg.BACKEND == "cyclone", msg.BACKEND
    node = runtime.Node(ADAPTER_SIM_NODE)
    (clock_sub,) = [s for s in node.subscriptions if s.topic_name == "/clock"]
    last = node.get_clock().now().nanoseconds
    print(f"READY {last} {clock_sub.qos_profile.reliability} {clock_sub.qos_profile.depth}", flush=True)
    if not clock_sub.wait_for_publishers(1, timeout_sec=60.0):
        print("NO CLOCK PUBLISHER", flush=True)
        return 1
    print("MATCHED", flush=True)
    while runtime.ok():
        runtime.spin_once(node, timeout_sec=0.5)  # returns on each /clock sample (or a signal)
        now = node.get_clock().now().nanoseconds
        if now != last:
            last = now
            print(f"NOW {now}", flush=True)
    node.destroy_node()
    runtime.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
