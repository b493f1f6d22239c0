"""Adaptive inverse compensation of synthetic-jet actuator nonlinearities (Chapter 6).

Plant (6.21)/(6.48): ``xdot = A x + B u`` with ``x = (alpha, q, beta, p, r)`` and deflections
``u = (delta_e, delta_a, delta_r)`` [deg]; on a *jet channel* ``i`` the plant input is the jet
drive ``v_i`` [V^2] and the applied deflection is ``u_i = f(v_i, alpha) - u_trim`` (``u_trim``:
the jet deflection at trim, see ``docs/aircraft_control.md``). ``f`` is unknown to the controller.

Control, one convention (project: ``e = x - x_m``, ``theta_tilde = theta_hat - theta_star``)::

    u_d    = -K x + r_vec(t) + v_eta                                    (6.22)/(6.50)
    v_i    = NI_hat_i(sat(u_d_i + u_trim), alpha) = theta_s^T B_s(.)     (6.8)
    x_m    : reference model (6.24), xdot_m = A_m x_m + B r_vec, integrated here (ZOH-matched)
    s_i    = e^T P B_i                       (P solves (6.33), P A_m + A_m^T P = -Q)
    theta_N_dot = +Gamma_N s_i (theta_s^T B_s) dB_N/dv                   ((6.29), sign derived)
    theta_s_dot = -Gamma_s s_i kappa_i B_s,  kappa_i = max(theta_N^T dB_N/dv, kappa_min)
                                                                         ((6.30), sign derived)
    beta_dot    = Gamma_beta |s_i| Omega,  Omega = [1, |theta_N|, |theta_s|, |theta_s|^2]  (6.31)
    v_eta_i     = -eps_i s_i / (rho + |s_i|),  eps_i = max(eps, beta^T Omega)           (6.47)

each law an explicit Euler step over ``dt`` followed by the box projection (6.34)-(6.36). The
derivation, and every departure from the seed (signs of (6.29)/(6.30), the slope floor
``kappa_min``, the saturation rule, ``u_trim``), are in ``docs/aircraft_control.md``.

Saturation rule: the reachable range ``[u_min(alpha), u_max(alpha)]`` of a jet is known actuator
data (:class:`JetEnvelope`); a demand outside it is saturated to the nearest end before the inverse,
and all three laws of that channel are frozen for that sample (the control error is then the
saturation error, which no parameter can remove). The command ``v`` is clipped to the drive range
``[v_min, v_max]``. No command is ever NaN or inf (NaN inputs take the lower bound, as in
:mod:`spline_plant.models.synthetic_jet`).

B-spline convention: the seed's order ``k`` (degree ``k - 1``); ``k = 4`` is cubic.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..adaptation import AdaptiveSpline
from ..bspline import TensorBSplineBasis, UniformBSplineBasis
from .base import ControllerBase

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
    "applied_deflections",
]

STATE_NAMES: tuple[str, ...] = ("alpha", "q", "beta", "p", "r")
INPUT_NAMES: tuple[str, ...] = ("delta_e", "delta_a", "delta_r")

Compensation = Literal["adaptive", "exact", "none"]


def _clamp(x: float, lo: float, hi: float) -> float:
    """Clamp a float to ``[lo, hi]``; NaN takes ``lo`` (the convention of the jet model)."""
    if x >= lo:
        return hi if x > hi else x
    return lo  # below, -inf or NaN


def _finite(name: str, v: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
        raise ValueError(f"{name}: must be a finite number, got {v!r}")
    return float(v)


# --------------------------------------------------------------------------------- envelope
@dataclasses.dataclass(frozen=True)
class JetEnvelope:
    """Known limits of one synthetic jet: drive range and reachable deflection range.

    The reachable range is ``[u_min(alpha), u_max(alpha)] = [f(v_min, alpha), f(v_max, alpha)]``.
    For the Chapter 4 model ``f`` is affine in ``alpha`` at fixed ``v`` ((4.7) with linear
    ``a``, ``b``), so the envelope is fixed by its values at the two measured angles of attack:
    four numbers of actuator data (the ends of the two wind-tunnel characteristics). The shape of
    ``f`` between them is what the controller does not know.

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
        """Envelope of a :class:`spline_plant.models.synthetic_jet.SyntheticJet` (duck-typed)."""
        lo_l, hi_l = jet.u_range(jet.alpha_l)
        lo_h, hi_h = jet.u_range(jet.alpha_h)
        return cls(float(jet.v_min), float(jet.v_max), float(jet.alpha_l), float(jet.alpha_h),
                   float(lo_l), float(lo_h), float(hi_l), float(hi_h))

    def clamp_alpha(self, alpha: float) -> float:
        """``alpha`` [deg] clamped to ``[alpha_min, alpha_max]`` (NaN -> ``alpha_min``)."""
        return _clamp(alpha, self.alpha_min, self.alpha_max)

    def u_range(self, alpha: float) -> tuple[float, float]:
        """``(u_min, u_max)`` [deg] at the clamped ``alpha``."""
        a = self.clamp_alpha(alpha)
        w = (a - self.alpha_min) / (self.alpha_max - self.alpha_min)
        return (self.u_min_lo + w * (self.u_min_hi - self.u_min_lo),
                self.u_max_lo + w * (self.u_max_hi - self.u_max_lo))


# --------------------------------------------------------------------------------- splines
@dataclasses.dataclass(frozen=True)
class JetSplineSpec:
    """Grids, initial values, gains and boxes of the two approximators and of beta (one channel).

    Defaults are this project's choices (the seed gives no grids; see the docs for why).

    Parameters
    ----------
    n_v, n_alpha_N : int
        Intervals of ``N_hat(v, alpha)`` (6.4) over ``[v_min, v_max] x [alpha_min, alpha_max]``.
    u_domain : (float, float)
        Deflection interval [deg] of ``NI_hat(u, alpha)`` (6.8) (absolute jet deflection).
    n_u, n_alpha_s : int
        Intervals of ``NI_hat``.
    k : int
        B-spline order (seed convention, degree ``k - 1``) of every axis.
    theta0_N, theta0_s : float
        Initial coefficients (Sec 6.3.3: 1, so both approximators start ``== 1``).
    gamma_N, gamma_s : float
        Adaptation gains ``Gamma_1 = gamma_N I``, ``Gamma_2 = gamma_s I`` (Sec 6.3.3: 300).
    lower_N, upper_N, lower_s, upper_s : float
        Projection boxes (6.34)/(6.35), component-wise.
    beta0, gamma_beta, beta_lower, beta_upper : sequence of 4 floats
        ``beta_hat(0)``, ``Gamma_3 = diag(gamma_beta)`` and the box (6.36).
    kappa_min : float
        Floor on the slope factor ``theta_N^T dB_N/dv`` used in the ``theta_s`` law (> 0; the
        true ``df/dv`` is positive; see docs). ``0`` disables the floor (the literal law).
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
    beta_upper: tuple[float, float, float, float] = (5.0, 0.1, 0.1, 0.001)
    kappa_min: float = 0.5

    def __post_init__(self) -> None:
        for name in ("n_v", "n_alpha_N", "n_u", "n_alpha_s", "k"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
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
        ud = tuple(_finite("u_domain", float(x)) for x in self.u_domain)
        if len(ud) != 2 or not ud[0] < ud[1]:
            raise ValueError(f"u_domain: need (a, b) with a < b, got {self.u_domain!r}")
        object.__setattr__(self, "u_domain", ud)
        for name in ("beta0", "gamma_beta", "beta_lower", "beta_upper"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 4 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"{name}: expected 4 finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if any(g <= 0 for g in self.gamma_beta):
            raise ValueError(f"gamma_beta: must be > 0, got {self.gamma_beta}")
        if not all(lo <= b0 <= hi for lo, b0, hi in zip(self.beta_lower, self.beta0, self.beta_upper)):
            raise ValueError("beta0: must lie in [beta_lower, beta_upper] component-wise")

    def bases(self, env: JetEnvelope) -> tuple[TensorBSplineBasis, TensorBSplineBasis]:
        """``(B_N over (v, alpha), B_s over (u, alpha))`` for the envelope's ranges."""
        b_n = TensorBSplineBasis([UniformBSplineBasis(env.v_min, env.v_max, self.n_v, self.k),
                                  UniformBSplineBasis(env.alpha_min, env.alpha_max, self.n_alpha_N, self.k)])
        b_s = TensorBSplineBasis([UniformBSplineBasis(self.u_domain[0], self.u_domain[1], self.n_u, self.k),
                                  UniformBSplineBasis(env.alpha_min, env.alpha_max, self.n_alpha_s, self.k)])
        return b_n, b_s


class _Spline2(AdaptiveSpline):
    """:class:`AdaptiveSpline` (no leakage) plus an update along an arbitrary sparse regressor.

    ``N_hat``'s law (6.29) moves ``theta_N`` along ``dB_N/dv``, not along ``B_N``, which
    :meth:`AdaptiveSpline.adapt_gradient` (cached ``B``) does not cover.
    """

    def __init__(self, basis: TensorBSplineBasis, theta0: float, gamma: float, lower: float, upper: float) -> None:
        super().__init__(basis, theta0, gamma, lower=lower, upper=upper)
        b_v, b_a = basis.bases
        self._bv, self._ba = b_v, b_a
        self._off = basis._offsets  # C-order offsets of the k_v x k_a block
        self._stride0 = basis.strides[0]

    def coefficients(self) -> FloatArray:
        """The coefficient vector itself (no copy; do not modify)."""
        return self._w

    def grad_regressor(self, x0: float, x1: float) -> tuple[NDArray[np.intp], FloatArray, FloatArray]:
        """Flat indices, ``B(x)`` and ``dB/dx0`` at ``(x0, x1)`` (inputs finite; clamped by the basis)."""
        i0, v0 = self._bv.sparse(x0)
        _, d0 = self._bv.sparse(x0, nu=1)
        i1, v1 = self._ba.sparse(x1)
        idx = self._off + (i0 * self._stride0 + i1)
        v1a = np.asarray(v1)
        return idx, np.multiply.outer(v0, v1a).ravel(), np.multiply.outer(d0, v1a).ravel()

    def step_along(self, dt: float, signal: float, idx: NDArray[np.intp], phi: FloatArray) -> None:
        """``theta[idx] += dt * signal * Gamma * phi``, then project those components."""
        self._step(idx, dt * signal, phi)


class JetInverseCompensator:
    """One channel's adaptive inverse: ``N_hat(v, alpha)``, ``NI_hat(u, alpha)`` and ``beta_hat``.

    Parameters
    ----------
    envelope : JetEnvelope
        Known drive and deflection limits of the jet.
    spec : JetSplineSpec
        Grids, initial values, gains and boxes.
    law_signs : {"derived", "seed_printed"}
        ``"derived"``: the laws from the Lyapunov function (docs). ``"seed_printed"``: the signs
        printed in (6.29)/(6.30) (kept to show that they are wrong; see the tests).
    freeze_when_saturated : bool
        Skip every law of this channel on samples whose demand was saturated.

    Notes
    -----
    Call :meth:`command` once per sample, then :meth:`adapt` (which uses the regressors cached by
    :meth:`command`).
    """

    def __init__(self, envelope: JetEnvelope, spec: JetSplineSpec | None = None, *,
                 law_signs: Literal["derived", "seed_printed"] = "derived",
                 freeze_when_saturated: bool = True, drive_limit_on_saturation: bool = True) -> None:
        if law_signs not in ("derived", "seed_printed"):
            raise ValueError(f"law_signs: must be 'derived' or 'seed_printed', got {law_signs!r}")
        self.envelope = envelope
        self.spec = spec = spec or JetSplineSpec()
        b_n, b_s = spec.bases(envelope)
        self.n_hat = _Spline2(b_n, spec.theta0_N, spec.gamma_N, spec.lower_N, spec.upper_N)
        self.ni_hat = _Spline2(b_s, spec.theta0_s, spec.gamma_s, spec.lower_s, spec.upper_s)
        self.law_signs = law_signs
        self._sign = 1.0 if law_signs == "derived" else -1.0
        self.freeze_when_saturated = bool(freeze_when_saturated)
        self.drive_limit_on_saturation = bool(drive_limit_on_saturation)
        self.freeze_mode = "at_limit"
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
        self._cached = False

    # -- bound -----------------------------------------------------------------------------
    def omega(self) -> tuple[float, float, float, float]:
        """``Omega = [1, |theta_N|, |theta_s|, |theta_s|^2]`` (Lemma 2), 2-norms."""
        tn = float(np.sqrt(np.dot(self.n_hat._w, self.n_hat._w)))
        ts2 = float(np.dot(self.ni_hat._w, self.ni_hat._w))
        return 1.0, tn, math.sqrt(ts2), ts2

    def bound(self) -> float:
        """``eta_hat = beta_hat^T Omega`` (6.20)."""
        om = self.omega()
        return sum(b * o for b, o in zip(self.beta, om))

    # -- per sample ------------------------------------------------------------------------
    def command(self, u_demand: float, alpha_deg: float) -> float:
        """Jet drive ``v`` [V^2] for the absolute deflection demand ``u_demand`` [deg].

        Saturates the demand to ``[u_min(alpha), u_max(alpha)]`` (NaN -> ``u_min``), evaluates
        ``NI_hat`` there and clips the result to ``[v_min, v_max]``. Always finite.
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
        if sat and self.drive_limit_on_saturation:
            # the true inverse at the envelope's edges is known: f(v_min) = u_min, f(v_max) = u_max
            self.v = env.v_max if sat > 0 else env.v_min
        else:
            self.v = _clamp(v_raw, env.v_min, env.v_max)
        self.v_raw, self.u_sat, self.alpha, self.saturated = v_raw, u_c, a, sat
        self._cached = True
        return self.v

    def adapt(self, dt: float, s: float) -> bool:
        """One Euler step of (6.26)-(6.31) with ``s = e^T P B_i``, then projection.

        Returns whether the laws ran (not when frozen by saturation or when ``s`` is not finite).
        Also refreshes :attr:`slope` and :attr:`u_hat` (``N_hat(v, alpha)``) for logging.
        """
        if not self._cached:
            raise RuntimeError("call command() before adapt()")
        idx, phi, dphi = self.n_hat.grad_regressor(self.v, self.alpha)
        th_n = self.n_hat._w[idx]
        self.slope = float(th_n @ dphi)
        self.u_hat = float(th_n @ phi)
        if not math.isfinite(s):
            return False
        if self.saturated and self.freeze_when_saturated:
            fm = self.freeze_mode
            if fm == "always":
                return False
            if fm == "at_limit":
                env = self.envelope
                if (self.saturated > 0 and self.v_raw >= env.v_max) or (self.saturated < 0 and self.v_raw <= env.v_min):
                    return False
        sg = self._sign
        kappa = self.slope if self.spec.kappa_min <= 0 else max(self.slope, self.spec.kappa_min)
        om = self.omega()  # Omega at the estimates of this sample (explicit Euler)
        # (6.29): theta_N_dot = +Gamma_N s (theta_s^T B_s) dB_N/dv
        self.n_hat.step_along(dt, sg * s * self.v_raw, idx, dphi)
        # (6.30): theta_s_dot = -Gamma_s s kappa B_s   (B_s cached by command())
        self.ni_hat.adapt_gradient(dt, -sg * s * kappa)
        # (6.31): beta_dot = Gamma_beta |s| Omega, box (6.36)
        abs_s = abs(s)
        b = self.beta
        for j in range(4):
            bj = b[j] + dt * self._gb[j] * abs_s * om[j]
            b[j] = self._blo[j] if bj < self._blo[j] else (self._bhi[j] if bj > self._bhi[j] else bj)
        return True


# --------------------------------------------------------------------------------- reference model
def zoh_reference_model(A: ArrayLike, B: ArrayLike, K: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
    """Sampled reference model ``x_m[k+1] = Phi x_m[k] + Gamma r[k]`` matched to the ZOH loop.

    ``Phi = A_d - B_d K``, ``Gamma = B_d`` with ``A_d = expm(A dt)``, ``B_d = int_0^dt expm(A s) ds B``:
    exactly what the sampled plant does under ``u[k] = -K x[k] + r[k]`` held over the period, so
    without a nonlinearity the error ``x - x_m`` obeys ``e[k+1] = Phi e[k]``. It differs from the
    exact discretisation of (6.24) (``-K x_m`` varying within the period) by ``O(dt |B K|)``.

    Returns
    -------
    Phi : ndarray, shape (n, n)
    Gamma : ndarray, shape (n, m)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    K = np.asarray(K, dtype=float)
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
        State feedback gain (LQR, Sec 6.3.2).
    P : array_like, shape (5, 5)
        Solution of (6.33) ``P A_m + A_m^T P = -Q`` (symmetric positive definite).
    x_m0 : array_like, shape (5,)
        Reference-model initial state (plant state convention).
    reference_gains : array_like, shape (3,)
        ``r_vec(t) = reference_gains * r(t)`` with ``r(t)`` the scenario's scalar reference.
    jet_channels : sequence of int
        Inputs implemented by synthetic jets (plant input ``v`` [V^2] there).
    compensation : {"adaptive", "exact", "none"}
        ``"adaptive"``: the spline inverse of Ch 6. ``"exact"``: the true inverse (an oracle
        baseline, needs ``exact_inverse``). ``"none"``: the jet is driven with ``v = u_d``
        (Figs 6.2/6.4).
    adapt : bool
        Run the laws (``False``: the ``*_frozen`` twins keep the initial estimates).
    v_eta : bool
        Add the robustifying term (6.47) on the compensated channels.
    epsilon, rho : float
        ``eps`` (floor of ``eps_i(t)``) and ``rho`` of (6.47) (Sec 6.3.3: 20 and 0.00017).
    alpha_trim_deg, alpha_scale : float
        ``alpha_deg = alpha_trim_deg + alpha_scale * x[0]``, the jets' angle of attack [deg].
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
    alpha_trim_deg: float = 5.0
    alpha_scale: float = 180.0 / math.pi
    u_trim: float = 0.0
    error_scale: float = 1.0

    def __post_init__(self) -> None:
        def mat(name: str, shape: tuple[int, ...]) -> FloatArray:
            a = np.array(getattr(self, name), dtype=float)
            if a.shape != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: not finite")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
            return a

        A = mat("A", (5, 5))
        del A
        mat("B", (5, 3))
        mat("K", (3, 5))
        P = mat("P", (5, 5))
        if not np.allclose(P, P.T, atol=1e-10) or np.linalg.eigvalsh(0.5 * (P + P.T)).min() <= 0:
            raise ValueError("P: must be symmetric positive definite")
        mat("x_m0", (5,))
        mat("reference_gains", (3,))
        chans = tuple(int(c) for c in self.jet_channels)
        if any(c not in (0, 1, 2) for c in chans) or len(set(chans)) != len(chans):
            raise ValueError(f"jet_channels: expected distinct indices 0..2, got {self.jet_channels!r}")
        object.__setattr__(self, "jet_channels", tuple(sorted(chans)))
        if self.compensation not in ("adaptive", "exact", "none"):
            raise ValueError(f"compensation: must be adaptive, exact or none, got {self.compensation!r}")
        for name in ("adapt", "v_eta"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: expected a bool, got {getattr(self, name)!r}")
        for name in ("epsilon", "rho", "alpha_trim_deg", "alpha_scale", "u_trim", "error_scale"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.epsilon < 0:
            raise ValueError(f"epsilon: must be >= 0, got {self.epsilon}")
        if self.rho <= 0:
            raise ValueError(f"rho: must be > 0, got {self.rho}")


class AircraftJetController(ControllerBase):
    """State feedback (6.50) with (adaptive) inverse compensation of synthetic-jet channels.

    Parameters
    ----------
    params : AircraftControlParams
    compensators : mapping of int to JetInverseCompensator, optional
        One per jet channel; required for ``compensation="adaptive"``.
    exact_inverse : callable, optional
        ``exact_inverse(u_demand, alpha_deg) -> (v, flags)`` (e.g.
        ``SyntheticJet.inverse_scalar``), for ``compensation="exact"``.

    Notes
    -----
    ``update(t, dt, x, r)``: ``x`` shape (5,) in the plant's state convention, ``r`` shape
    (1, order + 1) (only ``r[0, 0]`` is used). The command has shape (3,): ``v_i`` [V^2] on jet
    channels (in ``[v_min, v_max]`` when compensated), ``u_i`` [deg] elsewhere. The reference
    model state ``x_m`` is integrated here (ZOH-matched, :func:`zoh_reference_model`), starting
    from ``x_m0`` at the first sample; :meth:`log` exposes it.
    """

    def __init__(self, params: AircraftControlParams, compensators: Mapping[int, JetInverseCompensator] | None = None,
                 exact_inverse: Callable[[float, float], tuple[float, int]] | None = None) -> None:
        self.params = p = params
        self.jet_channels = p.jet_channels
        comps = dict(compensators or {})
        if p.compensation == "adaptive":
            if sorted(comps) != list(p.jet_channels):
                raise ValueError(f"compensators: need one per jet channel {p.jet_channels}, got {sorted(comps)}")
        elif comps:
            raise ValueError(f"compensators: only used with compensation='adaptive' (got {p.compensation!r})")
        if p.compensation == "exact" and p.jet_channels and exact_inverse is None:
            raise ValueError("exact_inverse: required for compensation='exact'")
        self.compensators = comps
        self.exact_inverse = exact_inverse
        self._K = np.array(p.K)
        self._PB = np.array(p.P @ p.B) * p.error_scale
        self._gains = np.array(p.reference_gains)
        self._A, self._B = np.array(p.A), np.array(p.B)
        self._zoh: dict[float, tuple[FloatArray, FloatArray]] = {}
        self._compensated = p.compensation != "none"
        self._use_veta = p.v_eta and self._compensated
        self._jet_set = set(p.jet_channels)
        self._env = next(iter(comps.values())).envelope if comps else None
        super().__init__(n_inputs=3)

    # -- state -----------------------------------------------------------------------------
    def reset_state(self) -> None:
        self.x_m = np.array(self.params.x_m0)
        self._t_m: float | None = None
        self._r_last = np.zeros(3)
        for c in self.compensators.values():
            c.reset()
        self._last: dict[str, float] = {}
        self.counters_extra = {f"saturated_{INPUT_NAMES[i]}": 0 for i in self.jet_channels}
        self.counters_extra["adapt_steps"] = 0

    def diagnostics(self) -> dict[str, int]:
        d = super().diagnostics()
        d.update(self.counters_extra)
        return d

    def _zoh_matrices(self, dt: float) -> tuple[FloatArray, FloatArray]:
        m = self._zoh.get(dt)
        if m is None:
            m = self._zoh[dt] = zoh_reference_model(self._A, self._B, self._K, dt)
        return m

    def _advance_reference_model(self, t: float, dt: float) -> None:
        """Bring ``x_m`` to time ``t`` holding the last ``r_vec`` (one step per period)."""
        if self._t_m is None:
            self._t_m = t
            return
        n = int(round((t - self._t_m) / dt)) if dt > 0 else 0
        if n <= 0:
            return
        Phi, Gam = self._zoh_matrices(dt)
        if n == 1:
            self.x_m = Phi @ self.x_m + Gam @ self._r_last
        else:  # samples were skipped (held command): exact n-step propagation, r held
            M = np.eye(6)
            M[:5, :5] = Phi
            M[:5, 5] = Gam @ self._r_last
            z = np.linalg.matrix_power(M, min(n, 10**9)) @ np.append(self.x_m, 1.0)
            self.x_m = z[:5] if np.all(np.isfinite(z)) else self.x_m
        self._t_m += n * dt

    def alpha_deg(self, x: FloatArray) -> float:
        """Angle of attack the jets see [deg] (not clamped)."""
        return self.params.alpha_trim_deg + self.params.alpha_scale * float(x[0])

    # -- law -------------------------------------------------------------------------------
    def compute(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        p = self.params
        self._advance_reference_model(t, dt)
        x_m = self.x_m
        e = x - x_m
        with np.errstate(over="ignore", invalid="ignore"):
            s_all = e @ self._PB
            r_vec = self._gains * float(r[0, 0])
            u_d = r_vec - self._K @ x
        out = u_d.copy()
        alpha = self.alpha_deg(x)
        log = self._last = {"alpha_deg": alpha, "e_norm": float(np.sqrt(e @ e))}
        for i, nm in enumerate(STATE_NAMES):
            log[f"x_m_{nm}"] = float(x_m[i])
        for i in self.jet_channels:
            nm = INPUT_NAMES[i]
            s = float(s_all[i])
            v_eta = 0.0
            eps = p.epsilon
            comp = self.compensators.get(i)
            if comp is not None:
                eps = max(eps, comp.bound())
            if self._use_veta:
                if math.isfinite(s):
                    v_eta = -eps * s / (p.rho + abs(s))
                elif s == s:  # +-inf
                    v_eta = -eps if s > 0 else eps
            ud = float(u_d[i]) + v_eta
            demand = ud + p.u_trim
            if p.compensation == "none":
                v = ud  # the jet driven with the desired deflection, no inverse
            elif p.compensation == "exact":
                assert self.exact_inverse is not None
                v, flags = self.exact_inverse(demand, alpha)
                if flags & 12:
                    self.counters_extra[f"saturated_{nm}"] += 1
            else:
                assert comp is not None
                v = comp.command(demand, alpha)
                if comp.saturated:
                    self.counters_extra[f"saturated_{nm}"] += 1
                if p.adapt and comp.adapt(dt, s):
                    self.counters_extra["adapt_steps"] += 1
                elif not p.adapt:
                    comp.adapt(0.0, math.nan)  # refresh slope/u_hat for the log only
                log[f"u_hat_{nm}"] = comp.u_hat - p.u_trim
                log[f"slope_{nm}"] = comp.slope
                log[f"sat_{nm}"] = float(comp.saturated)
                log[f"bound_{nm}"] = comp.bound()
            out[i] = v
            u_d[i] = ud
            log[f"v_eta_{nm}"] = v_eta
            log[f"eps_{nm}"] = eps
        for i, nm in enumerate(INPUT_NAMES):
            log[f"u_d_{nm}"] = float(u_d[i])
        if np.all(np.isfinite(r_vec)):
            self._r_last = r_vec
        return out

    def log(self) -> dict[str, float]:
        """Signals of the last sample: ``x_m_<state>``, ``e_norm``, ``alpha_deg``,
        ``u_d_<input>`` (desired deflection incl. ``v_eta``), and per jet channel ``v_eta_``,
        ``eps_``; adaptive ones also ``u_hat_`` (``N_hat(v, alpha) - u_trim``), ``slope_``,
        ``sat_`` (-1/0/+1) and ``bound_`` (``beta_hat^T Omega``)."""
        return dict(self._last)


# --------------------------------------------------------------------------------- metrics
def _tracking_error(result: Any) -> FloatArray:
    ex = result.extras
    try:
        xm = np.column_stack([np.asarray(ex[f"x_m_{n}"], dtype=float) for n in STATE_NAMES])
    except KeyError:
        raise ValueError("result: no logged x_m_* extras (not an AircraftJetController run)") from None
    return np.asarray(result.x, dtype=float) - xm


def aircraft_metrics(result: Any, settle_time: float = 0.0) -> dict[str, Any]:
    """State tracking error ``||x - x_m||`` (2-norm per sample) of an aircraft run.

    Parameters
    ----------
    result : SimResult
        A run of :class:`AircraftJetController` (``x_m_*`` in ``result.extras``).
    settle_time : float
        Start [s] of the "settled" window.

    Returns
    -------
    dict
        ``rms_state_error``, ``max_state_error`` (whole run), ``rms_state_error_settled``,
        ``max_state_error_settled`` (``t >= settle_time``), ``rms_state_error_per_state`` and
        ``..._settled`` (lists over ``alpha, q, beta, p, r``), ``state_names`` and, for adaptive
        jet channels, ``saturated_fraction_<input>``.
    """
    E = _tracking_error(result)
    t = np.asarray(result.t, dtype=float)
    nrm = np.sqrt(np.sum(E**2, axis=1))
    s = t >= settle_time
    out: dict[str, Any] = {
        "state_names": list(STATE_NAMES),
        "settle_time": float(settle_time),
        "rms_state_error": float(np.sqrt(np.mean(nrm**2))),
        "max_state_error": float(nrm.max()),
        "rms_state_error_settled": float(np.sqrt(np.mean(nrm[s] ** 2))),
        "max_state_error_settled": float(nrm[s].max()),
        "rms_state_error_per_state": [float(v) for v in np.sqrt(np.mean(E**2, axis=0))],
        "rms_state_error_per_state_settled": [float(v) for v in np.sqrt(np.mean(E[s] ** 2, axis=0))],
    }
    for nm in INPUT_NAMES:
        key = f"sat_{nm}"
        if key in result.extras:
            out[f"saturated_fraction_{nm}"] = float(np.mean(np.asarray(result.extras[key]) != 0))
    return out


def applied_deflections(plant: Any, result: Any) -> FloatArray:
    """Deflections ``u`` [deg] the airframe received at each sample, shape (N, 3).

    ``plant.effective_input(x, v)`` per sample (the true jet map; for plots like Fig 6.6).
    """
    X = np.asarray(result.x, dtype=float)
    U = np.asarray(result.u, dtype=float)
    eff = getattr(plant, "effective_input", None)
    if eff is None:
        return U.copy()
    return np.array([eff(X[k], U[k]) for k in range(len(X))])


def _as_int_tuple(chans: Sequence[int]) -> tuple[int, ...]:
    return tuple(int(c) for c in chans)
