"""Thin layer over real ``rclpy`` with the few additions the stack's API has.

The default backend wherever ``rclpy`` is importable (``SPLINE_STACK_BACKEND=cyclone`` selects
the adapter instead). Additions over rclpy, so node code is identical on both backends:

* ``Node(name, namespace)`` accepts the namespace positionally;
* ``create_publisher``/``create_subscription`` take a :class:`~spline_msgs_py.qos.QosProfile`
  (or None = the TopicSpec's / ROS default) and enforce the TopicSpec table;
* ``declare_parameter(name, value, description, read_only)`` builds the descriptor, accepts an
  integer override for a float parameter, and raises the runtime's ``ParameterError`` subclasses;
* ``check_parameter_overrides()`` fails on ``-p``/params-file values for undeclared parameters;
* timers get ``missed`` (skipped periods, counted from the steady clock in the callback);
* publishers get ``wait_for_subscriptions``; ``Node.wait_for_endpoints`` polls the graph
  (rclpy has no graph-event API in Python);
* ``spin``/``spin_once`` return (instead of raising) on SIGINT/SIGTERM or external shutdown.

Lifecycle
---------
:func:`init` starts rclpy *without* its signal handlers (``SignalHandlerOptions.NO``): rclpy's
handlers shut the context down inside the signal, so a node could no longer publish its final
diagnostics from ``destroy_node``. Ours only set a flag and wake the executor, so ``spin``
returns, ``destroy_node`` publishes with the context still valid, and :func:`shutdown` ends it.
A second SIGINT raises ``KeyboardInterrupt`` (a hung callback can still be left). ``shutdown``
called from inside a callback (the plant at the end of its run) only requests the stop.

Executor
--------
``rclpy.experimental.events_executor.EventsExecutor`` where rclpy provides it (Jazzy and later):
it dispatches from C++ and costs about 40 % of the CPU of ``SingleThreadedExecutor`` for the
same 1 kHz loop. ``SPLINE_STACK_EXECUTOR=single`` selects ``SingleThreadedExecutor``.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any, Callable, Sequence

import rclpy  # noqa: F401  (import error here means: no ROS 2 environment)
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult  # noqa: F401
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node as _RclpyNode
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from spline_msgs_py import msg as _msg
from spline_msgs_py.qos import QosProfile
from spline_msgs_py.topics import DEFAULT, TOPICS

from .dds_config import ensure_ros_discovery_range
from .errors import ParameterRejected, ParameterTypeError, TopicMismatch, UnknownParameter

try:
    from rclpy.experimental.events_executor import EventsExecutor
except ImportError:  # pragma: no cover - rclpy before Jazzy
    EventsExecutor = None  # type: ignore[assignment,misc]

from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

__all__ = ["Node", "init", "ok", "shutdown", "try_shutdown", "request_shutdown", "spin", "spin_once",
           "spin_until", "SingleThreadedExecutor", "Parameter", "SetParametersResult", "rclpy_qos",
           "get_global_executor", "executor_kind", "EXECUTOR_ENV"]

ParameterType = Parameter.Type

#: Environment variable choosing the executor: ``events`` (default where available) or ``single``.
EXECUTOR_ENV = "SPLINE_STACK_EXECUTOR"
_EXECUTORS = ("events", "single")
_SPIN_SLICE_S = 0.1  # longest wait inside spin(): a stop request is seen within this


def executor_kind() -> str:
    """``"events"`` or ``"single"``: the executor :func:`spin` uses in this process.

    Raises
    ------
    ValueError
        If ``SPLINE_STACK_EXECUTOR`` names another executor.
    """
    wanted = os.environ.get(EXECUTOR_ENV, "").strip().lower() or "events"
    if wanted not in _EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={wanted!r}: expected one of {_EXECUTORS}")
    return "events" if wanted == "events" and EventsExecutor is not None else "single"


def rclpy_qos(profile: QosProfile) -> QoSProfile:
    """rclpy QoSProfile for a backend-neutral :class:`QosProfile`.

    Raises
    ------
    ValueError
        If ``profile`` is not a concrete endpoint profile (:meth:`QosProfile.check_endpoint`).
    """
    profile.check_endpoint()
    return QoSProfile(
        reliability=(ReliabilityPolicy.RELIABLE if profile.reliability == "reliable"
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if profile.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE),
        history=HistoryPolicy.KEEP_LAST if profile.history == "keep_last" else HistoryPolicy.KEEP_ALL,
        depth=profile.depth,
    )


class _State:
    """Process-wide lifecycle state of this backend."""

    stop = False
    signals = 0
    spinning = 0
    executor: Any = None
    previous_handlers: dict[int, Any] = {}


def _wake() -> None:
    ex = _State.executor
    if ex is not None:
        try:
            ex.wake()
        except Exception:  # noqa: BLE001 - executor already shut down
            pass


def request_shutdown() -> None:
    """Make :func:`ok` false and wake the executor; :func:`spin` returns (signal- and thread-safe)."""
    _State.stop = True
    _wake()


def _on_signal(signum: int, frame: Any) -> None:
    _State.signals += 1
    if _State.signals > 1 and signum == signal.SIGINT:
        raise KeyboardInterrupt
    request_shutdown()


def init(args: Sequence[str] | None = None, **kw: Any) -> None:
    """``rclpy.init`` without rclpy's signal handlers; ours make ``spin`` return (see module docs)."""
    ensure_ros_discovery_range()
    kw.setdefault("signal_handler_options", SignalHandlerOptions.NO)
    rclpy.init(args=args, **kw)
    _State.stop = False
    _State.signals = 0
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            _State.previous_handlers[sig] = signal.signal(sig, _on_signal)


def ok(context: Any = None) -> bool:
    return not _State.stop and rclpy.ok(context=context)


def shutdown(context: Any = None) -> None:
    """End the run. Inside a callback (while spinning) this only requests the stop; otherwise it
    shuts the executor and the rclpy context down and restores the signal handlers. Idempotent."""
    if _State.spinning:
        request_shutdown()
        return
    _State.stop = True
    ex, _State.executor = _State.executor, None
    if ex is not None:
        try:
            ex.shutdown()
        except Exception:  # noqa: BLE001 - context already gone
            pass
    rclpy.try_shutdown(context=context)
    if threading.current_thread() is threading.main_thread():
        for sig, handler in list(_State.previous_handlers.items()):
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        _State.previous_handlers.clear()


try_shutdown = shutdown


def get_global_executor() -> Any:
    """The process's executor (an ``EventsExecutor`` or ``SingleThreadedExecutor``)."""
    if _State.executor is None:
        _State.executor = EventsExecutor() if executor_kind() == "events" else SingleThreadedExecutor()
    return _State.executor


def _checked_once(node: Any) -> None:
    if isinstance(node, Node) and not node._spline_overrides_checked:
        node.check_parameter_overrides()


def _attach(node: Any, executor: Any) -> Any:
    ex = executor or get_global_executor()
    if node is not None and node not in ex.get_nodes():
        ex.add_node(node)
    return ex


def spin(node: Any, executor: Any = None) -> None:
    """Run callbacks until SIGINT/SIGTERM, :func:`shutdown` or :func:`request_shutdown`."""
    _checked_once(node)
    ex = _attach(node, executor)
    _State.spinning += 1
    try:
        while ok():
            ex.spin_once(timeout_sec=_SPIN_SLICE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        _State.spinning -= 1


def spin_once(node: Any, *, executor: Any = None, timeout_sec: float | None = None) -> None:
    _checked_once(node)
    ex = _attach(node, executor)
    _State.spinning += 1
    try:
        ex.spin_once(timeout_sec=_SPIN_SLICE_S if timeout_sec is None else timeout_sec)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        _State.spinning -= 1


def spin_until(node: Any, predicate: Callable[[], bool], timeout_sec: float | None = None,
               executor: Any = None) -> bool:
    end = None if timeout_sec is None else time.monotonic() + timeout_sec
    while ok():
        if predicate():
            return True
        remaining = None if end is None else end - time.monotonic()
        if remaining is not None and remaining <= 0:
            return False
        spin_once(node, executor=executor,
                  timeout_sec=_SPIN_SLICE_S if remaining is None else min(remaining, _SPIN_SLICE_S))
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

    def _spline_profile(self, msg_type: type, topic: str, qos: Any, endpoint: str = "publisher") -> Any:
        if qos is not None and not isinstance(qos, (QosProfile, int)):
            return qos  # an rclpy QoSProfile: the caller knows what it does
        profile = QosProfile(depth=qos) if isinstance(qos, int) else qos
        resolved = self.resolve_topic_name(topic)
        spec = TOPICS.get(resolved) or (TOPICS.get("/" + topic) if not topic.startswith(("/", "~")) else None)
        if spec is not None:
            name = _msg.ros_type_name(msg_type)
            if name != spec.msg_type_name:
                raise TopicMismatch(f"topic {spec.name!r} carries {spec.msg_type_name}, not {name}")
            if profile is not None and not spec.accepts(profile, endpoint):  # history/depth are local
                raise TopicMismatch(f"topic {spec.name!r} must use QoS {spec.qos}, got {profile}")
            profile = profile or spec.qos
        return rclpy_qos(profile or DEFAULT)

    def create_publisher(self, msg_type: type, topic: str, qos_profile: Any = None, **kw: Any) -> Any:
        pub = super().create_publisher(msg_type, topic, self._spline_profile(msg_type, topic, qos_profile), **kw)
        pub.wait_for_subscriptions = (  # type: ignore[attr-defined]
            lambda count=1, timeout_sec=None: _poll(lambda: pub.get_subscription_count() >= count, timeout_sec))
        pub.flush = (  # type: ignore[attr-defined]
            lambda timeout_sec=1.0: pub.wait_for_all_acked(Duration(nanoseconds=int(timeout_sec * 1e9))))
        return pub

    def destroy_node(self) -> None:
        ex = _State.executor
        if ex is not None:
            try:
                if self in ex.get_nodes():
                    ex.remove_node(self)
            except Exception:  # noqa: BLE001 - executor already shut down
                pass
        super().destroy_node()

    def create_subscription(self, msg_type: type, topic: str, callback: Callable[[Any], Any],
                            qos_profile: Any = None, *, raw: bool = False, **kw: Any) -> Any:
        sub = super().create_subscription(msg_type, topic, callback,
                                          self._spline_profile(msg_type, topic, qos_profile, "subscription"),
                                          raw=raw, **kw)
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
        rcl_reset = timer.reset

        def reset() -> None:  # the next call is one period from now: count from here
            rcl_reset()
            state["start"], state["k"] = time.monotonic_ns(), 1

        timer.reset = reset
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
