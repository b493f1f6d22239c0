"""Grids, initial values, gains and boxes of one jet channel's approximators.

B-spline convention: the seed's order ``k`` (degree ``k - 1``); ``k = 4`` is cubic.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from spline_msgs_py.validate import MAX_ORDER, check_coefficients, finite_fields, finite_number

from ...bspline import TensorBSplineBasis, UniformBSplineBasis
from .envelope import JetEnvelope

__all__ = ["JetSplineSpec"]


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
        if self.k > MAX_ORDER:
            raise ValueError(f"k: order must be <= {MAX_ORDER}, got {self.k}")
        for axes in (("n_v", "n_alpha_N"), ("n_u", "n_alpha_s")):  # the tensor products' sizes, before allocating
            check_coefficients(", ".join(axes), math.prod(getattr(self, a) + self.k - 1 for a in axes))
        finite_fields(self, ("theta0_N", "theta0_s", "gamma_N", "gamma_s", "lower_N", "upper_N",
                             "lower_s", "upper_s", "kappa_min"))
        if self.gamma_N <= 0 or self.gamma_s <= 0:
            raise ValueError(f"gamma_N, gamma_s: must be > 0, got {self.gamma_N}, {self.gamma_s}")
        if not self.lower_N <= self.theta0_N <= self.upper_N:
            raise ValueError(f"theta0_N: {self.theta0_N} outside [lower_N, upper_N] = [{self.lower_N}, {self.upper_N}]")
        if not self.lower_s <= self.theta0_s <= self.upper_s:
            raise ValueError(f"theta0_s: {self.theta0_s} outside [lower_s, upper_s] = [{self.lower_s}, {self.upper_s}]")
        if self.kappa_min < 0:
            raise ValueError(f"kappa_min: must be >= 0, got {self.kappa_min}")
        try:
            ud = tuple(finite_number("u_domain", x) for x in self.u_domain)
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
