"""Adaptive inverse compensation of synthetic-jet actuator nonlinearities (Chapter 6).

Plant (6.21)/(6.48): ``xdot = A x + B u`` with ``x = (alpha, q, beta, p, r)`` [rad, rad/s] and
deflections ``u = (delta_e, delta_a, delta_r)`` [deg]. On a *jet channel* ``i`` the plant input
is the jet drive ``v_i`` [V^2] and the airframe receives ``u_i = f(v_i, alpha) - u_trim``
(``u_trim``: the jet's absolute deflection at trim). ``f`` is unknown to the controller; its
envelope (:class:`JetEnvelope`) is known actuator data.

Control law, in the project's conventions (``e = x - x_m``, ``theta_tilde = theta_hat - theta*``;
derivation in ``docs/aircraft_control.md``)::

    u_d       = -K x + r_vec(t) + v_eta                                   (6.22)/(6.50)
    v_i       = clip(NI_hat_i(sat_i(u_d_i + u_trim), alpha), v_min, v_max)  (6.8)
    x_m       : (6.24) xdot_m = A_m x_m + B r_vec, integrated here, sampled (ZOH-matched)
    s_i       = c e^T P B_i        P solves (6.33); c = error_scale (180/pi: e in deg)
    theta_N  += dt Gamma_N s_i (theta_s^T B_s) dB_N/dv                    (6.29), sign derived
    theta_s  += -dt Gamma_s s_i kappa_i B_s,
                kappa_i = max(theta_N^T dB_N/dv, kappa_min)               (6.30), sign derived
    beta     += dt Gamma_beta |s_i| Omega_i,
                Omega_i = [1, |theta_N|, |theta_s|, |theta_s|^2]          (6.31)
    v_eta_i   = -eps_i s_i / (rho + |s_i|),  eps_i = max(eps, beta^T Omega) (6.47)

Every law is one explicit Euler step over ``dt`` (all increments from the estimates of the same
sample) followed by the box projection (6.34)-(6.36) (component-wise clipping).

Saturation rule: a demand outside the reachable range ``[u_min(alpha), u_max(alpha)]`` is
saturated to the nearest end before the inverse; the laws of that channel are frozen while the
demand is saturated *and* the inverse already asks for the drive limit on that side
(``v_raw >= v_max`` above, ``v_raw <= v_min`` below), where further adaptation could only wind up.
The command is clipped to ``[v_min, v_max]``. No command is ever NaN or inf: every input to the
approximators is sanitised first (NaN takes the lower bound, as in
:mod:`spline_plant.models.synthetic_jet`), and every estimate lives in a finite box.

B-spline convention: the seed's order ``k`` (degree ``k - 1``); ``k = 4`` is cubic.
"""
from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Mapping
from typing import Any, Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..adaptation import AdaptiveSpline
from ..bspline import TensorBSplineBasis, UniformBSplineBasis
from .base import ControllerBase, Tunable

FloatArray = NDArray[np.float64]

__all__ = [
    "STATE_NAMES",
    "INPUT_NAMES",
    "JetEnvelope",
    "JetSplineSpec",
    "JetInverseCompensator",
    "AircraftControlParams",
    "AircraftJetController",
    "zoh_reference_model",
    "aircraft_metrics",
    "state_tracking_error",
    "applied_deflections",
    "aircraft_plot_signals",
    "HAVE_NUMBA_KERNEL",
]

STATE_NAMES: tuple[str, ...] = ("alpha", "q", "beta", "p", "r")
INPUT_NAMES: tuple[str, ...] = ("delta_e", "delta_a", "delta_r")
DEG_PER_RAD = 180.0 / math.pi

Compensation = Literal["adaptive", "exact", "none"]
FreezeMode = Literal["at_limit", "always", "never"]


def _clamp(x: float, lo: float, hi: float) -> float:
    """Clamp a float to ``[lo, hi]``; NaN takes ``lo`` (the convention of the jet model)."""
    if x >= lo:
        return hi if x > hi else x
    return lo  # below, -inf or NaN


def _finite(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
        raise ValueError(f"{name}: must be a finite number, got {v!r}")
    return float(v)


# --------------------------------------------------------------------------------- N_hat kernel
def _n_law_impl(w, gam, lo, hi, x0, x1, a0, sc0, n0, k0, a1, sc1, n1, k1, stride0, gain, out):  # pragma: no cover - also compiled
    """Slope and value of a 2-D tensor spline at ``(x0, x1)``, then an optional step along ``dB/dx0``.

    ``out[0] = theta^T dB/dx0``, ``out[1] = theta^T B`` (before the step); if ``gain != 0``:
    ``theta[J] += gain * gam[J] * dB_J/dx0`` and clip to ``[lo, hi]`` for the ``k0 k1`` nonzero
    ``J``. Inputs are clamped to the domain like :meth:`UniformBSplineBasis.locate`; the
    derivative is zero outside ``[a0, b0]`` (as :meth:`UniformBSplineBasis.sparse`).
    Same recursion as ``bspline._local_values`` (Cox-de Boor on unit knots).
    """
    s = (x0 - a0) * sc0
    inside = s >= 0.0 and s <= n0
    if s <= 0.0:
        j0, u0 = 0, 0.0
    elif s >= n0:
        j0, u0 = n0 - 1, 1.0
    else:
        j0 = int(s)
        u0 = s - j0
    t = (x1 - a1) * sc1
    if t <= 0.0:
        j1, u1 = 0, 0.0
    elif t >= n1:
        j1, u1 = n1 - 1, 1.0
    else:
        j1 = int(t)
        u1 = t - j1
    kk = k0 if k0 > k1 else k1
    vals0 = np.zeros(kk)
    d0 = np.zeros(kk)
    vals1 = np.zeros(kk)
    tmp = np.zeros(kk)
    # axis 0: order k0 - 1 values, then derivative and order k0 values
    vals0[0] = 1.0
    for p in range(2, k0):
        inv = 1.0 / (p - 1)
        for r in range(p):
            left = vals0[r - 1] if r >= 1 else 0.0
            right = vals0[r] if r < p - 1 else 0.0
            tmp[r] = ((u0 + p - 1 - r) * left + (r + 1 - u0) * right) * inv
        for r in range(p):
            vals0[r] = tmp[r]
    if k0 >= 2:
        for r in range(k0):
            left = vals0[r - 1] if r >= 1 else 0.0
            right = vals0[r] if r < k0 - 1 else 0.0
            d0[r] = (left - right) * sc0 if inside else 0.0
        inv = 1.0 / (k0 - 1)
        for r in range(k0):
            left = vals0[r - 1] if r >= 1 else 0.0
            right = vals0[r] if r < k0 - 1 else 0.0
            tmp[r] = ((u0 + k0 - 1 - r) * left + (r + 1 - u0) * right) * inv
        for r in range(k0):
            vals0[r] = tmp[r]
    else:
        d0[0] = 0.0
    vals1[0] = 1.0
    for p in range(2, k1 + 1):
        inv = 1.0 / (p - 1)
        for r in range(p):
            left = vals1[r - 1] if r >= 1 else 0.0
            right = vals1[r] if r < p - 1 else 0.0
            tmp[r] = ((u1 + p - 1 - r) * left + (r + 1 - u1) * right) * inv
        for r in range(p):
            vals1[r] = tmp[r]
    slope = 0.0
    value = 0.0
    for r in range(k0):
        base = (j0 + r) * stride0 + j1
        for c in range(k1):
            J = base + c
            wj = w[J]
            slope += wj * d0[r] * vals1[c]
            value += wj * vals0[r] * vals1[c]
    out[0] = slope
    out[1] = value
    if gain != 0.0:
        for r in range(k0):
            base = (j0 + r) * stride0 + j1
            for c in range(k1):
                J = base + c
                wj = w[J] + gain * gam[J] * d0[r] * vals1[c]
                if wj < lo[J]:
                    wj = lo[J]
                elif wj > hi[J]:
                    wj = hi[J]
                w[J] = wj


#: Magnitude beyond which ``s = c e^T P B_i`` is saturated inside the laws (non-physical values;
#: keeps every increment finite so the projection can act, see :meth:`JetInverseCompensator.adapt`).
_S_MAX = 1e9

HAVE_NUMBA_KERNEL = False
_n_law = _n_law_impl
if not os.environ.get("SPLINE_STACK_NO_NUMBA"):
    try:
        import numba as _numba
    except ImportError:  # pragma: no cover - optional dependency
        _numba = None
    if _numba is not None:
        _n_law = _numba.njit(cache=True, nogil=True)(_n_law_impl)
        HAVE_NUMBA_KERNEL = True


# --------------------------------------------------------------------------------- envelope
@dataclasses.dataclass(frozen=True)
class JetEnvelope:
    """Known limits of one synthetic jet: drive range and reachable deflection range.

    The reachable range is ``[u_min(alpha), u_max(alpha)] = [f(v_min, alpha), f(v_max, alpha)]``
    (absolute deflection [deg]). For the Chapter 4 model ``f`` is affine in ``alpha`` at fixed
    ``v`` ((4.7) with linear ``a``, ``b``), so the envelope is fixed by its values at the two
    characterised angles of attack: four numbers of actuator data (the ends of the two measured
    characteristics). The shape of ``f`` between them is what the controller does not know.

    Parameters
    ----------
    v_min, v_max : float
        Drive range [V^2], ``v_min < v_max``.
    alpha_min, alpha_max : float
        Angle-of-attack range of the characterisation [deg], ``alpha_min < alpha_max``.
    u_min_lo, u_min_hi : float
        ``u_min`` at ``alpha_min`` and at ``alpha_max`` [deg].
    u_max_lo, u_max_hi : float
        ``u_max`` at ``alpha_min`` and at ``alpha_max`` [deg]; ``u_max > u_min`` at both ends.
    """

    v_min: float
    v_max: float
    alpha_min: float
    alpha_max: float
    u_min_lo: float
    u_min_hi: float
    u_max_lo: float
    u_max_hi: float

    def __post_init__(self) -> None:
        for fld in dataclasses.fields(self):
            object.__setattr__(self, fld.name, _finite(fld.name, getattr(self, fld.name)))
        if not self.v_min < self.v_max:
            raise ValueError(f"v_min, v_max: need v_min < v_max, got {self.v_min}, {self.v_max}")
        if not self.alpha_min < self.alpha_max:
            raise ValueError(f"alpha_min, alpha_max: need alpha_min < alpha_max, got {self.alpha_min}, {self.alpha_max}")
        if not (self.u_min_lo < self.u_max_lo and self.u_min_hi < self.u_max_hi):
            raise ValueError("u_min_lo, u_max_lo, u_min_hi, u_max_hi: need u_min < u_max at both ends")

    @classmethod
    def from_jet(cls, jet: Any) -> JetEnvelope:
        """Envelope of a :class:`spline_plant.models.synthetic_jet.SyntheticJet` (duck-typed:
        ``v_min``, ``v_max``, ``alpha_l``, ``alpha_h``, ``u_range(alpha)``)."""
        lo_l, hi_l = jet.u_range(jet.alpha_l)
        lo_h, hi_h = jet.u_range(jet.alpha_h)
        return cls(float(jet.v_min), float(jet.v_max), float(jet.alpha_l), float(jet.alpha_h),
                   float(lo_l), float(lo_h), float(hi_l), float(hi_h))

    def clamp_alpha(self, alpha: float) -> float:
        """``alpha`` [deg] clamped to ``[alpha_min, alpha_max]`` (NaN -> ``alpha_min``)."""
        return _clamp(alpha, self.alpha_min, self.alpha_max)

    def u_range(self, alpha: float) -> tuple[float, float]:
        """``(u_min, u_max)`` [deg] at the clamped ``alpha`` (always finite)."""
        a = self.clamp_alpha(alpha)
        w = (a - self.alpha_min) / (self.alpha_max - self.alpha_min)
        return (self.u_min_lo + w * (self.u_min_hi - self.u_min_lo),
                self.u_max_lo + w * (self.u_max_hi - self.u_max_lo))


# --------------------------------------------------------------------------------- splines
@dataclasses.dataclass(frozen=True)
class JetSplineSpec:
    """Grids, initial values, gains and boxes of the two approximators and of ``beta`` (one channel).

    The seed gives no grids; the defaults are this project's (``docs/aircraft_control.md``).

    Parameters
    ----------
    n_v, n_alpha_N : int
        Intervals of ``N_hat(v, alpha)`` (6.4) on ``[v_min, v_max] x [alpha_min, alpha_max]``.
    u_domain : (float, float)
        Absolute-deflection interval [deg] of ``NI_hat(u, alpha)`` (6.8).
    n_u, n_alpha_s : int
        Intervals of ``NI_hat`` on ``u_domain x [alpha_min, alpha_max]``.
    k : int
        B-spline order of every axis (seed convention: degree ``k - 1``).
    theta0_N, theta0_s : float
        Initial coefficients (Sec 6.3.3: 1, so both approximators start identically 1).
    gamma_N, gamma_s : float
        ``Gamma_1 = gamma_N I``, ``Gamma_2 = gamma_s I`` (Sec 6.3.3: 300).
    lower_N, upper_N, lower_s, upper_s : float
        Projection boxes of (6.34)/(6.35), component-wise.
    beta0, gamma_beta, beta_lower, beta_upper : sequence of 4 floats
        ``beta_hat(0)``, ``Gamma_3 = diag(gamma_beta)`` and the box (6.36).
    kappa_min : float
        Floor [deg/V^2] of the slope factor ``theta_N^T dB_N/dv`` in the ``theta_s`` law;
        ``0`` gives the literal law (which cannot learn from ``theta0 = 1``; see docs).
    """

    n_v: int = 8
    n_alpha_N: int = 2
    u_domain: tuple[float, float] = (0.0, 25.0)
    n_u: int = 10
    n_alpha_s: int = 7
    k: int = 4
    theta0_N: float = 1.0
    theta0_s: float = 1.0
    gamma_N: float = 300.0
    gamma_s: float = 300.0
    lower_N: float = -20.0
    upper_N: float = 40.0
    lower_s: float = 0.0
    upper_s: float = 30.0
    beta0: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    gamma_beta: tuple[float, float, float, float] = (1.0, 0.1, 0.1, 0.001)
    beta_lower: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    beta_upper: tuple[float, float, float, float] = (5.0, 0.05, 0.05, 0.0005)
    kappa_min: float = 1.0

    def __post_init__(self) -> None:
        for name in ("n_v", "n_alpha_N", "n_u", "n_alpha_s", "k"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer)) or int(v) != v or v < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("theta0_N", "theta0_s", "gamma_N", "gamma_s", "lower_N", "upper_N",
                     "lower_s", "upper_s", "kappa_min"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.gamma_N <= 0 or self.gamma_s <= 0:
            raise ValueError(f"gamma_N, gamma_s: must be > 0, got {self.gamma_N}, {self.gamma_s}")
        if not self.lower_N <= self.theta0_N <= self.upper_N:
            raise ValueError(f"theta0_N: {self.theta0_N} outside [lower_N, upper_N] = [{self.lower_N}, {self.upper_N}]")
        if not self.lower_s <= self.theta0_s <= self.upper_s:
            raise ValueError(f"theta0_s: {self.theta0_s} outside [lower_s, upper_s] = [{self.lower_s}, {self.upper_s}]")
        if self.kappa_min < 0:
            raise ValueError(f"kappa_min: must be >= 0, got {self.kappa_min}")
        try:
            ud = tuple(_finite("u_domain", x) for x in self.u_domain)
        except TypeError:
            raise ValueError(f"u_domain: need (a, b), got {self.u_domain!r}") from None
        if len(ud) != 2 or not ud[0] < ud[1]:
            raise ValueError(f"u_domain: need (a, b) with a < b, got {self.u_domain!r}")
        object.__setattr__(self, "u_domain", ud)
        for name in ("beta0", "gamma_beta", "beta_lower", "beta_upper"):
            try:
                v = tuple(float(x) for x in getattr(self, name))
            except (TypeError, ValueError):
                raise ValueError(f"{name}: expected 4 finite numbers, got {getattr(self, name)!r}") from None
            if len(v) != 4 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"{name}: expected 4 finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if any(g <= 0 for g in self.gamma_beta):
            raise ValueError(f"gamma_beta: must be > 0, got {self.gamma_beta}")
        if not all(lo <= b0 <= hi for lo, b0, hi in zip(self.beta_lower, self.beta0, self.beta_upper)):
            raise ValueError("beta0: must lie in [beta_lower, beta_upper] component-wise")

    def bases(self, env: JetEnvelope) -> tuple[TensorBSplineBasis, TensorBSplineBasis]:
        """``(B_N on (v, alpha), B_s on (u, alpha))`` for the envelope's ranges."""
        b_n = TensorBSplineBasis([UniformBSplineBasis(env.v_min, env.v_max, self.n_v, self.k),
                                  UniformBSplineBasis(env.alpha_min, env.alpha_max, self.n_alpha_N, self.k)])
        b_s = TensorBSplineBasis([UniformBSplineBasis(self.u_domain[0], self.u_domain[1], self.n_u, self.k),
                                  UniformBSplineBasis(env.alpha_min, env.alpha_max, self.n_alpha_s, self.k)])
        return b_n, b_s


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


# --------------------------------------------------------------------------------- reference model
def zoh_reference_model(A: ArrayLike, B: ArrayLike, K: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
    """Sampled reference model ``x_m[k+1] = Phi x_m[k] + Gamma r[k]`` matched to the ZOH loop.

    ``Phi = A_d - B_d K``, ``Gamma = B_d`` with ``A_d = expm(A dt)``,
    ``B_d = int_0^dt expm(A s) ds B``: exactly what the sampled plant does under
    ``u[k] = -K x[k] + r[k]`` held over the period, so without a nonlinearity the error obeys
    ``e[k+1] = Phi e[k]``. It differs from the exact discretisation of (6.24) (``-K x_m``
    varying within the period) by ``O(dt |B K|)`` (tested).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    K : array_like, shape (m, n)
    dt : float
        Sample period [s], > 0.

    Returns
    -------
    Phi : ndarray, shape (n, n)
    Gamma : ndarray, shape (n, m)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    K = np.asarray(K, dtype=float)
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: must be finite and > 0, got {dt}")
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * dt
    M[:n, n:] = B * dt
    E = scipy.linalg.expm(M)
    Ad, Bd = E[:n, :n], E[:n, n:]
    return Ad - Bd @ K, Bd


# --------------------------------------------------------------------------------- controller
@dataclasses.dataclass(frozen=True)
class AircraftControlParams:
    """Configuration of :class:`AircraftJetController`.

    Parameters
    ----------
    A : array_like, shape (5, 5)
    B : array_like, shape (5, 3)
        Plant matrices (6.48).
    K : array_like, shape (3, 5)
        State-feedback gain (LQR of Sec 6.3.2).
    P : array_like, shape (5, 5)
        Solution of (6.33), ``P A_m + A_m^T P = -Q`` (symmetric positive definite).
    x_m0 : array_like, shape (5,)
        Reference-model initial state (plant state convention).
    reference_gains : array_like, shape (3,)
        ``r_vec(t) = reference_gains * r(t)`` [deg], ``r(t)`` the scenario's scalar reference.
    jet_channels : sequence of int
        Inputs implemented by synthetic jets (the plant input is ``v`` [V^2] there).
    compensation : {"adaptive", "exact", "none"}
        ``"adaptive"``: the spline inverse of Ch 6. ``"exact"``: the true inverse (an oracle
        baseline; needs ``exact_inverse``). ``"none"``: the jet is driven with ``v = u_d``
        (Figs 6.2, 6.4).
    adapt : bool
        Run the laws (``False``: the ``*_frozen`` twins keep the initial estimates).
    v_eta : bool
        Add the robustifying term (6.47) on the compensated jet channels.
    epsilon, rho : float
        ``eps`` (floor of ``eps_i(t)``) [deg] and ``rho`` of (6.47) (in the unit of ``s``).
    error_scale : float
        ``s_i = error_scale * e^T P B_i`` (laws and ``v_eta``): 180/pi expresses a rad-based
        state error in degrees, the unit the seed's numbers are for (see docs); 1 keeps the
        plant's unit.
    alpha_trim_deg, alpha_scale : float
        ``alpha_deg = alpha_trim_deg + alpha_scale * x[0]``: the jets' angle of attack [deg].
    u_trim : float
        Jet deflection at trim [deg]: the absolute demand is ``u_d_i + u_trim``.
    """

    A: FloatArray
    B: FloatArray
    K: FloatArray
    P: FloatArray
    x_m0: FloatArray
    reference_gains: FloatArray = dataclasses.field(default_factory=lambda: np.ones(3))
    jet_channels: tuple[int, ...] = ()
    compensation: Compensation = "adaptive"
    adapt: bool = True
    v_eta: bool = True
    epsilon: float = 20.0
    rho: float = 0.00017
    error_scale: float = 1.0
    alpha_trim_deg: float = 5.0
    alpha_scale: float = DEG_PER_RAD
    u_trim: float = 0.0

    def __post_init__(self) -> None:
        def mat(name: str, shape: tuple[int, ...]) -> FloatArray:
            try:
                a = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: not a numeric array") from None
            if a.shape != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: not finite")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
            return a

        mat("A", (5, 5))
        mat("B", (5, 3))
        mat("K", (3, 5))
        P = mat("P", (5, 5))
        if not np.allclose(P, P.T, atol=1e-10) or np.linalg.eigvalsh(0.5 * (P + P.T)).min() <= 0:
            raise ValueError("P: must be symmetric positive definite")
        mat("x_m0", (5,))
        mat("reference_gains", (3,))
        try:
            chans = tuple(int(c) for c in self.jet_channels)
        except (TypeError, ValueError):
            raise ValueError(f"jet_channels: expected indices 0..2, got {self.jet_channels!r}") from None
        if any(c not in (0, 1, 2) for c in chans) or len(set(chans)) != len(chans):
            raise ValueError(f"jet_channels: expected distinct indices 0..2, got {self.jet_channels!r}")
        object.__setattr__(self, "jet_channels", tuple(sorted(chans)))
        if self.compensation not in ("adaptive", "exact", "none"):
            raise ValueError(f"compensation: must be adaptive, exact or none, got {self.compensation!r}")
        for name in ("adapt", "v_eta"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: expected true or false, got {getattr(self, name)!r}")
        for name in ("epsilon", "rho", "alpha_trim_deg", "alpha_scale", "u_trim", "error_scale"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.error_scale <= 0:
            raise ValueError(f"error_scale: must be > 0, got {self.error_scale}")
        if self.epsilon < 0:
            raise ValueError(f"epsilon: must be >= 0, got {self.epsilon}")
        if self.rho <= 0:
            raise ValueError(f"rho: must be > 0, got {self.rho}")


class AircraftJetController(ControllerBase):
    """State feedback (6.50) with (adaptive) inverse compensation of the synthetic-jet channels.

    Parameters
    ----------
    params : AircraftControlParams
    compensators : mapping of int to JetInverseCompensator, optional
        One per jet channel; required for (and only used with) ``compensation="adaptive"``.
    exact_inverse : callable, optional
        ``exact_inverse(u_demand, alpha_deg) -> (v, flags)`` (``SyntheticJet.inverse_scalar``)
        for ``compensation="exact"``; flags bits 4/8 mark a saturated demand.

    Notes
    -----
    ``update(t, dt, x, r)``: ``x`` shape (5,) in the plant's state convention, ``r`` shape
    (1, order + 1) (only ``r[0, 0]`` [deg] is used). The command has shape (3,): ``v_i`` [V^2]
    on jet channels (in ``[v_min, v_max]`` when compensated), ``u_i`` [deg] elsewhere. The
    reference model ``x_m`` is integrated here (:func:`zoh_reference_model`) from ``x_m0`` at
    the first sample; samples skipped by :meth:`update` are caught up with ``r`` held.

    Tunable gains (:meth:`~.base.ControllerBase.set_tunable`): with ``v_eta`` on compensated
    channels, ``epsilon`` (``>= 0``) and ``rho`` (``> 0``) of (6.47); with adaptive compensation
    and ``adapt``, per jet channel ``<input>.gamma_N`` and ``<input>.gamma_s`` (``Gamma_1``,
    ``Gamma_2`` of (6.29)/(6.30), ``>= 0``; 0 freezes that estimate).
    """

    def __init__(self, params: AircraftControlParams,
                 compensators: Mapping[int, JetInverseCompensator] | None = None,
                 exact_inverse: Callable[[float, float], tuple[float, int]] | None = None) -> None:
        if not isinstance(params, AircraftControlParams):
            raise ValueError(f"params: expected AircraftControlParams, got {type(params).__name__}")
        self.params = p = params
        self.jet_channels = p.jet_channels
        comps = dict(compensators or {})
        if p.compensation == "adaptive":
            if sorted(comps) != list(p.jet_channels):
                raise ValueError(f"compensators: need one per jet channel {p.jet_channels}, got {sorted(comps)}")
            for i, c in comps.items():
                if not isinstance(c, JetInverseCompensator):
                    raise ValueError(f"compensators[{i}]: expected JetInverseCompensator, got {type(c).__name__}")
        elif comps:
            raise ValueError(f"compensators: only used with compensation='adaptive' (got {p.compensation!r})")
        if p.compensation == "exact" and p.jet_channels and exact_inverse is None:
            raise ValueError("exact_inverse: required for compensation='exact'")
        self.compensators = comps
        self.exact_inverse = exact_inverse
        self._A, self._B, self._K = np.array(p.A), np.array(p.B), np.array(p.K)
        self._Kl = self._K.tolist()
        PB = (p.P @ p.B) * p.error_scale
        self._PBcols = [PB[:, i].tolist() for i in range(3)]
        self._gains = [float(g) for g in p.reference_gains]
        self._zoh: dict[float, tuple[list[list[float]], list[list[float]], FloatArray, FloatArray]] = {}
        self._use_veta = p.v_eta and p.compensation != "none"
        super().__init__(n_inputs=3)

    # -- tunable gains ---------------------------------------------------------------------
    def _set_param(self, name: str, v: float) -> None:
        self.params = dataclasses.replace(self.params, **{name: v})

    def _tunable_gains(self) -> list[Tunable]:
        out: list[Tunable] = []
        if self._use_veta:
            out.append(Tunable("epsilon", "eps [deg] of v_eta (6.47), the floor of eps_i(t) = max(eps, beta^T Omega), "
                               ">= 0", lambda: self.params.epsilon, lambda v, dt: self._set_param("epsilon", v)))
            out.append(Tunable("rho", "rho of v_eta (6.47) [unit of s = c e^T P B_i], > 0", lambda: self.params.rho,
                               lambda v, dt: self._set_param("rho", v), 0.0, strict=True))
        if self.params.adapt:
            for i, c in sorted(self.compensators.items()):
                nm = INPUT_NAMES[i]
                for key, a, law in (("gamma_N", c.n_hat, "(6.29) of N_hat"), ("gamma_s", c.ni_hat, "(6.30) of NI_hat")):
                    if a.uniform_gamma is not None:
                        out.append(Tunable(f"{nm}.{key}", f"adaptation gain Gamma = gamma I of {law} on {nm}, >= 0; "
                                           "0 freezes it", lambda a=a: float(a.gamma[0]),
                                           lambda v, dt, a=a: a.set_gamma(v)))
        return out

    # -- state -----------------------------------------------------------------------------
    def reset_state(self) -> None:
        self._xm = [float(v) for v in self.params.x_m0]
        self._t_m: float | None = None
        self._r_last = [0.0, 0.0, 0.0]
        for c in self.compensators.values():
            c.reset()
        self._last: dict[str, float] = {}
        self.counters_extra = {f"saturated_{INPUT_NAMES[i]}": 0 for i in self.jet_channels}
        self.counters_extra["adapt_steps"] = 0

    @property
    def x_m(self) -> FloatArray:
        """Reference-model state at the last sample, shape (5,)."""
        return np.array(self._xm)

    def diagnostics(self) -> dict[str, int]:
        d = super().diagnostics()
        d.update(self.counters_extra)
        return d

    def _zoh_matrices(self, dt: float):
        m = self._zoh.get(dt)
        if m is None:
            Phi, Gam = zoh_reference_model(self._A, self._B, self._K, dt)
            m = self._zoh[dt] = (Phi.tolist(), Gam.tolist(), Phi, Gam)
        return m

    def _advance_reference_model(self, t: float, dt: float) -> None:
        """Bring ``x_m`` to time ``t``, one period at a time, holding the last ``r_vec``."""
        if self._t_m is None:
            self._t_m = t
            return
        if not (dt > 0 and math.isfinite(dt)):
            return
        n = int(round((t - self._t_m) / dt))
        if n <= 0:
            return
        Phil, Gaml, Phi, Gam = self._zoh_matrices(dt)
        xm, r = self._xm, self._r_last
        if n == 1:
            self._xm = [Phil[i][0] * xm[0] + Phil[i][1] * xm[1] + Phil[i][2] * xm[2] + Phil[i][3] * xm[3]
                        + Phil[i][4] * xm[4] + Gaml[i][0] * r[0] + Gaml[i][1] * r[1] + Gaml[i][2] * r[2]
                        for i in range(5)]
        else:  # samples were skipped: exact n-step propagation with r held
            M = np.eye(6)
            M[:5, :5] = Phi
            M[:5, 5] = Gam @ np.array(r)
            z = np.linalg.matrix_power(M, min(n, 10**9)) @ np.append(np.array(xm), 1.0)
            if np.all(np.isfinite(z)):
                self._xm = z[:5].tolist()
        self._t_m += n * dt

    def alpha_deg(self, x: ArrayLike) -> float:
        """Angle of attack the jets see [deg] (not clamped)."""
        return self.params.alpha_trim_deg + self.params.alpha_scale * float(np.asarray(x, dtype=float)[0])

    # -- law -------------------------------------------------------------------------------
    def compute(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        p = self.params
        self._advance_reference_model(t, dt)
        xl = x.tolist()
        xm = self._xm
        e = [xl[0] - xm[0], xl[1] - xm[1], xl[2] - xm[2], xl[3] - xm[3], xl[4] - xm[4]]
        r0 = float(r[0, 0])
        g = self._gains
        r_vec = [g[0] * r0, g[1] * r0, g[2] * r0]
        K = self._Kl
        u_d = [r_vec[i] - (K[i][0] * xl[0] + K[i][1] * xl[1] + K[i][2] * xl[2] + K[i][3] * xl[3] + K[i][4] * xl[4])
               for i in range(3)]
        out = list(u_d)
        alpha = p.alpha_trim_deg + p.alpha_scale * xl[0]
        log = self._last = {
            "alpha_deg": alpha,
            "e_norm": math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3] + e[4] * e[4]),
            "x_m_alpha": xm[0], "x_m_q": xm[1], "x_m_beta": xm[2], "x_m_p": xm[3], "x_m_r": xm[4],
        }
        comp_mode = p.compensation
        for i in self.jet_channels:
            nm = INPUT_NAMES[i]
            pb = self._PBcols[i]
            s = e[0] * pb[0] + e[1] * pb[1] + e[2] * pb[2] + e[3] * pb[3] + e[4] * pb[4]
            comp = self.compensators.get(i)
            eps = p.epsilon
            if comp is not None:
                bnd = comp.bound()
                if bnd > eps:
                    eps = bnd
            v_eta = 0.0
            if self._use_veta:
                if s - s == 0.0:  # finite
                    v_eta = -eps * s / (p.rho + abs(s))
                elif s == s:  # +-inf
                    v_eta = -eps if s > 0 else eps
            ud = u_d[i] + v_eta
            demand = ud + p.u_trim
            if comp_mode == "none":
                v = ud  # the jet driven with the desired deflection, no inverse (plant clamps it)
            elif comp_mode == "exact":
                assert self.exact_inverse is not None
                v, flags = self.exact_inverse(demand, alpha)
                sat = 1.0 if flags & 8 else (-1.0 if flags & 4 else 0.0)
                if sat:
                    self.counters_extra[f"saturated_{nm}"] += 1
                log[f"sat_{nm}"] = sat
            else:
                assert comp is not None
                v = comp.command(demand, alpha)
                if comp.saturated:
                    self.counters_extra[f"saturated_{nm}"] += 1
                if comp.adapt(dt, s, enabled=p.adapt):
                    self.counters_extra["adapt_steps"] += 1
                om = comp.omega()
                log[f"u_hat_{nm}"] = comp.u_hat - p.u_trim
                log[f"slope_{nm}"] = comp.slope
                log[f"sat_{nm}"] = float(comp.saturated)
                log[f"bound_{nm}"] = comp.bound()
                log[f"theta_N_norm_{nm}"] = om[1]
                log[f"theta_s_norm_{nm}"] = om[2]
            out[i] = v
            u_d[i] = ud
            log[f"v_eta_{nm}"] = v_eta
            log[f"s_{nm}"] = s
        log["u_d_delta_e"], log["u_d_delta_a"], log["u_d_delta_r"] = u_d
        if r_vec[0] - r_vec[0] == 0.0 and r_vec[1] - r_vec[1] == 0.0 and r_vec[2] - r_vec[2] == 0.0:
            self._r_last = r_vec
        return np.array(out)

    def log(self) -> dict[str, float]:
        """Signals of the last sample (all floats).

        ``x_m_<state>`` (reference model at the sample time), ``e_norm`` (``||x - x_m||``),
        ``alpha_deg``, ``u_d_<input>`` (desired deflection incl. ``v_eta`` [deg]); per jet
        channel ``v_eta_<input>``, ``s_<input>`` (``c e^T P B_i``); per exact/adaptive channel
        ``sat_<input>`` (-1/0/+1); per adaptive channel ``u_hat_<input>``
        (``N_hat(v, alpha) - u_trim`` [deg]), ``slope_<input>`` (``dN_hat/dv``),
        ``bound_<input>`` (``beta_hat^T Omega``), ``theta_N_norm_<input>``,
        ``theta_s_norm_<input>``.
        """
        return dict(self._last)


# --------------------------------------------------------------------------------- metrics
def state_tracking_error(result: Any) -> FloatArray:
    """``x - x_m`` per sample, shape (N, 5), from a run's ``x`` and logged ``x_m_*`` extras."""
    ex = result.extras
    try:
        xm = np.column_stack([np.asarray(ex[f"x_m_{n}"], dtype=float) for n in STATE_NAMES])
    except KeyError:
        raise ValueError("result: no logged x_m_* extras (not an AircraftJetController run)") from None
    return np.asarray(result.x, dtype=float) - xm


def aircraft_metrics(result: Any, settle_time: float = 0.0) -> dict[str, Any]:
    """State tracking error ``||x - x_m||`` (2-norm over the 5 states, per sample) of a run.

    Parameters
    ----------
    result : SimResult
        A run of :class:`AircraftJetController` (``x_m_*`` in ``result.extras``).
    settle_time : float
        Start [s] of the "settled" window (the scenario's ``settle_time``).

    Returns
    -------
    dict
        ``rms_state_error``, ``max_state_error`` (whole run), ``rms_state_error_settled``,
        ``max_state_error_settled`` (``t >= settle_time``), ``rms_state_error_per_state`` and
        ``rms_state_error_per_state_settled`` (lists over ``state_names``), ``settle_time``;
        for every channel with a logged ``sat_<input>``, ``saturated_fraction_<input>``.
        Units: the plant's state units (rad, rad/s).
    """
    E = state_tracking_error(result)
    t = np.asarray(result.t, dtype=float)
    nrm = np.sqrt(np.sum(E**2, axis=1))
    s = t >= settle_time
    settled = bool(np.any(s))  # a run shorter than settle_time has no settled window (null)
    out: dict[str, Any] = {
        "state_names": list(STATE_NAMES),
        "settle_time": float(settle_time),
        "rms_state_error": float(np.sqrt(np.mean(nrm**2))),
        "max_state_error": float(nrm.max()),
        "rms_state_error_settled": float(np.sqrt(np.mean(nrm[s] ** 2))) if settled else None,
        "max_state_error_settled": float(nrm[s].max()) if settled else None,
        "rms_state_error_per_state": [float(v) for v in np.sqrt(np.mean(E**2, axis=0))],
        "rms_state_error_per_state_settled": (
            [float(v) for v in np.sqrt(np.mean(E[s] ** 2, axis=0))] if settled else None),
    }
    for nm in INPUT_NAMES:
        key = f"sat_{nm}"
        if key in result.extras:
            out[f"saturated_fraction_{nm}"] = float(np.mean(np.asarray(result.extras[key]) != 0))
    return out


def applied_deflections(plant: Any, result: Any) -> FloatArray:
    """Deflections ``u`` [deg] the airframe received at each sample, shape (N, 3).

    ``plant.effective_input(x, v)`` per sample (the true jet map, unknown to the controller);
    the command itself for a plant without it. For plots like Fig 6.6.
    """
    X = np.asarray(result.x, dtype=float)
    U = np.asarray(result.u, dtype=float)
    eff = getattr(plant, "effective_input", None)
    if eff is None:
        return U.copy()
    return np.array([eff(X[k], U[k]) for k in range(len(X))])


def aircraft_plot_signals(result: Any, plant: Any | None = None) -> dict[str, FloatArray]:
    """Arrays for the Figs 6.2-6.10 plots of one run (numerics only; plotting is elsewhere).

    Returns
    -------
    dict
        ``t`` (N,); ``e`` (N, 5) = ``x - x_m`` [rad, rad/s] (Figs 6.2-6.5, 6.10); ``x``,
        ``x_m`` (N, 5); ``alpha``, ``alpha_m`` (N,) [rad] (Fig 6.7; ``alpha - alpha_m`` for
        Fig 6.8); ``u_d`` (N, 3) desired deflections incl. ``v_eta`` [deg]; ``command`` (N, 3)
        (jet drives [V^2] on jet channels); ``v_eta`` (N, 3) (0 off the compensated channels);
        ``u`` (N, 3) the deflections applied by the plant [deg] (Fig 6.6; only with ``plant``).
    """
    ex = result.extras
    n = len(result.t)
    e = state_tracking_error(result)
    x = np.asarray(result.x, dtype=float)
    out: dict[str, FloatArray] = {
        "t": np.asarray(result.t, dtype=float), "e": e, "x": x, "x_m": x - e,
        "alpha": x[:, 0], "alpha_m": (x - e)[:, 0],
        "u_d": np.column_stack([np.asarray(ex.get(f"u_d_{nm}", np.full(n, np.nan)), dtype=float) for nm in INPUT_NAMES]),
        "command": np.asarray(result.u, dtype=float),
        "v_eta": np.column_stack([np.asarray(ex.get(f"v_eta_{nm}", np.zeros(n)), dtype=float) for nm in INPUT_NAMES]),
    }
    if plant is not None:
        out["u"] = applied_deflections(plant, result)
    return out
