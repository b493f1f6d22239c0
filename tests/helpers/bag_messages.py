"""Deterministic test messages for the bag tests: tick ``k`` -> CDR bytes, by rosbags.

Shared by ``tests/test_bag.py`` and ``bag_writer_proc.py`` so the test can regenerate, from
the tick number alone, the exact bytes the writer process recorded.
"""

from __future__ import annotations

import math

from rosbags.typesys import Stores, get_typestore

from spline_msgs_py.bag.schemas import ros2msg_schema

STORE = get_typestore(Stores.ROS2_HUMBLE)
CLOCK = "rosgraph_msgs/msg/Clock"
ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"
PERIOD_NS = 1_000_000  # 1 kHz ticks
STATUS_EVERY = 100  # /status at 10 Hz
REPORT_EVERY = 10  # bag_writer_proc prints PROGRESS after every 10th tick

#: topic -> (type, QoS as rosbag2 YAML text or None)
TOPICS = {
    "/clock": (CLOCK, "- history: 1\n  depth: 1\n  reliability: 2\n  durability: 2"),
    "/plant/state": (ARRAY, None),
    "/controller/command": (ARRAY, None),
    "/status": (STRING, "[{reliability: reliable, durability: transient_local, depth: 1}]"),
}


def schema(type_name: str) -> str:
    """rosbag2-style ros2msg text (dependencies concatenated)."""
    return ros2msg_schema(type_name)


def _time(t_ns: int):  # noqa: ANN202
    return STORE.types["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)


def _array(label: str, values: list[float]):  # noqa: ANN202
    types = STORE.types
    n = len(values)
    dim = types["std_msgs/msg/MultiArrayDimension"](label=label, size=n, stride=n)
    layout = types["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
    import numpy as np

    return types[ARRAY](layout=layout, data=np.asarray(values, dtype=np.float64))


def values(topic: str, k: int, t0_ns: int) -> object:
    """Field values of the tick-``k`` message on ``topic`` (floats / str / (sec, nanosec))."""
    t_ns = t0_ns + k * PERIOD_NS
    if topic == "/clock":
        return (t_ns // 10**9, t_ns % 10**9)
    if topic == "/plant/state":
        return [float(k), math.sin(1e-3 * k), math.cos(1e-3 * k), 1e-3 * k]
    if topic == "/controller/command":
        return [-0.5 * k, math.tanh(1e-2 * k)]
    if topic == "/status":
        return f"tick {k} t={t_ns}"
    raise KeyError(topic)


def message_bytes(topic: str, k: int, t0_ns: int) -> bytes:
    """CDR bytes of the tick-``k`` message on ``topic``."""
    v = values(topic, k, t0_ns)
    type_name = TOPICS[topic][0]
    if topic == "/clock":
        msg = STORE.types[CLOCK](clock=_time(t0_ns + k * PERIOD_NS))
    elif type_name == ARRAY:
        msg = _array(topic.rsplit("/", 1)[-1], v)  # type: ignore[arg-type]
    else:
        msg = STORE.types[STRING](data=v)
    return bytes(STORE.serialize_cdr(msg, type_name))


def topics_at(k: int) -> list[str]:
    """Topics written at tick ``k``, in writing order."""
    names = ["/clock", "/plant/state", "/controller/command"]
    if k % STATUS_EVERY == 0:
        names.append("/status")
    return names


def tick_of(topic: str, t_ns: int, t0_ns: int) -> int:
    """Tick number of a message from its log time (exact multiple of the period)."""
    k, rem = divmod(t_ns - t0_ns, PERIOD_NS)
    if rem:
        raise ValueError(f"{topic}: log time {t_ns} is not on the tick grid")
    return k
