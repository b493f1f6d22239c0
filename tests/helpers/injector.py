"""Test helper process: publishes bad messages onto one topic.

usage: injector.py TOPIC KIND COUNT RATE_HZ LABEL N SUBSCRIBERS
KIND in wrong_length, nonfinite, bad_label, no_layout. Waits for SUBSCRIBERS subscribers, publishes
COUNT messages, prints {"sent": COUNT}, then keeps its writer until SIGINT/SIGTERM: a reader that
matched this writer late still gets every message by retransmission.
"""
import json
import math
import sys
import time

from spline_msgs_py import runtime, topics
from spline_msgs_py.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout
from spline_msgs_py.node import writer_qos


def _dim(label: str, n: int) -> MultiArrayDimension:
    return MultiArrayDimension(label=label, size=n, stride=n)  # keywords: rclpy's classes take no positionals


def bad(kind: str, good_label: str, n: int, t: float) -> Float64MultiArray:
    if kind == "wrong_length":
        data = [t] + [0.0] * (n + 3)
        return Float64MultiArray(layout=MultiArrayLayout(dim=[_dim(good_label, len(data))]), data=data)
    if kind == "nonfinite":
        data = [t] + [math.nan] * n
        return Float64MultiArray(layout=MultiArrayLayout(dim=[_dim(good_label, len(data))]), data=data)
    if kind == "bad_label":
        data = [t] + [0.0] * n
        return Float64MultiArray(layout=MultiArrayLayout(dim=[_dim("t[s],q[m]", len(data))]), data=data)
    return Float64MultiArray(data=[t, 1.0])


def main() -> int:
    topic, kind, count, rate = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
    label, n, subs = sys.argv[5], int(sys.argv[6]), int(sys.argv[7])
    spec = topics.spec_for(topic)
    runtime.init(args=[])
    node = runtime.Node("injector")
    # a deep writer history (as the nodes' own writers have): a reader that matched a moment
    # after this writer saw it still gets the first messages by retransmission
    pub = node.create_publisher(spec.msg_type, spec.name, writer_qos(spec))
    if not pub.wait_for_subscriptions(subs, 60.0):
        print(json.dumps({"error": "subscribers"}), flush=True)
        return 1
    for i in range(count):
        pub.publish(bad(kind, label, n, 1e-3 * i))
        time.sleep(1.0 / rate)
    print(json.dumps({"sent": count}), flush=True)
    try:
        runtime.spin(node)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    runtime.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
