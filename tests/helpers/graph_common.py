"""What the graph test's processes agree on: node names, topics, types and samples.

The adapter process (``graph_adapter_node.py``) runs :data:`ADAPTER_NODE` in
:data:`ADAPTER_NAMESPACE`, the rclpy process (``graph_rclpy_peer.py``) :data:`RCLPY_NODE`;
``graph_sim_node.py`` runs :data:`ADAPTER_SIM_NODE` (``use_sim_time``) next to
``graph_rclpy_clock.py``.  Sample ``k`` of every topic is fully determined by ``k``.
"""

from __future__ import annotations

from spline_msgs_py.msg import idl

ADAPTER_NAMESPACE = "/graph_ns"
ADAPTER_NODE = "adapter_talker"
ADAPTER_SIM_NODE = "adapter_sim"
RCLPY_NODE = "rclpy_peer"

#: adapter publishes these (topic -> ROS type); the rclpy peer subscribes to them
EXPECTED_TOPICS: dict[str, str] = {
    "/graph/array": "std_msgs/msg/Float64MultiArray",
    "/graph/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
#: the rclpy peer publishes this (topic -> ROS type); the adapter subscribes to it
RCLPY_TOPIC = ("/graph/from_rclpy", "geometry_msgs/msg/Vector3")


def array_sample(k: int) -> idl.Float64MultiArray:
    """Float64MultiArray number ``k`` (an odd-length label: float64 alignment after it matters)."""
    dim = idl.MultiArrayDimension(label="t[s],x[m]", size=2, stride=2)
    return idl.Float64MultiArray(layout=idl.MultiArrayLayout(dim=[dim]), data=[k * 0.001, -1.0 / k])


def diagnostics_sample(k: int) -> idl.DiagnosticArray:
    """DiagnosticArray number ``k``: two statuses with different levels and key/values."""
    header = idl.Header(stamp=idl.Time(sec=k, nanosec=7), frame_id="odd")
    levels = (idl.DiagnosticStatus.OK, idl.DiagnosticStatus.WARN, idl.DiagnosticStatus.ERROR,
              idl.DiagnosticStatus.STALE)
    status = [
        idl.DiagnosticStatus(level=levels[k % 4], name="plant", message=f"step {k}", hardware_id="hw1",
                             values=[idl.KeyValue(key="rejected", value=str(k)), idl.KeyValue(key="é", value="")]),
        idl.DiagnosticStatus(level=levels[(k + 1) % 4], name="controller", message="", hardware_id="",
                             values=[]),
    ]
    return idl.DiagnosticArray(header=header, status=status)


def describe_diagnostics(m: object) -> str:
    """One line for a DiagnosticArray of either backend (levels as integers)."""
    parts = [f"{m.header.stamp.sec}.{m.header.stamp.nanosec}/{m.header.frame_id}"]
    for s in m.status:
        kv = ",".join(f"{v.key}={v.value}" for v in s.values)
        parts.append(f"{s.level[0]}|{s.name}|{s.message}|{s.hardware_id}|{kv}")
    return ";".join(parts)


def vector_sample(k: int) -> tuple[float, float, float]:
    """Vector3 number ``k`` sent by the rclpy peer."""
    return (float(k), -0.5 * k, 1e-300 * k)
