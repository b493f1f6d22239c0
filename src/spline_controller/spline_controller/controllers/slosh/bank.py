"""A bank of adaptive splines evaluated on shared bases: the slosh controllers' hot path.

The slosh controllers hold up to a dozen small approximators, several on the same basis and the
same inputs (e.g. every ``g_hat_ij(psi)``). :class:`SplineBank` takes them as
:class:`~spline_controller.adaptation.AdaptiveSpline` objects (so construction and validation stay
in one place), evaluates each distinct basis once per sample, and runs the update laws on the
``nnz`` active coefficients in plain Python floats (``nnz <= 16`` here; numpy calls cost more
than the arithmetic at that size).

The arithmetic is the same as :meth:`AdaptiveSpline.adapt` (the law each member's gains
configure): the dead zone ``d0`` (``deadzone: smooth | switch``) on the member's error ``s``,
then one explicit-Euler step of ``theta' = Gamma (phi signal - (sigma + nu |s|)(theta -
theta^0))`` (sigma- and e-modification) followed by clipping of the active components onto
``[lower, upper]``; with leakage the estimate is stored as ``theta = theta^0 + c w`` with a
scalar ``c`` (the leakage multiplies ``c``), so a step costs O(nnz). Tests check the bank
against ``AdaptiveSpline`` sample by sample.

Gains may change between samples (:meth:`SplineBank.set_gamma`, :meth:`SplineBank.set_sigma`):
``gamma = 0`` freezes a member exactly, as in ``AdaptiveSpline``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from operator import mul

import numpy as np
from numpy.typing import NDArray

from ...adaptation import AdaptiveSpline, deadzone_weight
from ...bspline import cubic_sparse

FloatArray = NDArray[np.float64]

__all__ = ["SplineBank"]


def _basis_key(a: AdaptiveSpline, inputs: tuple[int, ...]) -> tuple:
    return (inputs, tuple((b.a, b.b, b.n, b.k) for b in a.basis.bases))


class _Member:
    """State of one approximator (Python lists; ``theta = anchor + c * w`` when leaky)."""

    __slots__ = ("src", "group", "leaky", "w", "anchor", "lo", "hi", "gam", "g0", "sigma", "nu", "d0",
                 "deadzone", "c", "theta0", "a0", "lo0", "hi0", "frozen")

    def __init__(self, src: AdaptiveSpline, group: int) -> None:
        self.src = src
        self.group = group
        self.sigma = src.sigma
        self.nu = src.nu
        self.d0 = src.d0
        self.deadzone = src.deadzone
        self.leaky = src.sigma > 0.0 or src.nu > 0.0
        self.lo = src.lower.tolist()
        self.hi = src.upper.tolist()
        self.gam = src.gamma.tolist()
        self.g0 = float(src.gamma[0]) if np.all(src.gamma == src.gamma[0]) else 0.0
        self.frozen = not np.any(src.gamma)
        self.anchor = src.anchor.tolist()
        src.reset()
        self.theta0 = src.theta.tolist()
        # uniform anchor / box as scalars (the common case): anchor . phi = a0 (partition of unity)
        self.a0 = self.anchor[0] if all(v == self.anchor[0] for v in self.anchor) else None
        uni = all(v == self.lo[0] for v in self.lo) and all(v == self.hi[0] for v in self.hi)
        self.lo0, self.hi0 = (self.lo[0], self.hi[0]) if uni else (None, None)
        if self.leaky and not self.g0 and not self.frozen:
            raise ValueError("gamma: sigma- or e-modification in the bank needs a uniform gamma per approximator")
        self.reset()

    def set_representation(self, leaky: bool) -> None:
        """Switch between ``theta = w`` and ``theta = anchor + c w`` keeping ``theta``."""
        if leaky == self.leaky:
            return
        theta = self.theta()
        self.leaky = leaky
        self.c = 1.0
        self.w = (theta - np.array(self.anchor)).tolist() if leaky else theta.tolist()

    def reset(self) -> None:
        self.c = 1.0
        if self.leaky:
            self.w = [t - a for t, a in zip(self.theta0, self.anchor)]
        else:
            self.w = list(self.theta0)

    def raw_theta(self) -> FloatArray:
        if self.leaky:
            return np.array(self.anchor) + self.c * np.array(self.w)
        return np.array(self.w)

    def theta(self) -> FloatArray:
        # anchor + c w may sit one rounding error outside a bound the step clipped to: clip it
        return np.clip(self.raw_theta(), self.src.lower, self.src.upper)


class SplineBank:
    """Adaptive splines on shared bases.

    Parameters
    ----------
    members : sequence of (AdaptiveSpline, tuple of int)
        Each approximator and the indices of the features it reads (its input dimension).
        Approximators with equal bases (intervals, sizes, orders) and equal inputs share one
        basis evaluation.
    """

    def __init__(self, members: Sequence[tuple[AdaptiveSpline, tuple[int, ...]]]) -> None:
        keys: dict[tuple, int] = {}
        self._groups: list[tuple[tuple[int, ...], AdaptiveSpline]] = []
        self._m: list[_Member] = []
        for a, inputs in members:
            if not isinstance(a, AdaptiveSpline):
                raise ValueError(f"members: expected AdaptiveSpline, got {type(a).__name__}")
            inputs = tuple(int(i) for i in inputs)
            if a.basis.d != len(inputs):
                raise ValueError(f"members: a {a.basis.d}-D spline was given {len(inputs)} inputs")
            k = _basis_key(a, inputs)
            if k not in keys:
                keys[k] = len(self._groups)
                self._groups.append((inputs, a))
            self._m.append(_Member(a, keys[k]))
        self.size = len(self._m)
        # per group: its 1-D bases, strides and block offsets (pure Python for d <= 3: a numba
        # call costs more than the 16-64 products), else the compiled tensor kernel
        self._g1d = [a.basis.d == 1 for _, a in self._groups]
        self._b1 = [a.basis.bases[0] if a.basis.d == 1 else None for _, a in self._groups]
        self._tb = [a.basis for _, a in self._groups]
        self._py = [1 < a.basis.d <= 3 for _, a in self._groups]
        self._bases = [a.basis.bases for _, a in self._groups]
        self._strides = [a.basis.strides for _, a in self._groups]
        self._offs = [a.basis._offsets.tolist() for _, a in self._groups]
        # cubic axes (k = 4) are evaluated by bspline.cubic_sparse: (a, scale, n) per axis, or None
        self._cubic = [[(b.a, b.scale, b.n) if b.k == 4 else None for b in a.basis.bases] for _, a in self._groups]
        self._kidx = [np.zeros(a.basis.nnz, dtype=np.int64) for _, a in self._groups]
        self._kval = [np.zeros(a.basis.nnz) for _, a in self._groups]
        self._reg: list[tuple[list[int], list[float]]] = [([], [])] * len(self._groups)
        self._values = [0.0] * self.size

    def reset(self) -> None:
        for m in self._m:
            m.reset()

    # ------------------------------------------------------------------ evaluation
    def _regressor(self, gi: int, z: list[float]) -> tuple[list[int], list[float]]:
        inputs = self._groups[gi][0]
        cub = self._cubic[gi]
        if self._g1d[gi]:
            c = cub[0]
            if c is not None:
                start, v = cubic_sparse(z[inputs[0]], *c)
            else:
                start, v = self._b1[gi].sparse(z[inputs[0]])  # type: ignore[union-attr]
            return list(range(start, start + len(v))), v
        if self._py[gi]:
            base = 0
            vals: list[float] = [1.0]
            for i, b, st, c in zip(inputs, self._bases[gi], self._strides[gi], cub):
                start, v = cubic_sparse(z[i], *c) if c is not None else b.sparse(z[i])
                base += start * st
                vals = [p * q for p in vals for q in v]
            return [base + o for o in self._offs[gi]], vals
        idx, val = self._kidx[gi], self._kval[gi]
        self._tb[gi].sparse_into(np.array([z[i] for i in inputs]), idx, val)
        return idx.tolist(), val.tolist()

    def evaluate(self, z: list[float]) -> list[float]:
        """``f_hat_i(z)`` for every member (in construction order); caches the regressors.

        The returned list is reused by the next call (copy it to keep it)."""
        reg = [self._regressor(gi, z) for gi in range(len(self._groups))]
        self._reg = reg
        out = self._values
        for j, m in enumerate(self._m):
            idx, phi = reg[m.group]
            acc = sum(map(mul, map(m.w.__getitem__, idx), phi))
            if m.leaky:
                if m.a0 is not None:
                    base = m.a0 * sum(phi)
                else:
                    base = sum(map(mul, map(m.anchor.__getitem__, idx), phi))
                acc = base + m.c * acc
            out[j] = acc
        return out

    # ------------------------------------------------------------------ laws
    def adapt(self, dt: float, signals: Sequence[float], errors: Sequence[float] | None = None) -> int:
        """One step of every member's law, then projection of its active components (the
        regressors are the ones cached by the last :meth:`evaluate`).

        Member ``j`` with ``signal_j`` (``s`` for an ``f`` estimate, ``s v`` for a ``g`` estimate)
        and error ``s_j = errors[j]`` (default ``signal_j``), exactly as
        :meth:`AdaptiveSpline.adapt`: with ``w = deadzone_weight(s_j, d0_j, deadzone_j)``, nothing
        moves if ``w = 0``; else ``signal_j, s_j <- w signal_j, w s_j`` and::

            theta_j <- Proj(theta^0 + c (theta_j - theta^0) + dt Gamma_j phi_j signal_j),
            c = 1 - dt gamma_j (sigma_j + nu_j |s_j|)   (floored at 0 when nu_j > 0)

        A member whose step ``dt * signal * gamma`` is not finite is left unchanged (no NaN can
        enter an estimate); returns how many were skipped."""
        reg = self._reg
        skipped = 0
        lim = 1e300
        for j, (m, sig) in enumerate(zip(self._m, signals)):
            if m.frozen:  # gamma = 0: theta_dot = 0
                continue
            s = sig if errors is None else errors[j]
            if m.d0 > 0.0:
                wz = deadzone_weight(s, m.d0, m.deadzone)
                if wz == 0.0:  # inside the dead zone: the whole law stops
                    continue
                if wz != 1.0:
                    sig, s = wz * sig, wz * s
            idx, phi = reg[m.group]
            w, lo, hi = m.w, m.lo, m.hi
            if not -lim < dt * sig * (m.g0 or max(m.gam)) < lim:
                skipped += 1
                continue
            if not m.leaky:
                gl = m.gam
                gain = dt * sig
                for i, p in zip(idx, phi):
                    wi = w[i] + gain * gl[i] * p
                    w[i] = lo[i] if wi < lo[i] else (hi[i] if wi > hi[i] else wi)
                continue
            if m.nu > 0.0:  # e-modification: the leaked part is floored at theta^0 (AdaptiveSpline.adapt_emod)
                if dt * m.g0 * m.sigma >= 1.0:
                    raise ValueError("dt * gamma * sigma >= 1: the leakage step is unstable; lower dt")
                decay = 1.0 - dt * m.g0 * (m.sigma + m.nu * abs(s))
                if decay <= 0.0:
                    m.w = w = [0.0] * len(w)
                    m.c = 1.0
                    decay = 1.0
            else:
                decay = 1.0 - dt * m.g0 * m.sigma
                if decay <= 0.0:
                    raise ValueError("dt * gamma * sigma >= 1: the leakage step is unstable; lower dt")
            c = m.c * decay
            if c < 1e-150:
                m.w = w = [c * v for v in w]
                c = 1.0
            m.c = c
            gain = dt * sig * m.g0
            a0, l0, h0 = m.a0, m.lo0, m.hi0
            if a0 is not None and l0 is not None:
                inv = 1.0 / c
                for i, p in zip(idx, phi):
                    th = a0 + c * w[i] + gain * p
                    th = l0 if th < l0 else (h0 if th > h0 else th)
                    w[i] = (th - a0) * inv
                continue
            a = m.anchor
            for i, p in zip(idx, phi):
                th = a[i] + c * w[i] + gain * p
                th = lo[i] if th < lo[i] else (hi[i] if th > hi[i] else th)
                w[i] = (th - a[i]) / c
        return skipped

    # ------------------------------------------------------------------ introspection
    def theta(self, j: int) -> FloatArray:
        """Coefficients of member ``j``, shape (size_j,)."""
        return self._m[j].theta()

    def set_theta(self, j: int, theta: FloatArray) -> None:
        """Overwrite member ``j``'s coefficients (clipped to its box), e.g. to test adversarial
        estimates."""
        m = self._m[j]
        th = np.clip(np.asarray(theta, dtype=float).reshape(-1), m.src.lower, m.src.upper)
        if th.shape != (len(m.w),):
            raise ValueError(f"theta: expected shape ({len(m.w)},), got {th.shape}")
        m.c = 1.0
        m.w = (th - np.array(m.anchor)).tolist() if m.leaky else th.tolist()

    def gamma(self, j: int) -> float | None:
        """Uniform adaptation gain of member ``j`` (None if its ``Gamma`` is not uniform)."""
        m = self._m[j]
        return m.gam[0] if all(g == m.gam[0] for g in m.gam) else None

    def sigma(self, j: int) -> float:
        """sigma-modification leakage of member ``j``."""
        return self._m[j].sigma

    def set_gamma(self, j: int, gamma: float, dt: float | None = None) -> None:
        """Uniform adaptation gain ``Gamma = gamma I`` of member ``j`` from the next :meth:`adapt`.

        ``gamma >= 0`` (0 freezes the member); the template ``member(j)`` is updated too.

        Raises
        ------
        ValueError
            If ``gamma`` is not finite or negative, or if ``dt`` is given and the leakage step
            would be unstable (``dt gamma sigma >= 1``). Nothing is changed then.
        """
        m = self._m[j]
        v = float(gamma)
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"gamma: adaptation gain must be finite and >= 0, got {gamma}")
        if dt is not None and dt * v * m.sigma >= 1.0:
            raise ValueError(f"gamma: dt * gamma * sigma = {dt * v * m.sigma:g} >= 1 makes the leakage step "
                             f"unstable (dt = {dt:g}, sigma = {m.sigma:g})")
        m.src.set_gamma(v)
        m.gam = [v] * len(m.gam)
        m.g0 = v
        m.frozen = v == 0.0

    def set_sigma(self, j: int, sigma: float, dt: float | None = None) -> None:
        """sigma-modification leakage of member ``j`` from the next :meth:`adapt` (``>= 0``).

        The estimate is unchanged; the template ``member(j)`` is updated too.

        Raises
        ------
        ValueError
            If ``sigma`` is not finite or negative, if ``sigma > 0`` for a member whose ``Gamma``
            is not uniform, or if ``dt`` is given and ``dt gamma sigma >= 1``. Nothing is changed
            then.
        """
        m = self._m[j]
        v = float(sigma)
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"sigma: leakage must be finite and >= 0, got {sigma}")
        if v > 0.0 and not m.g0 and not m.frozen:
            raise ValueError("sigma: sigma-modification in the bank needs a uniform gamma per approximator")
        if dt is not None and dt * m.g0 * v >= 1.0:
            raise ValueError(f"sigma: dt * gamma * sigma = {dt * m.g0 * v:g} >= 1 makes the leakage step "
                             f"unstable (dt = {dt:g}, gamma = {m.g0:g})")
        m.src.set_sigma(v)
        m.set_representation(v > 0.0 or m.nu > 0.0)
        m.sigma = v

    def member(self, j: int) -> AdaptiveSpline:
        """The template :class:`AdaptiveSpline` of member ``j`` (basis, gains, box)."""
        return self._m[j].src

    def in_boxes(self) -> bool:
        """Every member's coefficients finite and inside its box."""
        for m in self._m:
            th = m.raw_theta()  # the stored value, allowing only the representation's rounding
            tol = 1e-12 * np.maximum(1.0, np.maximum(np.abs(m.src.lower), np.abs(m.src.upper)))
            if not (np.all(np.isfinite(th)) and np.all(th >= m.src.lower - tol) and np.all(th <= m.src.upper + tol)):
                return False
        return True
