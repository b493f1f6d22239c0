"""The seed's SISO slosh controller (5.22)-(5.53), run as literally as it can be run.

This is a *demonstration of the seed's design*, kept so that its failure shows in the metrics
(``docs/slosh_control.md``). The well-defined design is :class:`.sliding.SlidingSplineController`.

What "literally" means (every choice forced by a gap in the seed):

- ``alpha_i`` are never defined and ``z_i = x_i - y_d^(i-1) - alpha_i`` with
  ``alpha_i = alpha_i(z_i, ...)`` is circular, so ``alpha_i = 0`` (and ``alpha_i' = 0``):
  ``z = (theta - y_d, theta_dot - y_d', theta_f_dot - y_d'', psi - y_d''')`` (5.22)-(5.25).
  (``z_3``, ``z_4`` compare slosh states with derivatives of the attitude reference: the plant is
  not in chain form.)
- Control (5.45) with the known ``f_o1 = x_2``, ``f_o4 = x_3 - x_2`` and spline ``f_hat_2``,
  ``f_hat_3``, ``g_hat_2``, ``g_hat_3``::

      u = [sum_i z_i (y_d^(i) - f_hat_i) - lam sum_i z_i^2] / (z_2 g_hat_2 + z_3 g_hat_3)

  which needs ``y_d`` up to its 4th derivative. The denominator goes to 0/0 exactly when tracking
  succeeds; it is guarded: ``|D| >= d_min`` (sign kept; ``D = 0`` -> ``+d_min``), each guarded
  sample counted (``counters["denominator_guard"]``) and logged at a throttled rate, and the
  command limited to ``|u| <= u_max`` (``counters["saturated"]``).
- Laws (5.52)-(5.53): normalised gradient with ``epsilon = theta_hat^T phi`` (no measured signal),
  ``theta_hat' = -Gamma phi epsilon / (1 + kappa phi^T phi)``, then box projection. They only
  shrink the estimates towards 0 (clipped at the box): nothing is learnt.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ...adaptation import AdaptiveSpline
from ..base import ControllerBase, Tunable
from .channels import Approx, Feature

FloatArray = NDArray[np.float64]

__all__ = ["SeedSISOController"]


class SeedSISOController(ControllerBase):
    """The seed's (5.45) with (5.52)/(5.53) for the SISO slosh plant (guarded, see module doc).

    Parameters
    ----------
    features : sequence of Feature, length 4
        ``(theta, theta_dot, theta_f_dot, psi)`` = the seed's ``x_1 .. x_4``.
    f2, f3, g2, g3 : AdaptiveSpline or float
        Estimates of (5.15)/(5.16), evaluated on ``inputs``.
    inputs : sequence of int
        Feature indices fed to the splines (the seed's (5.17): all four states).
    lam : float or sequence of 4 floats
        ``lambda_i > 0``.
    kappa : float
        Normalisation ``kappa >= 0`` of (5.48)/(5.49).
    d_min : float
        Smallest admitted ``|z_2 g_hat_2 + z_3 g_hat_3|`` (> 0).
    u_max : float
        Command limit [N] (> 0).
    adapt : bool
        Run the laws.

    Notes
    -----
    Tunable gains (:meth:`~..base.ControllerBase.set_tunable`): ``lam_1`` .. ``lam_4``
    (``> 0``), ``kappa`` (``>= 0``) and, with ``adapt``, ``<f2|f3|g2|g3>.gamma`` (``>= 0``) of
    each adaptive estimate with a uniform ``Gamma``.
    """

    def __init__(
        self,
        features: Sequence[Feature],
        f2: Approx,
        f3: Approx,
        g2: Approx,
        g3: Approx,
        inputs: Sequence[int],
        *,
        lam: float | Sequence[float] = 1.0,
        kappa: float = 1.0,
        d_min: float = 1e-6,
        u_max: float = 1000.0,
        adapt: bool = True,
    ) -> None:
        if len(features) != 4:
            raise ValueError(f"features: need (theta, theta_dot, theta_f_dot, psi), got {len(features)}")
        self._feat = [(f.plus, f.other, f.sign) for f in features]
        lam_l = [float(lam)] * 4 if isinstance(lam, (int, float)) else [float(v) for v in lam]
        if len(lam_l) != 4 or any(not math.isfinite(v) or v <= 0 for v in lam_l):
            raise ValueError(f"lam: need one value > 0 or four, got {lam!r}")
        self.lam = lam_l
        for nm, v in (("kappa", kappa), ("d_min", d_min), ("u_max", u_max)):
            if not math.isfinite(v) or v < 0 or (nm != "kappa" and v == 0):
                raise ValueError(f"{nm}: must be finite and {'>= 0' if nm == 'kappa' else '> 0'}, got {v}")
        self.kappa, self.d_min, self.u_max = float(kappa), float(d_min), float(u_max)
        self.est = (f2, f3, g2, g3)
        self.inputs = tuple(int(i) for i in inputs)
        if any(i < 0 or i >= 4 for i in self.inputs):
            raise ValueError(f"inputs: feature indices must lie in [0, 4), got {self.inputs}")
        for a in self.est:
            if isinstance(a, AdaptiveSpline) and a.basis.d != len(self.inputs):
                raise ValueError(f"inputs: a {a.basis.d}-D spline was given {len(self.inputs)} inputs")
        self.adapt = bool(adapt)
        self._D = 0.0
        self._z = [0.0] * 4
        super().__init__(n_inputs=1)

    def _tunable_gains(self) -> list[Tunable]:
        def set_lam(i: int, v: float) -> None:
            lam = list(self.lam)
            lam[i] = v
            self.lam = lam

        def set_kappa(v: float, dt: float | None) -> None:
            self.kappa = v

        out = [Tunable(f"lam_{i + 1}", f"lambda_{i + 1} [1/s] of the seed's (5.45), > 0", lambda i=i: self.lam[i],
                       lambda v, dt, i=i: set_lam(i, v), 0.0, strict=True) for i in range(4)]
        out.append(Tunable("kappa", "normalisation kappa of the laws (5.48)/(5.49), >= 0", lambda: self.kappa,
                           set_kappa))
        if self.adapt:
            for nm, a in zip(("f2", "f3", "g2", "g3"), self.est):
                if isinstance(a, AdaptiveSpline) and a.uniform_gamma is not None:
                    out.append(Tunable(f"{nm}.gamma", f"adaptation gain Gamma = gamma I of {nm}, >= 0; 0 freezes it",
                                       lambda a=a: float(a.gamma[0]), lambda v, dt, a=a: a.set_gamma(v)))
        return out

    def reset_state(self) -> None:
        for a in self.est:
            if isinstance(a, AdaptiveSpline):
                a.reset()
        self.counters.update({"denominator_guard": 0, "saturated": 0})

    def _eval(self, a: Approx, zin: FloatArray | float) -> float:
        if isinstance(a, AdaptiveSpline):
            return a(zin)
        return float(a)

    def compute(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        xl = x.tolist()
        xs = [xl[p] if o < 0 else xl[p] + s * xl[o] for p, o, s in self._feat]
        rl = r.tolist()[0]
        if len(rl) < 5:
            raise ValueError("r: the seed's (5.45) needs y_d up to its 4th derivative (reference order >= 4)")
        z = [xs[i] - rl[i] for i in range(4)]
        zin: FloatArray | float = xs[self.inputs[0]] if len(self.inputs) == 1 else np.array([xs[i] for i in self.inputs])
        f2, f3, g2, g3 = (self._eval(a, zin) for a in self.est)
        fhat = [xs[1], f2, f3, xs[2] - xs[1]]  # f_o1 = x2, f_o4 = x3 - x2 (known)
        num = 0.0
        for i in range(4):
            num += z[i] * (rl[i + 1] - fhat[i]) - self.lam[i] * z[i] * z[i]
        D = z[1] * g2 + z[2] * g3
        if not abs(D) >= self.d_min:
            self.counters["denominator_guard"] += 1
            self._log.warning("denominator_guard", f"t={t}: |z2 g2 + z3 g3| = {abs(D):.3g} < d_min; guarded")
            D = math.copysign(self.d_min, D) if D != 0.0 else self.d_min
        u = num / D
        if not abs(u) <= self.u_max:
            self.counters["saturated"] += 1
            u = math.copysign(self.u_max, u) if not math.isnan(u) else 0.0
        if self.adapt and math.isfinite(u):
            for a in self.est:
                if isinstance(a, AdaptiveSpline):
                    a.adapt_normalized(dt, 0.0, self.kappa)  # epsilon = theta_hat^T phi (the seed's)
        self._D, self._z = D, z
        return np.array([u])

    def estimates(self) -> dict[str, FloatArray | float]:
        names = ("f2", "f3", "g2", "g3")
        return {n: (a.theta if isinstance(a, AdaptiveSpline) else float(a)) for n, a in zip(names, self.est)}

    def log(self) -> dict[str, float]:
        return {"denominator": self._D, "z1": self._z[0], "z2": self._z[1], "z3": self._z[2], "z4": self._z[3]}
