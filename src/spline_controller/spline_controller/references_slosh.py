"""The tilt-free lateral manoeuvre of the gimbal slosh models (pure numerics).

In body axes the lateral velocity obeys ``v_z' = theta' v_x + a_z``: a lateral-velocity
manoeuvre ``v_z,d(t)`` is produced either by lateral specific force ``a_z`` (which tilts the fuel
by ``-a_z / a_x``) or by pitching the vehicle (``theta' v_x``). :class:`TiltFreeReference`
pitches: after a switch time ``t0`` its attitude reference satisfies

    theta_d'(t) v_x(t) = w v_z,d'(t),

so the lateral specific force the manoeuvre needs is ``a_z,d = (1 - w) v_z,d'`` (zero for
``w = 1``). Before ``t0`` (while ``v_x`` is small) ``theta_d = 0`` and the manoeuvre is made by
lateral force. ``t0`` is a zero of ``cos(omega t + phase)``, so ``theta_d'`` is continuous there
(``theta_d''`` steps by ``-w A omega^2 sin(omega t0 + phase) / v_x(t0)``).

For ``v_z,d = offset + A sin(omega t + phase)`` and ``v_x = v_0 + a t`` (``a > 0``), with
``u = v_x(t)``, ``beta = omega / a``, ``gamma = phase - omega v_0 / a`` (so ``omega t + phase =
beta u + gamma``)::

    theta_d(t) = w (A omega / a) [cos(gamma) (Ci(beta u) - Ci(beta u_0))
                                  - sin(gamma) (Si(beta u) - Si(beta u_0))],   t >= t0,

``u_0 = v_x(t0)``; for ``a = 0``: ``theta_d = w A (sin(omega t + phase) - sin(omega t0 + phase)) / v_0``.
All rows are exact (scipy's ``sici``), no quadrature.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["TiltFreeReference", "first_cos_zero"]


def first_cos_zero(omega: float, phase: float, t_from: float) -> float:
    """The first ``t >= t_from`` with ``cos(omega t + phase) = 0`` (``omega > 0``)."""
    k = math.ceil((omega * t_from + phase - math.pi / 2) / math.pi - 1e-12)
    return (math.pi / 2 + k * math.pi - phase) / omega



def _sici(x):
    """``scipy.special.sici`` (imported on first use: building any controller imports this
    module, and only the slosh references need scipy.special)."""
    from scipy.special import sici  # noqa: PLC0415

    return sici(x)

class TiltFreeReference:
    """``v_z,d`` (a sinusoid) and the attitude ``theta_d`` that produces it by pitching.

    Parameters
    ----------
    n_outputs : int
        Rows of :meth:`evaluate` (the plant's outputs).
    vz_row, theta_row : int
        Rows of ``v_z`` and ``theta``.
    others : mapping row -> reference with ``evaluate_many``, optional
        The other rows (e.g. ``psi``, reported only); a row given nowhere is zero.
    tracked : sequence of bool, optional
        One per row (default: ``v_z`` and ``theta`` tracked, the others not).
    amplitude, omega, phase, offset : float
        ``v_z,d = offset + amplitude sin(omega t + phase)`` [m/s]; ``omega > 0`` [rad/s].
    v_x0, a_x : float
        Axial velocity ``v_x(t) = v_x0 + a_x t`` [m/s]; ``a_x >= 0`` and ``v_x(t0) > 0``.
    weight : float
        ``w`` in ``[0, 1]``: the share of ``v_z,d'`` produced by pitching after ``t0``.
    pitch_from : float
        ``t0`` is the first zero of ``cos(omega t + phase)`` at or after this time [s].
    order : {1, 2}
    """

    def __init__(self, n_outputs: int, vz_row: int, theta_row: int, *, amplitude: float, omega: float,
                 phase: float = 0.0, offset: float = 0.0, v_x0: float, a_x: float, weight: float = 1.0,
                 pitch_from: float = 0.0, order: int = 2, others: Mapping[int, Any] | None = None,
                 tracked: Sequence[bool] | None = None) -> None:
        vals = {"amplitude": amplitude, "omega": omega, "phase": phase, "offset": offset, "v_x0": v_x0,
                "a_x": a_x, "weight": weight, "pitch_from": pitch_from}
        for name, v in vals.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name}: must be a finite number, got {v!r}")
        if omega <= 0:
            raise ValueError(f"omega: must be > 0, got {omega}")
        if a_x < 0:
            raise ValueError(f"a_x: the axial velocity must not decrease (a_x >= 0), got {a_x}")
        if not 0.0 <= weight <= 1.0:
            raise ValueError(f"weight: must be in [0, 1], got {weight}")
        if pitch_from < 0:
            raise ValueError(f"pitch_from: must be >= 0, got {pitch_from}")
        if order not in (1, 2):
            raise ValueError(f"order: must be 1 or 2 (theta_d and its first two derivatives), got {order!r}")
        if not (0 <= vz_row < n_outputs and 0 <= theta_row < n_outputs and vz_row != theta_row):
            raise ValueError(f"rows: v_z row {vz_row} and theta row {theta_row} must be distinct rows of {n_outputs}")
        self.n_outputs, self.vz_row, self.theta_row, self.order = int(n_outputs), int(vz_row), int(theta_row), int(order)
        self.A, self.omega, self.phase, self.offset = float(amplitude), float(omega), float(phase), float(offset)
        self.v_x0, self.a_x, self.weight = float(v_x0), float(a_x), float(weight)
        self.t0 = first_cos_zero(self.omega, self.phase, float(pitch_from))
        self.u0 = self.v_x0 + self.a_x * self.t0
        if not self.u0 > 0:
            raise ValueError(f"v_x0: the axial velocity at the switch time t0 = {self.t0:.6g} s is "
                             f"{self.u0:.6g} m/s; pitching needs v_x(t0) > 0 (raise pitch_from)")
        self.others = dict(others or {})
        for row, part in self.others.items():
            if row in (self.vz_row, self.theta_row) or not 0 <= row < self.n_outputs:
                raise ValueError(f"others: row {row} is not a free row of {self.n_outputs}")
            if getattr(part, "order", self.order) < self.order or getattr(part, "n_outputs", 1) != 1:
                raise ValueError(f"others: row {row} must be one output with {self.order} derivatives")
        if tracked is None:
            tracked = [i in (self.vz_row, self.theta_row) for i in range(self.n_outputs)]
        if len(tracked) != self.n_outputs:
            raise ValueError(f"tracked: expected {self.n_outputs} flags, got {len(tracked)}")
        self.tracked = tuple(bool(b) for b in tracked)
        if self.a_x > 0:
            self._beta = self.omega / self.a_x
            self._gamma = self.phase - self.omega * self.v_x0 / self.a_x
            si0, ci0 = _sici(self._beta * self.u0)
            self._si0, self._ci0 = float(si0), float(ci0)

    def v_x(self, t: FloatArray | float) -> FloatArray | float:
        """The axial velocity the reference assumes [m/s]."""
        return self.v_x0 + self.a_x * np.asarray(t, dtype=float)

    def _theta(self, t: FloatArray) -> FloatArray:
        """``theta_d, theta_d', theta_d''`` at ``t >= t0``, shape (3, len(t))."""
        w, A, om = self.weight, self.A, self.omega
        ph = om * t + self.phase
        c, s = np.cos(ph), np.sin(ph)
        u = self.v_x0 + self.a_x * t
        if self.a_x > 0:
            si, ci = _sici(self._beta * u)
            g = self._gamma
            th = w * (A * om / self.a_x) * (math.cos(g) * (ci - self._ci0) - math.sin(g) * (si - self._si0))
        else:
            th = w * A * (s - math.sin(om * self.t0 + self.phase)) / self.v_x0
        thd = w * A * om * c / u
        thdd = w * A * om * (-om * s * u - c * self.a_x) / u**2
        return np.array([th, thd, thdd])

    def evaluate_many(self, t: FloatArray) -> FloatArray:
        """Values and derivatives at every time in ``t``: shape (len(t), n_outputs, order + 1)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t.size, self.n_outputs, self.order + 1))
        ph = self.omega * t + self.phase
        for m in range(self.order + 1):
            out[:, self.vz_row, m] = self.A * self.omega**m * np.sin(ph + m * (math.pi / 2))
        out[:, self.vz_row, 0] += self.offset
        for row, part in self.others.items():
            out[:, row, :] = np.asarray(part.evaluate_many(t), dtype=float)[:, 0, : self.order + 1]
        on = t >= self.t0
        if np.any(on):
            out[on, self.theta_row, :] = self._theta(t[on])[: self.order + 1].T
        return out

    def evaluate(self, t: float) -> FloatArray:
        """Values and derivatives, shape (n_outputs, order + 1)."""
        return self.evaluate_many(np.array([float(t)]))[0]

    def lateral_specific_force(self, t: FloatArray | float) -> FloatArray:
        """``a_z,d = v_z,d' - theta_d' v_x``: the lateral specific force the reference demands [m/s^2]."""
        r = self.evaluate_many(np.atleast_1d(np.asarray(t, dtype=float)))
        return r[:, self.vz_row, 1] - r[:, self.theta_row, 1] * self.v_x(np.atleast_1d(t))

    @staticmethod
    def rows_of(outputs: Sequence[str]) -> tuple[int, int]:
        """Rows of ``v_z`` and ``theta`` among the plant's output names (``ValueError`` if absent)."""
        names = list(outputs)
        missing = [n for n in ("v_z", "theta") if n not in names]
        if missing:
            raise ValueError(f"outputs: the plant has no {missing} output (outputs: {names})")
        return names.index("v_z"), names.index("theta")
