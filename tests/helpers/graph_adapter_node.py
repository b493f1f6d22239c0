"""Adapter side of the graph test (run with ``SPLINE_STACK_BACKEND=cyclone``).

Node ``/graph_ns/adapter_talker``: publishes ``/graph/array`` and ``/graph/diagnostics``,
subscribes ``/graph/from_rclpy``.  Steps, each announced by one line:

``READY``                      entities created;
``NODES <json>``               the rclpy node is in the adapter's graph: all (name, namespace);
``PUBINFO <json>``             the rclpy publisher on /graph/from_rclpy as the adapter sees it
                               (node, namespace, type, type hash), and ``count_publishers``;
``MATCHED``                    both publishers and the subscription are matched;
``SENT <n>``                   samples 1..n of both topics published (after ``go`` on stdin);
``VEC <k> <x> <y> <z>``        each Vector3 received (floats as ``float.hex``);
then spins until SIGINT/SIGTERM.

Usage: graph_adapter_node.py --count N
"""

from __future__ import annotations

import json
import sys

from graph_common import (
    ADAPTER_NAMESPACE, ADAPTER_NODE, RCLPY_NODE, RCLPY_TOPIC, array_sample, diagnostics_sample,
)
from procs import args_after
from rt_common import spin_until_stopped

from spline_msgs_py import msg, runtime


def main() -> int:
    argv = runtime.remove_ros_args(sys.argv)
    count = int(args_after(argv, "--count", "5"))
    runtime.init(sys.argv)
    assert msg.BACKEND == "cyclone", msg.BACKEND
    node = runtime.Node(ADAPTER_NODE, namespace=ADAPTER_NAMESPACE)
    array_pub = node.create_publisher(msg.Float64MultiArray, "/graph/array")
    diag_pub = node.create_publisher(msg.DiagnosticArray, "/graph/diagnostics")
    received: list[int] = []

    def on_vector(m: msg.Vector3) -> None:
        received.append(1)
        print(f"VEC {len(received)} {m.x.hex()} {m.y.hex()} {m.z.hex()}", flush=True)

    sub = node.create_subscription(msg.Vector3, RCLPY_TOPIC[0], on_vector)
    print("READY", flush=True)

    if not node.wait_for_node("/" + RCLPY_NODE, timeout=60.0):
        print("NO NODE", flush=True)
        return 1
    print("NODES " + json.dumps(sorted(node.get_node_names_and_namespaces())), flush=True)

    def rclpy_publisher_known() -> bool:
        return any(i.node_name == RCLPY_NODE for i in node.get_publishers_info_by_topic(RCLPY_TOPIC[0]))

    if not node.wait_for_graph(rclpy_publisher_known, 60.0):
        print("NO PUBINFO", flush=True)
        return 1
    infos = [{"node_name": i.node_name, "node_namespace": i.node_namespace, "topic_type": i.topic_type,
              "topic_type_hash": i.topic_type_hash, "reliability": i.qos_profile.reliability}
             for i in node.get_publishers_info_by_topic(RCLPY_TOPIC[0])]
    print("PUBINFO " + json.dumps({"infos": infos, "count": node.count_publishers(RCLPY_TOPIC[0])}), flush=True)

    if not (array_pub.wait_for_subscriptions(1, 60.0) and diag_pub.wait_for_subscriptions(1, 60.0)
            and sub.wait_for_publishers(1, 60.0)):
        print("NOT MATCHED", flush=True)
        return 1
    print("MATCHED", flush=True)
    if sys.stdin.readline().strip() != "go":
        return 1
    for k in range(1, count + 1):
        array_pub.publish(array_sample(k))
        diag_pub.publish(diagnostics_sample(k))
    print(f"SENT {count}", flush=True)
    return spin_until_stopped(node)


if __name__ == "__main__":
    sys.exit(main())
