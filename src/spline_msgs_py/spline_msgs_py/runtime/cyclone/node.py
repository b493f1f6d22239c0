"""``Node`` of the Cyclone adapter: names, publishers, subscriptions, timers, graph queries."""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

from spline_msgs_py import msg as _msg
from spline_msgs_py.qos import QosProfile
from spline_msgs_py.topics import CLOCK_READER, CLOCK_TOPIC, DEFAULT, TOPICS

from .. import _log
from ..arguments import ParamEntry, overrides_for_node, parse_ros_args
from ..errors import TopicMismatch
from ..parameters import Parameter, SetParametersResult
from .context import Context, _require_context
from .entities import Publisher, Subscription, Timer
from .graph import TopicEndpointInfo
from .node_parameters import ParametersMixin

__all__ = ["Node"]

_NODE_NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_")


def _as_profile(qos: Any) -> QosProfile | None:
    if qos is None or isinstance(qos, QosProfile):
        return qos
    if isinstance(qos, int) and not isinstance(qos, bool):
        return QosProfile(depth=qos)
    raise TypeError(f"qos_profile must be a spline_msgs_py.qos.QosProfile, an int depth or None, got {qos!r}")


# ============================================================================ node
class Node(ParametersMixin):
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
        self._rt_ctx = ctx
        local = parse_ros_args(cli_args) if cli_args else None
        name = (local and local.node_name) or ctx.ros_args.node_name or node_name
        ns = (local and local.namespace) or ctx.ros_args.namespace or namespace or ""
        if not name or name[0].isdigit() or not set(name) <= _NODE_NAME_CHARS:
            raise ValueError(f"node_name {name!r} must match [A-Za-z_][A-Za-z0-9_]*")
        segments = ns.strip("/").split("/") if ns.strip("/") else []
        if any(not s or s[0].isdigit() or not set(s) <= _NODE_NAME_CHARS for s in segments):
            raise ValueError(f"namespace {ns!r} is not a valid ROS namespace ('' or '/ns[/sub]')")
        ns = "/" + "/".join(segments)
        self._rt_name = name
        self._rt_namespace = ns
        self._rt_fqn = (ns.rstrip("/") + "/" + name)
        self._rt_remaps = dict(ctx.ros_args.remaps)
        if local:
            self._rt_remaps.update(local.remaps)
        self._rt_overrides: dict[str, ParamEntry] = overrides_for_node(ctx.ros_args, self._rt_fqn)
        if local:
            self._rt_overrides.update(overrides_for_node(local, self._rt_fqn))
        for p in parameter_overrides or ():
            self._rt_overrides[p.name] = ParamEntry(p.name, p.value, "parameter_overrides", strict=True)
        self._rt_params: dict[str, Parameter] = {}
        self._rt_descriptors: dict[str, tuple[Any, str, bool]] = {}
        self._rt_on_set: list[Callable[[list[Parameter]], SetParametersResult]] = []
        self._rt_pubs: list[Publisher] = []
        self._rt_subs: list[Subscription] = []
        self._rt_timers: list[Timer] = []
        self._rt_generation = 0
        self._rt_overrides_checked = False
        self._rt_destroyed = False
        self._rt_logger = _log.Logger(self._rt_fqn.lstrip("/").replace("/", "."))
        self._rt_clock = _log.Clock()
        ctx.nodes.append(self)
        use_sim_time = self.declare_parameter("use_sim_time", False, "follow /clock instead of the system clock")
        if use_sim_time.value:
            # as rclpy's TimeSource: best-effort, keep-last 1 (hears `ros2 bag play --clock` too);
            # time is 0 until the first /clock sample
            self._rt_clock._sim_ns = 0
            self.create_subscription(CLOCK_TOPIC.msg_type, CLOCK_TOPIC.name, self._on_clock, CLOCK_READER)
        ctx.publish_graph()

    # -- identity
    def get_name(self) -> str:
        return self._rt_name

    def get_namespace(self) -> str:
        return self._rt_namespace

    def get_fully_qualified_name(self) -> str:
        return self._rt_fqn

    @property
    def context(self) -> Context:
        return self._rt_ctx

    def get_logger(self) -> _log.Logger:
        return self._rt_logger

    def get_clock(self) -> _log.Clock:
        return self._rt_clock

    def _on_clock(self, msg: Any) -> None:
        self._rt_clock._sim_ns = msg.clock.sec * 10**9 + msg.clock.nanosec

    # -- names
    def resolve_topic_name(self, topic: str, *, only_expand: bool = False) -> str:
        """Expand ``topic`` (relative, ``~/``-private or absolute) and apply ``-r`` remaps."""
        if not topic:
            raise ValueError("topic name must not be empty")
        if topic.startswith("~"):
            name = self._rt_fqn + topic[1:]
        elif topic.startswith("/"):
            name = topic
        else:
            name = self._rt_namespace.rstrip("/") + "/" + topic
        if "//" in name or name.endswith("/") or not all(
                seg and (set(seg) <= _NODE_NAME_CHARS) and not seg[0].isdigit() for seg in name[1:].split("/")):
            raise ValueError(f"topic name {topic!r} (expanded {name!r}) is not a valid ROS name")
        if only_expand:
            return name
        for src, dst in self._rt_remaps.items():
            if src == topic or self.resolve_topic_name(src, only_expand=True) == name:
                return self.resolve_topic_name(dst, only_expand=True)
        return name

    def _profile_for(self, msg_type: type, topic: str, resolved: str, qos: Any, endpoint: str) -> QosProfile:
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
        if profile is not None and not spec.accepts(profile, endpoint):
            # reliability and durability decide whether endpoints match; history/depth are local
            # (a recorder may keep a deeper reader history), so only those two must agree
            # (a best-effort reader where the spec allows it: /clock)
            extra = " or a best-effort reader" if spec.best_effort_readers and endpoint == "subscription" else ""
            raise TopicMismatch(f"topic {spec.name!r} must use QoS {spec.qos}{extra} (spline_msgs_py.topics), "
                                f"got {profile}")
        return profile if profile is not None else spec.qos

    # -- entities
    def create_publisher(self, msg_type: type, topic: str, qos_profile: Any = None, **_kw: Any) -> Publisher:
        """Publisher on ``topic``; ``qos_profile`` None = the topic's TopicSpec QoS or ROS 2 default.

        Raises
        ------
        TopicMismatch
            If ``topic`` is in :data:`spline_msgs_py.topics.TOPICS` with another type or QoS.
        """
        resolved = self.resolve_topic_name(topic)
        profile = self._profile_for(msg_type, topic, resolved, qos_profile, "publisher")
        pub = Publisher(self, msg_type, resolved, profile)
        self._rt_pubs.append(pub)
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
                           self._profile_for(msg_type, topic, resolved, qos_profile, "subscription"), raw)
        self._rt_subs.append(sub)
        self._changed()
        return sub

    def create_timer(self, timer_period_sec: float, callback: Callable[[], Any], callback_group: Any = None,
                     clock: Any = None) -> Timer:
        """Drift-free steady-clock timer (see :class:`Timer`)."""
        timer = Timer(self, timer_period_sec, callback)
        self._rt_timers.append(timer)
        self._changed()
        return timer

    def destroy_publisher(self, pub: Publisher) -> bool:
        return self._destroy_entity(self._rt_pubs, pub, pub._delete)

    def destroy_subscription(self, sub: Subscription) -> bool:
        return self._destroy_entity(self._rt_subs, sub, sub._delete)

    def destroy_timer(self, timer: Timer) -> bool:
        return self._destroy_entity(self._rt_timers, timer, timer.cancel)

    def _destroy_entity(self, entities: list[Any], entity: Any, release: Callable[[], None]) -> bool:
        """Take ``entity`` off the node (False if it is not one of its ``entities``), then
        ``release`` it.  Executors and ``ros_discovery_info`` drop it first, as rmw does: an
        executor detaches a subscription's read condition before the reader is deleted."""
        if entity not in entities:
            return False
        entities.remove(entity)
        self._changed()
        release()
        return True

    @property
    def publishers(self) -> list[Publisher]:
        return list(self._rt_pubs)

    @property
    def subscriptions(self) -> list[Subscription]:
        return list(self._rt_subs)

    @property
    def timers(self) -> list[Timer]:
        return list(self._rt_timers)

    def _changed(self) -> None:
        self._rt_generation += 1
        self._rt_ctx.entity_generation += 1
        for executor in list(self._rt_ctx.executors):
            executor._detach_stale()
        self._rt_ctx.publish_graph()
        self._rt_ctx.wake()

    def destroy_node(self) -> bool:
        """Delete the node's publishers, subscriptions and timers."""
        if self._rt_destroyed:
            return False
        self._rt_destroyed = True
        for timer in list(self._rt_timers):
            timer.cancel()
        self._rt_timers.clear()
        subs, pubs = list(self._rt_subs), list(self._rt_pubs)
        self._rt_subs.clear()
        self._rt_pubs.clear()
        self._rt_generation += 1
        self._rt_ctx.entity_generation += 1
        for executor in list(self._rt_ctx.executors):
            executor._detach_stale()
            executor.remove_node(self)
        for sub in subs:
            sub._delete()
        for pub in pubs:
            pub._delete()
        if self in self._rt_ctx.nodes:
            self._rt_ctx.nodes.remove(self)
        self._rt_ctx.publish_graph()
        return True

    # -- graph
    def count_publishers(self, topic: str) -> int:
        """Publishers on ``topic`` in the whole domain (any process), as ``rclpy``."""
        name = "rt" + self.resolve_topic_name(topic)
        return sum(1 for e in self._rt_ctx.endpoints("pub") if e.topic_name == name)

    def count_subscribers(self, topic: str) -> int:
        """Subscriptions on ``topic`` in the whole domain (any process), as ``rclpy``."""
        name = "rt" + self.resolve_topic_name(topic)
        return sum(1 for e in self._rt_ctx.endpoints("sub") if e.topic_name == name)

    def wait_for_endpoints(self, topic: str, *, publishers: int = 0, subscribers: int = 0,
                           timeout_sec: float | None = None) -> bool:
        """Block until ``topic`` has at least that many publishers and subscribers (discovery events)."""
        def satisfied() -> bool:
            return ((publishers <= 0 or self.count_publishers(topic) >= publishers)
                    and (subscribers <= 0 or self.count_subscribers(topic) >= subscribers))
        return self._rt_ctx.wait_for_graph(satisfied, timeout_sec)

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        """``[(name, namespace), ...]`` of every node in the domain, this process's included.

        Other processes' nodes are known from their ``ros_discovery_info`` samples (rmw's
        nodes and the adapter's alike), as ``rclpy`` knows them.
        """
        return self._rt_ctx.node_names_and_namespaces()

    def get_node_names(self) -> list[str]:
        """Names of every node in the domain (see :meth:`get_node_names_and_namespaces`)."""
        return [name for name, _ in self.get_node_names_and_namespaces()]

    def wait_for_node(self, fully_qualified_node_name: str, timeout: float | None = None) -> bool:
        """Block until a node ``/ns/name`` is in the graph (re-checked on discovery events); False on timeout."""
        fqn = "/" + fully_qualified_node_name.lstrip("/")

        def present() -> bool:
            return any((ns.rstrip("/") + "/" + name) == fqn for name, ns in self.get_node_names_and_namespaces())
        return self._rt_ctx.wait_for_graph(present, timeout)

    def wait_for_graph(self, predicate: Callable[[], bool], timeout_sec: float | None = None) -> bool:
        """Block until ``predicate()`` holds, re-evaluated on every discovery event; False on timeout/shutdown."""
        return self._rt_ctx.wait_for_graph(predicate, timeout_sec)

    def get_publishers_info_by_topic(self, topic_name: str, no_mangle: bool = False) -> list[TopicEndpointInfo]:
        """Every writer on ``topic_name`` in the domain, with node, type, type hash, GUID and QoS."""
        return self._endpoint_infos(topic_name, no_mangle, "pub")

    def get_subscriptions_info_by_topic(self, topic_name: str, no_mangle: bool = False) -> list[TopicEndpointInfo]:
        """Every reader on ``topic_name`` in the domain, with node, type, type hash, GUID and QoS."""
        return self._endpoint_infos(topic_name, no_mangle, "sub")

    def _endpoint_infos(self, topic_name: str, no_mangle: bool, kind: str) -> list[TopicEndpointInfo]:
        name = topic_name if no_mangle else "rt" + self.resolve_topic_name(topic_name)
        owners = self._rt_ctx.endpoint_owners()
        endpoint_type = "PUBLISHER" if kind == "pub" else "SUBSCRIPTION"
        return [TopicEndpointInfo.from_builtin(e, endpoint_type, owners)
                for e in self._rt_ctx.endpoints(kind) if e.topic_name == name]

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        """``[(topic, [type, ...]), ...]`` of ROS topics in the domain (from ``rt/`` DDS topics)."""
        found: dict[str, set[str]] = {}
        for kind in ("pub", "sub"):
            for e in self._rt_ctx.endpoints(kind):
                if e.topic_name.startswith("rt/"):
                    try:
                        t = _msg.ros_type_name_from_dds(e.type_name)
                    except KeyError:
                        t = e.type_name
                    found.setdefault(e.topic_name[2:], set()).add(t)
        return sorted((k, sorted(v)) for k, v in found.items())

