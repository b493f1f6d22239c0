"""Synthetic-jet actuator nonlinearity of Chapter 4: ``u = f(v, alpha)`` and its exact inverse.

Model ((4.7)-(4.9) of the seed)::

    f(v, alpha) = a(alpha) f_l(v) + b(alpha) f_h(v)
    f_l(v) = 15 - 33.335 / v                      (alpha_l = 3 deg, (4.2))
    f_h(v) = 20 + 5 sin^2(pi v / 32)              (alpha_h = 24 deg, (4.3))
    a(alpha) = (alpha_h - alpha) / (alpha_h - alpha_l),  b(alpha) = (alpha - alpha_l) / (alpha_h - alpha_l)

``a`` and ``b`` are the unique linear functions satisfying the constraints (4.8)
``a(alpha_l) = 1, a(alpha_h) = 0, b(alpha_l) = 0, b(alpha_h) = 1``; with the seed's numbers the
slope is ``1/21 = 0.047619...``. The seed prints ``0.0479`` (a rounding slip, see
``docs/aircraft.md``); ``blend="seed_printed"`` reproduces the printed coefficients for comparison,
and then ``f`` is not monotone in ``v`` near ``v = 16`` for ``alpha > 23.86`` deg, so no inverse is
offered for it.

Units and domain
----------------
- ``v`` is the actuator input ``A_pp^2`` [V^2] (squared peak-to-peak voltage, (4.1)).
- ``alpha`` is the angle of attack in **degrees** (the nonlinearity's own unit).
- ``u`` is the equivalent virtual deflection, in the unit of the aircraft model's input (read as
  degrees, see :mod:`spline_plant.models.aircraft.linear`).
- Valid region: ``v in [v_min, v_max]`` with ``v_min = 33.335/15`` (where ``f_l = 0``) and
  ``v_max = 16`` (where ``sin^2`` peaks; the seed writes the open interval ``[v_min, 16)``; ``f`` is
  continuous there, so we include the endpoint: the supremum ``u_max`` is attained at ``v = 16``).
  ``alpha in [alpha_l, alpha_h] = [3, 24]`` deg.

Domain rules (every function here returns finite numbers for every input, never NaN or inf)
--------------------------------------------------------------------------------------------
- ``alpha`` outside ``[3, 24]`` is clamped (flag :attr:`JetFlag.ALPHA_CLAMPED`): the model is only
  known on this interval and ``a``/``b`` must stay in ``[0, 1]`` for ``f`` to remain an
  interpolation of the two measured characteristics.
- ``v`` outside ``[v_min, v_max]`` is clamped (flag :attr:`JetFlag.V_CLAMPED`): the actuator
  saturates at the ends of its characterised range.
- The inverse: the reachable range of ``f(., alpha)`` is ``[u_min(alpha), u_max(alpha)]`` with
  ``u_min = f(v_min, alpha) = b(alpha) f_h(v_min) >= 0``; it moves with ``alpha`` and never
  contains negative values. A ``u_d`` outside it is saturated to the nearest end (flags
  :attr:`JetFlag.U_BELOW_RANGE` / :attr:`JetFlag.U_ABOVE_RANGE`), so the returned ``v`` is
  ``v_min`` or ``v_max`` and ``f(v, alpha)`` is the reachable value closest to ``u_d``.
- Non-finite inputs (flag :attr:`JetFlag.NONFINITE`): ``+inf``/``-inf`` are clamped like any
  out-of-range value (they also get the clamp/saturation flag); **NaN is treated as -inf**: it
  takes the lower bound (``v -> v_min``, ``alpha -> alpha_l``, ``u_d -> u_min(alpha)``, so the
  inverse of a NaN command is ``v_min``, the weakest actuation).
- Derivatives are those of the analytic formula evaluated at the clamped point (a one-sided
  continuation), not of the clamped map (which would be 0 outside the region).

Near ``v = 16`` at ``alpha = 24`` deg, ``df/dv -> 0`` (``f_l`` has weight 0 and ``f_h' = 0``
there): the inverse is continuous but ill-conditioned (``v`` error ~ sqrt of ``u`` error). The
solvers guarantee a small *residual* ``|f(v, alpha) - u_d|`` everywhere.

Fast paths
----------
:meth:`SyntheticJet.f_scalar`, :meth:`SyntheticJet.dfdv_scalar` and
:meth:`SyntheticJet.inverse_scalar` take Python floats and use only ``math``; the inverse looks up
a precomputed monotone table of ``v`` over ``(alpha, w)`` with ``w = sqrt((u_max - u)/(u_max -
u_min))`` (which straightens the square-root behaviour of the inverse at ``v = 16``), then takes
two Newton steps. The vectorised :meth:`SyntheticJet.inverse` is a bracketed (safeguarded)
Newton-bisection iteration run to machine precision.
"""
from __future__ import annotations

import dataclasses
import enum
import math
from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spline_msgs_py.validate import finite_fields

from ...errors import ModelError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "JetFlag",
    "NonInvertibleError",
    "SyntheticJetParams",
    "SyntheticJet",
    "SEED_PRINTED_BLEND",
]

#: The seed's printed (4.9): ``a = -0.0479 alpha + 1.1429``, ``b = 0.0479 alpha - 0.1429``
#: as ``(a0, a1, b0, b1)`` with ``a = a0 + a1 alpha``, ``b = b0 + b1 alpha``.
SEED_PRINTED_BLEND: tuple[float, float, float, float] = (1.1429, -0.0479, -0.1429, 0.0479)


class JetFlag(enum.IntFlag):
    """Bit flags reporting what the domain rules did to one evaluation."""

    OK = 0
    V_CLAMPED = 1  #: ``v`` was outside ``[v_min, v_max]`` and was clamped
    ALPHA_CLAMPED = 2  #: ``alpha`` was outside ``[alpha_l, alpha_h]`` and was clamped
    U_BELOW_RANGE = 4  #: ``u_d < u_min(alpha)``: saturated to ``u_min`` (``v = v_min``)
    U_ABOVE_RANGE = 8  #: ``u_d > u_max(alpha)``: saturated to ``u_max`` (``v = v_max``)
    NONFINITE = 16  #: an input was NaN or +-inf (NaN is treated as -inf)


class NonInvertibleError(ModelError):
    """The configured characteristic is not strictly increasing in ``v``: no inverse exists."""


@dataclasses.dataclass(frozen=True)
class SyntheticJetParams:
    """Coefficients of ``f(v, alpha) = a(alpha) f_l(v) + b(alpha) f_h(v)``; defaults are the seed's.

    Parameters
    ----------
    alpha_l_deg, alpha_h_deg : float
        Angles of attack [deg] of the two measured characteristics (3 and 24).
    low_offset, low_gain : float
        ``f_l(v) = low_offset - low_gain / v`` (15 and 33.335 [V^2]).
    high_offset, high_gain, high_freq : float
        ``f_h(v) = high_offset + high_gain sin^2(high_freq v)`` (20, 5 and pi/32 [1/V^2]).
    v_max : float
        Upper end of the valid input range [V^2]; at most ``pi / (2 high_freq)`` (16), where
        ``sin^2`` peaks, so that ``f_h`` is nondecreasing.
    blend : {"exact", "seed_printed"}
        ``"exact"``: ``a``, ``b`` solved from (4.8). ``"seed_printed"``: the printed (4.9)
        (requires ``alpha_l_deg = 3``, ``alpha_h_deg = 24``); for comparison only (not invertible).
    """

    alpha_l_deg: float = 3.0
    alpha_h_deg: float = 24.0
    low_offset: float = 15.0
    low_gain: float = 33.335
    high_offset: float = 20.0
    high_gain: float = 5.0
    high_freq: float = math.pi / 32.0
    v_max: float = 16.0
    blend: Literal["exact", "seed_printed"] = "exact"

    def __post_init__(self) -> None:
        finite_fields(self, exclude=("blend",))
        if self.blend not in ("exact", "seed_printed"):
            raise ValueError(f"blend: must be 'exact' or 'seed_printed', got {self.blend!r}")
        if not self.alpha_l_deg < self.alpha_h_deg:
            raise ValueError(
                f"alpha_l_deg: must be < alpha_h_deg (got {self.alpha_l_deg}, {self.alpha_h_deg})"
            )
        if self.blend == "seed_printed" and (self.alpha_l_deg, self.alpha_h_deg) != (3.0, 24.0):
            raise ValueError("blend: 'seed_printed' is only defined for alpha_l_deg=3, alpha_h_deg=24")
        if self.low_offset <= 0 or self.low_gain <= 0:
            raise ValueError(
                f"low_offset, low_gain: must be > 0 (got {self.low_offset}, {self.low_gain})"
            )
        if self.high_gain <= 0 or self.high_freq <= 0:
            raise ValueError(
                f"high_gain, high_freq: must be > 0 (got {self.high_gain}, {self.high_freq})"
            )
        v_min = self.low_gain / self.low_offset
        v_peak = math.pi / (2.0 * self.high_freq)
        if not v_min < self.v_max <= v_peak * (1.0 + 1e-12):
            raise ValueError(
                f"v_max: must lie in (v_min={v_min:.6g}, pi/(2 high_freq)={v_peak:.6g}], got {self.v_max}"
            )

    @property
    def v_min(self) -> float:
        """Lower end of the valid input range, ``low_gain / low_offset`` [V^2] (``f_l = 0``)."""
        return self.low_gain / self.low_offset

    @property
    def blend_coefficients(self) -> tuple[float, float, float, float]:
        """``(a0, a1, b0, b1)`` with ``a(alpha) = a0 + a1 alpha``, ``b(alpha) = b0 + b1 alpha``."""
        if self.blend == "seed_printed":
            return SEED_PRINTED_BLEND
        span = self.alpha_h_deg - self.alpha_l_deg
        return (self.alpha_h_deg / span, -1.0 / span, -self.alpha_l_deg / span, 1.0 / span)


ArrayOrFloat = FloatArray | np.float64


class SyntheticJet:
    """The nonlinearity ``u = f(v, alpha)``, its derivatives, reachable range and inverse.

    Parameters
    ----------
    params : SyntheticJetParams, optional
        Coefficients (the seed's by default, with the exact ``a``, ``b``).
    table_shape : (int, int)
        Nodes ``(n_alpha, n_w)`` of the inverse's lookup table used by :meth:`inverse_scalar`
        (and as the starting guess of :meth:`inverse`).

    Attributes
    ----------
    monotone : bool
        Whether ``df/dv > 0`` on a fine grid of ``[v_min, v_max) x [alpha_l, alpha_h]``
        (checked at construction). Only then are :meth:`u_range` and the inverses available.

    Notes
    -----
    Vectorised methods broadcast ``v``/``u_d`` against ``alpha`` and return ``float64`` arrays
    (0-d for scalar inputs); with ``return_flags=True`` they also return the
    :class:`JetFlag` bits as an ``int64`` array of the same shape.
    """

    def __init__(
        self, params: SyntheticJetParams | None = None, *, table_shape: tuple[int, int] = (64, 128)
    ) -> None:
        self.params = p = params or SyntheticJetParams()
        n_a, n_w = (int(table_shape[0]), int(table_shape[1]))
        if n_a < 2 or n_w < 2:
            raise ValueError(f"table_shape: need at least 2 nodes per axis, got {table_shape}")
        self.v_min = p.v_min
        self.v_max = p.v_max
        self.alpha_l = p.alpha_l_deg
        self.alpha_h = p.alpha_h_deg
        self._a0, self._a1, self._b0, self._b1 = p.blend_coefficients
        # f_l(v) = L0 - L1 / v ;  f_h(v) = H0 - H1 cos(W v) with H0 = off + gain/2, H1 = gain/2, W = 2 freq
        self._L0, self._L1 = p.low_offset, p.low_gain
        self._H1 = 0.5 * p.high_gain
        self._H0 = p.high_offset + self._H1
        self._W = 2.0 * p.high_freq
        self._fl_vmin, self._fh_vmin = self._fl_s(self.v_min), self._fh_s(self.v_min)
        self._fl_vmax, self._fh_vmax = self._fl_s(self.v_max), self._fh_s(self.v_max)
        self.monotone = self._check_monotone()
        self._na, self._nw = n_a, n_w
        self._table: list[list[float]] = []
        self._table_np = np.empty((0, 0))
        if self.monotone:
            self._build_table()

    # ------------------------------------------------------------------ blend and components
    def a(self, alpha: ArrayLike) -> ArrayOrFloat:
        """Weight of ``f_l``: ``a(alpha) = a0 + a1 alpha`` (raw linear function, no clamping)."""
        return np.asarray(self._a0 + self._a1 * np.asarray(alpha, dtype=float))[()]

    def b(self, alpha: ArrayLike) -> ArrayOrFloat:
        """Weight of ``f_h``: ``b(alpha) = b0 + b1 alpha`` (raw linear function, no clamping)."""
        return np.asarray(self._b0 + self._b1 * np.asarray(alpha, dtype=float))[()]

    def f_low(self, v: ArrayLike) -> ArrayOrFloat:
        """``f_l(v) = 15 - 33.335 / v`` (raw formula, ``v`` not clamped; ``v != 0``)."""
        return np.asarray(self._L0 - self._L1 / np.asarray(v, dtype=float))[()]

    def f_high(self, v: ArrayLike) -> ArrayOrFloat:
        """``f_h(v) = 20 + 5 sin^2(pi v / 32)`` (raw formula, ``v`` not clamped)."""
        return np.asarray(self._H0 - self._H1 * np.cos(self._W * np.asarray(v, dtype=float)))[()]

    def _fl_s(self, v: float) -> float:
        return self._L0 - self._L1 / v

    def _fh_s(self, v: float) -> float:
        return self._H0 - self._H1 * math.cos(self._W * v)

    # ------------------------------------------------------------------ sanitising
    def _sanitize(
        self, x: FloatArray, lo: float, hi: float, clamp_flag: int
    ) -> tuple[FloatArray, IntArray]:
        finite = np.isfinite(x)
        flags = np.where(finite, 0, int(JetFlag.NONFINITE)).astype(np.int64)
        out = np.where(np.isnan(x), lo, x)  # NaN is treated as -inf
        clamped = (out < lo) | (out > hi)
        flags |= np.where(clamped, clamp_flag, 0)
        return np.clip(out, lo, hi), flags

    def _alpha(self, alpha: FloatArray) -> tuple[FloatArray, IntArray]:
        return self._sanitize(alpha, self.alpha_l, self.alpha_h, int(JetFlag.ALPHA_CLAMPED))

    def _v(self, v: FloatArray) -> tuple[FloatArray, IntArray]:
        return self._sanitize(v, self.v_min, self.v_max, int(JetFlag.V_CLAMPED))

    def _ab(self, al: FloatArray) -> tuple[FloatArray, FloatArray]:
        return self._a0 + self._a1 * al, self._b0 + self._b1 * al

    def _f_ab(self, v: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
        return a * (self._L0 - self._L1 / v) + b * (self._H0 - self._H1 * np.cos(self._W * v))

    def _dfdv_ab(self, v: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
        return a * (self._L1 / (v * v)) + b * (self._H1 * self._W * np.sin(self._W * v))

    # ------------------------------------------------------------------ vectorised API
    @overload
    def f(self, v: ArrayLike, alpha: ArrayLike) -> ArrayOrFloat: ...
    @overload
    def f(
        self, v: ArrayLike, alpha: ArrayLike, *, return_flags: Literal[True]
    ) -> tuple[ArrayOrFloat, IntArray]: ...
    def f(self, v: ArrayLike, alpha: ArrayLike, *, return_flags: bool = False):  # type: ignore[no-untyped-def]
        """Effective deflection ``u = f(v, alpha)``.

        Parameters
        ----------
        v : array_like
            Actuator input [V^2]; clamped to ``[v_min, v_max]``.
        alpha : array_like
            Angle of attack [deg]; clamped to ``[alpha_l, alpha_h]``. Broadcast against ``v``.
        return_flags : bool
            Also return the :class:`JetFlag` bits (``int64`` array, broadcast shape).

        Returns
        -------
        u : ndarray
            Deflection, broadcast shape of ``v`` and ``alpha`` (always finite).
        """
        vv, aa = np.broadcast_arrays(np.asarray(v, dtype=float), np.asarray(alpha, dtype=float))
        vc, fv = self._v(vv)
        al, fa = self._alpha(aa)
        a, b = self._ab(al)
        u = np.asarray(self._f_ab(vc, a, b))[()]
        return (u, np.asarray(fv | fa)) if return_flags else u

    def dfdv(self, v: ArrayLike, alpha: ArrayLike) -> ArrayOrFloat:
        """``df/dv`` [deflection unit / V^2] at the clamped point (see module notes)."""
        vv, aa = np.broadcast_arrays(np.asarray(v, dtype=float), np.asarray(alpha, dtype=float))
        vc, _ = self._v(vv)
        al, _ = self._alpha(aa)
        a, b = self._ab(al)
        return np.asarray(self._dfdv_ab(vc, a, b))[()]

    def dfdalpha(self, v: ArrayLike, alpha: ArrayLike) -> ArrayOrFloat:
        """``df/dalpha = a1 f_l(v) + b1 f_h(v)`` [deflection unit / deg] at the clamped point."""
        vv, aa = np.broadcast_arrays(np.asarray(v, dtype=float), np.asarray(alpha, dtype=float))
        vc, _ = self._v(vv)
        del aa  # f is affine in alpha: the derivative does not depend on it
        fl = self._L0 - self._L1 / vc
        fh = self._H0 - self._H1 * np.cos(self._W * vc)
        return np.asarray(self._a1 * fl + self._b1 * fh)[()]

    def _require_monotone(self) -> None:
        if not self.monotone:
            raise NonInvertibleError(
                f"blend: f(., alpha) with blend={self.params.blend!r} is not strictly increasing in v "
                "on the valid region, so it has no inverse (use blend='exact')"
            )

    def u_range(self, alpha: ArrayLike) -> tuple[ArrayOrFloat, ArrayOrFloat]:
        """Reachable range ``[u_min(alpha), u_max(alpha)] = [f(v_min, alpha), f(v_max, alpha)]``.

        ``alpha`` [deg] is clamped to ``[alpha_l, alpha_h]`` (NaN -> ``alpha_l``).
        """
        self._require_monotone()
        al, _ = self._alpha(np.asarray(alpha, dtype=float))
        a, b = self._ab(al)
        lo = a * self._fl_vmin + b * self._fh_vmin
        hi = a * self._fl_vmax + b * self._fh_vmax
        return np.asarray(lo)[()], np.asarray(hi)[()]

    @overload
    def inverse(self, u_d: ArrayLike, alpha: ArrayLike) -> ArrayOrFloat: ...
    @overload
    def inverse(
        self, u_d: ArrayLike, alpha: ArrayLike, *, return_flags: Literal[True]
    ) -> tuple[ArrayOrFloat, IntArray]: ...
    def inverse(self, u_d: ArrayLike, alpha: ArrayLike, *, return_flags: bool = False):  # type: ignore[no-untyped-def]
        """Exact inverse ``v = f^{-1}(u_d, alpha)`` with the saturation rule.

        Parameters
        ----------
        u_d : array_like
            Desired deflection; saturated to ``[u_min(alpha), u_max(alpha)]`` (NaN -> ``u_min``).
        alpha : array_like
            Angle of attack [deg], clamped to ``[alpha_l, alpha_h]``; broadcast against ``u_d``.
        return_flags : bool
            Also return the :class:`JetFlag` bits.

        Returns
        -------
        v : ndarray
            Actuator input [V^2] in ``[v_min, v_max]`` with ``f(v, alpha)`` equal to the saturated
            ``u_d`` to a few ulp (safeguarded Newton-bisection to machine precision).

        Raises
        ------
        NonInvertibleError
            If the characteristic is not monotone (``blend="seed_printed"``).
        """
        self._require_monotone()
        uu, aa = np.broadcast_arrays(np.asarray(u_d, dtype=float), np.asarray(alpha, dtype=float))
        al, flags = self._alpha(aa)
        a, b = self._ab(al)
        lo = a * self._fl_vmin + b * self._fh_vmin
        hi = a * self._fl_vmax + b * self._fh_vmax
        flags = flags | np.where(np.isfinite(uu), 0, int(JetFlag.NONFINITE))
        uc = np.where(np.isnan(uu), lo, uu)
        flags |= np.where(uc < lo, int(JetFlag.U_BELOW_RANGE), 0)
        flags |= np.where(uc > hi, int(JetFlag.U_ABOVE_RANGE), 0)
        uc = np.minimum(np.maximum(uc, lo), hi)
        v0 = self._table_guess(uc, al, lo, hi)
        v = self._solve(uc, a, b, v0)
        v = np.where(uc <= lo, self.v_min, np.where(uc >= hi, self.v_max, v))
        v = np.asarray(v)[()]
        return (v, np.asarray(flags)) if return_flags else v

    def _solve(self, uc: FloatArray, a: FloatArray, b: FloatArray, v0: FloatArray) -> FloatArray:
        """Safeguarded Newton-bisection for ``f(v) = uc`` on ``[v_min, v_max]`` (``f`` increasing)."""
        vl = np.full(uc.shape, self.v_min)
        vh = np.full(uc.shape, self.v_max)
        v = np.clip(v0, self.v_min, self.v_max)
        eps = np.finfo(float).eps
        with np.errstate(divide="ignore", invalid="ignore"):
            for _ in range(200):
                F = self._f_ab(v, a, b) - uc
                D = self._dfdv_ab(v, a, b)
                vl = np.where(F < 0, v, vl)
                vh = np.where(F > 0, v, vh)
                vn = v - F / D
                ok = (D > 0) & (vn > vl) & (vn < vh)
                vn = np.where(ok, vn, 0.5 * (vl + vh))
                vn = np.where(F == 0, v, vn)
                done = (np.abs(vn - v) <= 2 * eps * v) | (vh - vl <= 2 * eps * vh)
                v = vn
                if bool(np.all(done)):
                    break
        return np.clip(v, self.v_min, self.v_max)

    # ------------------------------------------------------------------ table
    def _check_monotone(self) -> bool:
        span = self.v_max - self.v_min
        v = np.concatenate([
            np.linspace(self.v_min, self.v_max, 4001)[:-1],
            self.v_max - span * np.logspace(-9, -2, 400),
        ])
        al = np.linspace(self.alpha_l, self.alpha_h, 421)
        a, b = self._ab(al[:, None])
        return bool(np.all(self._dfdv_ab(v[None, :], a, b) > 0))

    def _build_table(self) -> None:
        al = np.linspace(self.alpha_l, self.alpha_h, self._na)
        w = np.linspace(0.0, 1.0, self._nw)
        A, Wg = np.meshgrid(al, w, indexing="ij")
        a, b = self._ab(A)
        lo = a * self._fl_vmin + b * self._fh_vmin
        hi = a * self._fl_vmax + b * self._fh_vmax
        u = hi - (hi - lo) * Wg * Wg
        v0 = np.full(u.shape, 0.5 * (self.v_min + self.v_max))
        T = self._solve(u, a, b, v0)
        T[:, 0] = self.v_max
        T[:, -1] = self.v_min
        self._table_np = T
        self._table = T.tolist()
        self._ascale = (self._na - 1) / (self.alpha_h - self.alpha_l)

    def _table_guess(self, uc: FloatArray, al: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
        T = self._table_np
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.sqrt(np.clip((hi - uc) / (hi - lo), 0.0, 1.0))
        w = np.where(np.isfinite(w), w, 0.0)
        x = (al - self.alpha_l) * self._ascale
        i = np.minimum(x.astype(np.int64), self._na - 2)
        tx = x - i
        y = w * (self._nw - 1)
        j = np.minimum(y.astype(np.int64), self._nw - 2)
        ty = y - j
        return (1 - tx) * ((1 - ty) * T[i, j] + ty * T[i, j + 1]) + tx * (
            (1 - ty) * T[i + 1, j] + ty * T[i + 1, j + 1]
        )

    # ------------------------------------------------------------------ scalar fast paths
    def _clamped_ab_scalar(self, v: float, alpha: float) -> tuple[float, float, float]:
        """``(v, a(alpha), b(alpha))`` at the clamped point (NaN takes the lower bound)."""
        if v >= self.v_min:
            if v > self.v_max:
                v = self.v_max
        else:  # below, -inf or NaN
            v = self.v_min
        if alpha >= self.alpha_l:
            if alpha > self.alpha_h:
                alpha = self.alpha_h
        else:
            alpha = self.alpha_l
        return v, self._a0 + self._a1 * alpha, self._b0 + self._b1 * alpha

    def f_scalar(self, v: float, alpha: float) -> float:
        """Scalar ``f(v, alpha)`` with the same clamping/NaN rules as :meth:`f` (no flags)."""
        v, a, b = self._clamped_ab_scalar(v, alpha)
        return a * (self._L0 - self._L1 / v) + b * (self._H0 - self._H1 * math.cos(self._W * v))

    def dfdv_scalar(self, v: float, alpha: float) -> float:
        """Scalar ``df/dv`` with the same rules as :meth:`dfdv`."""
        v, a, b = self._clamped_ab_scalar(v, alpha)
        return a * (self._L1 / (v * v)) + b * (self._H1 * self._W * math.sin(self._W * v))

    def inverse_scalar(self, u_d: float, alpha: float) -> tuple[float, int]:
        """Fast scalar inverse: ``(v, flags)`` with the rules of :meth:`inverse`.

        Table lookup plus two Newton steps; the residual ``|f(v, alpha) - u_d|`` is below
        ``1e-9`` on the whole reachable range (tested against ``scipy.optimize.brentq``).
        """
        if not self.monotone:
            self._require_monotone()
        flags = 0
        if alpha >= self.alpha_l:
            if alpha > self.alpha_h:
                flags = 2 if alpha != math.inf else 18
                alpha = self.alpha_h
        else:
            flags = 2 if alpha > -math.inf else (18 if alpha == -math.inf else 16)
            alpha = self.alpha_l
        a = self._a0 + self._a1 * alpha
        b = self._b0 + self._b1 * alpha
        lo = a * self._fl_vmin + b * self._fh_vmin
        hi = a * self._fl_vmax + b * self._fh_vmax
        if u_d >= lo:
            if u_d >= hi:
                if u_d > hi:
                    flags |= 8 if u_d != math.inf else 24
                return self.v_max, flags
        else:
            if u_d == u_d:  # finite below the range or -inf
                flags |= 4 if u_d != -math.inf else 20
            else:  # NaN
                flags |= 16
            return self.v_min, flags
        w = math.sqrt((hi - u_d) / (hi - lo))
        x = (alpha - self.alpha_l) * self._ascale
        i = int(x)
        if i > self._na - 2:
            i = self._na - 2
        tx = x - i
        y = w * (self._nw - 1)
        j = int(y)
        if j > self._nw - 2:
            j = self._nw - 2
        ty = y - j
        r0 = self._table[i]
        r1 = self._table[i + 1]
        v = (1.0 - tx) * ((1.0 - ty) * r0[j] + ty * r0[j + 1]) + tx * (
            (1.0 - ty) * r1[j] + ty * r1[j + 1]
        )
        L0, L1, H0, H1, W = self._L0, self._L1, self._H0, self._H1, self._W
        vmin, vmax = self.v_min, self.v_max
        for _ in range(2):
            s = W * v
            fv = a * (L0 - L1 / v) + b * (H0 - H1 * math.cos(s)) - u_d
            d = a * (L1 / (v * v)) + b * (H1 * W * math.sin(s))
            if d > 0.0:
                v -= fv / d
                if v < vmin:
                    v = vmin
                elif v > vmax:
                    v = vmax
        return v, flags
