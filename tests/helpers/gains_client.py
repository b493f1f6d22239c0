"""Test helper process: a plain rclpy client of a node's parameter services, as ``ros2 param`` is.

usage: gains_client.py NODE PLAN_JSON

``PLAN_JSON`` is a list of steps, run in order:

- ``{"after_t": 0.2}``: wait until ``/clock`` has reached this sample time [s];
- ``{"confirm": {"name": value, ...}}``: wait until the node's status on ``/diagnostics`` shows
  these values; prints ``{"confirmed": {...}, "t": stamp}`` (the sample time it is stamped with);
- ``{"after_confirmed": 0.2}``: wait until ``/clock`` is this far [s] past the last confirmed stamp;
- ``{"set": {"name": value, ...}}``: one ``rcl_interfaces/srv/SetParameters`` request (a float
  is sent as DOUBLE, also NaN; a str as STRING; an int as INTEGER; a bool as BOOL); prints
  ``{"set": {...}, "results": [[successful, reason], ...]}``;
- ``{"get": ["name", ...]}``: one ``GetParameters`` request; prints ``{"get": {name: value}}``.

Prints ``{"ready": true}`` once both services of ``NODE`` are available and ``{"done": true}`` at
the end (one JSON line per event; errors as ``{"error": ...}`` and exit 1).
"""
from __future__ import annotations

import json
import sys

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

TIMEOUT_S = 60.0


def to_msg(name: str, value: object) -> Parameter:
    v = ParameterValue()
    if isinstance(value, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        v.type, v.string_value = ParameterType.PARAMETER_STRING, value
    else:
        raise ValueError(f"value: unsupported type {type(value).__name__}")
    return Parameter(name=name, value=v)


def from_msg(v: ParameterValue) -> object:
    return {ParameterType.PARAMETER_BOOL: v.bool_value, ParameterType.PARAMETER_INTEGER: v.integer_value,
            ParameterType.PARAMETER_DOUBLE: v.double_value, ParameterType.PARAMETER_STRING: v.string_value,
            }.get(v.type, None)


def emit(obj: dict) -> None:
    print(json.dumps(obj), flush=True)


def main() -> int:
    target, plan = sys.argv[1], json.loads(sys.argv[2])
    rclpy.init(args=[])
    node = Node("gains_client")
    now = {"t": -1.0}

    def on_clock(msg: Clock) -> None:
        now["t"] = max(now["t"], msg.clock.sec + msg.clock.nanosec * 1e-9)

    node.create_subscription(Clock, "/clock", on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    statuses: list[tuple[float, dict[str, float]]] = []  # (stamp [s], values) of the target's statuses

    def on_diagnostics(msg: DiagnosticArray) -> None:
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        for st in msg.status:
            if st.name == target.rsplit("/", 1)[-1]:
                vals = {}
                for kv in st.values:
                    try:
                        vals[kv.key] = float(kv.value)
                    except ValueError:
                        pass
                statuses.append((stamp, vals))

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    confirmed = {"t": 0.0}
    set_cli = node.create_client(SetParameters, f"{target}/set_parameters")
    get_cli = node.create_client(GetParameters, f"{target}/get_parameters")

    def call(cli, request):
        future = cli.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=TIMEOUT_S)
        if not future.done():
            raise TimeoutError(f"{cli.srv_name}: no response within {TIMEOUT_S} s")
        return future.result()

    try:
        for cli in (set_cli, get_cli):
            if not cli.wait_for_service(timeout_sec=TIMEOUT_S):
                raise TimeoutError(f"{cli.srv_name}: service not available within {TIMEOUT_S} s")
        emit({"ready": True})
        for step in plan:
            if "after_t" in step:
                while now["t"] < step["after_t"]:
                    rclpy.spin_once(node, timeout_sec=1.0)
                emit({"clock": now["t"]})
            elif "confirm" in step:
                want = step["confirm"]
                while True:
                    hit = next((st for st in statuses if all(st[1].get(k) == v for k, v in want.items())), None)
                    if hit is not None:
                        break
                    rclpy.spin_once(node, timeout_sec=1.0)
                confirmed["t"] = hit[0]
                emit({"confirmed": want, "t": hit[0]})
            elif "after_confirmed" in step:
                while now["t"] < confirmed["t"] + step["after_confirmed"]:
                    rclpy.spin_once(node, timeout_sec=1.0)
                emit({"clock": now["t"]})
            elif "set" in step:
                req = SetParameters.Request(parameters=[to_msg(n, v) for n, v in step["set"].items()])
                res = call(set_cli, req)
                emit({"set": step["set"], "results": [[r.successful, r.reason] for r in res.results]})
            elif "get" in step:
                res = call(get_cli, GetParameters.Request(names=list(step["get"])))
                emit({"get": {n: from_msg(v) for n, v in zip(step["get"], res.values)}})
            else:
                raise ValueError(f"plan: unknown step {step!r}")
        emit({"done": True})
        return 0
    except Exception as exc:  # reported as an event; the test shows it
        emit({"error": f"{type(exc).__name__}: {exc}"})
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
