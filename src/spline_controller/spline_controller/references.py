"""Reference signals with analytic time derivatives (pure numerics).

Every reference has ``order`` (how many derivatives it provides) and
``evaluate(t) -> ndarray, shape (n_outputs, order + 1)`` whose row ``i`` is
``[y_d_i(t), y_d_i'(t), ..., y_d_i^(order)(t)]``.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["SinusoidTerm", "SinusoidSum", "MultiReference", "ConstantReference", "SmoothStep"]


@dataclasses.dataclass(frozen=True)
class SinusoidTerm:
    """``amplitude * sin(omega * t + phase)``; ``cos`` is ``phase = pi/2``."""

    amplitude: float
    omega: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        for name in ("amplitude", "omega", "phase"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name}: must be a finite number, got {v!r}")


class SinusoidSum:
    """Scalar reference ``offset + sum_i A_i sin(w_i t + p_i)`` with exact derivatives."""

    n_outputs = 1

    def __init__(self, terms: Sequence[SinusoidTerm], offset: float = 0.0, order: int = 2) -> None:
        if order < 0:
            raise ValueError(f"order: must be >= 0, got {order}")
        if not math.isfinite(offset):
            raise ValueError(f"offset: must be finite, got {offset}")
        self.terms = tuple(terms)
        self.offset = float(offset)
        self.order = int(order)
        self._a = np.array([tt.amplitude for tt in self.terms], dtype=float)
        self._w = np.array([tt.omega for tt in self.terms], dtype=float)
        self._p = np.array([tt.phase for tt in self.terms], dtype=float)

    def evaluate(self, t: float) -> FloatArray:
        out = np.empty((1, self.order + 1))
        ph = self._w * t + self._p
        for m in range(self.order + 1):
            # d^m/dt^m sin(w t + p) = w^m sin(w t + p + m pi/2)
            out[0, m] = float(np.sum(self._a * self._w**m * np.sin(ph + m * (math.pi / 2))))
        out[0, 0] += self.offset
        return out

    def evaluate_many(self, t: FloatArray) -> FloatArray:
        """Vectorised :meth:`evaluate`: shape (len(t), 1, order + 1)."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((t.size, 1, self.order + 1))
        ph = np.multiply.outer(t, self._w) + self._p
        for m in range(self.order + 1):
            out[:, 0, m] = np.sin(ph + m * (math.pi / 2)) @ (self._a * self._w**m)
        out[:, 0, 0] += self.offset
        return out


class ConstantReference:
    """Constant set-points (all derivatives zero)."""

    def __init__(self, values: Sequence[float], order: int = 2) -> None:
        v = np.asarray(values, dtype=float).reshape(-1)
        if not np.all(np.isfinite(v)):
            raise ValueError("values: must be finite")
        self.n_outputs = v.size
        self.order = int(order)
        self._out = np.zeros((v.size, self.order + 1))
        self._out[:, 0] = v

    def evaluate(self, t: float) -> FloatArray:
        return self._out.copy()


class SmoothStep:
    """Quintic (minimum-jerk) transition from ``y0`` to ``y1`` over ``[t0, t0 + T]``;
    continuous up to the second derivative."""

    n_outputs = 1

    def __init__(self, y0: float, y1: float, t0: float, duration: float, order: int = 2) -> None:
        if duration <= 0:
            raise ValueError(f"duration: must be > 0, got {duration}")
        self.y0, self.y1, self.t0, self.T, self.order = float(y0), float(y1), float(t0), float(duration), int(order)

    def evaluate(self, t: float) -> FloatArray:
        out = np.zeros((1, self.order + 1))
        s = min(max((t - self.t0) / self.T, 0.0), 1.0)
        inside = 0.0 < (t - self.t0) < self.T
        d = self.y1 - self.y0
        p = [10 * s**3 - 15 * s**4 + 6 * s**5,
             (30 * s**2 - 60 * s**3 + 30 * s**4) / self.T,
             (60 * s - 180 * s**2 + 120 * s**3) / self.T**2,
             (60 - 360 * s + 360 * s**2) / self.T**3]
        out[0, 0] = self.y0 + d * p[0]
        for m in range(1, min(self.order, 3) + 1):
            out[0, m] = d * p[m] if inside else 0.0
        return out


class MultiReference:
    """Stack scalar references into one multi-output reference (common ``order``)."""

    def __init__(self, parts: Sequence[SinusoidSum | ConstantReference | SmoothStep]) -> None:
        if not parts:
            raise ValueError("parts: need at least one reference")
        self.parts = tuple(parts)
        self.order = min(p.order for p in self.parts)
        self.n_outputs = sum(p.n_outputs for p in self.parts)

    def evaluate(self, t: float) -> FloatArray:
        return np.vstack([p.evaluate(t)[:, : self.order + 1] for p in self.parts])
