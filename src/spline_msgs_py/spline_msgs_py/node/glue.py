"""Node helpers: throttled logging, rejected-message counting, diagnostics and start-up readiness."""
from __future__ import annotations

import json
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import diagnostics, msg, runtime, topics
from ..convert import MessageRejected, SignalLayout, decode
from .config import declare_run_parameters

__all__ = ["Throttle", "Rejections", "DiagnosticsPublisher", "ReadyReporter", "ReportingNode"]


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
    process on it), polling at 50 Hz; the condition is about matched endpoints (events);
    ``quiet=True`` prints nothing (a gate inside a node).
    ``on_ready()``, if given, runs first (e.g. the node subscribes to ``/plant/state`` only then,
    so that a plant waiting for it as a subscriber starts when the node is ready)."""

    def __init__(self, node: Any, condition: Any, on_ready: Any = None, *, quiet: bool = False) -> None:
        self.node, self.condition, self.on_ready, self.ready, self.quiet = node, condition, on_ready, False, quiet
        self.timer = node.create_timer(0.02, self._check)

    def _check(self) -> None:
        if not self.ready and self.condition():
            self.ready = True
            if self.on_ready is not None:
                self.on_ready()
            if not self.quiet:
                print(f"READY {self.node.get_name()}", flush=True)
            self.timer.cancel()


class ReportingNode:
    """Mixin for a node class of a run (listed before ``runtime.Node``): it reads the run's
    parameters into ``self.cfg`` (:func:`~spline_msgs_py.node.config.declare_run_parameters`),
    and publishes its diagnostics, periodic and final, and the
    ``{"<done_key>": {"cpu_s", "cpu_s_run"}}`` line it prints on stdout at the end.

    The node sets ``self.diag`` (a :class:`DiagnosticsPublisher`) and defines
    :meth:`sample_time` (the time its statuses are stamped with) and :meth:`counters`;
    ``self._cpu0`` is the CPU time at its first sample (run CPU without start-up).
    """

    done_key = ""
    _cpu0: float | None = None
    #: Default of the ``peer_timeout`` parameter [s].
    PEER_TIMEOUT_S = 10.0

    def __init__(self, name: str) -> None:
        super().__init__(name)  # type: ignore[call-arg]
        self.cfg = declare_run_parameters(self)
        self.peer_timeout = float(self.declare_parameter(  # type: ignore[attr-defined]
            "peer_timeout", self.PEER_TIMEOUT_S, "once the run has started: end (exit 1) after this many "
            "seconds without a new sample (its peers are gone for good) [s]", read_only=True).value)
        if not (np.isfinite(self.peer_timeout) and self.peer_timeout > 0):
            raise ValueError(f"peer_timeout: must be finite and > 0 [s], got {self.peer_timeout}")
        self.error = ""  # why the run failed (the final report's "error"); empty: it did not
        self.exit_code = 0
        self._peer_last: tuple[float, float] | None = None  # (sample time, monotonic time it was new)
        self._peer_timer = self.create_timer(min(0.25, self.peer_timeout / 4), self._check_peers)  # type: ignore[attr-defined]

    def _check_peers(self) -> None:
        """End the node once its sample time has not moved for ``peer_timeout`` s after the run
        started (the node's samples come from the plant: no new one means no plant)."""
        try:
            t = self.sample_time()
        except AttributeError:  # still building itself (waiting for the plant's description)
            return
        now = time.monotonic()
        if self._peer_last is None or t != self._peer_last[0]:
            if t > 0 or self._peer_last is not None:
                self._peer_last = (t, now)
            return
        if now - self._peer_last[1] >= self.peer_timeout:
            self.error = (f"no new sample for {self.peer_timeout:g} s (peer_timeout: the plant, or a peer the "
                          f"node needs, is gone) after t = {t:.3f} s")
            self.exit_code = 1
            self.get_logger().error(self.error)  # type: ignore[attr-defined]
            self._peer_timer.cancel()
            runtime.request_shutdown()

    def sample_time(self) -> float:
        raise NotImplementedError

    def counters(self) -> dict[str, float]:
        raise NotImplementedError

    def publish_diagnostics(self) -> None:
        self.diag.publish(self.sample_time(), self.counters())

    def destroy_node(self) -> None:
        try:
            if hasattr(self, "diag"):  # start-up got that far
                self.diag.publish_final(self.sample_time(), self.counters())
                cpu = time.process_time()
                report: dict[str, Any] = {self.done_key: {"cpu_s": cpu, "cpu_s_run": cpu - (self._cpu0 or 0.0)}}
                if self.error:
                    report["error"] = self.error
                print(json.dumps(report), flush=True)
        finally:
            super().destroy_node()  # type: ignore[misc]
