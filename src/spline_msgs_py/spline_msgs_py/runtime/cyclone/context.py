"""Process context of the Cyclone adapter: arguments, the DomainParticipant, shutdown, graph.

One ``DomainParticipant`` per process, as rmw does.  ``init()`` installs SIGINT/SIGTERM
handlers that only set a flag and trigger a guard condition; executors wake on it.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Sequence

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import (
    DDSException, Entity, GuardCondition, InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState,
    WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from spline_msgs_py.msg import idl as _idl
from spline_msgs_py.topics import QosProfile

from .. import _log
from ..arguments import RosArgs, parse_ros_args
from ..dds_config import domain_id as _domain_id
from ..dds_config import ensure_dds_config
from ..errors import NotInitialized, SplineRuntimeError, TopicMismatch

if TYPE_CHECKING:
    from .executor import SingleThreadedExecutor
    from .node import Node

__all__ = ["Context", "init", "ok", "shutdown", "try_shutdown", "get_default_context", "cyclone_qos"]

_ANY_SAMPLE = SampleState.Any | ViewState.Any | InstanceState.Any
_MAX_WAIT_NS = 100_000_000  # upper bound of one blocking wait: signals are handled within this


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
        self.executors: set[SingleThreadedExecutor] = set()  # registered by the executors
        self.destroyed = False  # participant deleted (shutdown() done), not just requested
        self.entity_generation = 0  # bumped whenever a node's subscriptions/timers change (executors re-sync)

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
        self.destroyed = True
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
                    reader_gid_seq=[_gid(s._reader) for s in node._rt_subs],
                    writer_gid_seq=[_gid(p._writer) for p in node._rt_pubs])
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
    global _context
    ctx = _context
    _context = None
    if ctx is not None:
        ctx.destroy()
    if threading.current_thread() is threading.main_thread():
        for sig, handler in list(_previous_handlers.items()):
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        _previous_handlers.clear()


try_shutdown = shutdown

