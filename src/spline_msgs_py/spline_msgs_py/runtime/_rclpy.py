"""Thin pass-through to real ``rclpy`` with the few additions the stack's API has.

Used when ``rclpy`` is importable (or ``SPLINE_STACK_BACKEND=rclpy``).  Additions over
rclpy, so node code is identical on both backends:

* ``Node(name, namespace)`` accepts the namespace positionally;
* ``create_publisher``/``create_subscription`` take a :class:`~spline_msgs_py.topics.QosProfile`
  (or None = the TopicSpec's / ROS default) and enforce the TopicSpec table;
* ``declare_parameter(name, value, description, read_only)`` builds the descriptor, accepts an
  integer override for a float parameter, and raises the runtime's ``ParameterError`` subclasses;
* ``check_parameter_overrides()`` fails on ``-p``/params-file values for undeclared parameters;
* timers get ``missed`` (skipped periods, counted from the steady clock in the callback);
* publishers get ``wait_for_subscriptions``; ``Node.wait_for_endpoints`` polls the graph
  (rclpy has no graph-event API in Python);
* ``spin``/``spin_once`` return (instead of raising) on SIGINT/SIGTERM or external shutdown.

Not testable on the dev machines (rclpy cannot be installed there); exercised on ROS 2 hosts.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

import rclpy  # noqa: F401  (import error here means: no ROS 2 environment)
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult  # noqa: F401
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node as _RclpyNode
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from spline_msgs_py import msg as _msg
from spline_msgs_py.topics import DEFAULT, TOPICS, QosProfile

from .errors import ParameterRejected, ParameterTypeError, TopicMismatch, UnknownParameter

try:  # Humble+
    from rclpy.executors import ExternalShutdownException
except ImportError:  # pragma: no cover
    class ExternalShutdownException(Exception):  # type: ignore[no-redef]
        pass

try:
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
except ImportError:  # pragma: no cover
    InvalidParameterTypeException = InvalidParameterValueException = ValueError  # type: ignore

__all__ = ["Node", "init", "ok", "shutdown", "try_shutdown", "spin", "spin_once", "spin_until",
           "SingleThreadedExecutor", "Parameter", "SetParametersResult", "rclpy_qos", "get_global_executor"]

ParameterType = Parameter.Type


def rclpy_qos(profile: QosProfile) -> QoSProfile:
    """rclpy QoSProfile for a backend-neutral :class:`QosProfile`."""
    return QoSProfile(
        reliability=(ReliabilityPolicy.RELIABLE if profile.reliability == "reliable"
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if profile.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE),
        history=HistoryPolicy.KEEP_LAST if profile.history == "keep_last" else HistoryPolicy.KEEP_ALL,
        depth=profile.depth,
    )


def init(args: Sequence[str] | None = None, **kw: Any) -> None:
    rclpy.init(args=args, **kw)


def ok(context: Any = None) -> bool:
    return rclpy.ok(context=context)


def shutdown(context: Any = None) -> None:
    rclpy.try_shutdown(context=context)


try_shutdown = shutdown


def get_global_executor() -> Any:
    return rclpy.get_global_executor()


def _checked_once(node: Any) -> None:
    if isinstance(node, Node) and not node._spline_overrides_checked:
        node.check_parameter_overrides()


def spin(node: Any, executor: Any = None) -> None:
    _checked_once(node)
    try:
        rclpy.spin(node, executor=executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def spin_once(node: Any, *, executor: Any = None, timeout_sec: float | None = None) -> None:
    _checked_once(node)
    try:
        rclpy.spin_once(node, executor=executor, timeout_sec=timeout_sec)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def spin_until(node: Any, predicate: Callable[[], bool], timeout_sec: float | None = None,
               executor: Any = None) -> bool:
    end = None if timeout_sec is None else time.monotonic() + timeout_sec
    while rclpy.ok():
        if predicate():
            return True
        remaining = None if end is None else end - time.monotonic()
        if remaining is not None and remaining <= 0:
            return False
        spin_once(node, executor=executor, timeout_sec=remaining)
    return predicate()


def _poll(predicate: Callable[[], bool], timeout_sec: float | None) -> bool:
    end = None if timeout_sec is None else time.monotonic() + timeout_sec
    while not predicate():
        if end is not None and time.monotonic() >= end:
            return False
        time.sleep(0.01)
    return True


class Node(_RclpyNode):
    """``rclpy.node.Node`` with the stack's additions (see the module docstring)."""

    def __init__(self, node_name: str, namespace: str | None = "", **kw: Any) -> None:
        super().__init__(node_name, namespace=namespace or None, **kw)
        self._spline_overrides_checked = False

    def _spline_profile(self, msg_type: type, topic: str, qos: Any) -> Any:
        if qos is not None and not isinstance(qos, (QosProfile, int)):
            return qos  # an rclpy QoSProfile: the caller knows what it does
        profile = QosProfile(depth=qos) if isinstance(qos, int) else qos
        resolved = self.resolve_topic_name(topic)
        spec = TOPICS.get(resolved) or (TOPICS.get("/" + topic) if not topic.startswith(("/", "~")) else None)
        if spec is not None:
            name = _msg.ros_type_name(msg_type)
            if name != spec.msg_type_name:
                raise TopicMismatch(f"topic {spec.name!r} carries {spec.msg_type_name}, not {name}")
            if profile is not None and (profile.reliability, profile.durability) != (
                    spec.qos.reliability, spec.qos.durability):  # history/depth may differ (local)
                raise TopicMismatch(f"topic {spec.name!r} must use QoS {spec.qos}, got {profile}")
            profile = profile or spec.qos
        return rclpy_qos(profile or DEFAULT)

    def create_publisher(self, msg_type: type, topic: str, qos_profile: Any = None, **kw: Any) -> Any:
        pub = super().create_publisher(msg_type, topic, self._spline_profile(msg_type, topic, qos_profile), **kw)
        pub.wait_for_subscriptions = (  # type: ignore[attr-defined]
            lambda count=1, timeout_sec=None: _poll(lambda: pub.get_subscription_count() >= count, timeout_sec))
        return pub

    def create_subscription(self, msg_type: type, topic: str, callback: Callable[[Any], Any],
                            qos_profile: Any = None, *, raw: bool = False, **kw: Any) -> Any:
        sub = super().create_subscription(msg_type, topic, callback,
                                          self._spline_profile(msg_type, topic, qos_profile), raw=raw, **kw)
        if not hasattr(sub, "get_publisher_count"):
            sub.get_publisher_count = lambda: self.count_publishers(sub.topic_name)  # type: ignore[attr-defined]
        sub.wait_for_publishers = (  # type: ignore[attr-defined]
            lambda count=1, timeout_sec=None: _poll(lambda: sub.get_publisher_count() >= count, timeout_sec))
        return sub

    def create_timer(self, timer_period_sec: float, callback: Callable[[], Any], callback_group: Any = None,
                     clock: Any = None) -> Any:
        period_ns = int(round(timer_period_sec * 1e9))
        state = {"start": time.monotonic_ns(), "k": 1}
        holder: dict[str, Any] = {}

        def counted() -> Any:
            k_now = (time.monotonic_ns() - state["start"]) // period_ns
            if k_now > state["k"]:
                holder["timer"].missed += k_now - state["k"]
                state["k"] = k_now
            state["k"] += 1
            return callback()

        timer = super().create_timer(timer_period_sec, counted, callback_group, clock)
        timer.missed = 0
        holder["timer"] = timer
        return timer

    def declare_parameter(self, name: str, value: Any = None, description: str = "", read_only: bool = False,
                          *, descriptor: Any = None, ignore_override: bool = False) -> Any:
        descriptor = descriptor or ParameterDescriptor(description=description, read_only=read_only)
        overrides = getattr(self, "_parameter_overrides", {})
        given = overrides.get(name)
        if isinstance(value, float) and given is not None and given.type_ == Parameter.Type.INTEGER:
            overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(given.value))
        try:
            return super().declare_parameter(name, value, descriptor, ignore_override)
        except InvalidParameterTypeException as exc:
            raise ParameterTypeError(self.get_fully_qualified_name(), name, type(value).__name__,
                                     getattr(given, "value", None), "--ros-args") from exc
        except InvalidParameterValueException as exc:
            raise ParameterRejected(self.get_fully_qualified_name(), name, getattr(given, "value", value),
                                    str(exc), "--ros-args") from exc

    def check_parameter_overrides(self) -> None:
        self._spline_overrides_checked = True
        overrides = getattr(self, "_parameter_overrides", {})
        unknown = [n for n in overrides
                   if not self.has_parameter(n) and n != "use_sim_time" and not n.startswith("qos_overrides.")]
        if unknown:
            declared = [n for n in self._parameters] if hasattr(self, "_parameters") else []
            raise UnknownParameter(self.get_fully_qualified_name(), unknown, ["--ros-args"] * len(unknown), declared)

    def wait_for_endpoints(self, topic: str, *, publishers: int = 0, subscribers: int = 0,
                           timeout_sec: float | None = None) -> bool:
        return _poll(lambda: (self.count_publishers(topic) >= publishers
                              and self.count_subscribers(topic) >= subscribers), timeout_sec)
