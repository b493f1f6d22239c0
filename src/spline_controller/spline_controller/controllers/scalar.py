"""Scalar tracking controllers of Sections 1.1 and 2.2.

Plant ``xdot = f(x) + g(x) u``, ``y = x``; error ``e = y - y_d`` (project convention). Control
(1.2)/(2.8) in that convention::

    u = (-lam * e - f_hat(x) + yd_dot) / g_hat(x)

so that ``edot = -lam e + (f - f_hat) + (g - g_hat) u``. With
``V = e^2/2 + theta_f_tilde^T Gamma_f^-1 theta_f_tilde / 2 + (same for g)`` the laws
``theta_f_hat_dot = Gamma_f e phi_f`` and ``theta_g_hat_dot = Gamma_g e u phi_g`` give
``Vdot = -lam e^2`` (derivation in ``docs/adaptive_laws.md``). The seed's (2.15)/(2.16) are these
laws written for ``e = y - y_d``; applied with its own ``e = y_d - y`` they are unstable.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..adaptation import AdaptiveSpline
from .base import ControllerBase, Tunable

FloatArray = NDArray[np.float64]

__all__ = ["ScalarTrackingController"]

Approx = AdaptiveSpline | Callable[[float], float] | float


class ScalarTrackingController(ControllerBase):
    """``u = (-lam e - f_hat + yd_dot) / g_hat`` with fixed or adaptive ``f_hat``, ``g_hat``.

    Parameters
    ----------
    lam : float
        Error gain ``lambda > 0`` [1/s].
    f_hat : AdaptiveSpline, callable or float
        Drift estimate. An :class:`AdaptiveSpline` with ``adapt=True`` learns by the law its
        gains configure (:meth:`AdaptiveSpline.adapt`: the gradient law, with the optional
        sigma-/e-modification, dead zone and projection); a callable or constant is fixed.
    g_hat : AdaptiveSpline, callable or float, default 1
        Input-gain estimate. When adaptive, its projection box must keep it >= ``g_min`` > 0
        (checked: with a partition of unity, ``theta_g >= g_min`` component-wise implies
        ``g_hat >= g_min`` everywhere).
    adapt : bool
        Run the update laws (``False`` freezes the estimates: the ``*_frozen`` twins).

    Notes
    -----
    Tunable gains (:meth:`~.base.ControllerBase.set_tunable`): ``lam`` (``> 0``) and, with
    ``adapt``, ``f_hat.gamma`` / ``g_hat.gamma`` (``>= 0``; 0 freezes that estimate) of each
    adaptive estimate with a uniform ``Gamma``.
    """

    def __init__(self, lam: float, f_hat: Approx = 0.0, g_hat: Approx = 1.0, *, adapt: bool = True) -> None:
        if not math.isfinite(lam) or lam <= 0:
            raise ValueError(f"lam: must be finite and > 0, got {lam}")
        self.lam = float(lam)
        self.f_hat = f_hat
        self.g_hat = g_hat
        self.adapt = bool(adapt)
        if isinstance(g_hat, AdaptiveSpline):
            if not np.all(g_hat.lower > 0):
                raise ValueError("g_hat: an adaptive g_hat needs a projection lower bound > 0 "
                                 "(the control law divides by it)")
        elif not callable(g_hat) and (not math.isfinite(g_hat) or g_hat == 0):
            raise ValueError(f"g_hat: a constant g_hat must be finite and nonzero, got {g_hat}")
        self._last_f = 0.0
        self._last_g = 1.0
        super().__init__(n_inputs=1)

    def _tunable_gains(self) -> list[Tunable]:
        def set_lam(v: float, dt: float | None) -> None:
            self.lam = v

        out = [Tunable("lam", "error gain lambda [1/s] of u = (-lambda e - f_hat + yd_dot) / g_hat, > 0",
                       lambda: self.lam, set_lam, 0.0, strict=True)]
        if self.adapt:
            for nm, a in (("f_hat", self.f_hat), ("g_hat", self.g_hat)):
                if isinstance(a, AdaptiveSpline) and a.uniform_gamma is not None:
                    out.append(Tunable(
                        f"{nm}.gamma", f"adaptation gain Gamma = gamma I of {nm} (gradient law), >= 0; "
                        "0 freezes the estimate",
                        lambda a=a: float(a.gamma[0]), lambda v, dt, a=a: a.set_gamma(v)))
        return out

    def reset_state(self) -> None:
        for a in (self.f_hat, self.g_hat):
            if isinstance(a, AdaptiveSpline):
                a.reset()

    @staticmethod
    def _eval(a: Approx, x: float) -> float:
        if isinstance(a, AdaptiveSpline):
            return a((x,))
        if callable(a):
            return float(a(x))
        return float(a)

    def compute(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        xs = float(x[0])
        e = xs - float(r[0, 0])
        fh = self._eval(self.f_hat, xs)
        gh = self._eval(self.g_hat, xs)
        u = (-self.lam * e - fh + float(r[0, 1])) / gh
        if self.adapt:
            # s = e for both laws: the dead zone and the e-modification look at the tracking error
            if isinstance(self.f_hat, AdaptiveSpline):
                self.f_hat.adapt(dt, e)
            if isinstance(self.g_hat, AdaptiveSpline):
                self.g_hat.adapt(dt, e * u, e)
        self._last_f, self._last_g = fh, gh
        return np.array([u])

    def estimates(self) -> dict[str, FloatArray]:
        """Coefficient vectors of the adaptive estimates (``f_hat``, ``g_hat``), by name."""
        return {nm: a.theta for nm, a in (("f_hat", self.f_hat), ("g_hat", self.g_hat))
                if isinstance(a, AdaptiveSpline)}

    def parameter_peak(self) -> float | None:
        if not self.adapt:
            return None
        peaks = [a.max_abs() for a in (self.f_hat, self.g_hat) if isinstance(a, AdaptiveSpline)]
        return max(peaks) if peaks else None

    def log(self) -> dict[str, float]:
        return {"f_hat": self._last_f, "g_hat": self._last_g}
