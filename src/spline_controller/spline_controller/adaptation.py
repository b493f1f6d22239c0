"""Adaptive spline approximators ``f_hat(x) = theta_hat^T B(x)`` and their update laws.

Every law the seed uses is a method of :class:`AdaptiveSpline`, written for one error
convention: the tracking error is ``e = y - y_d`` and the parameter error is
``theta_tilde = theta_hat - theta_star`` (see ``docs/adaptive_laws.md`` for the derivations).

The estimates are part of the closed-loop state. Their discrete-time update is defined exactly:
at sample ``k`` the controller evaluates ``f_hat`` (which caches the sparse regressor
``phi = B(x_k)``), computes ``u_k``, then calls one ``adapt_*`` method, which applies one explicit
Euler step of the continuous law over ``dt`` and then projects onto the box
``lower <= theta_hat <= upper`` component-wise. So a run is reproducible bit for bit, and the
estimates stay in their box for any input sequence (projection is the last operation).

Cost: every update touches only the ``nnz`` nonzero regressor entries, including
sigma- and e-modification, whose leakage is kept as a lazy common scale factor (see
:meth:`AdaptiveSpline.adapt_sigma`).

Robust laws (for bounded noise and disturbances, ``docs/adaptive_laws.md``): sigma-modification
(:meth:`AdaptiveSpline.adapt_sigma`), e-modification (:meth:`AdaptiveSpline.adapt_emod`), a
dead zone, and box projection. :meth:`AdaptiveSpline.adapt` applies the combination its gains
configure; with ``sigma = nu = d0 = 0`` it is exactly :meth:`AdaptiveSpline.adapt_gradient`.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _kernels
from .bspline import TensorBSplineBasis, UniformBSplineBasis

FloatArray = NDArray[np.float64]

__all__ = ["AdaptiveSpline", "AdaptiveBound", "as_tensor_basis", "deadzone_weight", "DEADZONE_KINDS"]

DEADZONE_KINDS = ("smooth", "switch")


def deadzone_weight(s: float, d0: float, kind: str = "smooth") -> float:
    """The dead-zone factor ``w`` that multiplies the adaptation at error ``s``.

    ``"switch"``: ``w = 1`` if ``|s| > d0`` else ``0`` (adaptation off inside the zone).
    ``"smooth"``: ``w = max(0, 1 - d0 / |s|)``, so ``w s = sign(s) max(|s| - d0, 0)``, the
    continuous dead-zone function. ``d0 = 0`` gives ``w = 1`` for both.
    """
    if d0 == 0.0:
        return 1.0
    a = abs(s)
    if a <= d0:
        return 0.0
    return 1.0 if kind == "switch" else 1.0 - d0 / a


def as_tensor_basis(basis: UniformBSplineBasis | TensorBSplineBasis) -> TensorBSplineBasis:
    """Wrap a 1-D basis as a one-input tensor basis (one code path for every dimension)."""
    if isinstance(basis, UniformBSplineBasis):
        return TensorBSplineBasis([basis])
    if isinstance(basis, TensorBSplineBasis):
        return basis
    raise ValueError(f"basis: expected a B-spline basis, got {type(basis).__name__}")


def _vector(name: str, v: ArrayLike | float, n: int) -> FloatArray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name}: expected a scalar or shape ({n},), got {a.shape}")
    return a.copy()


def _nonneg_gain(name: str, meaning: str, value: float) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is finite and ``>= 0``."""
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{name}: {meaning} must be finite and >= 0, got {value}")
    return v


class AdaptiveSpline:
    """An adaptive B-spline approximator with box projection.

    Parameters
    ----------
    basis : UniformBSplineBasis or TensorBSplineBasis
        The regressor ``B(x)``.
    theta0 : float or ndarray, shape (size,)
        Initial estimate (also the sigma-modification anchor ``theta^0`` unless ``anchor``).
    gamma : float or ndarray, shape (size,)
        Adaptation gain (diagonal ``Gamma``), ``> 0``.
    lower, upper : float or ndarray, optional
        Projection box. Default: unbounded. ``theta0`` must lie inside it.
    sigma : float, default 0
        Leakage for :meth:`adapt_sigma` (and :meth:`adapt`).
    anchor : float or ndarray, optional
        ``theta^0`` of sigma- and e-modification; default ``theta0``. Must lie inside the box.
    nu : float, default 0
        e-modification gain of :meth:`adapt_emod` (and :meth:`adapt`), ``>= 0``.
    d0 : float, default 0
        Dead-zone size of :meth:`adapt` (no adaptation while ``|s| <= d0``), ``>= 0``.
    deadzone : {"smooth", "switch"}, default "smooth"
        Dead-zone variant (:func:`deadzone_weight`).

    Notes
    -----
    :meth:`set_gamma` and :meth:`set_sigma` change the gains between two updates (live tuning);
    a uniform ``gamma = 0`` is admitted there and freezes the estimate exactly.
    """

    def __init__(
        self,
        basis: UniformBSplineBasis | TensorBSplineBasis,
        theta0: ArrayLike | float = 0.0,
        gamma: ArrayLike | float = 1.0,
        *,
        lower: ArrayLike | float = -math.inf,
        upper: ArrayLike | float = math.inf,
        sigma: float = 0.0,
        anchor: ArrayLike | float | None = None,
        nu: float = 0.0,
        d0: float = 0.0,
        deadzone: str = "smooth",
    ) -> None:
        self.basis = as_tensor_basis(basis)
        n = self.basis.size
        self.size = n
        self._theta0 = _vector("theta0", theta0, n)
        self.gamma = _vector("gamma", gamma, n)
        self.lower = _vector("lower", lower, n)
        self.upper = _vector("upper", upper, n)
        if not np.all(np.isfinite(self._theta0)):
            raise ValueError("theta0: must be finite")
        if not np.all(np.isfinite(self.gamma)) or np.any(self.gamma <= 0):
            raise ValueError("gamma: adaptation gains must be finite and > 0")
        if np.any(np.isnan(self.lower)) or np.any(np.isnan(self.upper)) or np.any(self.lower > self.upper):
            raise ValueError("lower, upper: need lower <= upper component-wise")
        if np.any(self._theta0 < self.lower) or np.any(self._theta0 > self.upper):
            raise ValueError("theta0: initial estimate lies outside the projection box")
        self.sigma = _nonneg_gain("sigma", "leakage", sigma)
        self.nu = _nonneg_gain("nu", "e-modification gain", nu)
        self.d0 = _nonneg_gain("d0", "dead-zone size", d0)
        if deadzone not in DEADZONE_KINDS:
            raise ValueError(f"deadzone: must be one of {list(DEADZONE_KINDS)}, got {deadzone!r}")
        self.deadzone = deadzone
        self.anchor = self._theta0.copy() if anchor is None else _vector("anchor", anchor, n)
        if np.any(self.anchor < self.lower) or np.any(self.anchor > self.upper):
            raise ValueError("anchor: sigma-modification anchor lies outside the projection box")
        self._b1 = self.basis.bases[0] if self.basis.d == 1 else None
        # Reused regressor buffers for d > 1 (filled by the compiled kernel when available).
        self._kidx = np.zeros(self.basis.nnz, dtype=np.int64)
        self._kval = np.zeros(self.basis.nnz)
        # Uniform gain as a scalar (cheaper); 0.0 means "use the vector".
        self._g0 = float(self.gamma[0]) if np.all(self.gamma == self.gamma[0]) else 0.0
        self._frozen = False  # Gamma = 0 (set_gamma): every law is theta_dot = 0
        self._bounded = bool(np.any(np.isfinite(self.lower)) or np.any(np.isfinite(self.upper)))
        self.reset()

    # -- state -------------------------------------------------------------------------------
    # Without leakage w is theta itself. With sigma- or e-modification (lazy leakage)
    # theta = anchor + scale * w.
    def reset(self) -> None:
        """Back to ``theta0``."""
        self._leaky = self.sigma > 0.0 or self.nu > 0.0
        self._w = self._theta0 - self.anchor if self._leaky else self._theta0.copy()
        self._scale = 1.0
        # 1-D without leakage: theta as a Python list (k-term loops beat numpy calls on 4 floats)
        self._list = self._b1 is not None and not self._leaky
        if self._list:
            self._wl = self._w.tolist()
            self._lo, self._hi, self._gl = self.lower.tolist(), self.upper.tolist(), self.gamma.tolist()
            self._start = 0
            self._vl: list[float] = []
        self._idx: NDArray[np.intp] | slice | None = None
        self._phi: FloatArray | None = None

    @property
    def theta(self) -> FloatArray:
        """Current estimate, shape (size,) (a copy)."""
        if self._list:
            return np.array(self._wl)
        if not self._leaky:
            return self._w.copy()
        return self.anchor + self._scale * self._w

    @theta.setter
    def theta(self, value: ArrayLike) -> None:
        v = np.clip(_vector("theta", value, self.size), self.lower, self.upper)
        self._w = v - self.anchor if self._leaky else v
        self._scale = 1.0
        if self._list:
            self._wl = v.tolist()

    def max_abs(self) -> float:
        """``max_j |theta_hat_j|`` (equal to ``np.max(np.abs(self.theta))``, cheaper)."""
        if self._list:
            return max(map(abs, self._wl))
        return float(np.max(np.abs(self.theta)))

    # -- live gains --------------------------------------------------------------------------
    @property
    def uniform_gamma(self) -> float | None:
        """``gamma`` of a uniform gain ``Gamma = gamma I``; None if ``Gamma`` is not uniform."""
        g0 = float(self.gamma[0])
        return g0 if bool(np.all(self.gamma == g0)) else None

    def set_gamma(self, gamma: float) -> None:
        """Set a uniform adaptation gain ``Gamma = gamma I`` from the next ``adapt_*`` call.

        ``gamma >= 0``; ``0`` freezes the estimate (every law is then ``theta_hat_dot = 0``, and
        the estimate stays bit for bit where it is). The estimate itself is unchanged.

        Raises
        ------
        ValueError
            If ``gamma`` is not finite or negative.
        """
        v = _nonneg_gain("gamma", "adaptation gain", gamma)
        self.gamma = np.full(self.size, v)
        self._g0 = v
        self._frozen = v == 0.0
        if self._list:
            self._gl = self.gamma.tolist()

    def set_sigma(self, sigma: float) -> None:
        """Set the sigma-modification leakage from the next :meth:`adapt_sigma` call (``>= 0``).

        The estimate is unchanged; switching between ``sigma = 0`` and ``sigma > 0`` changes only
        its internal representation (see :meth:`reset`).

        Raises
        ------
        ValueError
            If ``sigma`` is not finite or negative.
        """
        v = _nonneg_gain("sigma", "leakage", sigma)
        if v == self.sigma:
            return
        leaky = v > 0.0 or self.nu > 0.0
        if leaky != self._leaky:
            theta = self.theta
            self.sigma = v
            self._leaky = leaky
            self._w = theta - self.anchor if leaky else theta
            self._scale = 1.0
            self._list = self._b1 is not None and not leaky
            if self._list:
                self._wl = self._w.tolist()
                self._lo, self._hi, self._gl = self.lower.tolist(), self.upper.tolist(), self.gamma.tolist()
                self._start = 0
                self._vl = []
            self._idx = None
            self._phi = None
        else:
            self.sigma = v

    # -- evaluation --------------------------------------------------------------------------
    def __call__(self, x: ArrayLike) -> float:
        """``f_hat(x) = theta_hat^T B(x)``; caches the regressor for the next ``adapt_*``."""
        if self._list:
            start, v = self._b1.sparse(x if isinstance(x, float) else float(x[0]))
            self._start, self._vl = start, v
            self._idx = None
            w = self._wl
            acc = 0.0
            for r, vr in enumerate(v):
                acc += w[start + r] * vr
            return acc
        if self._b1 is not None:  # 1-D with leakage: a contiguous slice of k coefficients
            start, v = self._b1.sparse(x if isinstance(x, float) else float(x[0]))
            idx: NDArray[np.intp] | slice = slice(start, start + self._b1.k)
            phi = np.array(v)
        else:
            self.basis.sparse_into(np.asarray(x, dtype=float), self._kidx, self._kval)
            idx, phi = self._kidx, self._kval
            if not self._leaky and _kernels.sparse_dot is not None:
                self._idx, self._phi = idx, phi
                return _kernels.sparse_dot(self._w, idx, phi)
        self._idx, self._phi = idx, phi
        if not self._leaky:
            return float(self._w[idx] @ phi)
        return float(self.anchor[idx] @ phi + self._scale * (self._w[idx] @ phi))

    def regressor(self) -> tuple[NDArray[np.intp] | slice, FloatArray]:
        """The sparse regressor cached by the last evaluation (internal buffers: copy to keep)."""
        if self._list and self._vl:
            return slice(self._start, self._start + len(self._vl)), np.array(self._vl)
        if self._idx is None or self._phi is None:
            raise RuntimeError("evaluate the approximator before adapting it")
        return self._idx, self._phi

    def _step(self, idx: NDArray[np.intp] | slice, gain: float, phi: FloatArray) -> None:
        """theta[idx] += gain * Gamma[idx] * phi, then project those components (no other
        component moved)."""
        if self._list:
            start, w, lo, hi, g = self._start, self._wl, self._lo, self._hi, self._gl
            for r, vr in enumerate(phi):
                i = start + r
                wi = w[i] + gain * g[i] * vr
                w[i] = lo[i] if wi < lo[i] else (hi[i] if wi > hi[i] else wi)
            return
        if not self._leaky and self._g0 and _kernels.sparse_step is not None and not isinstance(idx, slice):
            _kernels.sparse_step(self._w, idx, phi, gain * self._g0, self.lower, self.upper)
            return
        delta = (gain * self._g0) * phi if self._g0 else gain * self.gamma[idx] * phi
        if not self._leaky:  # w is theta itself
            w = self._w[idx] + delta
            if self._bounded:  # np.maximum/np.minimum: same result as np.clip, less overhead
                np.minimum(np.maximum(w, self.lower[idx], out=w), self.upper[idx], out=w)
            self._w[idx] = w
        elif self._bounded:
            th = self.anchor[idx] + self._scale * self._w[idx] + delta
            np.minimum(np.maximum(th, self.lower[idx], out=th), self.upper[idx], out=th)
            self._w[idx] = (th - self.anchor[idx]) / self._scale
        else:
            self._w[idx] += delta / self._scale

    # -- laws --------------------------------------------------------------------------------
    def adapt_gradient(self, dt: float, signal: float) -> None:
        """Lyapunov gradient law ``theta_hat_dot = Gamma phi(x) signal`` (2.15)/(2.16).

        With ``e = y - y_d``: ``signal = e`` for an ``f`` approximator and ``signal = e u`` for a
        ``g`` approximator (the seed's ``theta_tilde_dot = -Gamma e phi`` with
        ``theta_tilde = theta - theta_hat``).
        """
        if self._list:
            if not self._vl:
                raise RuntimeError("evaluate the approximator before adapting it")
            if not self._frozen:
                self._step(slice(0), dt * signal, self._vl)  # type: ignore[arg-type]
            return
        idx, phi = self.regressor()
        if not self._frozen:
            self._step(idx, dt * signal, phi)

    def adapt_normalized(self, dt: float, target: float, kappa: float) -> None:
        """Normalised gradient (5.46)-(5.49) on a regression error with a measured signal.

        ``epsilon = theta_hat^T phi - target`` where ``target`` is a measured (or filtered)
        value of the function being learnt, and
        ``theta_hat_dot = -Gamma phi epsilon / m^2``, ``m^2 = 1 + kappa phi^T phi``.
        (The seed's ``epsilon = theta_hat^T phi`` contains no measurement, so it only shrinks
        the estimate; see ``docs/slosh_control.md``.)
        """
        idx, phi = self.regressor()
        if self._frozen:
            return
        if self._list:
            theta = np.array(self._wl[idx])
            eps = float(theta @ phi) - target
            self._step(idx, -dt * eps / (1.0 + kappa * float(phi @ phi)), self._vl)  # type: ignore[arg-type]
            return
        theta = self._w[idx] if not self._leaky else self.anchor[idx] + self._scale * self._w[idx]
        eps = float(theta @ phi) - target
        m2 = 1.0 + kappa * float(phi @ phi)
        self._step(idx, -dt * eps / m2, phi)

    def adapt_sigma(self, dt: float, signal: float) -> None:
        """sigma-modification (5.89)-(5.100):
        ``theta_hat_dot = Gamma (phi signal - sigma (theta_hat - theta^0))``.

        Exact explicit-Euler step ``theta_{k+1} = Proj(theta^0 + (1 - dt gamma sigma)(theta_k -
        theta^0) + dt Gamma phi signal)``, kept O(nnz) by storing ``theta - theta^0`` as a scalar
        scale times a vector (needs a uniform ``gamma`` for the leakage; a non-uniform one falls
        back to the dense O(size) update).
        """
        idx, phi = self.regressor()
        if self.sigma == 0.0:
            self.adapt_gradient(dt, signal)
            return
        if self._frozen:
            return
        self._leak_step(idx, phi, dt, signal, self.sigma, clamp=False)

    def adapt_emod(self, dt: float, signal: float, error: float | None = None) -> None:
        """e-modification (Narendra and Annaswamy):
        ``theta_hat_dot = Gamma (phi signal - nu |s| (theta_hat - theta^0))``, ``s = error``
        (default ``signal``), plus the sigma leakage if ``sigma > 0``.

        Explicit-Euler step with the leakage rate ``rho_k = sigma + nu |s_k|``::

            theta_{k+1} = Proj(theta^0 + c_k (theta_k - theta^0) + dt Gamma phi_k signal_k),
            c_k = max(0, 1 - dt gamma rho_k)

        The clamp at 0 matters only for a transient with ``dt gamma nu |s_k| > 1``: the leaked
        part then goes to ``theta^0`` instead of past it (the exact solution of the leakage ODE,
        ``exp(-gamma rho dt)``, is never negative). The sigma part alone must keep
        ``dt gamma sigma < 1`` (as in :meth:`adapt_sigma`). O(nnz) like :meth:`adapt_sigma`.
        """
        s = signal if error is None else error
        if self.nu == 0.0:
            self.adapt_sigma(dt, signal)
            return
        idx, phi = self.regressor()
        if self._frozen:
            return
        if self._g0 and dt * self._g0 * self.sigma >= 1.0:
            raise ValueError("dt * gamma * sigma >= 1: the leakage step is unstable; lower dt")
        self._leak_step(idx, phi, dt, signal, self.sigma + self.nu * abs(s), clamp=True)

    def adapt(self, dt: float, signal: float, error: float | None = None) -> None:
        """The law the gains configure: dead zone (``d0``), then e-modification (``nu``),
        sigma-modification (``sigma``) or the plain gradient, then projection.

        ``s = error`` (default ``signal``) is the tracking error the dead zone and the
        e-modification look at; ``signal`` is the gradient's factor (``s`` for an ``f``
        estimate, ``s u`` for a ``g`` estimate). With the dead-zone factor
        ``w_k = deadzone_weight(s_k, d0, deadzone)``::

            w_k = 0:  theta_{k+1} = theta_k              (the whole law stops in the zone)
            w_k > 0:  theta_{k+1} = Proj(theta^0 + c_k (theta_k - theta^0) + dt Gamma phi_k w_k signal_k),
                      c_k = max(0, 1 - dt gamma (sigma + nu w_k |s_k|))

        With ``d0 = 0`` (``w_k = 1``) and ``nu = 0`` this is :meth:`adapt_sigma`, with also
        ``sigma = 0`` :meth:`adapt_gradient`, bit for bit. ``"switch"`` has ``w_k = 1`` outside
        the zone; ``"smooth"`` has ``w_k s_k = sign(s_k)(|s_k| - d0)``.
        """
        s = signal if error is None else error
        if self.d0 > 0.0:
            w = deadzone_weight(s, self.d0, self.deadzone)
            if w == 0.0:
                self.regressor()  # same contract as the other laws: evaluate first
                return
            if w != 1.0:
                signal, s = w * signal, w * s
        if self.nu > 0.0:
            self.adapt_emod(dt, signal, s)
        elif self.sigma > 0.0:
            self.adapt_sigma(dt, signal)
        else:
            self.adapt_gradient(dt, signal)

    def _leak_step(self, idx: NDArray[np.intp] | slice, phi: FloatArray, dt: float, signal: float,
                   rate: float, *, clamp: bool) -> None:
        """``theta <- Proj(theta^0 + (1 - dt gamma rate)(theta - theta^0) + dt Gamma phi signal)``
        (leaky representation; ``clamp``: the factor is floored at 0, else it must be > 0)."""
        if self._g0:
            decay = 1.0 - dt * self._g0 * rate
            if decay <= 0.0:
                if not clamp:
                    raise ValueError("dt * gamma * sigma >= 1: the leakage step is unstable; lower dt")
                self._w[:] = 0.0  # the leaked part is gone: theta = theta^0
                self._scale = 1.0
            else:
                self._scale *= decay
                if self._scale < 1e-150:
                    self._w *= self._scale
                    self._scale = 1.0
            # Leaked entries move towards the anchor, which lies in the box: they stay inside.
            self._step(idx, dt * signal, phi)
        else:
            theta = self.theta
            factor = -dt * self.gamma * rate
            if clamp:
                factor = np.maximum(factor, -1.0)
            theta += factor * (theta - self.anchor)
            theta[idx] += (dt * signal) * self.gamma[idx] * phi
            self._w = np.clip(theta, self.lower, self.upper) - self.anchor
            self._scale = 1.0  # (leaky representation: w = theta - anchor)


class AdaptiveBound:
    """Adaptive bound with tanh smoothing (5.101)-(5.103).

    ``eta_hat_dot = gamma (s tanh(s / epsilon) - sigma (eta_hat - eta^0))``, projected onto
    ``[0, upper]``; the robustifying term is ``eta_hat tanh(s / epsilon)``.
    """

    def __init__(
        self, gamma: float, epsilon: float, *, sigma: float = 0.0, eta0: float = 0.0,
        upper: float = math.inf,
    ) -> None:
        for name, v in (("gamma", gamma), ("epsilon", epsilon)):
            if not math.isfinite(v) or v <= 0:
                raise ValueError(f"{name}: must be finite and > 0, got {v}")
        if not math.isfinite(sigma) or sigma < 0:
            raise ValueError(f"sigma: must be finite and >= 0, got {sigma}")
        if not (0.0 <= eta0 <= upper):
            raise ValueError(f"eta0: must lie in [0, upper={upper}], got {eta0}")
        self.gamma, self.epsilon, self.sigma = float(gamma), float(epsilon), float(sigma)
        self.eta0, self.upper = float(eta0), float(upper)
        self.value = self.eta0

    def reset(self) -> None:
        self.value = self.eta0

    def term(self, s: float) -> float:
        """Robustifying term ``eta_hat tanh(s / epsilon)``."""
        return self.value * math.tanh(s / self.epsilon)

    def adapt(self, dt: float, s: float) -> None:
        v = self.value + dt * self.gamma * (s * math.tanh(s / self.epsilon) - self.sigma * (self.value - self.eta0))
        self.value = min(max(v, 0.0), self.upper)
