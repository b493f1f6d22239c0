"""The one runtime API every node uses (nodes never import rclpy or cyclonedds).

Backend: real ``rclpy`` when importable (the default: ROS 2 Jazzy's wheels are in the project's
environment), else the project's Cyclone DDS adapter; ``SPLINE_STACK_BACKEND=cyclone|rclpy``
overrides (see :mod:`spline_msgs_py.msg._backend`).

Typical node module::

    from spline_msgs_py import runtime, topics
    from spline_msgs_py.convert import SignalLayout, decode, encode

    class PlantNode(runtime.Node):
        def __init__(self):
            super().__init__("plant")
            dt = self.declare_parameter("dt", 0.001, "step [s]", read_only=True).value
            spec = topics.PLANT_STATE
            self.pub = self.create_publisher(spec.msg_type, spec.name, spec.qos)
            self.timer = self.create_timer(dt, self.step)

    def main(args=None):
        return runtime.run(PlantNode, args)

API (both backends): ``init(args=None)``, ``ok()``, ``shutdown()``, ``spin(node)``,
``spin_once(node, timeout_sec=None)``, ``spin_until(node, predicate, timeout_sec=None)``,
``run(node_factory, args=None) -> exit code``, ``request_shutdown()``, ``flush(publisher)``, ``Node(name, namespace='')`` with
``create_publisher(msg_type, topic, qos=None)``,
``create_subscription(msg_type, topic, callback, qos=None, raw=False)``,
``create_timer(period_s, callback)`` (``timer.missed``), ``declare_parameter(name, value,
description='', read_only=False)``, ``get_parameter(name).value``, ``set_parameters``,
``add_on_set_parameters_callback``, ``check_parameter_overrides()``, ``get_logger()``,
``get_clock().now().nanoseconds``, ``count_publishers/count_subscribers(topic)``,
``wait_for_endpoints(topic, publishers=, subscribers=, timeout_sec=)``, ``destroy_node()``;
``publisher.wait_for_subscriptions(count, timeout_sec)``,
``subscription.wait_for_publishers(count, timeout_sec)``.
"""

from __future__ import annotations

import gc
import os
import sys
from typing import Any, Callable, Sequence

from spline_msgs_py.errors import SplineMsgsError
from spline_msgs_py.msg._backend import selected_backend
from spline_msgs_py.qos import QosProfile

from . import supervision
from ._log import protect_std_streams
from .arguments import parse_ros_args, remove_ros_args
from .errors import (
    ArgumentError, NotInitialized, ParameterAlreadyDeclared, ParameterError, ParameterNotDeclared,
    ParameterReadOnly, ParameterRejected, ParameterTypeError, ParamsFileError, SplineRuntimeError,
    TopicMismatch, UnknownParameter,
)

#: ``"rclpy"`` or ``"cyclone"``.
BACKEND: str = selected_backend()

if BACKEND == "rclpy":
    from ._rclpy import (
        Node, Parameter, ParameterType, SetParametersResult, SingleThreadedExecutor, get_global_executor,
        init, ok, request_shutdown, shutdown, spin, spin_once, spin_until, try_shutdown,
    )
else:
    from .cyclone import (
        Node, Publisher, SingleThreadedExecutor, Subscription, Timer, get_default_context, get_global_executor,
        init, ok, shutdown, spin, spin_once, spin_until, try_shutdown,
    )
    from .parameters import Parameter, ParameterType, SetParametersResult

    def request_shutdown() -> None:
        """Make ``ok()`` false and wake the executor, so ``spin`` returns (signal- and thread-safe)."""
        get_default_context().request_shutdown()

__all__ = [
    "BACKEND", "init", "ok", "shutdown", "try_shutdown", "request_shutdown", "flush", "spin", "spin_once", "spin_until",
    "spin_during_startup", "run", "Node",
    "SingleThreadedExecutor", "get_global_executor", "Parameter", "ParameterType", "SetParametersResult",
    "QosProfile", "remove_ros_args", "parse_ros_args",
    "SplineRuntimeError", "NotInitialized", "ArgumentError", "TopicMismatch", "ParameterError",
    "ParameterNotDeclared", "ParameterAlreadyDeclared", "ParameterTypeError", "ParameterReadOnly",
    "ParameterRejected", "UnknownParameter", "ParamsFileError",
]
if BACKEND == "cyclone":
    __all__ += ["Publisher", "Subscription", "Timer", "get_default_context"]


def run(node_factory: Callable[[], Any], args: Sequence[str] | None = None) -> int:
    """``main`` of a node program: init, build the node, spin until SIGINT/SIGTERM, clean up.

    Parameters
    ----------
    node_factory : callable
        Builds the node (a ``Node`` subclass, or a lambda), after :func:`init`.
    args : list of str, optional
        Command line (default ``sys.argv``).

    Returns
    -------
    int
        0 after a normal or signal-triggered shutdown (quietly), or the node's ``exit_code``
        attribute if it set one (a run that failed: e.g. the plant gave up waiting for its
        peers, a node lost them for good; 1), read after ``destroy_node`` (so a failure while
        shutting down counts: the recorder's bag could not be finalised); 2 if start-up failed
        with a stack error or ``ValueError`` (bad argument, parameter or config: one line on
        stderr naming it).  Exceptions raised by callbacks while spinning propagate.

    Notes
    -----
    Started by ``spline-stack launch`` (``SPLINE_STACK_SUPERVISOR_PID`` set), the node stops as
    on SIGINT when the launcher is gone (:mod:`spline_msgs_py.runtime.supervision`).

    Once the node is built, everything allocated so far (modules, scenario, node) is moved
    to the garbage collector's permanent generation (``gc.collect(); gc.freeze()``): a full
    collection then scans only what the loop allocates, instead of the ~50,000 start-up
    objects, which took ~40 ms on the dev machine -- a missed sample or 40 at 1 kHz.
    """
    node = None
    prog = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "node"
    protect_std_streams()  # a failing stdout/stderr (full log disk) drops text, never ends the node
    try:
        try:
            init(args=args)
            supervision.attach(request_shutdown)  # launched: stop when the launcher is gone
            node = node_factory()
            if hasattr(node, "check_parameter_overrides"):
                node.check_parameter_overrides()
            gc.collect()
            gc.freeze()
        except (SplineMsgsError, ValueError) as exc:  # start-up configuration errors: one line
            print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
            return 2
        try:
            spin(node)
        except KeyboardInterrupt:
            pass
    finally:
        try:
            if node is not None:
                node.destroy_node()  # still inside the context: final diagnostics go out
        except KeyboardInterrupt:
            pass
        finally:
            shutdown()
    # read after destroy_node: a failure there (the recorder's bag cannot be finalised) counts
    return int(getattr(node, "exit_code", 0) or 0)


def spin_during_startup(node: Any, predicate: Callable[[], bool], timeout_sec: float | None = None) -> bool:
    """:func:`spin_until` from inside a node's constructor (waiting for data the node needs to build
    itself). The check of ``-p`` overrides against declared parameters, which the first spin
    normally does, is left to :func:`run`, after the constructor has declared everything."""
    attr = "_spline_overrides_checked" if BACKEND == "rclpy" else "_rt_overrides_checked"
    before = getattr(node, attr)
    setattr(node, attr, True)
    try:
        return spin_until(node, predicate, timeout_sec)
    finally:
        setattr(node, attr, before)


def flush(publisher: Any, timeout_sec: float = 1.0) -> bool:
    """Wait until reliable readers acknowledged everything ``publisher`` sent (the last sample of a
    node before it exits); False on timeout. Fast DDS drops unacknowledged samples when a writer is
    deleted; Cyclone lingers, so there this returns at once in the usual case."""
    return bool(publisher.flush(timeout_sec))
