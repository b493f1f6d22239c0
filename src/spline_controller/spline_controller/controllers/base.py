"""Common controller behaviour: hold the last command on non-finite input, count events."""
from __future__ import annotations

import logging
import math
import time

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["ControllerBase", "ThrottledLogger"]


class ThrottledLogger:
    """Log at most once per ``period_s`` of wall time per key (counts what it suppresses)."""

    def __init__(self, logger: logging.Logger, period_s: float = 1.0) -> None:
        self.logger = logger
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def warning(self, key: str, msg: str) -> None:
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        self.logger.warning(msg + (f" ({n} similar suppressed)" if n else ""))


class ControllerBase:
    """Base of every controller.

    Subclasses implement :meth:`compute` (and :meth:`reset_state`). :meth:`update` checks only
    finiteness: a state or reference that is not finite ("no data") produces no new command; the
    last one is held and the event counted in ``diagnostics()["rejected_inputs"]``. A computed
    command that is not finite is likewise replaced by the last one and counted in
    ``"nonfinite_commands"``, so a command is never NaN or inf.
    """

    n_inputs: int

    def __init__(self, n_inputs: int, safe_command: FloatArray | None = None) -> None:
        self.n_inputs = int(n_inputs)
        self.safe_command = np.zeros(self.n_inputs) if safe_command is None else np.asarray(safe_command, float)
        self._log = ThrottledLogger(logging.getLogger(f"spline_controller.{type(self).__name__}"))
        self.reset()

    def reset(self) -> None:
        self._u = self.safe_command.copy()
        self.counters = {"updates": 0, "rejected_inputs": 0, "nonfinite_commands": 0}
        self.reset_state()

    def reset_state(self) -> None:
        """Reset estimates and internal states (override)."""

    def compute(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        raise NotImplementedError

    def update(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        """Command for sample time ``t`` [s]; ``dt`` is the control period [s]."""
        self.counters["updates"] += 1
        isfinite = math.isfinite
        if not (isfinite(t) and all(map(isfinite, x.tolist())) and all(map(isfinite, r.ravel().tolist()))):
            self.counters["rejected_inputs"] += 1
            self._log.warning("nonfinite", f"t={t}: non-finite state or reference; holding last command")
            return self._u.copy()
        u = self.compute(t, dt, x, r)
        if not all(map(isfinite, u.tolist())):
            self.counters["nonfinite_commands"] += 1
            self._log.warning("nonfinite_u", f"t={t}: controller produced {u}; holding last command")
            return self._u.copy()
        self._u = u
        return u

    def diagnostics(self) -> dict[str, int]:
        return dict(self.counters)
