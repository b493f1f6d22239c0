"""Process context of the Cyclone adapter: arguments, the DomainParticipant, shutdown, graph.

One ``DomainParticipant`` per process, as rmw does.  ``init()`` installs SIGINT/SIGTERM
handlers that only set a flag and trigger a guard condition; executors wake on it.  The
context also keeps this process's view of the ROS 2 graph: it publishes its nodes on
``ros_discovery_info`` and reads the other participants' samples (see :mod:`.graph`).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Protocol, Sequence

from cyclonedds.builtin import (
    BuiltinDataReader, BuiltinTopicDcpsParticipant, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription,
)
from cyclonedds.core import (
    DDSException, Entity, GuardCondition, InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState,
    WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from spline_msgs_py.msg.type_hashes import type_hash_user_data
from spline_msgs_py.qos import QosProfile

from .. import _log
from ..arguments import RosArgs, parse_ros_args
from ..dds_config import domain_id as _domain_id
from ..dds_config import ensure_dds_config
from ..errors import NotInitialized, SplineRuntimeError, TopicMismatch
from ._dds import ANY_SAMPLE, MAX_WAIT_NS, cyclone_qos, delete_entity
from .graph import DISCOVERY_QOS, DiscoveryLayout, discovery_layout, discovery_topic

__all__ = ["Context", "ContextNode", "ContextExecutor", "init", "ok", "shutdown", "try_shutdown",
           "get_default_context"]


# ============================================================================ what the context holds
# Nodes and executors register themselves with the context; these protocols say what of them
# the context and its other users rely on, so this module needs neither .node nor .executor.
class ContextNode(Protocol):
    """What the context uses of its nodes (:class:`.node.Node` is one)."""

    _rt_subs: list[Any]  # subscriptions: their ``_reader`` is announced on ros_discovery_info
    _rt_pubs: list[Any]  # publishers: their ``_writer`` likewise

    def get_name(self) -> str: ...

    def get_namespace(self) -> str: ...

    def destroy_node(self) -> bool: ...


class ContextExecutor(Protocol):
    """What a node uses of the executors registered with its context
    (:class:`.executor.SingleThreadedExecutor` is one)."""

    def _detach_stale(self) -> None: ...

    def remove_node(self, node: Any) -> None: ...


# ============================================================================ helpers
class _BuiltinReaders:
    """Readers of the DDS builtin topics (participants, publications, subscriptions) and their conditions."""

    def __init__(self, participant: DomainParticipant) -> None:
        alive = SampleState.Any | ViewState.Any | InstanceState.Alive
        unread = SampleState.NotRead | ViewState.Any | InstanceState.Any
        gone = SampleState.Any | ViewState.Any | InstanceState.NotAliveDisposed | InstanceState.NotAliveNoWriters
        self.pubs = BuiltinDataReader(participant, BuiltinTopicDcpsPublication)
        self.subs = BuiltinDataReader(participant, BuiltinTopicDcpsSubscription)
        self.participants = BuiltinDataReader(participant, BuiltinTopicDcpsParticipant)
        self.alive_pubs, self.unread_pubs = ReadCondition(self.pubs, alive), ReadCondition(self.pubs, unread)
        self.alive_subs, self.unread_subs = ReadCondition(self.subs, alive), ReadCondition(self.subs, unread)
        self.alive_participants = ReadCondition(self.participants, alive)
        self.unread_participants = ReadCondition(self.participants, unread)
        self.gone_participants = ReadCondition(self.participants, gone)

    def unread_pairs(self) -> list[tuple[Any, Any]]:
        """(reader, its not-read condition) of each builtin reader."""
        return [(self.pubs, self.unread_pubs), (self.subs, self.unread_subs),
                (self.participants, self.unread_participants)]


def _create_participant(domain: int, attempts: int = 5) -> DomainParticipant:
    """The process's participant. Creation is retried a few times: with ``ParticipantIndex=auto``
    Cyclone claims the RTPS unicast port pair of the first free index, and another vendor's
    participant starting in the same instant (Fast DDS takes the same ports) can win one of the
    pair between Cyclone's check and its bind; the next attempt takes the next index."""
    for attempt in range(attempts):
        try:
            return DomainParticipant(domain, qos=Qos(Policy.Userdata(data=b"enclave=/;")))
        except DDSException:
            if attempt == attempts - 1:
                raise
            time.sleep(0.05 * (attempt + 1))
    raise AssertionError("unreachable")


# ============================================================================ context
class Context:
    """Process-wide state: parsed arguments, the DomainParticipant, shutdown flag, nodes."""

    def __init__(self, args: Sequence[str] | None) -> None:
        self.ros_args: RosArgs = parse_ros_args(args)
        for logger_name, level in self.ros_args.log_levels.items():
            _log.set_default_level(level, logger_name)
        self.dds_config = ensure_dds_config()
        self.domain_id = _domain_id()
        self.layout: DiscoveryLayout = discovery_layout()
        self.participant = _create_participant(self.domain_id)
        self.guard = GuardCondition(self.participant)
        self.nodes: list[ContextNode] = []
        self._topics: dict[str, Topic] = {}
        self._shutdown_requested = False
        self._lock = threading.RLock()
        self._discovery_writer: DataWriter | None = None
        # the other participants' ros_discovery_info: read from the start (a reader history
        # deep enough for the samples between two graph queries; every query takes them all)
        self._discovery_topic = discovery_topic(self.participant, self.layout)
        reader_qos = cyclone_qos(QosProfile("reliable", "transient_local", "keep_last", 1000),
                                 user_data=type_hash_user_data(self.layout.type_hash))
        self._discovery_reader = DataReader(self.participant, self._discovery_topic,
                                            qos=reader_qos + Qos(Policy.IgnoreLocal.Participant))
        self._discovery_cond = ReadCondition(self._discovery_reader, ANY_SAMPLE)
        self._peers: dict[bytes, list[Any]] = {}  # participant GUID -> its NodeEntitiesInfo list
        self._builtin: _BuiltinReaders | None = None
        self._signals = 0
        self.executors: set[ContextExecutor] = set()  # registered by the executors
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
        delete_entity(self._discovery_writer)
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
        delete_entity(self.participant)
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
            layout = self.layout
            if self._discovery_writer is None:
                qos = cyclone_qos(DISCOVERY_QOS, user_data=type_hash_user_data(layout.type_hash))
                self._discovery_writer = DataWriter(self.participant, self._discovery_topic, qos=qos)
            infos = [
                layout.node_info(
                    node_namespace=node.get_namespace(), node_name=node.get_name(),
                    reader_gid_seq=[layout.make_gid(s._reader.guid.bytes) for s in node._rt_subs],
                    writer_gid_seq=[layout.make_gid(p._writer.guid.bytes) for p in node._rt_pubs])
                for node in self.nodes
            ]
            self._discovery_writer.write(layout.participant_info(gid=layout.make_gid(self.participant.guid.bytes),
                                                                 node_entities_info_seq=infos))

    def _take_discovery(self) -> None:
        """Fold the ``ros_discovery_info`` samples received since the last call into ``_peers``."""
        with self._lock:
            info_cls = self.layout.participant_info
            while True:
                samples = self._discovery_reader.take(N=256)
                for sample in samples:
                    if isinstance(sample, info_cls):
                        self._peers[bytes(sample.gid.data[:16])] = list(sample.node_entities_info_seq)
                if len(samples) < 256:
                    return

    def _peer_infos(self) -> list[tuple[bytes, list[Any]]]:
        """``(participant GUID, NodeEntitiesInfo list)`` of every other live participant."""
        self._take_discovery()
        alive = self.participant_guids()
        own = bytes(self.participant.guid.bytes)
        with self._lock:
            for gone in self._departed_guids():
                self._peers.pop(gone, None)
            return [(g, infos) for g, infos in self._peers.items() if g != own and g in alive]

    def node_names_and_namespaces(self) -> list[tuple[str, str]]:
        """``(name, namespace)`` of every node in the domain: this process's and those other
        participants announce on ``ros_discovery_info`` (in either layout's field names)."""
        own = [(n.get_name(), n.get_namespace()) for n in list(self.nodes)]
        return own + [(i.node_name, i.node_namespace) for _, infos in self._peer_infos() for i in infos]

    def endpoint_owners(self) -> dict[bytes, tuple[str, str]]:
        """DDS GUID (16 bytes) of every reader/writer a node is known to own -> (name, namespace)."""
        owners: dict[bytes, tuple[str, str]] = {}
        for _, infos in self._peer_infos():
            for i in infos:
                for g in (*i.reader_gid_seq, *i.writer_gid_seq):
                    owners[bytes(g.data[:16])] = (i.node_name, i.node_namespace)
        for node in list(self.nodes):
            key = (node.get_name(), node.get_namespace())
            for entity in (*[s._reader for s in node._rt_subs], *[p._writer for p in node._rt_pubs]):
                owners[bytes(entity.guid.bytes)] = key
        return owners

    # -- graph queries (builtin topics)
    def _graph(self) -> _BuiltinReaders:
        with self._lock:
            if self._builtin is None:
                self._builtin = _BuiltinReaders(self.participant)
            return self._builtin

    def _mark_graph_read(self) -> None:
        builtin = self._graph()
        with self._lock:
            for reader, unread in builtin.unread_pairs():
                reader.read(N=100000, condition=unread)
        self._take_discovery()

    def participant_guids(self) -> set[bytes]:
        """16-byte GUIDs of the live participants of the domain (this one included)."""
        b = self._graph()
        with self._lock:
            b.participants.read(N=100000, condition=b.unread_participants)
            return {bytes(p.key.bytes) for p in b.participants.read(N=100000, condition=b.alive_participants)}

    def _departed_guids(self) -> set[bytes]:
        """GUIDs of the participants that left since the last call (their builtin samples are taken)."""
        b = self._graph()
        with self._lock:
            return {bytes(p.key.bytes) for p in b.participants.take(N=100000, condition=b.gone_participants)}

    def endpoints(self, kind: str) -> list[Any]:
        """Alive DCPSPublication (``kind="pub"``) or DCPSSubscription samples of the whole domain."""
        b = self._graph()
        reader, alive, unread = ((b.pubs, b.alive_pubs, b.unread_pubs) if kind == "pub"
                                 else (b.subs, b.alive_subs, b.unread_subs))
        with self._lock:
            reader.read(N=100000, condition=unread)  # mark everything read: resets the unread condition
            return reader.read(N=100000, condition=alive)

    def wait_for_graph(self, predicate: Callable[[], bool], timeout_sec: float | None) -> bool:
        """Block until ``predicate()`` holds, re-evaluating it on every discovery event
        (DDS endpoints and participants, ``ros_discovery_info`` samples).

        Waits are sliced to 0.1 s, within which a shutdown (signal) ends the wait (False).  The
        context's guard condition is not waited on: wake-ups for executors would keep it
        triggered for a caller that does not spin.
        """
        b = self._graph()
        conditions = (b.unread_pubs, b.unread_subs, b.unread_participants, self._discovery_cond)
        ws = WaitSet(self.participant)
        for cond in conditions:
            ws.attach(cond)
        end = None if timeout_sec is None else time.monotonic_ns() + int(timeout_sec * 1e9)
        try:
            while self.ok():
                self._mark_graph_read()  # the conditions above fire again only on new events
                if predicate():
                    return True
                now = time.monotonic_ns()
                if end is not None and now >= end:
                    return False
                ws.wait(MAX_WAIT_NS if end is None else min(MAX_WAIT_NS, end - now))
            return False
        finally:
            for cond in conditions:
                try:
                    ws.detach(cond)
                except DDSException:
                    pass
            delete_entity(ws)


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

