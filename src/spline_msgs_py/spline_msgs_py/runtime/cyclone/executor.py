"""Single-threaded WaitSet executor of the Cyclone adapter (see the package docstring)."""

from __future__ import annotations

import ctypes
import threading
import time
from typing import Any, Callable

from cyclonedds.core import DDSException, Entity, WaitSet
from cyclonedds.internal import load_cyclonedds

from . import context as _context_mod
from ._dds import MAX_WAIT_NS, set_timer_slack_1ns
from .context import _require_context
from .entities import Subscription, Timer
from .node import Node

__all__ = ["SingleThreadedExecutor", "get_global_executor", "spin", "spin_once", "spin_until"]

_global_executor: "SingleThreadedExecutor | None" = None

# dds_waitset_attach/detach/wait called directly (ctypes releases the GIL during the call): the
# attach argument is our own integer key and the wait fills an array with the keys of the
# conditions that triggered, so a wake-up takes only from the readers that have data and reads
# the guard condition only when it fired (cyclonedds' WaitSet.wait returns just a count).
_dll = load_cyclonedds()
_ws_attach = _dll.dds_waitset_attach
_ws_attach.argtypes = [ctypes.c_int32, ctypes.c_int32, ctypes.c_ssize_t]
_ws_attach.restype = ctypes.c_int32
_ws_detach = _dll.dds_waitset_detach
_ws_detach.argtypes = [ctypes.c_int32, ctypes.c_int32]
_ws_detach.restype = ctypes.c_int32
_ws_wait = _dll.dds_waitset_wait
_ws_wait.argtypes = [ctypes.c_int32, ctypes.POINTER(ctypes.c_ssize_t), ctypes.c_size_t, ctypes.c_int64]
_ws_wait.restype = ctypes.c_int32
_GUARD_KEY = 0


# ============================================================================ executor
class _WakeupEstimator:
    """Online estimate of how late a timed wait wakes, to start the final spin early enough."""

    def __init__(self) -> None:
        self.mean_ns = 50_000.0
        self.dev_ns = 25_000.0
        self.margin_ns = self._margin()

    def record(self, overshoot_ns: int) -> None:
        o = min(max(float(overshoot_ns), 0.0), 2_000_000.0)
        self.mean_ns += (o - self.mean_ns) / 32.0
        self.dev_ns += (abs(o - self.mean_ns) - self.dev_ns) / 32.0
        self.margin_ns = self._margin()

    def _margin(self) -> int:
        # capped: longer overshoots are preemptions, which a longer busy-wait would not fix but
        # would turn into a CPU hog on a loaded host
        return int(min(max(self.mean_ns + 4.0 * self.dev_ns + 20_000.0, 50_000.0), 300_000.0))


class SingleThreadedExecutor:
    """Runs the callbacks of its nodes in one thread, in event order (see the module docstring)."""

    def __init__(self, *, context: Any = None) -> None:
        self._rt_ctx = _require_context("SingleThreadedExecutor()")
        self._nodes: list[Node] = []
        self._ws = WaitSet(self._rt_ctx.participant)
        self._ws_ref = self._ws._ref
        _ws_attach(self._ws_ref, self._rt_ctx.guard._ref, _GUARD_KEY)
        self._attached: dict[Subscription, int] = {}  # subscription -> waitset key
        self._by_key: dict[int, Subscription] = {}
        self._next_key = _GUARD_KEY + 1
        self._xs = (ctypes.c_ssize_t * 2)()
        self._rt_subs: list[Subscription] = []
        self._rt_timers: list[Timer] = []
        self._gen: int | None = None  # context.entity_generation at the last _sync (None: re-sync)
        self._wake = _WakeupEstimator()
        self._thread: int | None = None
        self._rt_ctx.executors.add(self)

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
        # an error return means the condition is already gone (deleting it detaches it)
        _ws_detach(self._ws_ref, cond._ref)

    def _detach_stale(self) -> None:
        live = {s for n in self._nodes for s in n._rt_subs}
        for sub in [s for s in self._attached if s not in live]:
            self._by_key.pop(self._attached.pop(sub), None)
            self._safe_detach(sub._cond)
        self._gen = None

    def _sync(self) -> None:
        gen = self._rt_ctx.entity_generation
        if gen == self._gen:
            return
        self._detach_stale()
        subs = [s for n in self._nodes for s in n._rt_subs]
        for sub in subs:
            if sub not in self._attached:
                key = self._next_key
                self._next_key += 1
                ret = _ws_attach(self._ws_ref, sub._cond._ref, key)
                if ret < 0:
                    raise DDSException(ret, f"attaching the subscription on {sub.topic_name!r} to the executor")
                self._attached[sub] = key
                self._by_key[key] = sub
        self._xs = (ctypes.c_ssize_t * (len(self._attached) + 1))()
        self._rt_subs = subs
        self._rt_timers = [t for n in self._nodes for t in n._rt_timers]
        for node in self._nodes:
            if not node._rt_overrides_checked:
                node.check_parameter_overrides()
        self._gen = gen

    def _next_timer(self) -> Timer | None:
        best = None
        for t in self._rt_timers:
            if not t._canceled and (best is None or t.next_deadline_ns < best.next_deadline_ns):
                best = t
        return best

    def _fire_due(self) -> None:
        now = time.monotonic_ns()
        due = sorted((t for t in self._rt_timers if not t._canceled and t.next_deadline_ns <= now),
                     key=lambda t: t.next_deadline_ns)
        for t in due:
            t._fire(time.monotonic_ns())

    def _dispatch_readers(self) -> int:
        n = 0
        for sub in self._rt_subs:
            n += sub._dispatch()
        return n

    def _dispatch_triggered(self, triggered: int) -> int:
        """Handle the first ``triggered`` keys the wait returned: the guard first (shutdown, or
        entities changed), then the subscriptions among them, in subscription order.

        Returns the number of samples delivered, or -1 if the context is shutting down.
        """
        xs = self._xs
        if triggered == 1 and xs[0] != _GUARD_KEY:  # the common case: one reader has data
            sub = self._by_key.get(xs[0])
            return 0 if sub is None else sub._dispatch()
        keys = [xs[i] for i in range(min(triggered, len(xs)))]
        if _GUARD_KEY in keys:
            ctx = self._rt_ctx
            ctx.guard.take()
            if ctx._shutdown_requested:
                return -1
            self._sync()
        by_key = self._by_key
        ready = {by_key[k] for k in keys if k in by_key}
        n = 0
        if ready:
            attached = self._attached
            for sub in self._rt_subs:  # a callback may destroy a later subscription: re-check
                if sub in ready and sub in attached:
                    n += sub._dispatch()
        return n

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait for work (data, a timer deadline, shutdown) for at most ``timeout_sec`` and do it.

        After a SIGINT/SIGTERM (``ok()`` false) but before :func:`shutdown`, it does not block
        and only delivers the samples already received, so a node can drain its queues in
        ``destroy_node`` (e.g. the recorder); timers no longer fire.
        """
        thread = threading.get_ident()
        if thread != self._thread:
            set_timer_slack_1ns()
            self._thread = thread
        ctx = self._rt_ctx
        if ctx.destroyed:
            return
        self._sync()
        if not ctx.ok():
            self._dispatch_readers()
            return
        end = None if timeout_sec is None else time.monotonic_ns() + max(0, int(timeout_sec * 1e9))
        monotonic_ns = time.monotonic_ns
        while not ctx._shutdown_requested:
            now = monotonic_ns()
            timer = self._next_timer() if self._rt_timers else None
            limit, aim_timer, lead = end, False, 0
            if timer is not None:
                deadline = timer.next_deadline_ns
                if deadline <= now:
                    self._fire_due()
                    return
                lead = min(self._wake.margin_ns, timer.timer_period_ns >> 2)
                coarse = deadline - lead
                if limit is None or coarse < limit:
                    limit, aim_timer = coarse, True
            wait = MAX_WAIT_NS if limit is None else min(MAX_WAIT_NS, limit - now)
            if wait > 0:
                xs = self._xs
                triggered = _ws_wait(self._ws_ref, xs, len(xs), wait)
                if triggered:
                    if triggered < 0:
                        raise DDSException(triggered, "waiting in the executor's WaitSet")
                    if self._dispatch_triggered(triggered):
                        return  # samples delivered (or shutting down)
                elif aim_timer and wait == limit - now:
                    self._wake.record(monotonic_ns() - limit)
            if timer is not None:
                timer = self._next_timer()  # a callback may have changed the timers
            if timer is not None:
                deadline = timer.next_deadline_ns
                now = monotonic_ns()
                if now >= deadline - lead and (end is None or deadline <= end):
                    # busy-wait (sched_yield() could hand the core away for a whole slice),
                    # polling the WaitSet: a sample that arrives before the deadline is
                    # delivered before the timer fires (event order; e.g. a plant's command
                    # just in time for its tick)
                    ws = self._ws_ref
                    while monotonic_ns() < deadline:
                        xs = self._xs  # (re-read: a guard-triggered _sync may have resized it)
                        triggered = _ws_wait(ws, xs, len(xs), 0)
                        if triggered > 0 and self._dispatch_triggered(triggered):
                            return
                    self._fire_due()
                    return
            if end is not None and monotonic_ns() >= end:
                return

    def spin(self) -> None:
        """Run until :func:`ok` is false (SIGINT/SIGTERM or :func:`shutdown`)."""
        while self._rt_ctx.ok():
            self.spin_once(None)

    def spin_until(self, predicate: Callable[[], bool], timeout_sec: float | None = None) -> bool:
        """Spin until ``predicate()`` is true; False on timeout or shutdown."""
        end = None if timeout_sec is None else time.monotonic() + timeout_sec
        while self._rt_ctx.ok():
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
        self._rt_ctx.executors.discard(self)
        return True


def get_global_executor() -> SingleThreadedExecutor:
    """The executor behind the module-level :func:`spin` / :func:`spin_once`."""
    global _global_executor
    if _global_executor is None or _global_executor._rt_ctx is not _context_mod._context:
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

