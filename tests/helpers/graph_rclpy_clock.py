"""A plain rclpy node publishing ``/clock`` best-effort, keep-last 1, as ``ros2 bag play --clock``.

Lines: ``READY``; ``MATCHED`` once a subscription matched the writer (a reliable reader
would not: best-effort writers only match best-effort readers).  Each ``set <ns>`` line on
stdin sets the time it publishes; it republishes the current time every 20 ms (a player
publishes its clock at a rate), so a lost best-effort sample is replaced.  Spins until SIGINT.
"""

from __future__ import annotations

import sys
import threading

import rclpy
from procs import node_lifetime
from rclpy.executors import ExternalShutdownException
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("rclpy_clock")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = node.create_publisher(Clock, "/clock", qos)
    current = [None]
    matched = [False]

    def read_stdin() -> None:
        for line in sys.stdin:
            if line.startswith("set "):
                current[0] = int(line.split()[1])

    threading.Thread(target=read_stdin, daemon=True).start()

    def tick() -> None:
        if not matched[0] and pub.get_subscription_count() >= 1:
            matched[0] = True
            print("MATCHED", flush=True)
        if current[0] is not None:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(current[0], 10**9)
            pub.publish(msg)

    node.create_timer(0.02, tick)
    print("READY", flush=True)
    with node_lifetime(node, rclpy.try_shutdown, quiet=(KeyboardInterrupt, ExternalShutdownException)):
        rclpy.spin(node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
