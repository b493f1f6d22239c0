"""Reference signals with analytic time derivatives (pure numerics).

Every reference has ``order`` (how many derivatives it provides),
``evaluate(t) -> ndarray, shape (n_outputs, order + 1)`` whose row ``i`` is
``[y_d_i(t), y_d_i'(t), ..., y_d_i^(order)(t)]``, and ``tracked`` (one bool per output: ``False``
marks an output that is only reported, whose row is a placeholder the metrics leave out).

:class:`ReferenceModel` is the one stateful reference: the sampled state of a linear reference
model, a function of the sample index ``k = t / dt``.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["SinusoidTerm", "SinusoidSum", "MultiReference", "ConstantReference", "SmoothStep", "ReferenceModel"]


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

    def __init__(self, terms: Sequence[SinusoidTerm], offset: float = 0.0, order: int = 2,
                 tracked: bool = True) -> None:
        if order < 0:
            raise ValueError(f"order: must be >= 0, got {order}")
        if not math.isfinite(offset):
            raise ValueError(f"offset: must be finite, got {offset}")
        self.terms = tuple(terms)
        self.offset = float(offset)
        self.order = int(order)
        self.tracked = (bool(tracked),)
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
        self.tracked = (True,) * v.size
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
        self.tracked = (True,)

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
        self.tracked = tuple(b for p in self.parts for b in p.tracked)

    def evaluate(self, t: float) -> FloatArray:
        return np.vstack([p.evaluate(t)[:, : self.order + 1] for p in self.parts])


class ReferenceModel:
    """Sampled state of the linear reference model ``x_m[k+1] = Phi x_m[k] + Gamma r_vec[k]``.

    The reference of a state-tracking design (Chapter 6, (6.24)): its outputs are the ``n``
    states of the model, which the plant's states are to follow. ``r_vec[k] = gains * r(t_k)``
    with ``r`` a scalar :class:`SinusoidSum` (the command); ``Phi``, ``Gamma`` are the ZOH-matched
    matrices of ``xdot_m = A_m x_m + B r_vec`` over one period ``dt``.

    Row ``i`` of :meth:`evaluate` is ``[x_m_i(t_k)]`` (``order`` 0) or
    ``[x_m_i(t_k), xdot_m_i(t_k)]`` (``order`` 1) with ``xdot_m = A_m x_m + B r_vec`` at the
    sample: the derivative of (6.24) at ``t_k``, from which a controller recovers
    ``r_vec = B^+ (xdot_m - A_m x_m)`` exactly (``B`` of full column rank).

    Evaluation is defined on the sample grid only: ``t`` must be ``k dt`` (``k >= 0``) to
    ``1e-9 dt``, otherwise :class:`ValueError` (a ZOH-matched model has no value between
    samples). ``x_m[k]`` is computed lazily and deterministically (same arithmetic whatever
    the order of the calls): the model is stepped forward from a cursor, and checkpoints every
    :attr:`CHECKPOINT` samples make a step back cost at most that many steps, so a long run
    keeps ``O(k / CHECKPOINT)`` states in memory.

    Parameters
    ----------
    Phi : array_like, shape (n, n)
    Gamma, B : array_like, shape (n, m)
    A_m : array_like, shape (n, n)
    x_m0 : array_like, shape (n,)
        ``x_m[0]`` (the state at ``t = 0``).
    command : SinusoidSum
        The scalar command ``r(t)`` (only its value is used).
    gains : array_like, shape (m,)
    dt : float
        Sample period [s], > 0.
    order : {0, 1}
    """

    CHECKPOINT = 1024

    def __init__(self, Phi, Gamma, A_m, B, x_m0, command: SinusoidSum, gains, dt: float, order: int = 1) -> None:
        def mat(name: str, v, shape: tuple[int, ...]) -> FloatArray:
            a = np.array(v, dtype=float)
            if a.shape != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: not finite")
            return a

        B = np.asarray(B, dtype=float)
        if B.ndim != 2:
            raise ValueError(f"B: expected a matrix, got shape {B.shape}")
        n, m = B.shape
        self.B = mat("B", B, (n, m))
        self.Phi, self.Gamma = mat("Phi", Phi, (n, n)), mat("Gamma", Gamma, (n, m))
        self.A_m = mat("A_m", A_m, (n, n))
        self.x_m0 = mat("x_m0", x_m0, (n,))
        self.gains = mat("gains", gains, (m,))
        if not isinstance(command, SinusoidSum):
            raise ValueError(f"command: expected SinusoidSum, got {type(command).__name__}")
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be finite and > 0, got {dt!r}")
        if order not in (0, 1):
            raise ValueError(f"order: must be 0 or 1, got {order!r}")
        self.command, self.dt, self.order = command, float(dt), int(order)
        self.n_outputs = n
        self.tracked = (True,) * n
        self._Phil, self._Gaml = self.Phi.tolist(), self.Gamma.tolist()
        self._gl = self.gains.tolist()
        self._n, self._m = n, m
        self._checkpoints: list[list[float]] = [self.x_m0.tolist()]
        self._k, self._x = 0, self.x_m0.tolist()
        self._Aml, self._Bl = self.A_m.tolist(), self.B.tolist()
        self._r_k, self._r = -1, [0.0] * m

    def sample_index(self, t: float) -> int:
        """``k`` with ``t = k dt`` (:class:`ValueError` off the sample grid or for ``t < 0``)."""
        t = float(t)
        k = round(t / self.dt) if math.isfinite(t) else -1
        if k < 0 or abs(t - k * self.dt) > 1e-9 * self.dt:
            raise ValueError(f"t: {t!r} is not a sample time k dt (k >= 0, dt = {self.dt}) of the sampled "
                             "reference model")
        return int(k)

    def r_vec(self, k: int) -> list[float]:
        """``r_vec[k] = gains * r(k dt)``."""
        if k != self._r_k:
            r0 = float(self.command.evaluate(k * self.dt)[0, 0])
            self._r_k, self._r = k, [g * r0 for g in self._gl]
        return self._r

    def _step(self, x: list[float], k: int) -> list[float]:
        r = self.r_vec(k)
        out = []
        for Pi, Gi in zip(self._Phil, self._Gaml):
            acc = 0.0  # one left-to-right sum: the same rounding whoever steps the model
            for a, b in zip(Pi, x):
                acc += a * b
            for a, b in zip(Gi, r):
                acc += a * b
            out.append(acc)
        return out

    def state(self, k: int) -> FloatArray:
        """``x_m[k]``, shape (n,) (``k >= 0``)."""
        if k < self._k:  # step back: restart from the last checkpoint at or before k
            c = k // self.CHECKPOINT
            self._k, self._x = c * self.CHECKPOINT, list(self._checkpoints[c])
        while self._k < k:
            self._x = self._step(self._x, self._k)
            self._k += 1
            if self._k % self.CHECKPOINT == 0 and self._k // self.CHECKPOINT == len(self._checkpoints):
                self._checkpoints.append(list(self._x))
        return np.array(self._x)

    def _row(self, k: int) -> FloatArray:
        self.state(k)
        x = self._x
        if self.order == 0:
            return np.array(x)[:, None]
        r = self.r_vec(k)
        rows = []
        for xi, Ai, Bi in zip(x, self._Aml, self._Bl):
            acc = 0.0
            for a, b in zip(Ai, x):
                acc += a * b
            for a, b in zip(Bi, r):
                acc += a * b
            rows.append((xi, acc))
        return np.array(rows)

    def evaluate(self, t: float) -> FloatArray:
        """Shape (n, order + 1): ``x_m(t_k)`` and (order 1) ``xdot_m(t_k)``; ``t = k dt``."""
        return self._row(self.sample_index(t))

    def evaluate_many(self, t: FloatArray) -> FloatArray:
        """Vectorised :meth:`evaluate` over sample times: shape (len(t), n, order + 1)."""
        ks = [self.sample_index(tt) for tt in np.asarray(t, dtype=float).ravel()]
        out = np.empty((len(ks), self._n, self.order + 1))
        for j in np.argsort(ks, kind="stable"):  # one forward sweep for any order of times
            out[j] = self._row(ks[j])
        return out
