"""Shared node glue: scenario parameters, signal layouts, rejection counting, diagnostics.

Used by the plant, controller, reference and recorder nodes. Only this glue and the node files
import the runtime; the numerics stay ROS-free.
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from spline_msgs_py import diagnostics, msg, runtime, topics
from spline_msgs_py.convert import MessageRejected, SignalLayout, clock_cdr, decode, encode, encode_cdr

from ..engine import ControlAffinePlant
from ..scenario import Scenario, ScenarioError, load_scenario

__all__ = ["writer_qos", "reader_qos", "Throttle", "ReadyReporter", "NodeConfig", "declare_run_parameters", "apply_scheduling", "Layouts",
           "layouts_for", "Rejections", "DiagnosticsPublisher", "decode", "encode", "encode_cdr", "clock_cdr"]

MODES = ("realtime", "lockstep")
WRITER_DEPTH = 1000  # samples a writer keeps for retransmission (1 s at 1 kHz)


def writer_qos(spec: topics.TopicSpec) -> topics.QosProfile:
    """The topic's profile with a deep *writer* history. Reliability and durability (what decides
    matching) are the table's; the depth is local to the writer. A reader that matched a moment
    after the writer saw it still gets the first samples by retransmission instead of losing them
    to a keep-last-10 history that has already moved on at 1 kHz."""
    return dataclasses.replace(spec.qos, history="keep_last", depth=max(spec.qos.depth, WRITER_DEPTH))


def reader_qos(spec: topics.TopicSpec, mode: str) -> topics.QosProfile:
    """The topic's profile for a node's *reader*: in lockstep (simulated time, nothing may be lost)
    a deep history like the writers', so a reader that falls behind during a burst catches up
    instead of dropping samples; in realtime the table's keep-last depth (the latest sample wins)."""
    if mode != "lockstep":
        return spec.qos
    return dataclasses.replace(spec.qos, history="keep_last", depth=max(spec.qos.depth, WRITER_DEPTH))


@dataclasses.dataclass(frozen=True)
class NodeConfig:
    """What every node of a run reads from its parameters (frozen after start-up)."""

    scenario: Scenario
    mode: str
    duration: float
    rate_hz: float
    command_timeout: float
    realtime_priority: int = 0
    cpu_affinity: tuple[int, ...] = ()


def declare_run_parameters(node: Any) -> NodeConfig:
    """Declare and read ``scenario``, ``mode``, ``duration``, ``rate_hz``, ``command_timeout``, and
    ``realtime_priority`` / ``cpu_affinity``, which it applies at once (:func:`apply_scheduling`)."""
    name = node.declare_parameter(
        "scenario", "intro_spline_adaptive",
        "scenario name (see `spline-stack scenarios`) or path to a scenario YAML", read_only=True).value
    mode = node.declare_parameter("mode", "lockstep", "realtime (fixed rate) or lockstep (simulated time)",
                                  read_only=True).value
    duration = float(node.declare_parameter("duration", 0.0, "run length [s]; 0 = the scenario's", read_only=True).value)
    rate = float(node.declare_parameter("rate_hz", 0.0, "realtime loop rate [Hz]; 0 = the scenario's", read_only=True).value)
    timeout = float(node.declare_parameter(
        "command_timeout", 0.0, "age [s] after which the plant applies the safe command; 0 = 20 periods",
        read_only=True).value)
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
    try:
        scn = load_scenario(str(name))
    except ScenarioError as exc:
        raise ValueError(f"scenario: {exc}") from None
    if duration < 0 or rate < 0 or timeout < 0:
        raise ValueError("duration, rate_hz, command_timeout: must be >= 0")
    duration = duration or scn.duration
    if abs(round(duration / scn.dt) * scn.dt - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"duration: must be a multiple of the scenario's dt={scn.dt}")
    rate = rate or scn.rate_hz
    priority, cpus = apply_scheduling(node)
    return NodeConfig(scn, mode, duration, rate, timeout or 20.0 / rate, priority, cpus)


def apply_scheduling(node: Any) -> tuple[int, tuple[int, ...]]:
    """Declare ``realtime_priority`` (0 = off, default; 1-99 = ``SCHED_FIFO`` for all the node's
    threads) and ``cpu_affinity`` ("" = no pinning, default; e.g. "1" or "0-1") and apply them.

    Off by default and never needed for correctness; for realtime runs on a loaded host
    (``spline_stack.launch.launch(..., realtime_priority=P)``). Without the privilege (root or
    ``CAP_SYS_NICE``) the node warns and runs at normal priority.

    Raises
    ------
    ValueError
        For a priority outside [0, 99] or a malformed/unavailable CPU list (names the parameter).
    """
    from spline_msgs_py.runtime.scheduling import parse_cpu_list, set_realtime_priority

    priority = int(node.declare_parameter(
        "realtime_priority", 0, "SCHED_FIFO priority 1-99 of all this node's threads (needs root or "
        "CAP_SYS_NICE); 0 = normal scheduling", read_only=True).value)
    cpus = parse_cpu_list(node.declare_parameter(
        "cpu_affinity", "", "pin all this node's threads to these CPUs, e.g. '1' or '0-1'; '' = no pinning",
        read_only=True).value)
    if not 0 <= priority <= 99:
        raise ValueError(f"realtime_priority: must be 0 (off) or 1..99, got {priority}")
    if priority or cpus:
        try:
            node.get_logger().info(set_realtime_priority(priority, cpus))
        except OSError as exc:  # no privilege, not Linux (a bad CPU list is a ValueError: start-up error)
            node.get_logger().warn(f"realtime_priority {priority}, cpu_affinity {cpus}: not applied ({exc}); "
                                   "running at normal priority")
    return priority, cpus


@dataclasses.dataclass(frozen=True)
class Layouts:
    state: SignalLayout
    reference: SignalLayout
    command: SignalLayout
    n_states: int
    n_outputs: int
    order: int


def layouts_for(plant: ControlAffinePlant, order: int) -> Layouts:
    """Element names and units of the three signal topics for ``plant`` and a reference of
    ``order`` derivatives: ``x.<state>`` then ``y.<output>``; ``r.<output>``, ``r.<output>_d1``...;
    ``u.<input>``."""
    st = [(f"x.{n}", u) for n, u in zip(plant.states.names, plant.states.units)]
    st += [(f"y.{n}", u) for n, u in zip(plant.outputs.names, plant.outputs.units)]
    ref = []
    for n, u in zip(plant.outputs.names, plant.outputs.units):
        for m in range(order + 1):
            unit = u if m == 0 else (f"{u}/s" if m == 1 else f"{u}/s^{m}")
            ref.append((f"r.{n}" if m == 0 else f"r.{n}_d{m}", unit))
    cmd = [(f"u.{n}", u) for n, u in zip(plant.inputs.names, plant.inputs.units)]
    return Layouts(SignalLayout.from_pairs(st), SignalLayout.from_pairs(ref), SignalLayout.from_pairs(cmd),
                   plant.n_states, plant.n_outputs, order)


class Throttle:
    """True at most once per ``period_s`` (steady clock). Checked before a log call on a hot path:
    the message is not even formatted when it would be dropped, and rclpy's throttled logging
    (which identifies its caller on every call, ~0.1 ms) is not reached at 1 kHz."""

    def __init__(self, period_s: float = 1.0) -> None:
        self.period_ns = int(period_s * 1e9)
        self._next = 0

    def __call__(self) -> bool:
        now = time.monotonic_ns()
        if now < self._next:
            return False
        self._next = now + self.period_ns
        return True


class Rejections:
    """Counts rejected messages per topic and reason; logs at most once a second."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self.counts: dict[str, int] = {}
        self._log_now = Throttle(1.0)

    def __call__(self, topic: str, exc: Exception) -> None:
        reason = getattr(exc, "reason", type(exc).__name__)
        key = f"rejected{topic.replace('/', '_')}_{reason}"
        self.counts[key] = self.counts.get(key, 0) + 1
        if self._log_now():
            self.node.get_logger().warn(f"rejected message on {topic}: {exc} (total {self.total})")

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def decode(self, topic: str, msg: Any, layout: SignalLayout) -> tuple[float, np.ndarray] | None:
        """``convert.decode`` of a message or of its CDR bytes (``raw=True`` subscriptions: the hot
        path, no IDL deserialization); None, counted and logged, if it is rejected."""
        try:
            return decode(msg, layout)
        except MessageRejected as exc:
            self(topic, exc)
        except Exception as exc:  # malformed beyond the convention (wrong type, missing fields)
            self(topic, exc)
        return None


class DiagnosticsPublisher:
    """Publishes a node's counters as its ``DiagnosticStatus`` on ``/diagnostics`` (latched; level
    from :func:`spline_msgs_py.diagnostics.level_of`)."""

    def __init__(self, node: Any, hardware_id: str) -> None:
        spec = topics.DIAGNOSTICS_TOPIC
        self.pub = node.create_publisher(spec.msg_type, spec.name, spec.qos)  # keep-last 1, latched
        self.name = node.get_name()
        self.hardware_id = hardware_id

    def publish(self, t: float, counters: Mapping[str, float]) -> None:
        self.pub.publish(diagnostics.build_array(msg, self.name, self.hardware_id, t, counters))

    def publish_final(self, t: float, counters: Mapping[str, float]) -> None:
        """The node's last status (``final`` = 1), sent while the context is still valid and
        acknowledged by the readers before the node goes (see :func:`spline_msgs_py.runtime.flush`)."""
        self.publish(t, {**counters, "final": 1})
        runtime.flush(self.pub)

class ReadyReporter:
    """Prints ``READY <node>`` on stdout once ``condition()`` holds (the launcher starts the next
    process on it), polling at 50 Hz; the condition is about matched endpoints (events)."""

    def __init__(self, node: Any, condition: Any) -> None:
        self.node, self.condition, self.ready = node, condition, False
        self.timer = node.create_timer(0.02, self._check)

    def _check(self) -> None:
        if not self.ready and self.condition():
            self.ready = True
            print(f"READY {self.node.get_name()}", flush=True)
            self.timer.cancel()
