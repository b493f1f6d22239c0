"""Node diagnostics in the ROS 2 convention: one ``diagnostic_msgs/DiagnosticStatus`` per node,
in a ``DiagnosticArray`` on ``/diagnostics`` (what ``diagnostic_aggregator``, rqt_robot_monitor
and ros2_control's diagnostics use).

Every node of the stack sends its counters as key/value pairs (values as text, integers without a
decimal point), ``name`` = the node's name, ``hardware_id`` = the scenario, and
``header.stamp`` = the sample time the counters refer to. The level follows from the counters
(:func:`level_of`):

``ERROR``
    the plant is applying the safe command right now (``safe_command_active`` = 1);
``WARN``
    deadline misses above :data:`DEADLINE_MISS_WARN` (1 %) of the steps, once at least
    :data:`MIN_STEPS_FOR_RATE` steps ran, or :data:`REJECTED_WARN` (10) or more rejected messages;
``OK``
    otherwise.

:func:`decode_statuses` turns a recorded ``DiagnosticArray`` back into per-node dictionaries,
for ``spline-stack analyze`` and the tests. Data only: no DDS here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "OK", "WARN", "ERROR", "STALE", "LEVEL_NAMES", "DEADLINE_MISS_WARN", "MIN_STEPS_FOR_RATE", "REJECTED_WARN",
    "NodeStatus", "level_of", "format_value", "build_array", "decode_statuses",
]

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
#: Share of steps with a deadline miss above which the plant reports WARN.
DEADLINE_MISS_WARN = 0.01
#: The miss share is judged only after this many steps (one late start-up step is not a trend).
MIN_STEPS_FOR_RATE = 100
#: Rejected messages (any topic, any reason) from which a node reports WARN.
REJECTED_WARN = 10


def level_of(counters: Mapping[str, float]) -> tuple[int, str]:
    """Level and one-line message for a node's counters (see the module docstring)."""
    if counters.get("safe_command_active", 0):
        return ERROR, "applying the safe command (no recent command)"
    problems = []
    steps = float(counters.get("steps", 0))
    misses = float(counters.get("deadline_misses", 0))
    if steps >= MIN_STEPS_FOR_RATE and misses > DEADLINE_MISS_WARN * steps:
        problems.append(f"deadline misses {100 * misses / steps:.1f} % of {int(steps)} steps")
    rejected = int(counters.get("rejected_total", 0))
    if rejected >= REJECTED_WARN:
        problems.append(f"{rejected} messages rejected")
    if problems:
        return WARN, "; ".join(problems)
    return OK, "ok"


def format_value(value: float) -> str:
    """A counter as text: integers without a decimal point, other floats with full precision."""
    v = float(value)
    return str(int(v)) if v.is_integer() and abs(v) < 2**53 else repr(v)


@dataclass(frozen=True)
class NodeStatus:
    """One node's status decoded from a ``DiagnosticArray``."""

    name: str
    level: int
    message: str
    hardware_id: str
    stamp_ns: int
    values: dict[str, float]


def build_array(msg_module: Any, name: str, hardware_id: str, t: float,
                counters: Mapping[str, float]) -> Any:
    """A ``DiagnosticArray`` with one status for ``name``; ``msg_module`` is
    :mod:`spline_msgs_py.msg` (the backend's classes)."""
    level, text = level_of(counters)
    ns = int(round(t * 1e9))
    status = msg_module.DiagnosticStatus(
        level=bytes([level]), name=name, message=text, hardware_id=hardware_id,
        values=[msg_module.KeyValue(key=k, value=format_value(counters[k])) for k in sorted(counters)])
    header = msg_module.Header(stamp=msg_module.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
    return msg_module.DiagnosticArray(header=header, status=[status])


def _as_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return float("nan")


def decode_statuses(array_msg: Any) -> list[NodeStatus]:
    """The statuses of a deserialized ``DiagnosticArray`` (values parsed as floats; NaN if not a
    number)."""
    stamp = array_msg.header.stamp
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    out = []
    for st in array_msg.status:
        level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
        out.append(NodeStatus(st.name, int(level), st.message, st.hardware_id, ns,
                              {kv.key: _as_float(kv.value) for kv in st.values}))
    return out
