"""Publisher, Subscription and Timer of the Cyclone adapter."""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Protocol

from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.core import DDSException, Listener, ReadCondition
from cyclonedds.pub import DataWriter
from cyclonedds.util import duration
from cyclonedds.sub import DataReader

from spline_msgs_py.convert import clock_message_cdr, float64_multiarray_cdr
from spline_msgs_py.msg import idl as _idl
from spline_msgs_py.qos import QosProfile

from ._dds import ANY_SAMPLE, cyclone_qos, delete_entity
from .graph import endpoint_user_data

if TYPE_CHECKING:
    from .context import Context

__all__ = ["Publisher", "Subscription", "Timer", "EntityOwner"]

_TAKE_BATCH = 32  # samples per take; _dispatch takes again while batches come back full ...
_MAX_PER_DISPATCH = 256  # ... up to this many, so that a flood cannot starve timers and other readers


# ============================================================================ entities
class EntityOwner(Protocol):
    """The node an entity belongs to (:class:`.node.Node` is one)."""

    _rt_ctx: Context

    def destroy_publisher(self, publisher: Publisher) -> bool: ...

    def destroy_subscription(self, subscription: Subscription) -> bool: ...

    def destroy_timer(self, timer: Timer) -> bool: ...


class _Endpoint:
    """What a :class:`Publisher` and a :class:`Subscription` share: the topic, its QoS and the
    count of matched endpoints, kept by the DDS listener."""

    def __init__(self, node: EntityOwner, msg_type: type, topic: str, profile: QosProfile) -> None:
        self.msg_type = msg_type
        self.topic_name = topic
        self.qos_profile = profile
        self._node = node
        self._cv = threading.Condition()
        self._matched = 0

    def _create_entity(self, entity_cls: type, matched_event: str) -> Any:
        """The DataWriter/DataReader on ``rt/<topic>``; ``matched_event`` names the listener
        callback that keeps the match count."""
        ctx = self._node._rt_ctx
        listener = Listener(**{matched_event: self._on_matched})
        dds_topic = ctx.topic("rt" + self.topic_name, self.msg_type)
        qos = cyclone_qos(self.qos_profile, user_data=endpoint_user_data(self.msg_type))  # typehash=RIHS01_...;
        return entity_cls(ctx.participant, dds_topic, qos=qos, listener=listener)

    @property
    def topic(self) -> str:
        return self.topic_name

    def _on_matched(self, entity: Any, status: Any) -> None:
        with self._cv:
            self._matched = int(status.current_count)
            self._cv.notify_all()

    def _wait_matched(self, count: int, timeout_sec: float | None) -> bool:
        """Wait on the match condition (set by the DDS listener), in slices so that a
        SIGINT/SIGTERM (which only sets the context's flag) ends the wait within 0.1 s."""
        ctx = self._node._rt_ctx
        end = None if timeout_sec is None else time.monotonic() + timeout_sec
        with self._cv:
            while self._matched < count:
                if not ctx.ok():
                    return False
                remaining = 0.1 if end is None else min(0.1, end - time.monotonic())
                if remaining <= 0:
                    return False
                self._cv.wait(remaining)
            return True


class Publisher(_Endpoint):
    """A DataWriter on ``rt/<topic>``; create with :meth:`Node.create_publisher`.

    Its USER_DATA carries the type hash (``typehash=RIHS01_...;``), as rmw's writers do.
    """

    def __init__(self, node: EntityOwner, msg_type: type, topic: str, profile: QosProfile) -> None:
        super().__init__(node, msg_type, topic, profile)
        self._writer = self._create_entity(DataWriter, "on_publication_matched")
        self._ref = self._writer._ref
        # Float64MultiArray and Clock objects: convert's direct serializers (~2 us instead of ~15-20 us)
        self._fast = {_idl.Float64MultiArray: float64_multiarray_cdr, _idl.Clock: clock_message_cdr}.get(msg_type)

    def publish(self, msg: Any) -> None:
        """Publish a message of ``msg_type``, or already-serialized CDR ``bytes`` (header included)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data = bytes(msg)
        elif type(msg) is self.msg_type:
            fast = self._fast
            data = (fast(msg) if fast is not None else None) or msg.serialize(use_version_2=False)
        else:
            raise TypeError(f"publisher on {self.topic_name!r} expects {self.msg_type.__name__}, "
                            f"got {type(msg).__name__}")
        pad = -len(data) % 4
        ret = ddspy_write(self._ref, data + b"\0" * pad if pad else data)
        if ret < 0:
            raise DDSException(ret, f"publish on {self.topic_name!r}")

    def flush(self, timeout_sec: float = 1.0) -> bool:
        """Block until every reliable reader acknowledged what was published (or the timeout);
        a node calls it after its last sample, before the writer is deleted."""
        try:
            return bool(self._writer.wait_for_acks(duration(nanoseconds=int(timeout_sec * 1e9))))
        except DDSException:
            return False

    def get_subscription_count(self) -> int:
        """Number of matched subscriptions (readers whose QoS is compatible)."""
        return self._matched

    def wait_for_subscriptions(self, count: int = 1, timeout_sec: float | None = None) -> bool:
        """Block until at least ``count`` subscriptions are matched (event-driven); False on timeout/shutdown."""
        return self._wait_matched(count, timeout_sec)

    def destroy(self) -> bool:
        return self._node.destroy_publisher(self)

    def _delete(self) -> None:
        delete_entity(self._writer)


class Subscription(_Endpoint):
    """A DataReader on ``rt/<topic>``; create with :meth:`Node.create_subscription`.

    Its USER_DATA carries the type hash (``typehash=RIHS01_...;``), as rmw's readers do.
    """

    def __init__(self, node: EntityOwner, msg_type: type, topic: str, callback: Callable[[Any], Any],
                 profile: QosProfile, raw: bool) -> None:
        super().__init__(node, msg_type, topic, profile)
        self.callback = callback
        self.raw = raw
        self._reader = self._create_entity(DataReader, "on_subscription_matched")
        self._reader_ref = self._reader._ref
        self._cond = ReadCondition(self._reader, ANY_SAMPLE)
        self._deserialize = msg_type.deserialize
        self._deleted = False

    def get_publisher_count(self) -> int:
        """Number of matched publishers."""
        return self._matched

    def wait_for_publishers(self, count: int = 1, timeout_sec: float | None = None) -> bool:
        """Block until at least ``count`` publishers are matched (event-driven); False on timeout/shutdown."""
        return self._wait_matched(count, timeout_sec)

    def _dispatch(self) -> int:
        """Take what is available (up to ``_MAX_PER_DISPATCH``) and call the callback once per
        sample, in arrival order."""
        n = 0
        callback, deserialize = self.callback, (None if self.raw else self._deserialize)
        while True:
            batch = ddspy_take(self._reader_ref, ANY_SAMPLE, _TAKE_BATCH)
            if batch.__class__ is int:
                if batch < 0:
                    raise DDSException(batch, f"take on {self.topic_name!r}")
                return n
            for data, info in batch:
                if info.valid_data:
                    callback(data if deserialize is None else deserialize(data))
                    n += 1
            if len(batch) < _TAKE_BATCH or n >= _MAX_PER_DISPATCH or self._deleted:  # (a callback may destroy it)
                return n

    def destroy(self) -> bool:
        return self._node.destroy_subscription(self)

    def _delete(self) -> None:
        self._deleted = True
        delete_entity(self._cond)
        delete_entity(self._reader)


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

    def __init__(self, node: EntityOwner, period_s: float, callback: Callable[[], Any]) -> None:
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
        self._node._rt_ctx.wake()

    def is_ready(self) -> bool:
        return not self._canceled and time.monotonic_ns() >= self.next_deadline_ns

    def time_until_next_call(self) -> int | None:
        """Nanoseconds until the next deadline (None if canceled)."""
        return None if self._canceled else self.next_deadline_ns - time.monotonic_ns()

    def destroy(self) -> bool:
        return self._node.destroy_timer(self)


