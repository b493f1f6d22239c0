"""Publisher process: waits for a matched subscription, then for ``go`` on stdin, then
publishes samples 1..N from a timer and keeps spinning until SIGINT/SIGTERM.

Usage: rt_talker.py --topic /t --count N [--period 0.001] [--kind array|string] [--depth 100]
Prints: READY, MATCHED subs=<count_subscribers>, SENT <n>.
"""

from __future__ import annotations

import sys

from procs import args_after
from rt_common import LAYOUT, exit_unmatched, sample, spin_until_stopped, string_sample

from spline_msgs_py import msg, runtime
from spline_msgs_py.convert import encode
from spline_msgs_py.topics import QosProfile


def main() -> int:
    argv = runtime.remove_ros_args(sys.argv)
    topic = args_after(argv, "--topic", "/test/chatter")
    count = int(args_after(argv, "--count", "100"))
    period = float(args_after(argv, "--period", "0.001"))
    kind = args_after(argv, "--kind", "array")
    depth = int(args_after(argv, "--depth", "100"))
    runtime.init(sys.argv)
    node = runtime.Node("talker")
    msg_type = msg.Float64MultiArray if kind == "array" else msg.String
    pub = node.create_publisher(msg_type, topic, QosProfile(depth=depth))
    print("READY", flush=True)
    if not pub.wait_for_subscriptions(1, timeout_sec=30.0):
        return exit_unmatched("SUBSCRIBER")
    print(f"MATCHED subs={node.count_subscribers(topic)}", flush=True)
    if sys.stdin.readline().strip() != "go":
        return 1
    sent = [0]

    def tick() -> None:
        if sent[0] >= count:
            return
        k = sent[0] + 1
        if kind == "array":
            t, values = sample(k)
            pub.publish(encode(LAYOUT, t, values))
        else:
            pub.publish(msg.String(data=string_sample(k)))
        sent[0] = k
        if k == count:
            print(f"SENT {k}", flush=True)

    node.create_timer(period, tick)
    return spin_until_stopped(node)


if __name__ == "__main__":
    sys.exit(main())
