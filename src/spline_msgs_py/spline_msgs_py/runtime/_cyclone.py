"""The Cyclone DDS adapter: the subset of the rclpy API the stack uses, on ``cyclonedds``.

Wire conventions are ROS 2's, so these nodes talk to real ROS 2 nodes (rmw_cyclonedds or
rmw_fastrtps) on the same domain: DDS topic ``rt/<name>``, type ``<pkg>::msg::dds_::<Type>_``,
XCDR1 data representation, ROS 2 default QoS unless :mod:`spline_msgs_py.topics` says
otherwise, domain ``ROS_DOMAIN_ID``, and a ``ros_discovery_info`` sample per participant
(so ``ros2 node list`` shows the nodes).

One ``DomainParticipant`` per process (the context), as rmw does.  The executor is
single-threaded: it blocks on a WaitSet of the subscriptions' read conditions and a guard
condition until shortly before the next timer deadline, then busy-waits until the deadline
(``time.sleep`` and WaitSet waits overshoot by ~0.1 ms with the default timer slack; the
executor sets the thread's timer slack to 1 ns and learns the remaining wake-up overshoot
online, so the busy-wait is typically ~0.1 ms per period).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterable, Sequence

from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import (
    DDSException, Entity, GuardCondition, InstanceState, Listener, Policy, Qos, ReadCondition, SampleState,
    ViewState, WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from spline_msgs_py import msg as _msg
from spline_msgs_py.msg import idl as _idl
from spline_msgs_py.topics import CLOCK_TOPIC, DEFAULT, TOPICS, QosProfile

from . import _log
from .arguments import ParamEntry, RosArgs, overrides_for_node, parse_ros_args
from .dds_config import domain_id as _domain_id
from .dds_config import ensure_dds_config
from .errors import (
    NotInitialized, ParameterAlreadyDeclared, ParameterError, ParameterNotDeclared, ParameterReadOnly,
    ParameterRejected, ParameterTypeError, SplineRuntimeError, TopicMismatch, UnknownParameter,
)
from .parameters import Parameter, ParameterType, SetParametersResult, coerce_value, declared_type, type_name

__all__ = [
    "Context", "Node", "Publisher", "Subscription", "Timer", "SingleThreadedExecutor",
    "init", "ok", "shutdown", "try_shutdown", "spin", "spin_once", "spin_until", "get_global_executor",
    "get_default_context", "cyclone_qos",
]

_ANY_SAMPLE = SampleState.Any | ViewState.Any | InstanceState.Any
_TAKE_BATCH = 256
_MAX_WAIT_NS = 100_000_000  # upper bound of one blocking wait: signals are handled within this
_NODE_NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_")


# ============================================================================ helpers
def cyclone_qos(profile: QosProfile) -> Qos:
    """Cyclone QoS for a :class:`~spline_msgs_py.topics.QosProfile`, XCDR1 pinned."""
    reliability = (Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
                   if profile.reliability == "reliable" else Policy.Reliability.BestEffort)
    durability = (Policy.Durability.TransientLocal if profile.durability == "transient_local"
                  else Policy.Durability.Volatile)
    history = (Policy.History.KeepLast(profile.depth) if profile.history == "keep_last"
               else Policy.History.KeepAll)
    return Qos(reliability, durability, history, Policy.DataRepresentation(use_cdrv0_representation=True))


def _delete_entity(entity: Entity | None) -> None:
    """Delete a cyclonedds entity now (instead of at garbage collection)."""
    if entity is None:
        return
    ref = getattr(entity, "_ref", None)
    if ref is not None and ref in Entity._entities:
        del Entity._entities[ref]
        entity._delete(ref)


def _gid(entity: Entity) -> _idl.Gid:
    return _idl.Gid(data=entity.guid.bytes + bytes(8))


_libc = None


def _set_timer_slack_1ns() -> None:
    """Linux: make this thread's timed waits wake within ~20 us instead of ~100 us (best effort)."""
    global _libc
    if not sys.platform.startswith("linux"):
        return
    try:
        if _libc is None:
            _libc = ctypes.CDLL(None, use_errno=True)
        _libc.prctl(29, 1, 0, 0, 0)  # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


def _as_profile(qos: Any) -> QosProfile | None:
    if qos is None or isinstance(qos, QosProfile):
        return qos
    if isinstance(qos, int) and not isinstance(qos, bool):
        return QosProfile(depth=qos)
    raise TypeError(f"qos_profile must be a spline_msgs_py.topics.QosProfile, an int depth or None, got {qos!r}")


# ============================================================================ context
class Context:
    """Process-wide state: parsed arguments, the DomainParticipant, shutdown flag, nodes."""

    def __init__(self, args: Sequence[str] | None) -> None:
        self.ros_args: RosArgs = parse_ros_args(args)
        for logger_name, level in self.ros_args.log_levels.items():
            _log.set_default_level(level, logger_name)
        self.dds_config = ensure_dds_config()
        self.domain_id = _domain_id()
        self.participant = DomainParticipant(self.domain_id, qos=Qos(Policy.Userdata(data=b"enclave=/;")))
        self.guard = GuardCondition(self.participant)
        self.nodes: list[Node] = []
        self._topics: dict[str, Topic] = {}
        self._shutdown_requested = False
        self._lock = threading.RLock()
        self._discovery_writer: DataWriter | None = None
        self._builtin: tuple[Any, ...] | None = None
        self._signals = 0

    # -- lifecycle
    def ok(self) -> bool:
        return not self._shutdown_requested

    def request_shutdown(self) -> None:
        """Make ``ok()`` false and wake every executor (safe from signal handlers and threads)."""
        self._shutdown_requested = True
        try:
            self.guard.set(True)
        except DDSException:
            pass

    def wake(self) -> None:
        self.guard.set(True)

    def destroy(self) -> None:
        self._shutdown_requested = True
        for node in list(self.nodes):
            node.destroy_node()
        _delete_entity(self._discovery_writer)
        self._discovery_writer = None
        # Deleting the participant deletes all its children in C; forget their handles too, so
        # that garbage-collecting the Python objects later never deletes a reused handle.
        pref = self.participant._ref
        owned = []
        for ref, entity in list(Entity._entities.items()):
            try:
                if entity._get_participant(ref) == pref:
                    owned.append(ref)
            except Exception:  # noqa: BLE001 - a stale handle: nothing to forget
                pass
        _delete_entity(self.participant)
        for ref in owned:
            Entity._entities.pop(ref, None)

    # -- topics
    def topic(self, dds_name: str, idl_cls: type) -> Topic:
        with self._lock:
            topic = self._topics.get(dds_name)
            if topic is None:
                try:
                    topic = Topic(self.participant, dds_name, idl_cls)
                except DDSException as exc:
                    raise TopicMismatch(f"cannot create DDS topic {dds_name!r} with type "
                                        f"{idl_cls.__idl_typename__}: {exc}") from None
                self._topics[dds_name] = topic
            elif topic.data_type is not idl_cls:
                raise TopicMismatch(f"topic {dds_name!r} already used with type {topic.data_type.__idl_typename__}, "
                                    f"not {idl_cls.__idl_typename__}")
            return topic

    # -- ros_discovery_info
    def publish_graph(self) -> None:
        """Publish this participant's nodes and their readers/writers on ``ros_discovery_info``."""
        if self._shutdown_requested:
            return
        with self._lock:
            if self._discovery_writer is None:
                topic = Topic(self.participant, "ros_discovery_info", _idl.ParticipantEntitiesInfo)
                qos = cyclone_qos(QosProfile("reliable", "transient_local", "keep_last", 1))
                self._discovery_writer = DataWriter(self.participant, topic, qos=qos)
            infos = [
                _idl.NodeEntitiesInfo(
                    node_namespace=node.get_namespace(), node_name=node.get_name(),
                    reader_gid_seq=[_gid(s._reader) for s in node._subs],
                    writer_gid_seq=[_gid(p._writer) for p in node._pubs])
                for node in self.nodes
            ]
            self._discovery_writer.write(_idl.ParticipantEntitiesInfo(gid=_gid(self.participant),
                                                                      node_entities_info_seq=infos))

    # -- graph queries (builtin topics)
    def _graph(self) -> tuple[Any, ...]:
        with self._lock:
            if self._builtin is None:
                pubs = BuiltinDataReader(self.participant, BuiltinTopicDcpsPublication)
                subs = BuiltinDataReader(self.participant, BuiltinTopicDcpsSubscription)
                alive = SampleState.Any | ViewState.Any | InstanceState.Alive
                unread = SampleState.NotRead | ViewState.Any | InstanceState.Any
                self._builtin = (pubs, subs, ReadCondition(pubs, alive), ReadCondition(subs, alive),
                                 ReadCondition(pubs, unread), ReadCondition(subs, unread))
            return self._builtin

    def endpoints(self, kind: str) -> list[Any]:
        """Alive DCPSPublication (``kind="pub"``) or DCPSSubscription samples of the whole domain."""
        pubs, subs, alive_p, alive_s, unread_p, unread_s = self._graph()
        reader, alive, unread = (pubs, alive_p, unread_p) if kind == "pub" else (subs, alive_s, unread_s)
        with self._lock:
            reader.read(N=100000, condition=unread)  # mark everything read: resets the unread condition
            return reader.read(N=100000, condition=alive)

    def wait_for_graph(self, predicate: Callable[[], bool], timeout_sec: float | None) -> bool:
        """Block until ``predicate()`` holds, re-evaluating it on every discovery event."""
        pubs, subs, _, _, unread_p, unread_s = self._graph()
        ws = WaitSet(self.participant)
        ws.attach(unread_p)
        ws.attach(unread_s)
        ws.attach(self.guard)
        end = None if timeout_sec is None else time.monotonic_ns() + int(timeout_sec * 1e9)
        try:
            while self.ok():
                if predicate():
                    return True
                now = time.monotonic_ns()
                if end is not None and now >= end:
                    return False
                ws.wait(_MAX_WAIT_NS if end is None else min(_MAX_WAIT_NS, end - now))
            return False
        finally:
            for cond in (unread_p, unread_s, self.guard):
                try:
                    ws.detach(cond)
                except DDSException:
                    pass
            _delete_entity(ws)


_context: Context | None = None
_global_executor: "SingleThreadedExecutor | None" = None
_previous_handlers: dict[int, Any] = {}


def _signal_handler(signum: int, frame: Any) -> None:
    ctx = _context
    if ctx is None:
        return
    ctx._signals += 1
    if ctx._signals > 1 and signum == signal.SIGINT:
        raise KeyboardInterrupt  # second Ctrl-C: get out even if a callback hangs
    ctx.request_shutdown()


def _require_context(what: str) -> Context:
    if _context is None:
        raise NotInitialized(what)
    return _context


def get_default_context() -> Context:
    """The process context created by :func:`init`."""
    return _require_context("get_default_context()")


def init(args: Sequence[str] | None = None, *, context: Any = None, domain_id: int | None = None,
         signal_handler_options: Any = None) -> None:
    """Initialise the runtime: parse ``--ros-args`` (default ``sys.argv``), create the participant.

    Installs SIGINT/SIGTERM handlers (main thread only) that make :func:`ok` false and wake
    the executors, so ``spin`` returns and ``main`` can exit 0.

    Raises
    ------
    ArgumentError, ParamsFileError
        For bad ``--ros-args`` or parameter files.
    SplineRuntimeError
        If already initialised.
    """
    global _context
    if _context is not None:
        raise SplineRuntimeError("init() called twice without shutdown()")
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))
    _context = Context(sys.argv if args is None else list(args))
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            _previous_handlers[sig] = signal.signal(sig, _signal_handler)


def ok(context: Any = None) -> bool:
    """True between :func:`init` and :func:`shutdown` (or a SIGINT/SIGTERM)."""
    return _context is not None and _context.ok()


def shutdown(context: Any = None) -> None:
    """Destroy all nodes and the participant.  Idempotent; restores the signal handlers."""
    global _context, _global_executor
    ctx = _context
    _context = None
    _global_executor = None
    if ctx is not None:
        ctx.destroy()
    if threading.current_thread() is threading.main_thread():
        for sig, handler in list(_previous_handlers.items()):
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        _previous_handlers.clear()


try_shutdown = shutdown


# ============================================================================ entities
def _wait_matched(entity: "Publisher | Subscription", count: int, timeout_sec: float | None) -> bool:
    """Wait on the entity's match condition (set by the DDS listener), in slices so that a
    SIGINT/SIGTERM (which only sets the context's flag) ends the wait within 0.1 s."""
    ctx = entity._node._ctx
    end = None if timeout_sec is None else time.monotonic() + timeout_sec
    with entity._cv:
        while entity._matched < count:
            if not ctx.ok():
                return False
            remaining = 0.1 if end is None else min(0.1, end - time.monotonic())
            if remaining <= 0:
                return False
            entity._cv.wait(remaining)
        return True


class Publisher:
    """A DataWriter on ``rt/<topic>``; create with :meth:`Node.create_publisher`."""

    def __init__(self, node: "Node", msg_type: type, topic: str, profile: QosProfile) -> None:
        self.msg_type = msg_type
        self.topic_name = topic
        self.qos_profile = profile
        self._node = node
        self._cv = threading.Condition()
        self._matched = 0
        listener = Listener(on_publication_matched=self._on_matched)
        dds_topic = node._ctx.topic("rt" + topic, msg_type)
        self._writer = DataWriter(node._ctx.participant, dds_topic, qos=cyclone_qos(profile), listener=listener)
        self._ref = self._writer._ref

    @property
    def topic(self) -> str:
        return self.topic_name

    def _on_matched(self, writer: Any, status: Any) -> None:
        with self._cv:
            self._matched = int(status.current_count)
            self._cv.notify_all()

    def publish(self, msg: Any) -> None:
        """Publish a message of ``msg_type``, or already-serialized CDR ``bytes`` (header included)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data = bytes(msg)
        elif type(msg) is self.msg_type:
            data = msg.serialize(use_version_2=False)
        else:
            raise TypeError(f"publisher on {self.topic_name!r} expects {self.msg_type.__name__}, "
                            f"got {type(msg).__name__}")
        pad = -len(data) % 4
        ret = ddspy_write(self._ref, data + b"\0" * pad if pad else data)
        if ret < 0:
            raise DDSException(ret, f"publish on {self.topic_name!r}")

    def get_subscription_count(self) -> int:
        """Number of matched subscriptions (readers whose QoS is compatible)."""
        return self._matched

    def wait_for_subscriptions(self, count: int = 1, timeout_sec: float | None = None) -> bool:
        """Block until at least ``count`` subscriptions are matched (event-driven); False on timeout/shutdown."""
        return _wait_matched(self, count, timeout_sec)

    def destroy(self) -> bool:
        return self._node.destroy_publisher(self)

    def _delete(self) -> None:
        _delete_entity(self._writer)


class Subscription:
    """A DataReader on ``rt/<topic>``; create with :meth:`Node.create_subscription`."""

    def __init__(self, node: "Node", msg_type: type, topic: str, callback: Callable[[Any], Any],
                 profile: QosProfile, raw: bool) -> None:
        self.msg_type = msg_type
        self.topic_name = topic
        self.callback = callback
        self.qos_profile = profile
        self.raw = raw
        self._node = node
        self._cv = threading.Condition()
        self._matched = 0
        listener = Listener(on_subscription_matched=self._on_matched)
        dds_topic = node._ctx.topic("rt" + topic, msg_type)
        self._reader = DataReader(node._ctx.participant, dds_topic, qos=cyclone_qos(profile), listener=listener)
        self._reader_ref = self._reader._ref
        self._cond = ReadCondition(self._reader, _ANY_SAMPLE)
        self._deserialize = msg_type.deserialize

    @property
    def topic(self) -> str:
        return self.topic_name

    def _on_matched(self, reader: Any, status: Any) -> None:
        with self._cv:
            self._matched = int(status.current_count)
            self._cv.notify_all()

    def get_publisher_count(self) -> int:
        """Number of matched publishers."""
        return self._matched

    def wait_for_publishers(self, count: int = 1, timeout_sec: float | None = None) -> bool:
        """Block until at least ``count`` publishers are matched (event-driven); False on timeout/shutdown."""
        return _wait_matched(self, count, timeout_sec)

    def _dispatch(self) -> int:
        """Take what is available and call the callback once per sample, in order."""
        batch = ddspy_take(self._reader_ref, _ANY_SAMPLE, _TAKE_BATCH)
        if isinstance(batch, int):
            if batch < 0:
                raise DDSException(batch, f"take on {self.topic_name!r}")
            return 0
        n = 0
        for data, info in batch:
            if not info.valid_data:
                continue
            self.callback(data if self.raw else self._deserialize(data))
            n += 1
        return n

    def destroy(self) -> bool:
        return self._node.destroy_subscription(self)

    def _delete(self) -> None:
        _delete_entity(self._cond)
        _delete_entity(self._reader)


class Timer:
    """A drift-free periodic timer: deadline ``k`` is ``start + k * period``.

    When the executor gets to a timer more than one period late, the callback runs once
    and the skipped deadlines are added to :attr:`missed` (no burst of catch-up calls).

    Attributes
    ----------
    timer_period_ns : int
    missed : int
        Deadlines skipped because the executor was late.
    calls : int
        Callbacks run.
    last_lateness_ns : int
        How late [ns] the last callback started relative to its deadline.
    """

    def __init__(self, node: "Node", period_s: float, callback: Callable[[], Any]) -> None:
        period_ns = int(round(float(period_s) * 1e9))
        if period_ns <= 0:
            raise ValueError(f"timer_period_sec must be > 0, got {period_s!r}")
        self.timer_period_ns = period_ns
        self.callback = callback
        self._node = node
        self.missed = 0
        self.calls = 0
        self.last_lateness_ns = 0
        self._canceled = False
        self._start_ns = time.monotonic_ns()
        self._k = 1
        self.next_deadline_ns = self._start_ns + period_ns

    @property
    def timer_period_sec(self) -> float:
        return self.timer_period_ns * 1e-9

    def _fire(self, now: int) -> None:
        period = self.timer_period_ns
        k_now = (now - self._start_ns) // period  # index of the latest deadline <= now
        if k_now > self._k:
            self.missed += k_now - self._k
            self._k = k_now
        self.last_lateness_ns = now - (self._start_ns + self._k * period)
        self._k += 1
        self.next_deadline_ns = self._start_ns + self._k * period
        self.calls += 1
        self.callback()

    def cancel(self) -> None:
        self._canceled = True

    def is_canceled(self) -> bool:
        return self._canceled

    def reset(self) -> None:
        """Restart the period from now (and un-cancel)."""
        self._canceled = False
        self._start_ns = time.monotonic_ns()
        self._k = 1
        self.next_deadline_ns = self._start_ns + self.timer_period_ns
        self._node._ctx.wake()

    def is_ready(self) -> bool:
        return not self._canceled and time.monotonic_ns() >= self.next_deadline_ns

    def time_until_next_call(self) -> int | None:
        """Nanoseconds until the next deadline (None if canceled)."""
        return None if self._canceled else self.next_deadline_ns - time.monotonic_ns()

    def destroy(self) -> bool:
        return self._node.destroy_timer(self)


# ============================================================================ node
class Node:
    """A ROS 2 node on the Cyclone adapter (the rclpy ``Node`` API subset the stack uses).

    Parameters
    ----------
    node_name : str
        ``[A-Za-z_][A-Za-z0-9_]*``; ``--ros-args -r __node:=NAME`` overrides it.
    namespace : str
        ``""`` or ``"/ns[/sub]"`` (a missing leading slash is added); ``-r __ns:=`` overrides it.
    cli_args : list of str, optional
        Node-specific ``--ros-args`` (applied after the process-wide ones).
    parameter_overrides : list of Parameter, optional
        Values that take precedence over all arguments (as rclpy).
    """

    def __init__(self, node_name: str, namespace: str | None = "", *, context: Any = None,
                 cli_args: Sequence[str] | None = None, parameter_overrides: Iterable[Parameter] | None = None,
                 **_rclpy_only: Any) -> None:
        ctx = _require_context(f"Node({node_name!r})")
        self._ctx = ctx
        local = parse_ros_args(cli_args) if cli_args else None
        name = (local and local.node_name) or ctx.ros_args.node_name or node_name
        ns = (local and local.namespace) or ctx.ros_args.namespace or namespace or ""
        if not name or name[0].isdigit() or not set(name) <= _NODE_NAME_CHARS:
            raise ValueError(f"node_name {name!r} must match [A-Za-z_][A-Za-z0-9_]*")
        segments = ns.strip("/").split("/") if ns.strip("/") else []
        if any(not s or s[0].isdigit() or not set(s) <= _NODE_NAME_CHARS for s in segments):
            raise ValueError(f"namespace {ns!r} is not a valid ROS namespace ('' or '/ns[/sub]')")
        ns = "/" + "/".join(segments)
        self._name = name
        self._namespace = ns
        self._fqn = (ns.rstrip("/") + "/" + name)
        self._remaps = dict(ctx.ros_args.remaps)
        if local:
            self._remaps.update(local.remaps)
        self._overrides: dict[str, ParamEntry] = overrides_for_node(ctx.ros_args, self._fqn)
        if local:
            self._overrides.update(overrides_for_node(local, self._fqn))
        for p in parameter_overrides or ():
            self._overrides[p.name] = ParamEntry(p.name, p.value, "parameter_overrides", strict=True)
        self._params: dict[str, Parameter] = {}
        self._descriptors: dict[str, tuple[Any, str, bool]] = {}
        self._on_set: list[Callable[[list[Parameter]], SetParametersResult]] = []
        self._pubs: list[Publisher] = []
        self._subs: list[Subscription] = []
        self._timers: list[Timer] = []
        self._generation = 0
        self._overrides_checked = False
        self._destroyed = False
        self._logger = _log.Logger(self._fqn.lstrip("/").replace("/", "."))
        self._clock = _log.Clock()
        ctx.nodes.append(self)
        use_sim_time = self.declare_parameter("use_sim_time", False, "follow /clock instead of the system clock")
        if use_sim_time.value:
            self._clock._sim_ns = 0
            self.create_subscription(CLOCK_TOPIC.msg_type, CLOCK_TOPIC.name, self._on_clock, CLOCK_TOPIC.qos)
        ctx.publish_graph()

    # -- identity
    def get_name(self) -> str:
        return self._name

    def get_namespace(self) -> str:
        return self._namespace

    def get_fully_qualified_name(self) -> str:
        return self._fqn

    @property
    def context(self) -> Context:
        return self._ctx

    def get_logger(self) -> _log.Logger:
        return self._logger

    def get_clock(self) -> _log.Clock:
        return self._clock

    def _on_clock(self, msg: Any) -> None:
        self._clock._sim_ns = msg.clock.sec * 10**9 + msg.clock.nanosec

    # -- names
    def resolve_topic_name(self, topic: str, *, only_expand: bool = False) -> str:
        """Expand ``topic`` (relative, ``~/``-private or absolute) and apply ``-r`` remaps."""
        if not topic:
            raise ValueError("topic name must not be empty")
        if topic.startswith("~"):
            name = self._fqn + topic[1:]
        elif topic.startswith("/"):
            name = topic
        else:
            name = self._namespace.rstrip("/") + "/" + topic
        if "//" in name or name.endswith("/") or not all(
                seg and (set(seg) <= _NODE_NAME_CHARS) and not seg[0].isdigit() for seg in name[1:].split("/")):
            raise ValueError(f"topic name {topic!r} (expanded {name!r}) is not a valid ROS name")
        if only_expand:
            return name
        for src, dst in self._remaps.items():
            if src == topic or self.resolve_topic_name(src, only_expand=True) == name:
                return self.resolve_topic_name(dst, only_expand=True)
        return name

    def _profile_for(self, msg_type: type, topic: str, resolved: str, qos: Any) -> QosProfile:
        if not hasattr(msg_type, "__idl_typename__"):
            raise TypeError(f"msg_type {msg_type!r} is not a spline_msgs_py.msg message class")
        profile = _as_profile(qos)
        spec = TOPICS.get(resolved) or (TOPICS.get("/" + topic) if not topic.startswith(("/", "~")) else None)
        if spec is None:
            return profile or DEFAULT
        type_name_ = _msg.ros_type_name(msg_type)
        if type_name_ != spec.msg_type_name:
            raise TopicMismatch(f"topic {spec.name!r} carries {spec.msg_type_name}, not {type_name_} "
                                f"(spline_msgs_py.topics)")
        if profile is not None and profile != spec.qos:
            raise TopicMismatch(f"topic {spec.name!r} must use QoS {spec.qos} (spline_msgs_py.topics), got {profile}")
        return spec.qos

    # -- entities
    def create_publisher(self, msg_type: type, topic: str, qos_profile: Any = None, **_kw: Any) -> Publisher:
        """Publisher on ``topic``; ``qos_profile`` None = the topic's TopicSpec QoS or ROS 2 default.

        Raises
        ------
        TopicMismatch
            If ``topic`` is in :data:`spline_msgs_py.topics.TOPICS` with another type or QoS.
        """
        resolved = self.resolve_topic_name(topic)
        pub = Publisher(self, msg_type, resolved, self._profile_for(msg_type, topic, resolved, qos_profile))
        self._pubs.append(pub)
        self._changed()
        return pub

    def create_subscription(self, msg_type: type, topic: str, callback: Callable[[Any], Any],
                            qos_profile: Any = None, *, raw: bool = False, **_kw: Any) -> Subscription:
        """Subscription on ``topic``; ``raw=True`` passes the received CDR ``bytes`` to ``callback``.

        Raw bytes are the serialized message including the 4-byte encapsulation header, as
        received from DDS and stored by rosbag2 (the DDS payload may carry up to 3 trailing
        zero bytes of padding to a multiple of 4; CDR decoders ignore them).
        """
        resolved = self.resolve_topic_name(topic)
        sub = Subscription(self, msg_type, resolved, callback,
                           self._profile_for(msg_type, topic, resolved, qos_profile), raw)
        self._subs.append(sub)
        self._changed()
        return sub

    def create_timer(self, timer_period_sec: float, callback: Callable[[], Any], callback_group: Any = None,
                     clock: Any = None) -> Timer:
        """Drift-free steady-clock timer (see :class:`Timer`)."""
        timer = Timer(self, timer_period_sec, callback)
        self._timers.append(timer)
        self._changed()
        return timer

    def destroy_publisher(self, pub: Publisher) -> bool:
        if pub not in self._pubs:
            return False
        self._pubs.remove(pub)
        pub._delete()
        self._changed()
        return True

    def destroy_subscription(self, sub: Subscription) -> bool:
        if sub not in self._subs:
            return False
        self._subs.remove(sub)
        self._changed()  # executors detach the read condition before it is deleted
        sub._delete()
        return True

    def destroy_timer(self, timer: Timer) -> bool:
        if timer not in self._timers:
            return False
        self._timers.remove(timer)
        timer.cancel()
        self._changed()
        return True

    @property
    def publishers(self) -> list[Publisher]:
        return list(self._pubs)

    @property
    def subscriptions(self) -> list[Subscription]:
        return list(self._subs)

    @property
    def timers(self) -> list[Timer]:
        return list(self._timers)

    def _changed(self) -> None:
        self._generation += 1
        for executor in list(_executors):
            executor._detach_stale()
        self._ctx.publish_graph()
        self._ctx.wake()

    def destroy_node(self) -> bool:
        """Delete the node's publishers, subscriptions and timers."""
        if self._destroyed:
            return False
        self._destroyed = True
        for timer in list(self._timers):
            timer.cancel()
        self._timers.clear()
        subs, pubs = list(self._subs), list(self._pubs)
        self._subs.clear()
        self._pubs.clear()
        self._generation += 1
        for executor in list(_executors):
            executor._detach_stale()
            executor.remove_node(self)
        for sub in subs:
            sub._delete()
        for pub in pubs:
            pub._delete()
        if self in self._ctx.nodes:
            self._ctx.nodes.remove(self)
        self._ctx.publish_graph()
        return True

    # -- graph
    def count_publishers(self, topic: str) -> int:
        """Publishers on ``topic`` in the whole domain (any process), as ``rclpy``."""
        name = "rt" + self.resolve_topic_name(topic)
        return sum(1 for e in self._ctx.endpoints("pub") if e.topic_name == name)

    def count_subscribers(self, topic: str) -> int:
        """Subscriptions on ``topic`` in the whole domain (any process), as ``rclpy``."""
        name = "rt" + self.resolve_topic_name(topic)
        return sum(1 for e in self._ctx.endpoints("sub") if e.topic_name == name)

    def wait_for_endpoints(self, topic: str, *, publishers: int = 0, subscribers: int = 0,
                           timeout_sec: float | None = None) -> bool:
        """Block until ``topic`` has at least that many publishers and subscribers (discovery events)."""
        def satisfied() -> bool:
            return ((publishers <= 0 or self.count_publishers(topic) >= publishers)
                    and (subscribers <= 0 or self.count_subscribers(topic) >= subscribers))
        return self._ctx.wait_for_graph(satisfied, timeout_sec)

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        """``[(topic, [type, ...]), ...]`` of ROS topics in the domain (from ``rt/`` DDS topics)."""
        found: dict[str, set[str]] = {}
        for kind in ("pub", "sub"):
            for e in self._ctx.endpoints(kind):
                if e.topic_name.startswith("rt/"):
                    try:
                        t = _msg.ros_type_name_from_dds(e.type_name)
                    except KeyError:
                        t = e.type_name
                    found.setdefault(e.topic_name[2:], set()).add(t)
        return sorted((k, sorted(v)) for k, v in found.items())

    # -- parameters
    def declare_parameter(self, name: str, value: Any = None, description: str = "",
                          read_only: bool = False, *, descriptor: Any = None,
                          ignore_override: bool = False) -> Parameter:
        """Declare a parameter; a ``-p``/params-file value for it replaces ``value``.

        Parameters
        ----------
        name : str
            Dotted name.
        value : object
            Default; fixes the type (int is accepted for a float default).  ``None``:
            the type of whatever value is given.
        description : str
        read_only : bool
            Reject later :meth:`set_parameters`.

        Raises
        ------
        ParameterTypeError
            If the given value has another type than the default (names the parameter and
            where the value came from).
        ParameterRejected
            If an on-set-parameters callback rejects the initial value.
        ParameterAlreadyDeclared
        """
        if descriptor is not None:  # rclpy-style ParameterDescriptor
            description = getattr(descriptor, "description", description)
            read_only = getattr(descriptor, "read_only", read_only)
        if name in self._params:
            raise ParameterAlreadyDeclared(self._fqn, name)
        expected = declared_type(value)
        if expected is None:
            raise ParameterTypeError(self._fqn, name, "bool, int, float, str or a homogeneous list",
                                     value, "declare_parameter default")
        ok_, value = coerce_value(value, expected)
        source = "default"
        entry = None if ignore_override else self._overrides.get(name)
        if entry is not None:
            ok_, coerced = coerce_value(entry.value, expected)
            if not ok_:
                raise ParameterTypeError(self._fqn, name, self._type_text(expected, value), entry.value, entry.source)
            value, source = coerced, entry.source
        param = Parameter(name, value=value)
        result = self._run_callbacks([param])
        if not result.successful:
            raise ParameterRejected(self._fqn, name, value, result.reason, source)
        self._params[name] = param
        self._descriptors[name] = (expected if expected != ParameterType.NOT_SET else param.type_,
                                   description, bool(read_only))
        return param

    @staticmethod
    def _type_text(expected: Any, default: Any) -> str:
        return f"{type_name(expected)} (like the default {default!r})"

    def declare_parameters(self, namespace: str, parameters: Sequence[tuple[Any, ...]]) -> list[Parameter]:
        """``[(name, value[, description]), ...]`` -> declared parameters (names prefixed ``namespace.``)."""
        out = []
        for item in parameters:
            full = f"{namespace}.{item[0]}" if namespace else item[0]
            out.append(self.declare_parameter(full, *item[1:]))
        return out

    def has_parameter(self, name: str) -> bool:
        return name in self._params

    def get_parameter(self, name: str) -> Parameter:
        try:
            return self._params[name]
        except KeyError:
            raise ParameterNotDeclared(self._fqn, name) from None

    def get_parameters(self, names: Iterable[str]) -> list[Parameter]:
        return [self.get_parameter(n) for n in names]

    def get_parameter_or(self, name: str, alternative_value: Parameter | None = None) -> Parameter | None:
        return self._params.get(name, alternative_value)

    def describe_parameter(self, name: str) -> dict[str, Any]:
        """``{"type": ..., "description": ..., "read_only": ...}``."""
        if name not in self._descriptors:
            raise ParameterNotDeclared(self._fqn, name)
        t, description, read_only = self._descriptors[name]
        return {"type": t, "description": description, "read_only": read_only}

    def add_on_set_parameters_callback(self, callback: Callable[[list[Parameter]], SetParametersResult]) -> None:
        """Register ``callback(params) -> SetParametersResult``; it vets declarations and sets."""
        self._on_set.insert(0, callback)  # rclpy calls the most recently added first

    def remove_on_set_parameters_callback(self, callback: Callable[..., Any]) -> None:
        self._on_set.remove(callback)

    def _run_callbacks(self, params: list[Parameter]) -> SetParametersResult:
        for cb in self._on_set:
            result = cb(params)
            if result is None or not getattr(result, "successful", False):
                reason = getattr(result, "reason", "") if result is not None else "callback returned None"
                return SetParametersResult(successful=False, reason=reason or "rejected")
        return SetParametersResult(successful=True)

    def set_parameters(self, parameters: Sequence[Parameter]) -> list[SetParametersResult]:
        """Set declared parameters one by one (type-checked, read-only respected, callbacks run)."""
        return [self._set_one(p) for p in parameters]

    def set_parameters_atomically(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        checked = []
        for p in parameters:
            try:
                checked.append(self._check_set(p))
            except ParameterError as exc:
                return SetParametersResult(False, str(exc))
        result = self._run_callbacks(checked)
        if result.successful:
            for p in checked:
                self._params[p.name] = p
        return result

    def _check_set(self, p: Parameter) -> Parameter:
        if p.name not in self._params:
            raise ParameterNotDeclared(self._fqn, p.name)
        expected, _, read_only = self._descriptors[p.name]
        if read_only:
            raise ParameterReadOnly(self._fqn, p.name)
        ok_, value = coerce_value(p.value, expected)
        if not ok_:
            raise ParameterTypeError(self._fqn, p.name, type_name(expected), p.value, "set_parameters")
        return Parameter(p.name, value=value)

    def _set_one(self, p: Parameter) -> SetParametersResult:
        try:
            checked = self._check_set(p)
        except ParameterError as exc:
            return SetParametersResult(False, str(exc))
        result = self._run_callbacks([checked])
        if result.successful:
            self._params[p.name] = checked
        return result

    def check_parameter_overrides(self) -> None:
        """Fail if ``-p`` or a node-specific params-file entry names an undeclared parameter.

        Called automatically when the node is first spun.

        Raises
        ------
        UnknownParameter
        """
        self._overrides_checked = True
        unknown = [e for n, e in self._overrides.items() if e.strict and n not in self._params]
        if unknown:
            raise UnknownParameter(self._fqn, [e.name for e in unknown], [e.source for e in unknown],
                                   list(self._params))


# ============================================================================ executor
class _WakeupEstimator:
    """Online estimate of how late a timed wait wakes, to start the final spin early enough."""

    def __init__(self) -> None:
        self.mean_ns = 50_000.0
        self.dev_ns = 25_000.0

    def record(self, overshoot_ns: int) -> None:
        o = min(max(float(overshoot_ns), 0.0), 2_000_000.0)
        self.mean_ns += (o - self.mean_ns) / 32.0
        self.dev_ns += (abs(o - self.mean_ns) - self.dev_ns) / 32.0

    @property
    def margin_ns(self) -> int:
        return int(min(max(self.mean_ns + 4.0 * self.dev_ns + 20_000.0, 50_000.0), 1_000_000.0))


_executors: "set[SingleThreadedExecutor]" = set()


class SingleThreadedExecutor:
    """Runs the callbacks of its nodes in one thread, in event order (see the module docstring)."""

    def __init__(self, *, context: Any = None) -> None:
        self._ctx = _require_context("SingleThreadedExecutor()")
        self._nodes: list[Node] = []
        self._ws = WaitSet(self._ctx.participant)
        self._ws.attach(self._ctx.guard)
        self._attached: dict[Subscription, ReadCondition] = {}
        self._subs: list[Subscription] = []
        self._timers: list[Timer] = []
        self._gen: tuple[Any, ...] | None = None
        self._wake = _WakeupEstimator()
        self._thread: int | None = None
        _executors.add(self)

    @property
    def wakeup_margin_ns(self) -> int:
        """Current lead [ns] with which a timed wait ends before a timer deadline."""
        return self._wake.margin_ns

    def add_node(self, node: Node) -> bool:
        if node in self._nodes:
            return False
        self._nodes.append(node)
        self._gen = None
        return True

    def remove_node(self, node: Node) -> None:
        if node in self._nodes:
            self._nodes.remove(node)
            self._gen = None

    def get_nodes(self) -> list[Node]:
        return list(self._nodes)

    def _safe_detach(self, cond: Entity) -> None:
        try:
            self._ws.detach(cond)
        except DDSException:
            self._ws.attached = [v for v in self._ws.attached if v[0] is not cond]

    def _detach_stale(self) -> None:
        live = {s for n in self._nodes for s in n._subs}
        for sub in [s for s in self._attached if s not in live]:
            self._safe_detach(self._attached.pop(sub))
        self._gen = None

    def _sync(self) -> None:
        gen = tuple((id(n), n._generation) for n in self._nodes)
        if gen == self._gen:
            return
        self._detach_stale()
        subs = [s for n in self._nodes for s in n._subs]
        for sub in subs:
            if sub not in self._attached:
                self._ws.attach(sub._cond)
                self._attached[sub] = sub._cond
        self._subs = subs
        self._timers = [t for n in self._nodes for t in n._timers]
        for node in self._nodes:
            if not node._overrides_checked:
                node.check_parameter_overrides()
        self._gen = gen

    def _next_timer(self) -> Timer | None:
        best = None
        for t in self._timers:
            if not t._canceled and (best is None or t.next_deadline_ns < best.next_deadline_ns):
                best = t
        return best

    def _fire_due(self) -> None:
        now = time.monotonic_ns()
        due = sorted((t for t in self._timers if not t._canceled and t.next_deadline_ns <= now),
                     key=lambda t: t.next_deadline_ns)
        for t in due:
            t._fire(time.monotonic_ns())

    def _dispatch_readers(self) -> int:
        n = 0
        for sub in self._subs:
            n += sub._dispatch()
        return n

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait for work (data, a timer deadline, shutdown) for at most ``timeout_sec`` and do it."""
        thread = threading.get_ident()
        if thread != self._thread:
            _set_timer_slack_1ns()
            self._thread = thread
        self._sync()
        ctx = self._ctx
        end = None if timeout_sec is None else time.monotonic_ns() + max(0, int(timeout_sec * 1e9))
        while ctx.ok():
            now = time.monotonic_ns()
            timer = self._next_timer()
            if timer is not None and timer.next_deadline_ns <= now:
                self._fire_due()
                return
            limit, aim_timer = end, False
            if timer is not None:
                coarse = timer.next_deadline_ns - self._wake.margin_ns
                if limit is None or coarse < limit:
                    limit, aim_timer = coarse, True
            wait = _MAX_WAIT_NS if limit is None else min(_MAX_WAIT_NS, limit - now)
            triggered = 0
            if wait > 0:
                triggered = self._ws.wait(wait)
                if triggered == 0 and aim_timer and wait == limit - now:
                    self._wake.record(time.monotonic_ns() - limit)
            if triggered and ctx.guard.read():
                ctx.guard.take()
                if not ctx.ok():
                    return
                self._sync()
            if triggered and self._dispatch_readers():
                return
            now = time.monotonic_ns()
            timer = self._next_timer()
            if (timer is not None and now >= timer.next_deadline_ns - self._wake.margin_ns
                    and (end is None or timer.next_deadline_ns <= end)):
                deadline = timer.next_deadline_ns
                while time.monotonic_ns() < deadline:
                    pass  # busy-wait: sched_yield() could hand the core away for a whole slice
                self._fire_due()
                return
            if end is not None and now >= end:
                return

    def spin(self) -> None:
        """Run until :func:`ok` is false (SIGINT/SIGTERM or :func:`shutdown`)."""
        while self._ctx.ok():
            self.spin_once(None)

    def spin_until(self, predicate: Callable[[], bool], timeout_sec: float | None = None) -> bool:
        """Spin until ``predicate()`` is true; False on timeout or shutdown."""
        end = None if timeout_sec is None else time.monotonic() + timeout_sec
        while self._ctx.ok():
            if predicate():
                return True
            remaining = None if end is None else end - time.monotonic()
            if remaining is not None and remaining <= 0:
                return False
            self.spin_once(remaining)
        return predicate()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        for node in list(self._nodes):
            self.remove_node(node)
        _executors.discard(self)
        return True


def get_global_executor() -> SingleThreadedExecutor:
    """The executor behind the module-level :func:`spin` / :func:`spin_once`."""
    global _global_executor
    if _global_executor is None or _global_executor._ctx is not _context:
        _global_executor = SingleThreadedExecutor()
    return _global_executor


def spin(node: Node, executor: SingleThreadedExecutor | None = None) -> None:
    """Run ``node``'s callbacks until shutdown (returns on SIGINT/SIGTERM)."""
    executor = executor or get_global_executor()
    executor.add_node(node)
    executor.spin()


def spin_once(node: Node, *, executor: SingleThreadedExecutor | None = None,
              timeout_sec: float | None = None) -> None:
    """Wait at most ``timeout_sec`` for work on ``node`` and do it."""
    executor = executor or get_global_executor()
    executor.add_node(node)
    executor.spin_once(timeout_sec)


def spin_until(node: Node, predicate: Callable[[], bool], timeout_sec: float | None = None,
               executor: SingleThreadedExecutor | None = None) -> bool:
    """Spin ``node`` until ``predicate()`` holds (True) or the timeout/shutdown (False)."""
    executor = executor or get_global_executor()
    executor.add_node(node)
    return executor.spin_until(predicate, timeout_sec)
