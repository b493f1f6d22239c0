"""Subscriber process: prints every received sample, DONE after N, spins until SIGINT/SIGTERM.

Usage: rt_listener.py --topic /t --count N [--kind array|string] [--raw] [--depth 100]
Prints: READY, MATCHED pubs=<count_publishers>, then per sample
``MSG <t.hex()> <v.hex()>...`` (decoded array), ``STR <data>``, or ``RAW <bytes hex>``; DONE.
"""

from __future__ import annotations

import sys

from procs import args_after
from rt_common import LAYOUT, exit_unmatched, spin_until_stopped

from spline_msgs_py import msg, runtime
from spline_msgs_py.convert import decode
from spline_msgs_py.topics import QosProfile


def main() -> int:
    argv = runtime.remove_ros_args(sys.argv)
    topic = args_after(argv, "--topic", "/test/chatter")
    count = int(args_after(argv, "--count", "100"))
    kind = args_after(argv, "--kind", "array")
    depth = int(args_after(argv, "--depth", "100"))
    raw = "--raw" in argv
    runtime.init(sys.argv)
    node = runtime.Node("listener")
    received = [0]

    def on_msg(m: object) -> None:
        if raw:
            print("RAW", bytes(m).hex(), flush=True)
        elif kind == "array":
            t, values = decode(m, LAYOUT)
            print("MSG", t.hex(), *[float(v).hex() for v in values], flush=True)
        else:
            print("STR", m.data, flush=True)
        received[0] += 1
        if received[0] == count:
            print("DONE", flush=True)

    msg_type = msg.Float64MultiArray if kind == "array" else msg.String
    sub = node.create_subscription(msg_type, topic, on_msg, QosProfile(depth=depth), raw=raw)
    print("READY", flush=True)
    if not sub.wait_for_publishers(1, timeout_sec=30.0):
        return exit_unmatched("PUBLISHER")
    print(f"MATCHED pubs={node.count_publishers(topic)}", flush=True)
    return spin_until_stopped(node)


if __name__ == "__main__":
    sys.exit(main())
