"""One jet channel's adaptive inverse (6.8) with the laws (6.26)-(6.31) and the projection (6.34)-(6.36).

The slope, value and gradient step of ``N_hat`` run in
:data:`~spline_controller._kernels.tensor2_slope_step` (compiled when numba is available).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ... import _kernels
from ...adaptation import AdaptiveSpline
from ._util import _clamp
from .envelope import JetEnvelope
from .spline_spec import JetSplineSpec

__all__ = ["JetInverseCompensator", "FreezeMode", "HAVE_NUMBA_KERNEL"]

FreezeMode = Literal["at_limit", "always", "never"]

#: Whether :data:`_n_law` is the compiled kernel.
HAVE_NUMBA_KERNEL = _kernels.HAVE_NUMBA
#: Slope, value and gradient step of ``N_hat`` (compiled) and its plain-Python source.
_n_law = _kernels.tensor2_slope_step
_n_law_impl = _kernels.tensor2_slope_step_py

#: Magnitude beyond which ``s = c e^T P B_i`` is saturated inside the laws (non-physical values;
#: keeps every increment finite so the projection can act, see :meth:`JetInverseCompensator.adapt`).
_S_MAX = 1e9


class JetInverseCompensator:
    """One channel's adaptive inverse: ``N_hat(v, alpha)``, ``NI_hat(u, alpha)`` and ``beta_hat``.

    Parameters
    ----------
    envelope : JetEnvelope
        Known drive and deflection limits of the jet.
    spec : JetSplineSpec, optional
        Grids, initial values, gains and boxes (defaults: the project's choice).
    law_signs : {"derived", "seed_printed"}
        ``"derived"``: the laws from the Lyapunov function (docs). ``"seed_printed"``: the signs
        printed in (6.29)/(6.30), kept to show that they are wrong (tests).
    freeze : {"at_limit", "always", "never"}
        When the demand is saturated: freeze the laws only if the inverse already asks for the
        drive limit on that side (``"at_limit"``, default), on every saturated sample
        (``"always"``) or never.

    Attributes
    ----------
    n_hat, ni_hat : AdaptiveSpline
        ``N_hat`` (6.4) over ``TensorBSplineBasis((v, alpha))`` and ``NI_hat`` (6.8) over
        ``TensorBSplineBasis((u, alpha))``.
    beta : list of 4 float
        ``beta_hat`` of (6.20).

    Notes
    -----
    Call :meth:`command` once per sample, then :meth:`adapt` (it uses the regressor cached by
    :meth:`command`).
    """

    def __init__(self, envelope: JetEnvelope, spec: JetSplineSpec | None = None, *,
                 law_signs: Literal["derived", "seed_printed"] = "derived",
                 freeze: FreezeMode = "at_limit") -> None:
        if law_signs not in ("derived", "seed_printed"):
            raise ValueError(f"law_signs: must be 'derived' or 'seed_printed', got {law_signs!r}")
        if freeze not in ("at_limit", "always", "never"):
            raise ValueError(f"freeze: must be 'at_limit', 'always' or 'never', got {freeze!r}")
        if not isinstance(envelope, JetEnvelope):
            raise ValueError(f"envelope: expected JetEnvelope, got {type(envelope).__name__}")
        self.envelope = envelope
        self.spec = spec = spec or JetSplineSpec()
        b_n, b_s = spec.bases(envelope)
        self.n_hat = AdaptiveSpline(b_n, spec.theta0_N, spec.gamma_N, lower=spec.lower_N, upper=spec.upper_N)
        self.ni_hat = AdaptiveSpline(b_s, spec.theta0_s, spec.gamma_s, lower=spec.lower_s, upper=spec.upper_s)
        self.law_signs = law_signs
        self._sign = 1.0 if law_signs == "derived" else -1.0
        self.freeze = freeze
        bv, ba = b_n.bases
        self._kargs = (bv.a, bv.scale, bv.n, bv.k, ba.a, ba.scale, ba.n, ba.k, b_n.strides[0])
        self._out = np.zeros(2)
        self._gb = list(spec.gamma_beta)
        self._blo, self._bhi = list(spec.beta_lower), list(spec.beta_upper)
        self.reset()

    def reset(self) -> None:
        """Estimates back to their initial values."""
        self.n_hat.reset()
        self.ni_hat.reset()
        self.beta = list(self.spec.beta0)
        self.saturated = 0  # -1 below, +1 above the reachable range, 0 inside (last sample)
        self.v = self.envelope.v_min
        self.v_raw = 0.0
        self.u_sat = 0.0
        self.alpha = self.envelope.alpha_min
        self.slope = 0.0
        self.u_hat = 0.0
        self.frozen = False
        self._cached = False
        self._omega = self._compute_omega()

    # -- bound -----------------------------------------------------------------------------
    def _compute_omega(self) -> tuple[float, float, float, float]:
        wn = self.n_hat._w
        ws = self.ni_hat._w
        ts2 = float(np.dot(ws, ws))
        return 1.0, math.sqrt(float(np.dot(wn, wn))), math.sqrt(ts2), ts2

    def omega(self) -> tuple[float, float, float, float]:
        """``Omega = [1, ||theta_N||, ||theta_s||, ||theta_s||^2]`` (Lemma 2), 2-norms."""
        return self._omega

    def bound(self) -> float:
        """``eta_hat = beta_hat^T Omega`` (6.20)."""
        b, om = self.beta, self._omega
        return b[0] * om[0] + b[1] * om[1] + b[2] * om[2] + b[3] * om[3]

    # -- per sample ------------------------------------------------------------------------
    def command(self, u_demand: float, alpha_deg: float) -> float:
        """Jet drive ``v`` [V^2] in ``[v_min, v_max]`` for the absolute deflection demand [deg].

        The demand is saturated to ``[u_min(alpha), u_max(alpha)]`` (NaN -> ``u_min``), then
        ``v = clip(NI_hat(u, alpha), v_min, v_max)``. Always finite.
        """
        env = self.envelope
        a = env.clamp_alpha(alpha_deg)
        lo, hi = env.u_range(a)
        if u_demand >= lo:
            if u_demand > hi:
                u_c, sat = hi, 1
            else:
                u_c, sat = u_demand, 0
        else:
            u_c, sat = lo, -1
        v_raw = self.ni_hat((u_c, a))  # caches B_s(u_c, a) for adapt()
        self.v = _clamp(v_raw, env.v_min, env.v_max)
        self.v_raw, self.u_sat, self.alpha, self.saturated = v_raw, u_c, a, sat
        self._cached = True
        return self.v

    def adapt(self, dt: float, s: float, enabled: bool = True) -> bool:
        """One Euler step of (6.26)-(6.31) with ``s = c e^T P B_i``, then projection.

        Also refreshes :attr:`slope` (``dN_hat/dv``) and :attr:`u_hat` (``N_hat(v, alpha)``)
        at the applied drive. Returns whether the laws ran (not when ``enabled`` is false,
        ``s`` or ``dt`` is not finite, or the saturation rule froze them). ``|s|`` above 1e9
        (non-physical) is saturated so that no increment overflows before the projection.
        """
        if not self._cached:
            raise RuntimeError("call command() before adapt()")
        env = self.envelope
        sat = self.saturated
        frozen = not enabled or not math.isfinite(s) or not (0.0 < dt < math.inf)
        if not frozen and abs(s) > _S_MAX:  # non-physical: keeps every product below finite
            s = math.copysign(_S_MAX, s)
        if sat and not frozen:
            fm = self.freeze
            if fm == "always" or (fm == "at_limit" and ((sat > 0 and self.v_raw >= env.v_max)
                                                        or (sat < 0 and self.v_raw <= env.v_min))):
                frozen = True
        self.frozen = frozen and enabled
        nh = self.n_hat
        sg = self._sign
        gain = 0.0 if frozen else dt * sg * s * self.v_raw  # (6.29): +Gamma_N s (theta_s^T B_s) dB_N/dv
        out = self._out
        _n_law(nh._w, nh.gamma, nh.lower, nh.upper, self.v, self.alpha, *self._kargs, gain, out)
        self.slope, self.u_hat = float(out[0]), float(out[1])
        if frozen:
            return False
        kmin = self.spec.kappa_min
        kappa = self.slope if kmin <= 0.0 or self.slope > kmin else kmin
        # (6.30): theta_s_dot = -Gamma_s s kappa B_s   (B_s cached by command())
        self.ni_hat.adapt_gradient(dt, -sg * s * kappa)
        # (6.31): beta_dot = Gamma_beta |s| Omega, box (6.36); Omega of this sample (explicit Euler)
        abs_s = abs(s)
        b, om = self.beta, self._omega
        for j in range(4):
            bj = b[j] + dt * self._gb[j] * abs_s * om[j]
            b[j] = self._blo[j] if bj < self._blo[j] else (self._bhi[j] if bj > self._bhi[j] else bj)
        self._omega = self._compute_omega()
        return True
