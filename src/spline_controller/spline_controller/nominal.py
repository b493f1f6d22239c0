"""The controller's nominal model: what it knows of the plant, from the plant's description.

A controller is built from a :class:`spline_msgs_py.description.PlantDescription` (signal names
and units, default initial state, and ``nominal`` data: parameters and matrices), never from the
simulator's model objects. This module turns that data into the few functions the controllers'
design needs: the scalar example's ``f`` and ``g`` (for offline fits) and the synthetic jet's map
and inverse (for exact inverse compensation and the jets' envelope).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any


from spline_msgs_py.description import PlantDescription
from .errors import ControllerConfigError, NominalModelError

__all__ = ["require", "scalar_functions", "NominalJet", "V_CLAMPED", "ALPHA_CLAMPED", "U_BELOW", "U_ABOVE",
           "NONFINITE"]

#: Flags of :meth:`NominalJet.inverse_scalar` (the bit values of the jet model's ``JetFlag``).
V_CLAMPED, ALPHA_CLAMPED, U_BELOW, U_ABOVE, NONFINITE = 1, 2, 4, 8, 16


def require(desc: PlantDescription, key: str, field: str, why: str) -> Any:
    """``desc.nominal[key]``, or an error naming ``field`` and saying ``why`` it is needed."""
    if key not in desc.nominal:
        raise NominalModelError(field, f"{why}; the plant's description ({desc.model}) has no {key!r}")
    return desc.get(key)


def scalar_functions(desc: PlantDescription, field: str) -> tuple[Callable[[float], float], Callable[[float], float]]:
    """``f(x) = f_amp cos(f_freq x)`` and ``g(x) = g0 + g1 sin x`` of the scalar example."""
    why = "an offline fit needs the scalar example's nominal f and g"
    f_amp, f_freq, g0, g1 = (float(require(desc, k, field, why)) for k in ("f_amp", "f_freq", "g0", "g1"))
    return (lambda x: f_amp * math.cos(f_freq * x)), (lambda x: g0 + g1 * math.sin(x))


class NominalJet:
    """The synthetic jet's map ``u = f(v, alpha) = a(alpha) f_l(v) + b(alpha) f_h(v)`` from the
    description's ``jet`` data, with ``f_l(v) = low_offset - low_gain / v`` and
    ``f_h(v) = high_offset + high_gain sin^2(high_freq v)``, on ``v in [v_min, v_max]`` [V^2] and
    ``alpha in [alpha_l, alpha_h]`` [deg] (clamped outside)."""

    def __init__(self, data: dict[str, float]) -> None:
        try:
            self.v_min, self.v_max = float(data["v_min"]), float(data["v_max"])
            self.alpha_l, self.alpha_h = float(data["alpha_l"]), float(data["alpha_h"])
            self._ab = tuple(float(data[k]) for k in ("a0", "a1", "b0", "b1"))
            self._low = (float(data["low_offset"]), float(data["low_gain"]))
            self._high = (float(data["high_offset"]), float(data["high_gain"]), float(data["high_freq"]))
        except KeyError as exc:
            raise ControllerConfigError("plant description: jet", f"missing {exc.args[0]!r}") from None

    def _clamp_alpha(self, alpha: float) -> tuple[float, int]:
        if alpha != alpha:  # NaN: the lower bound, flagged as non-finite only
            return self.alpha_l, NONFINITE
        if alpha < self.alpha_l or alpha > self.alpha_h:
            flags = ALPHA_CLAMPED | (0 if math.isfinite(alpha) else NONFINITE)
            return min(max(alpha, self.alpha_l), self.alpha_h), flags
        return alpha, 0

    def f(self, v: float, alpha: float) -> float:
        """``f(v, alpha)`` at the clamped point [deg]."""
        alpha = self._clamp_alpha(alpha)[0]
        v = min(max(v, self.v_min), self.v_max)
        a0, a1, b0, b1 = self._ab
        lo, hi = self._low, self._high
        return ((a0 + a1 * alpha) * (lo[0] - lo[1] / v)
                + (b0 + b1 * alpha) * (hi[0] + hi[1] * math.sin(hi[2] * v) ** 2))

    def u_range(self, alpha: float) -> tuple[float, float]:
        """Reachable ``(u_min, u_max)`` at ``alpha``: ``f`` at ``v_min`` and ``v_max``."""
        return self.f(self.v_min, alpha), self.f(self.v_max, alpha)

    def inverse_scalar(self, u_d: float, alpha: float) -> tuple[float, int]:
        """``(v, flags)`` with ``f(v, alpha) = u_d``; a demand outside the reachable range gives
        ``v_min`` (flag ``U_BELOW``) or ``v_max`` (``U_ABOVE``); NaN gives ``v_min``."""
        alpha, flags = self._clamp_alpha(alpha)
        lo, hi = self.u_range(alpha)
        if u_d != u_d:
            return self.v_min, flags | NONFINITE
        if u_d <= lo:
            return self.v_min, flags | (U_BELOW if u_d < lo else 0) | (0 if math.isfinite(u_d) else NONFINITE)
        if u_d >= hi:
            return self.v_max, flags | (U_ABOVE if u_d > hi else 0) | (0 if math.isfinite(u_d) else NONFINITE)
        from scipy.optimize import brentq  # noqa: PLC0415 - deferred: only the exact inverse needs it

        v = brentq(lambda vv: self.f(vv, alpha) - u_d, self.v_min, self.v_max, xtol=1e-14, rtol=1e-15)
        return float(v), flags
