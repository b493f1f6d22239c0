"""Adaptive spline sliding-mode controllers for the fuel-slosh spacecraft (seed Chapter 5).

One controller class, :class:`SlidingSplineController`, covers the SISO design of Sec. 5.1
(output ``theta``, input ``F_T``), the gimbal design of Sec. 5.2 (outputs ``v_z, theta``; the
controller's inputs are the lateral force and moment ``(F_z, M_c)``, mapped onto
``(delta, F_T, M)`` by a fixed ``input_map``, see ``builders.slosh.gimbal_null_space_map``) and
their use on the multi-mass model (unmodelled slosh modes). The seed's own SISO laws, run as
literally as they can be run, are in :mod:`.seed`. The live estimates are held by a
:class:`~.bank.SplineBank` (shared basis evaluations, laws in plain floats).
Derivations, departures from the seed and results: ``docs/slosh_control.md``.

Conventions (project-wide): ``e = y - y_d``; ``theta_tilde = theta_hat - theta_star``; B-spline
order ``k`` (degree ``k - 1``).

Design, per tracked channel ``i`` with relative degree ``r_i``::

    r_i = 1 (v_z):    s_i = e_i + c_i int(e_i)                       (5.88)
    r_i = 2 (theta):  s_i = e_i' + lam_i e_i + c_i int(e_i)           (departure: (5.88) has r = 1)
    optional slosh damping (both):  s_i += a_i chi_i,  chi_i = psi - cq_i y_d,i'   (docs 4.7)

    y_i^(r_i) = f_i(x) + sum_j g_ij(x) v_j                           (v: the controller's inputs)
    f_hat_i = f_known_i + theta_fi^T B_fi(z),   g_hat_ij = theta_gij^T B_gij(z)
    W_i = -f_hat_i - eta_hat_i tanh(s_i/eps_i) - kappa_i tanh(s_i/eps_i)
          + y_d,i^(r_i) - (lam_i e_i' + c_i e_i) - k_i s_i           (r = 1: - c_i e_i only)
          - a_i chi_i',  chi_i' = psi_dot - cq_i y_d,i''     (measured: no input enters it)

and the command solves ``G_hat v = W`` for the tracked rows by weighted minimum norm (allocation
below). Then ``s_i' = -k_i s_i - theta_fi_tilde^T B_fi - sum_j theta_gij_tilde^T B_gij v_j + (approx.
error) - (robust terms)`` and the laws

    theta_fi_hat' = gamma_fi (B_fi s_i - sigma (theta_fi_hat - theta_fi^0))
    theta_gij_hat' = gamma_gij (B_gij s_i v_j - sigma (theta_gij_hat - theta_gij^0))   (with the u_j
                                                     factor the seed's (5.92)-(5.100) lack)
    eta_hat_i' = gamma_eta (s_i tanh(s_i/eps) - sigma (eta_hat_i - eta_i^0))     (5.101)-(5.103)

make ``V = sum s_i^2/2 + sum theta_tilde^T theta_tilde/(2 gamma) + sum eta_tilde^2/(2 gamma_eta)``
decrease outside a ball (``sigma = 0`` and no bound: ``V' = -sum k_i s_i^2 + s . eta``). All
laws are explicit-Euler steps followed by box projection (:mod:`...adaptation`). Each spline
estimate may also carry e-modification (``nu``: leakage ``nu |s_i|`` on top of ``sigma``) and a
dead zone (``d0``: its law stops while ``|s_i| <= d0``), in the discrete form of
:meth:`AdaptiveSpline.adapt`.

Allocation. With ``D = diag(accel_scale)`` (per tracked row) and ``S = diag(input_scale)`` (per
input), the normalised matrix ``A = D^-1 G_hat S`` and ``w = D^-1 W``: ``v = S A^T (A A^T +
mu I)^-1 w``, ``mu = max(0, g_floor^2 - lambda_min(A A^T))``. If ``A A^T`` is well conditioned
(``mu = 0``) this is the exact minimum of ``sum (v_j / scale_j)^2`` subject to ``G_hat v = W``
(so ``G_hat v = W`` holds exactly and the Lyapunov argument is untouched). Otherwise (a vanishing
``g_hat``, a rank-deficient estimate, the structurally singular 3x3 gimbal matrix when ``psi`` is
tracked too) it is Tikhonov-damped and ``|S^-1 v| <= |w| / g_floor``: the command stays bounded
for *any* estimate, the event is counted (``counters["singular_allocation"]``) and logged at a
throttled rate. A non-finite adaptation signal (overflowing states) skips that step
(``counters["adapt_skipped"]``): no NaN can enter an estimate.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...adaptation import AdaptiveBound, AdaptiveSpline
from ..base import ControllerBase, Tunable
from .bank import SplineBank
from .channels import Approx, Feature, SlidingChannel

FloatArray = NDArray[np.float64]

__all__ = ["SlidingSplineController"]


def _as_inputs(name: str, idx: Sequence[int], n_features: int) -> tuple[int, ...]:
    t = tuple(int(i) for i in idx)
    if not t or any(i < 0 or i >= n_features for i in t):
        raise ValueError(f"{name}: feature indices must lie in [0, {n_features}), got {t}")
    return t


class SlidingSplineController(ControllerBase):
    """Adaptive spline sliding controller with weighted minimum-norm allocation.

    Parameters
    ----------
    features : sequence of Feature
        The controller's signals ``z`` computed from the plant state.
    channels : sequence of SlidingChannel
        Tracked outputs (``n_c >= 1``).
    f_hat : sequence of (AdaptiveSpline or float), length n_c
        Drift estimates ``f_hat_i`` (a float is a fixed value).
    f_inputs : sequence of sequence of int, length n_c
        Feature indices fed to each ``f_hat_i`` (its basis dimension).
    g_hat : sequence of sequence of (AdaptiveSpline or float), shape (n_c, n_v)
        Input-gain estimates ``g_hat_ij`` of the controller's inputs ``v`` (row = channel).
    g_inputs : sequence of sequence of sequence of int, shape (n_c, n_v, *)
        Feature indices of each ``g_hat_ij``.
    bounds : sequence of (AdaptiveBound or None), length n_c, optional
        Adaptive reconstruction-error bounds (5.101)-(5.103).
    input_scale : array_like, shape (n_v,), optional
        Actuator scales [input units] of the allocation's weights ``1/scale_j^2`` (default 1).
    input_map : array_like, shape (n_u, n_v), optional
        Plant command ``u = P v`` (default identity). E.g. the SISO controller on a body-frame
        model: ``v = F_T``, ``u = (delta, F_T, M) = (0, F_T, d F_T)``.
    u_max : array_like, shape (n_v,), optional
        Safety limit ``|v_j| <= u_max_j`` (default inf). Hits are counted in
        ``counters["saturated"]``; the laws then use the limited ``v``.
    g_floor : float
        Smallest admitted singular value of the normalised allocation matrix (> 0).
    v_x : callable ``(t, x_list) -> float``, optional
        Axial velocity [m/s] for ``kinematic`` channels (a state, or the exogenous ``v_x(t)``).
    theta_dot : int, optional
        Feature index of ``theta_dot`` for ``kinematic`` channels.
    adapt : bool
        Run the laws (``False``: the estimates stay at their initial values, the ``*_frozen``
        twins; the integral of ``e`` still runs).

    Notes
    -----
    Tunable gains (:meth:`~..base.ControllerBase.set_tunable`), per channel ``<c>``:
    ``<c>.k`` (``> 0``), ``<c>.lam`` (relative degree 2, ``> 0``), ``<c>.c_int`` (``>= 0``);
    with ``adapt``, for each adaptive estimate ``<c>.f_hat.gamma`` / ``<c>.g_hat_<j>.gamma``
    (``>= 0``, 0 freezes it) and ``.sigma`` (``>= 0``), and for an adaptive bound
    ``<c>.bound.gamma`` and ``<c>.bound.sigma``. With the period ``dt`` given, a leakage step
    ``dt gamma sigma >= 1`` is refused.
    """

    def __init__(
        self,
        features: Sequence[Feature],
        channels: Sequence[SlidingChannel],
        f_hat: Sequence[Approx],
        f_inputs: Sequence[Sequence[int]],
        g_hat: Sequence[Sequence[Approx]],
        g_inputs: Sequence[Sequence[Sequence[int]]],
        *,
        bounds: Sequence[AdaptiveBound | None] | None = None,
        input_scale: ArrayLike | None = None,
        input_map: ArrayLike | None = None,
        u_max: ArrayLike | float | None = None,
        g_floor: float = 0.05,
        v_x: Callable[[float, list[float]], float] | None = None,
        theta_dot: int | None = None,
        adapt: bool = True,
    ) -> None:
        self.features = tuple(features)
        if not self.features:
            raise ValueError("features: need at least one feature")
        nf = len(self.features)
        self.channels = tuple(channels)
        nc = len(self.channels)
        if nc < 1:
            raise ValueError("channels: need at least one tracked channel")
        for ch in self.channels:
            if not 0 <= ch.output < nf or (ch.rate is not None and not 0 <= ch.rate < nf):
                raise ValueError(f"channels: {ch.name}: feature index out of range")
            if ch.ref_row < 0:
                raise ValueError(f"channels: {ch.name}: ref_row must be >= 0")
            if ch.damp_signal is not None and not (0 <= ch.damp_signal < nf and 0 <= ch.damp_rate < nf):  # type: ignore[operator]
                raise ValueError(f"channels: {ch.name}: damp_signal / damp_rate feature index out of range")
        if len(f_hat) != nc or len(f_inputs) != nc:
            raise ValueError(f"f_hat, f_inputs: need one per channel ({nc})")
        if len(g_hat) != nc or len(g_inputs) != nc:
            raise ValueError(f"g_hat, g_inputs: need one row per channel ({nc})")
        nv = len(g_hat[0])
        if nv < 1 or any(len(row) != nv for row in g_hat) or any(len(row) != nv for row in g_inputs):
            raise ValueError("g_hat, g_inputs: every row needs one entry per controller input")
        self.n_virtual = nv
        for nm, a in [("f_hat", f) for f in f_hat] + [("g_hat", g) for row in g_hat for g in row]:
            if not isinstance(a, AdaptiveSpline):
                if isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a):
                    raise ValueError(f"{nm}: expected an AdaptiveSpline or a finite number, got {a!r}")
        self.f_hat = tuple(f_hat)
        self.g_hat = tuple(tuple(row) for row in g_hat)
        self._f_in = tuple(_as_inputs("f_inputs", fi, nf) for fi in f_inputs)
        self._g_in = tuple(tuple(_as_inputs("g_inputs", gi, nf) for gi in row) for row in g_inputs)
        for a, idx in list(zip(self.f_hat, self._f_in)) + [
            (g, gi) for row, rin in zip(self.g_hat, self._g_in) for g, gi in zip(row, rin)
        ]:
            if isinstance(a, AdaptiveSpline) and a.basis.d != len(idx):
                raise ValueError(f"f_inputs, g_inputs: a {a.basis.d}-D spline was given {len(idx)} inputs")
        self.bounds = tuple(bounds) if bounds is not None else (None,) * nc
        if len(self.bounds) != nc:
            raise ValueError(f"bounds: need one per channel ({nc}) or None")
        scale = np.ones(nv) if input_scale is None else np.asarray(input_scale, dtype=float).reshape(-1)
        if scale.shape != (nv,) or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise ValueError(f"input_scale: need {nv} finite values > 0, got {input_scale!r}")
        self.input_scale = scale
        if input_map is None:
            self.input_map = None
            n_u = nv
        else:
            P = np.asarray(input_map, dtype=float)
            if P.ndim != 2 or P.shape[1] != nv or not np.all(np.isfinite(P)):
                raise ValueError(f"input_map: expected a finite (n_u, {nv}) matrix, got shape {P.shape}")
            self.input_map = P
            n_u = P.shape[0]
        umax = np.full(nv, math.inf) if u_max is None else np.asarray(u_max, dtype=float).reshape(-1)
        if umax.size == 1:
            umax = np.full(nv, float(umax[0]))
        if umax.shape != (nv,) or np.any(np.isnan(umax)) or np.any(umax <= 0):
            raise ValueError(f"u_max: need {nv} values > 0 (inf allowed), got {u_max!r}")
        self.u_max = umax
        if not math.isfinite(g_floor) or g_floor <= 0:
            raise ValueError(f"g_floor: must be finite and > 0, got {g_floor}")
        self.g_floor = float(g_floor)
        if any(ch.kinematic for ch in self.channels) and (v_x is None or theta_dot is None):
            raise ValueError("v_x, theta_dot: a kinematic channel needs the axial velocity and theta_dot")
        if theta_dot is not None and not 0 <= theta_dot < nf:
            raise ValueError(f"theta_dot: feature index out of range, got {theta_dot}")
        self.v_x = v_x
        self.theta_dot = theta_dot
        self.adapt = bool(adapt)

        # ---- the live estimates: one bank, shared basis evaluations (the AdaptiveSpline objects
        # are the validated templates and keep their initial coefficients; see estimates())
        members: list[tuple[AdaptiveSpline, tuple[int, ...]]] = []
        self._fm: list[int] = []   # bank index of f_hat_i, or -1 (fixed)
        self._gm: list[list[int]] = []
        for f, fi in zip(self.f_hat, self._f_in):
            if isinstance(f, AdaptiveSpline):
                members.append((f, fi))
                self._fm.append(len(members) - 1)
            else:
                self._fm.append(-1)
        for row, rin in zip(self.g_hat, self._g_in):
            idx_row = []
            for g, gi in zip(row, rin):
                if isinstance(g, AdaptiveSpline):
                    members.append((g, gi))
                    idx_row.append(len(members) - 1)
                else:
                    idx_row.append(-1)
            self._gm.append(idx_row)
        self.bank = SplineBank(members)
        self._fconst = [0.0 if isinstance(f, AdaptiveSpline) else float(f) for f in self.f_hat]
        self._gconst = [[0.0 if isinstance(g, AdaptiveSpline) else float(g) for g in row] for row in self.g_hat]
        # signal of member m = s[channel] * (1 for f, v[j] for g_ij)
        self._sig_map: list[tuple[int, int]] = [(0, -1)] * len(members)
        for i, m in enumerate(self._fm):
            if m >= 0:
                self._sig_map[m] = (i, -1)
        for i, row in enumerate(self._gm):
            for j, m in enumerate(row):
                if m >= 0:
                    self._sig_map[m] = (i, j)

        # ---- hot-path tables (plain Python: 1-3 channels, 1-3 inputs)
        self._feat = [(f.plus, f.other, f.sign) for f in self.features]
        self._simple_feat = all(o < 0 for _, o, _ in self._feat)
        self._inv_acc = [1.0 / ch.accel_scale for ch in self.channels]
        self._scale = scale.tolist()
        self._umax = umax.tolist()
        self._floor2 = self.g_floor**2
        self._P = None if self.input_map is None else self.input_map.tolist()
        self._n_u = n_u
        self._warn_box()
        super().__init__(n_inputs=n_u)

    # ------------------------------------------------------------------ set-up helpers
    def _entry_range(self, i: int, j: int) -> tuple[float, float]:
        """Range of the normalised entry ``A_ij = g_hat_ij * scale_j / accel_scale_i`` over every
        estimate in the box and every state: by the partition of unity, ``g_hat_ij(x)`` is a convex
        combination of its coefficients, so it lies in ``[min lower, max upper]``."""
        g = self.g_hat[i][j]
        if isinstance(g, AdaptiveSpline):
            lo, hi = float(np.min(g.lower)), float(np.max(g.upper))
        else:
            lo = hi = float(g)
        f = self._scale[j] * self._inv_acc[i]
        return lo * f, hi * f

    def sigma_min_bound(self) -> float | None:
        """A lower bound on the smallest singular value of the normalised allocation matrix over
        all estimates in the projection boxes (``None`` when not computed: more than two channels
        or a non-square matrix). If it is ``>= g_floor`` the damping guard can never fire.

        1 x m: ``|A| >= min |A_1j|`` over the entry that stays farthest from zero. 2 x 2: ``det A``
        is multilinear in the entries, so its extremes over the entry box are at the 16 vertices;
        ``sigma_min >= min|det A| / max ||A||_F`` (the Frobenius norm is convex: also a vertex)."""
        nc, nv = len(self.channels), self.n_virtual
        if nc == 1:
            best = 0.0
            for j in range(nv):
                lo, hi = self._entry_range(0, j)
                best = max(best, 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi)))
            return best
        if nc == 2 and nv == 2:
            import itertools

            rng = [self._entry_range(i, j) for i in range(2) for j in range(2)]
            dets, fro = [], []
            for a00, a01, a10, a11 in itertools.product(*rng):
                dets.append(a00 * a11 - a01 * a10)
                fro.append(math.sqrt(a00 * a00 + a01 * a01 + a10 * a10 + a11 * a11))
            if min(dets) <= 0.0 <= max(dets):
                return 0.0
            return min(abs(d) for d in dets) / max(fro)
        return None

    def _warn_box(self) -> None:
        """Warn once if the projection boxes admit a (nearly) singular allocation matrix (the
        runtime guard then bounds the command; see the module docstring)."""
        bound = self.sigma_min_bound()
        if bound is not None and bound < self.g_floor:
            import logging

            logging.getLogger(f"spline_controller.{type(self).__name__}").warning(
                "g_hat: the projection box admits |g_hat| -> 0 (guaranteed sigma_min %.3g < g_floor %g); "
                "commands will be bounded by the damped allocation and each such sample counted",
                bound, self.g_floor)

    # ------------------------------------------------------------------ tunable gains
    def _set_channel(self, i: int, **changes: float) -> None:
        """Replace channel ``i`` by a copy with ``changes`` (validated by :class:`SlidingChannel`)."""
        chans = list(self.channels)
        chans[i] = dataclasses.replace(chans[i], **changes)
        self.channels = tuple(chans)

    def _tunable_gains(self) -> list[Tunable]:
        out: list[Tunable] = []
        for i, ch in enumerate(self.channels):
            c = ch.name
            out.append(Tunable(f"{c}.k", f"gain k [1/s] on the sliding variable s of channel {c}, > 0",
                               lambda i=i: self.channels[i].k, lambda v, dt, i=i: self._set_channel(i, k=v),
                               0.0, strict=True))
            if ch.relative_degree == 2:
                out.append(Tunable(f"{c}.lam", f"lambda [1/s] of s = e' + lambda e + c int(e) of channel {c}, > 0",
                                   lambda i=i: self.channels[i].lam, lambda v, dt, i=i: self._set_channel(i, lam=v),
                                   0.0, strict=True))
            unit = "1/s" if ch.relative_degree == 1 else "1/s^2"
            out.append(Tunable(f"{c}.c_int", f"integral coefficient c [{unit}] in s of channel {c}, >= 0",
                               lambda i=i: self.channels[i].c_int,
                               lambda v, dt, i=i: self._set_channel(i, c_int=v)))
            if not self.adapt:
                continue
            members = [("f_hat", self._fm[i])] + [(f"g_hat_{j}", m) for j, m in enumerate(self._gm[i])]
            for nm, m in members:
                if m < 0 or self.bank.gamma(m) is None:
                    continue
                out.append(Tunable(
                    f"{c}.{nm}.gamma", f"adaptation gain gamma of {nm} of channel {c}, >= 0; 0 freezes the estimate",
                    lambda m=m: self.bank.gamma(m), lambda v, dt, m=m: self.bank.set_gamma(m, v, dt)))
                out.append(Tunable(
                    f"{c}.{nm}.sigma", f"sigma-modification leakage of {nm} of channel {c}, >= 0",
                    lambda m=m: self.bank.sigma(m), lambda v, dt, m=m: self.bank.set_sigma(m, v, dt)))
            b = self.bounds[i]
            if b is not None:
                out.append(Tunable(
                    f"{c}.bound.gamma", f"adaptation gain of the bound eta_hat of channel {c}, >= 0; 0 freezes it",
                    lambda b=b: b.gamma, lambda v, dt, b=b: self._set_bound(b, "gamma", v, dt)))
                out.append(Tunable(
                    f"{c}.bound.sigma", f"sigma-modification leakage of the bound eta_hat of channel {c}, >= 0",
                    lambda b=b: b.sigma, lambda v, dt, b=b: self._set_bound(b, "sigma", v, dt)))
        return out

    @staticmethod
    def _set_bound(b: AdaptiveBound, which: str, v: float, dt: float | None) -> None:
        gamma, sigma = (v, b.sigma) if which == "gamma" else (b.gamma, v)
        if dt is not None and dt * gamma * sigma >= 1.0:
            raise ValueError(f"{which}: dt * gamma * sigma = {dt * gamma * sigma:g} >= 1 makes the bound's "
                             f"leakage step unstable (dt = {dt:g})")
        setattr(b, which, v)

    def reset_state(self) -> None:
        self.bank.reset()
        for b in self.bounds:
            if b is not None:
                b.reset()
        nc = len(self.channels)
        self._int = [0.0] * nc
        self._s = [0.0] * nc
        self._e = [0.0] * nc
        self._fh = [0.0] * nc
        self._mu = 0.0
        self._v = [0.0] * self.n_virtual
        self._wn = [0.0] * len(self.channels)
        self._chi = [0.0] * nc
        self.counters.update({"singular_allocation": 0, "saturated": 0, "adapt_skipped": 0})

    # ------------------------------------------------------------------ evaluation helpers
    # ------------------------------------------------------------------ allocation
    def _allocate(self, A: list[list[float]], w: list[float]) -> list[float]:
        """Damped minimum-norm solution ``y = A^T (A A^T + mu I)^-1 w`` (normalised units)."""
        n = len(A)
        m = len(A[0])
        floor = self._floor2
        if n == 1:
            a = A[0]
            q = 0.0
            for v in a:
                q += v * v
            mu = floor - q if q < floor else 0.0
            self._mu = mu
            if mu > 0.0:
                self._singular(f"|g_hat| = {math.sqrt(q):.3g} < g_floor = {self.g_floor:g}")
            c = w[0] / (q + mu)
            return [v * c for v in a]
        if n == 2:
            a0, a1 = A
            p = q = r = 0.0
            for j in range(m):
                p += a0[j] * a0[j]
                q += a0[j] * a1[j]
                r += a1[j] * a1[j]
            half = 0.5 * (p - r)
            lmin = 0.5 * (p + r) - math.sqrt(half * half + q * q)
            mu = floor - lmin if lmin < floor else 0.0
            self._mu = mu
            if mu > 0.0:
                self._singular(f"sigma_min(A) = {math.sqrt(max(lmin, 0.0)):.3g} < g_floor = {self.g_floor:g}")
                p += mu
                r += mu
            det = p * r - q * q
            y0 = (r * w[0] - q * w[1]) / det
            y1 = (p * w[1] - q * w[0]) / det
            return [a0[j] * y0 + a1[j] * y1 for j in range(m)]
        An = np.array(A)
        M = An @ An.T
        lmin = float(np.linalg.eigvalsh(M)[0])
        mu = floor - lmin if lmin < floor else 0.0
        self._mu = mu
        if mu > 0.0:
            self._singular(f"sigma_min(A) = {math.sqrt(max(lmin, 0.0)):.3g} < g_floor = {self.g_floor:g}")
        y = np.linalg.solve(M + mu * np.eye(n), np.asarray(w))
        return (An.T @ y).tolist()

    def _singular(self, why: str) -> None:
        self.counters["singular_allocation"] += 1
        self._log.warning("singular_allocation", f"allocation matrix nearly singular ({why}); "
                          "command bounded by Tikhonov damping")

    # ------------------------------------------------------------------ control law
    def compute(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        xl = x.tolist()
        if self._simple_feat:
            z = [xl[p] for p, _, _ in self._feat]
        else:
            z = [xl[p] if o < 0 else xl[p] + sg * xl[o] for p, o, sg in self._feat]
        rl = r.tolist()
        nv = self.n_virtual
        vals = self.bank.evaluate(z)
        A: list[list[float]] = []
        w: list[float] = []
        s_all = self._s
        e_all = self._e
        scale = self._scale
        for i, ch in enumerate(self.channels):
            ri = rl[ch.ref_row]
            e = z[ch.output] - ri[0]
            if ch.rate is None:
                s = e + ch.c_int * self._int[i]
                W = ri[1] - ch.c_int * e
            else:
                ed = z[ch.rate] - ri[1]
                s = ed + ch.lam * e + ch.c_int * self._int[i]
                W = ri[2] - ch.lam * ed - ch.c_int * e
            if ch.damped:
                # slosh damping: s += a chi, s' += a chi' with chi = psi - c_q y_d' (the measured
                # psi_dot and the reference's derivatives: no input enters chi')
                chi = z[ch.damp_signal]  # type: ignore[index]
                chid = z[ch.damp_rate]  # type: ignore[index]
                if ch.damp_tilt:  # needs y_d'' (reference order 2, checked by the builder)
                    chi -= ch.damp_tilt * ri[1]
                    chid -= ch.damp_tilt * ri[2]
                s += ch.damp_gain * chi
                W -= ch.damp_gain * chid
                self._chi[i] = chi
            m = self._fm[i]
            fh = vals[m] if m >= 0 else self._fconst[i]
            if ch.kinematic:
                fh += z[self.theta_dot] * self.v_x(t, xl)  # type: ignore[misc, index]
            W -= fh + ch.k * s
            b = self.bounds[i]
            if b is not None:
                W -= b.term(s)
            if ch.robust_gain:
                W -= ch.robust_gain * math.tanh(s / ch.epsilon)
            ia = self._inv_acc[i]
            gm = self._gm[i]
            gc = self._gconst[i]
            A.append([(vals[gm[j]] if gm[j] >= 0 else gc[j]) * scale[j] * ia for j in range(nv)])
            w.append(W * ia)
            s_all[i] = s
            e_all[i] = e
            self._fh[i] = fh
        y = self._allocate(A, w)
        self._wn = w
        v = [y[j] * scale[j] for j in range(nv)]
        umax = self._umax
        for j in range(nv):
            lim = umax[j]
            if v[j] > lim or v[j] < -lim:
                v[j] = lim if v[j] > 0 else -lim
                self.counters["saturated"] += 1
                self._log.warning("saturated", f"t={t}: command {j} limited to +-{lim:g}")
        self._v = v
        finite = all(map(math.isfinite, s_all)) and all(map(math.isfinite, v))
        if self.adapt:
            if finite:
                # One explicit-Euler step of every law, then projection, on the regressors cached
                # by bank.evaluate above: f_hat_i with s_i, g_hat_ij with s_i v_j (the u_j factor).
                # The dead zone and e-modification of a member look at its channel's s_i.
                sm = self._sig_map
                skipped = self.bank.adapt(dt, [s_all[i] * (v[j] if j >= 0 else 1.0) for i, j in sm],
                                          [s_all[i] for i, _ in sm])
                for i, b in enumerate(self.bounds):
                    if b is not None:
                        b.adapt(dt, s_all[i])
            else:
                skipped = 1
            if skipped:
                self.counters["adapt_skipped"] += 1
                self._log.warning("adapt_skipped", f"t={t}: non-finite adaptation signal; estimates not updated")
        for i, ch in enumerate(self.channels):
            if ch.c_int:
                new = self._int[i] + dt * e_all[i]
                if math.isfinite(new):
                    self._int[i] = new
        if self._P is None:
            return np.array(v)
        return np.array([sum(pj * vj for pj, vj in zip(row, v)) for row in self._P])

    # ------------------------------------------------------------------ introspection
    @property
    def sliding(self) -> list[float]:
        """``s_i`` of the last update (per channel)."""
        return list(self._s)

    @property
    def normalised_demand(self) -> list[float]:
        """``w = D^-1 W`` of the last update (the allocation's right-hand side)."""
        return list(self._wn)

    @property
    def virtual_command(self) -> list[float]:
        """``v`` of the last update (the controller's inputs, before ``input_map``)."""
        return list(self._v)

    def estimates(self) -> dict[str, FloatArray | float]:
        """Current coefficient vectors (``f_<channel>``, ``g_<channel>_<j>``) and bounds (``eta_<channel>``)."""
        out: dict[str, FloatArray | float] = {}
        for i, (ch, b) in enumerate(zip(self.channels, self.bounds)):
            m = self._fm[i]
            out[f"f_{ch.name}"] = self.bank.theta(m) if m >= 0 else self._fconst[i]
            for j, mj in enumerate(self._gm[i]):
                out[f"g_{ch.name}_{j}"] = self.bank.theta(mj) if mj >= 0 else self._gconst[i][j]
            if b is not None:
                out[f"eta_{ch.name}"] = b.value
        return out

    def in_boxes(self) -> bool:
        """Every adaptive estimate inside its projection box (and every bound in ``[0, upper]``)."""
        if not self.bank.in_boxes():
            return False
        for b in self.bounds:
            if b is not None and not (0.0 <= b.value <= b.upper):
                return False
        return True

    def log(self) -> dict[str, float]:
        out = {f"s_{ch.name}": s for ch, s in zip(self.channels, self._s)}
        out.update({f"fhat_{ch.name}": f for ch, f in zip(self.channels, self._fh)})
        out.update({f"chi_{ch.name}": c for ch, c in zip(self.channels, self._chi) if ch.damped})
        for ch, b in zip(self.channels, self.bounds):
            if b is not None:
                out[f"eta_{ch.name}"] = b.value
        out["alloc_damping"] = self._mu
        return out
