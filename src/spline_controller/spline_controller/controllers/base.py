"""Common controller behaviour: hold the last command on non-finite input, count events, and
change tunable gains between updates (:meth:`ControllerBase.set_tunable`)."""
from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["ControllerBase", "ThrottledLogger", "Tunable", "gain_value"]


def gain_value(name: str, value: object, minimum: float = 0.0, *, strict: bool = False) -> float:
    """``value`` as a float gain, checked: a real number (not a bool), finite, ``>= minimum``
    (``> minimum`` when ``strict``).

    Raises
    ------
    ValueError
        Naming ``name`` and what is wrong with ``value``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v}")
    if v < minimum or (strict and v == minimum):
        raise ValueError(f"{name}: must be {'>' if strict else '>='} {minimum:g}, got {v:g}")
    return v


@dataclasses.dataclass(frozen=True)
class Tunable:
    """One gain of a controller that may change between two updates.

    Parameters
    ----------
    name : str
        Dotted name, e.g. ``"f_hat.gamma"`` (``[A-Za-z_][A-Za-z0-9_.]*``).
    description : str
        What it is, its unit and its admitted range (for parameter descriptions).
    get : callable ``() -> float``
        Current value.
    set : callable ``(value, dt) -> None``
        Apply an already range-checked value; ``dt`` is the control period [s] or None. Raises
        ``ValueError`` for a value that is in range but inadmissible together with other gains
        or the period (e.g. an unstable leakage step ``dt gamma sigma >= 1``).
    minimum : float
        Lower limit of the value.
    strict : bool
        ``True``: the value must be ``> minimum``; ``False``: ``>= minimum``.
    """

    name: str
    description: str
    get: Callable[[], float]
    set: Callable[[float, float | None], None]
    minimum: float = 0.0
    strict: bool = False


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

    Tunable gains: :meth:`tunables` lists the gains that may change while the controller runs
    (subclasses declare them in :meth:`_tunable_gains`) and :meth:`set_tunable` changes one. A
    change takes effect at the next :meth:`update` and touches nothing else (estimates, integral
    states and counters keep their values; :meth:`reset` does not restore gains).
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

    def parameters(self) -> FloatArray | None:
        """The adapted coefficient estimates ``theta_hat`` as one vector, or None when nothing
        adapts.

        Derived from ``estimates()`` (a mapping of name to coefficient vector, provided by the
        adaptive controllers): the array-valued entries, concatenated in the mapping's order.
        Scalars in ``estimates()`` (fixed constants, adaptive bounds ``eta_hat``) are not
        coefficients of a spline and are left out. None if the controller has no
        ``estimates()``, has ``adapt`` false, or no array-valued estimate.
        """
        est = getattr(self, "estimates", None)
        if est is None or getattr(self, "adapt", True) is False:
            return None
        parts = [np.ravel(v) for v in est().values() if isinstance(v, np.ndarray)]
        return np.concatenate(parts).astype(float) if parts else None

    def parameter_peak(self) -> float | None:
        """``max_j |theta_hat_j|`` of :meth:`parameters` (None when nothing adapts); subclasses
        may override it with a cheaper, equal computation (it is called once per sample when a
        run tracks its estimates)."""
        p = self.parameters()
        return None if p is None else (float(np.max(np.abs(p))) if p.size else 0.0)

    # -- tunable gains -------------------------------------------------------------------------
    def _tunable_gains(self) -> list[Tunable]:
        """The gains that may change at run time (override; default: none)."""
        return []

    def _tunable_table(self) -> dict[str, Tunable]:
        table = self.__dict__.get("_tunable_cache")
        if table is None:  # the set is fixed by the structure, which never changes after construction
            table = self.__dict__["_tunable_cache"] = {g.name: g for g in self._tunable_gains()}
        return table

    def tunables(self) -> dict[str, float]:
        """Current values of the gains that may change at run time, by name."""
        return {n: g.get() for n, g in self._tunable_table().items()}

    def tunable_descriptions(self) -> dict[str, str]:
        """Description (meaning, unit, admitted range) of every tunable gain, by name."""
        return {n: g.description for n, g in self._tunable_table().items()}

    def set_tunable(self, name: str, value: float, *, dt: float | None = None) -> float:
        """Change one tunable gain; it takes effect at the next :meth:`update`.

        Parameters
        ----------
        name : str
            One of :meth:`tunables`.
        value : float
            New value (an int is accepted; a bool or a non-number is not).
        dt : float, optional
            The control period [s] the controller runs at. When given, values that make a
            discrete update unstable at this period are refused too.

        Returns
        -------
        float
            The value now in effect.

        Raises
        ------
        ValueError
            Unknown name, or a value that is not a finite number in the gain's range (the
            message starts with the gain's name). The controller is then unchanged.
        """
        table = self._tunable_table()
        g = table.get(name)
        if g is None:
            raise ValueError(f"{name}: not a tunable gain of {type(self).__name__}; tunable: {sorted(table)}")
        v = gain_value(name, value, g.minimum, strict=g.strict)
        if v != g.get():
            try:
                g.set(v, dt)
            except ValueError as exc:  # name the tunable, not the setter's own argument
                head, sep, tail = str(exc).partition(": ")
                raise ValueError(f"{name}: {tail if sep and head.isidentifier() else exc}") from None
        return v
