"""Bookkeeping of the plant node's send/command loop (pure; no ROS).

- :class:`LatencyLog`: the state-to-command latency of every sample, from the first send of
  ``x_k`` to the arrival of the first command tagged ``t_k`` (on time or late).
- :class:`LockstepRetry`: in lockstep mode, when to resend ``x_k`` because no command came, and
  when to stop resending and let the safe-command rule advance the plant.
- :class:`StartGate`: when the run may start (the peers the plant waits for are there), and when
  to give up waiting.

Neither reads a clock: every method that needs the time takes it as ``now`` (seconds of a
monotonic clock, the caller's choice), so both are deterministic under test.
"""
from __future__ import annotations

import enum

import numpy as np
from numpy.typing import NDArray

__all__ = ["LatencyLog", "LockstepRetry", "RetryAction", "StartGate", "GateAction"]


class LatencyLog:
    """State-to-command latency of samples ``0 .. n_samples - 1``.

    Parameters
    ----------
    n_samples : int
        Number of samples of the run (``x_0`` to ``x_N``: ``N + 1``).

    Notes
    -----
    Each sample is measured at most once: from the *first* send of ``x_k`` (a resend does not
    restart the clock) to the first command for ``t_k`` that arrives after it. A command for a
    sample not sent yet, or for one already measured (a duplicate, or an older sample once a newer
    one was measured), is ignored.
    """

    def __init__(self, n_samples: int) -> None:
        self._sent_at = np.zeros(n_samples)  # time [s] x_k was first sent
        self._latency = np.empty(n_samples)  # [s], the first `count` entries are valid
        self.count = 0  #: samples measured so far
        self.last_sent = -1  #: index of the newest sample sent so far (-1 before the first send)
        self._next_k = 0  # oldest sample whose latency may still be measured

    @property
    def latencies(self) -> NDArray[np.float64]:
        """Measured latencies [s], in the order their commands arrived (a copy)."""
        return self._latency[: self.count].copy()

    def record_sent(self, k: int, now: float) -> bool:
        """Note a send of ``x_k`` at time ``now`` [s].

        Returns
        -------
        bool
            True for the first send of ``x_k``; False for a resend (time not recorded).
        """
        if k <= self.last_sent:
            return False
        self._sent_at[k] = now
        self.last_sent = k
        return True

    def record_command(self, k: int, now: float) -> bool:
        """Note the arrival of a command tagged ``t_k`` at time ``now`` [s].

        Returns
        -------
        bool
            True if this command measured the latency of ``x_k``.
        """
        if not self._next_k <= k <= self.last_sent:
            return False
        self._latency[self.count] = now - self._sent_at[k]
        self.count += 1
        self._next_k = k + 1
        return True

    def summary(self) -> dict[str, float]:
        """Percentiles of the measured latencies in milliseconds.

        Returns
        -------
        dict
            ``latency_ms_p50``, ``latency_ms_p99`` (``numpy.percentile``, linear interpolation)
            and ``latency_ms_max``; empty if nothing was measured.
        """
        ms = self._latency[: self.count] * 1e3
        if not ms.size:
            return {}
        return {"latency_ms_p50": float(np.percentile(ms, 50)), "latency_ms_p99": float(np.percentile(ms, 99)),
                "latency_ms_max": float(ms.max())}


class RetryAction(enum.Enum):
    """What :meth:`LockstepRetry.poll` asks the node to do."""

    WAIT = "wait"  #: the timeout has not expired: keep waiting for the command
    RESEND = "resend"  #: resend ``x_k`` (counted in :attr:`LockstepRetry.retransmits`)
    GIVE_UP = "give_up"  #: resends used up: advance under the late/safe-command rule


class LockstepRetry:
    """Resend-on-timeout rule of lockstep mode.

    The plant waits for the command for ``t_k`` before it advances. When none has come
    ``timeout`` seconds after the latest send (first send or resend) of ``x_k``, it resends
    ``x_k``; after ``max_retries`` resends of the same sample, the next timeout gives up on it.

    Parameters
    ----------
    timeout : float
        Wait [s] after a send before the next resend (or giving up); must be > 0.
    max_retries : int
        Resends of one sample before giving up; 0 (or less) gives up at the first timeout.
    now : float
        Start time [s]: the first timeout counts from here until :meth:`sent` is called.

    Notes
    -----
    The caller reports every send with :meth:`sent` and every advance of ``k`` with
    :meth:`advanced`; :meth:`poll` only decides.
    """

    def __init__(self, timeout: float, max_retries: int, now: float) -> None:
        if not timeout > 0:
            raise ValueError(f"timeout: must be > 0, got {timeout}")
        self.timeout = float(timeout)
        self.max_retries = int(max_retries)
        self.retries = 0  #: resends of the current sample
        self.retransmits = 0  #: resends of the whole run
        self._last_send = float(now)

    def sent(self, now: float) -> None:
        """A sample was sent (first send or resend) at ``now`` [s]: the timeout restarts."""
        self._last_send = float(now)

    def advanced(self) -> None:
        """The plant moved on to the next sample: its resends start from zero."""
        self.retries = 0

    def poll(self, now: float) -> RetryAction:
        """Decide at time ``now`` [s], while the command for the current sample is missing.

        Returns
        -------
        RetryAction
            ``WAIT`` until ``timeout`` has passed since the latest send; then ``RESEND`` (and the
            resend is counted) while fewer than ``max_retries`` resends were made; else
            ``GIVE_UP``.
        """
        if now - self._last_send <= self.timeout:
            return RetryAction.WAIT
        if self.retries < self.max_retries:
            self.retries += 1
            self.retransmits += 1
            return RetryAction.RESEND
        return RetryAction.GIVE_UP


class GateAction(enum.Enum):
    """What :meth:`StartGate.poll` tells the plant to do."""

    WAIT = "wait"
    START = "start"
    GIVE_UP = "give_up"


class StartGate:
    """The plant starts its run once ``/plant/state`` has ``subscribers`` subscribers, among them
    the ``nodes`` named, and ``/controller/command`` has ``command_publishers`` publishers; it
    gives up after ``timeout`` seconds from ``now``.

    Parameters
    ----------
    subscribers, command_publishers : int
        Counts to wait for (0: none).
    nodes : sequence of str
        Node names that must be among the subscribers of ``/plant/state`` (so that another
        subscriber, a ``ros2 topic echo``, cannot stand in for the recorder).
    timeout : float
        Seconds to wait at most (finite and >= 0: the ``startup_timeout`` parameter; 0: start
        only if the peers are there at the first poll).
    now : float
        The time the wait starts.

    Raises
    ------
    ValueError
        ``timeout`` not finite or negative (names ``startup_timeout``).
    """

    def __init__(self, subscribers: int, command_publishers: int, nodes: tuple[str, ...], timeout: float,
                 now: float) -> None:
        if not (np.isfinite(timeout) and timeout >= 0):
            raise ValueError(f"startup_timeout: must be finite and >= 0 [s], got {timeout}")
        self.subscribers, self.command_publishers, self.nodes = subscribers, command_publishers, tuple(nodes)
        self.deadline = now + timeout
        self.timeout = timeout

    def ready(self, subscribers: int, command_publishers: int, subscriber_nodes: set[str] | frozenset[str]) -> bool:
        return (subscribers >= self.subscribers and command_publishers >= self.command_publishers
                and all(n in subscriber_nodes for n in self.nodes))

    def poll(self, subscribers: int, command_publishers: int, subscriber_nodes: set[str] | frozenset[str],
             now: float) -> GateAction:
        """``START`` once the peers are there; ``GIVE_UP`` after the timeout; else ``WAIT``."""
        if self.ready(subscribers, command_publishers, subscriber_nodes):
            return GateAction.START
        return GateAction.GIVE_UP if now > self.deadline else GateAction.WAIT

    def shortfall(self, subscribers: int, command_publishers: int, subscriber_nodes: set[str] | frozenset[str]) -> str:
        """What is missing, for the give-up message."""
        missing = [n for n in self.nodes if n not in subscriber_nodes]
        return (f"after {self.timeout} s: {subscribers} of {self.subscribers} subscribers on /plant/state"
                + (f" (missing {missing})" if missing else "")
                + f", {command_publishers} of {self.command_publishers} publishers on /controller/command")
