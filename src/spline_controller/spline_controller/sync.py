"""Match plant states and reference samples by their exact sample time (pure; no ROS).

The controller node computes the command for ``t_k`` once it holds both ``x_k`` and ``r(t_k)``,
whichever arrives second. The reference node runs one sample ahead, so normally the reference is
already there when the state arrives. A state superseded before its reference arrived is dropped
and counted; references are kept in a small bounded buffer.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["SampleSync", "ReferenceSchedule"]


class SampleSync:
    def __init__(self, horizon: int = 64) -> None:
        if horizon < 1:
            raise ValueError(f"horizon: must be >= 1, got {horizon}")
        self.horizon = horizon
        self._refs: OrderedDict[float, FloatArray] = OrderedDict()
        self._state: tuple[float, FloatArray] | None = None
        self.counters = {"matched": 0, "states_dropped": 0, "references_dropped": 0}

    def add_reference(self, t: float, r: FloatArray) -> tuple[float, FloatArray, FloatArray] | None:
        self._refs[t] = r
        while len(self._refs) > self.horizon:
            self._refs.popitem(last=False)
            self.counters["references_dropped"] += 1
        if self._state is not None and self._state[0] == t:
            return self._match()
        return None

    def add_state(self, t: float, x: FloatArray) -> tuple[float, FloatArray, FloatArray] | None:
        if self._state is not None:
            self.counters["states_dropped"] += 1
        self._state = (t, x)
        if t in self._refs:
            return self._match()
        return None

    def _match(self) -> tuple[float, FloatArray, FloatArray]:
        assert self._state is not None
        t, x = self._state
        r = self._refs[t]
        for old in [k for k in self._refs if k <= t]:
            del self._refs[old]
        self._state = None
        self.counters["matched"] += 1
        return t, x, r


class ReferenceSchedule:
    """Which reference samples the reference node sends on each plant state (pure; no ROS).

    On state ``x_k`` it sends ``r(t_k) .. r(t_{k+L})`` (``L`` = ``lookahead``), each sample once
    over the run; a repeated or older state (``k`` not above the latest one seen: the plant's
    retransmit of ``x_k``) gets ``r(t_k)`` again, in case that reference was lost, and is counted
    in ``resent``.
    """

    def __init__(self, lookahead: int) -> None:
        if lookahead < 0:
            raise ValueError(f"lookahead: must be >= 0, got {lookahead}")
        self.lookahead = lookahead
        self.last_sent = -1  # latest k whose r(t_k) was sent
        self.last_state = -1  # latest state index seen
        self.resent = 0

    def on_state(self, k: int) -> range:
        """The sample indices to send now, in order."""
        if k <= self.last_state:
            self.resent += 1
            return range(k, k + 1)
        self.last_state = k
        todo = range(max(self.last_sent + 1, k), k + self.lookahead + 1)
        if len(todo):
            self.last_sent = todo[-1]
        return todo
