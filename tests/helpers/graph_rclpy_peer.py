"""rclpy side of the graph test: a plain rclpy (Jazzy, Fast DDS) node, no spline_msgs_py runtime.

Node ``/rclpy_peer``: subscribes ``/graph/array`` and ``/graph/diagnostics``, publishes
``/graph/from_rclpy``.  Lines:

``READY``
``NODES <json>``            the adapter's node is listed: all (name, namespace) rclpy sees;
``INFO <json>``             per topic, every endpoint rclpy reports (node, namespace, type,
                            type hash, kind), once the adapter's endpoints are attributed to
                            its node;
``ARRAY <k> <hex> ...``     each Float64MultiArray received: label then data as ``float.hex``;
``DIAG <k> <description>``  each DiagnosticArray received (``graph_common.describe_diagnostics``);
``SENT <n>``                Vector3 samples 1..n published, once the adapter's reader matched
                            (after ``go`` on stdin);
then spins until SIGINT.  The helper polls rclpy's graph between spins (rclpy has no
graph-event API); the test only synchronises on these lines.

Usage: graph_rclpy_peer.py --count N
"""

from __future__ import annotations

import json
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3
from graph_common import (
    ADAPTER_NAMESPACE, ADAPTER_NODE, EXPECTED_TOPICS, RCLPY_NODE, RCLPY_TOPIC, describe_diagnostics, vector_sample,
)
from procs import args_after, node_lifetime
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import Float64MultiArray


def _infos(node, topic: str) -> list[dict]:
    out = []
    for kind, infos in (("PUBLISHER", node.get_publishers_info_by_topic(topic)),
                        ("SUBSCRIPTION", node.get_subscriptions_info_by_topic(topic))):
        for i in infos:
            out.append({"node_name": i.node_name, "node_namespace": i.node_namespace, "topic_type": i.topic_type,
                        "topic_type_hash": str(i.topic_type_hash), "kind": kind,
                        "reliability": int(i.qos_profile.reliability)})
    return out


def main() -> int:
    count = int(args_after(sys.argv, "--count", "5"))
    rclpy.init()
    node = rclpy.create_node(RCLPY_NODE)
    arrays, diags = [0], [0]

    def on_array(m: Float64MultiArray) -> None:
        arrays[0] += 1
        print(f"ARRAY {arrays[0]} {m.layout.dim[0].label} " + " ".join(float(v).hex() for v in m.data), flush=True)

    def on_diag(m: DiagnosticArray) -> None:
        diags[0] += 1
        print(f"DIAG {diags[0]} {describe_diagnostics(m)}", flush=True)

    node.create_subscription(Float64MultiArray, "/graph/array", on_array, 10)
    node.create_subscription(DiagnosticArray, "/graph/diagnostics", on_diag, 10)
    pub = node.create_publisher(Vector3, RCLPY_TOPIC[0], 10)
    go = threading.Event()
    threading.Thread(target=lambda: sys.stdin.readline().strip() == "go" and go.set(), daemon=True).start()
    print("READY", flush=True)

    adapter = (ADAPTER_NODE, ADAPTER_NAMESPACE)
    stage = "nodes"
    deadline = time.monotonic() + 60.0
    with node_lifetime(node, rclpy.try_shutdown, quiet=(KeyboardInterrupt, ExternalShutdownException)):
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.02)
            if stage == "nodes" and adapter in node.get_node_names_and_namespaces():
                print("NODES " + json.dumps(sorted(node.get_node_names_and_namespaces())), flush=True)
                stage = "info"
            if stage == "info":
                topics = [*EXPECTED_TOPICS, RCLPY_TOPIC[0]]
                infos = {t: _infos(node, t) for t in topics}
                if all(any(i["node_name"] == ADAPTER_NODE for i in infos[t]) for t in topics):
                    print("INFO " + json.dumps(infos), flush=True)
                    stage = "send"
            if stage == "send" and go.is_set() and pub.get_subscription_count() >= 1:
                for k in range(1, count + 1):
                    x, y, z = vector_sample(k)
                    pub.publish(Vector3(x=x, y=y, z=z))
                print(f"SENT {count}", flush=True)
                stage = "spin"
            if stage in ("nodes", "info") and time.monotonic() > deadline:
                print(f"TIMEOUT {stage} {node.get_node_names_and_namespaces()}", flush=True)
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
