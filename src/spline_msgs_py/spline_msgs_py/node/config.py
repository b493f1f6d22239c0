"""What every node reads from its parameters: the scenario document, the mode and the timing.

Also the QoS a node's endpoints use (the topic table's profile with a deep history where
nothing may be lost) and optional real-time scheduling.
"""
from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

from .. import topics
from ..runtime.scheduling import parse_cpu_list, set_realtime_priority
from ..scenario import ScenarioDocument, ScenarioError, load_document
from ..scenario.document import check_run_size
from ..validate import MAX_RATE_HZ, MAX_TIMEOUT, MIN_RATE_HZ, number_parameter, timeout_parameter

__all__ = ["MODES", "WRITER_DEPTH", "check_run_overrides", "writer_qos", "reader_qos", "NodeConfig",
           "declare_run_parameters", "apply_scheduling"]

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

    scenario: ScenarioDocument
    mode: str
    duration: float
    rate_hz: float
    command_timeout: float
    realtime_priority: int = 0
    cpu_affinity: tuple[int, ...] = ()


def declare_run_parameters(node: Any) -> NodeConfig:
    """Declare and read ``scenario``, ``scenario_path``, ``mode``, ``duration``, ``rate_hz``,
    ``command_timeout``, and ``realtime_priority`` / ``cpu_affinity``, which it applies at once
    (:func:`apply_scheduling`)."""
    name = node.declare_parameter(
        "scenario", "intro_spline_adaptive",
        "scenario name (see `spline-stack scenarios`) or path to a scenario YAML", read_only=True).value
    path = node.declare_parameter(
        "scenario_path", [""], "directories searched for <scenario>.yaml before the working directory and the "
        "shipped scenarios ([''] = none)", read_only=True).value
    mode = node.declare_parameter("mode", "lockstep", "realtime (fixed rate) or lockstep (simulated time)",
                                  read_only=True).value
    given = {key: node.declare_parameter(key, 0.0, text, read_only=True) for key, text in (
        ("duration", "run length [s]; 0 = the scenario's"),
        ("rate_hz", f"realtime loop rate [Hz], {MIN_RATE_HZ:.3g}..{MAX_RATE_HZ:g}; 0 = the scenario's"),
        ("command_timeout", f"age [s] after which the plant applies the safe command, at most {MAX_TIMEOUT:g}; "
                            "0 = 20 periods"))}
    for p in given.values():  # finite and in range before the scenario is read
        number_parameter(p)
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
    try:
        scn = load_document(str(name), [str(p) for p in path if p])
    except ScenarioError as exc:
        raise ValueError(f"scenario: {exc}") from None
    duration, rate, timeout = check_run_overrides(scn, *(given[k].value for k in given))
    priority, cpus = apply_scheduling(node)
    return NodeConfig(scn, mode, duration, rate, timeout, priority, cpus)


class _Given(NamedTuple):
    name: str
    value: Any


def check_run_overrides(scn: ScenarioDocument, duration: float = 0.0, rate_hz: float = 0.0,
                        command_timeout: float = 0.0) -> tuple[float, float, float]:
    """The run's ``duration``, ``rate_hz`` and ``command_timeout`` with the given overrides
    (0 = the scenario's; the timeout's default is 20 periods, at most a day), each checked: finite, in range, the
    duration a multiple of ``dt`` and within the sample limit
    (:func:`~spline_msgs_py.scenario.document.check_run_size`) *before* anything is allocated.
    Every node runs it on its parameters, and the launcher on its options before any process
    starts. Raises :class:`ScenarioError` naming the parameter."""
    if scn.timing is None or scn.realtime is None:
        raise ScenarioError("scenario", f"{scn.name!r} is a {scn.kind!r} scenario, not a closed loop")
    try:
        duration = number_parameter(_Given("duration", duration), above=0.0, zero_ok=True)
        rate_hz = number_parameter(_Given("rate_hz", rate_hz), minimum=MIN_RATE_HZ, maximum=MAX_RATE_HZ,
                                   zero_ok=True)
        command_timeout = timeout_parameter(_Given("command_timeout", command_timeout), zero_ok=True)
    except ValueError as exc:
        name, _, problem = str(exc).partition(": ")
        raise ScenarioError(name, problem) from None
    if duration:
        check_run_size(duration, scn.timing.dt, scn.timing.substeps, "duration")
        if abs(round(duration / scn.timing.dt) * scn.timing.dt - duration) > 1e-9 * max(1.0, duration):
            raise ScenarioError("duration", f"must be a multiple of the scenario's dt={scn.timing.dt}")
    duration = duration or scn.timing.duration
    rate_hz = rate_hz or scn.realtime.rate_hz
    command_timeout = command_timeout or scn.realtime.command_timeout or min(20.0 / rate_hz, MAX_TIMEOUT)
    return duration, rate_hz, command_timeout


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
