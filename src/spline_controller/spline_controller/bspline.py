"""Uniform B-spline bases of the seed's Section 2.1, evaluated sparsely.

Conventions
-----------
- ``k`` is the *order* (the seed's convention): degree ``k - 1``; ``k = 4`` is cubic. scipy's
  ``BSpline`` takes the degree, so ``scipy_degree == k - 1``.
- The cardinal B-spline ``g_k`` (2.1) has knots ``0, 1, ..., k`` and support ``[0, k)``.
- The dilated basis (2.3) on ``[a, b]`` with ``n`` intervals is
  ``phi_j(x) = g_k(n (x - a) / (b - a) - j)`` for ``j = 1 - k, ..., n - 1``: ``n + k - 1``
  functions, indexed ``0 .. n + k - 2`` here (index ``i`` is ``j = i + 1 - k``). It equals
  scipy's ``BSpline.design_matrix`` on the uniform knot vector :attr:`UniformBSplineBasis.knots`.
- Outside ``[a, b]`` the input is clamped to the nearest end ("clamp" extrapolation): the basis
  keeps its boundary value, so the partition of unity and the bound ``|f_hat| <= max |theta|``
  hold for every input, and every derivative is zero there. Adaptive laws rely on both.
- The tensor-product basis (2.25) flattens ``(j_1, ..., j_d)`` in C (row-major) order.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spline_msgs_py.validate import MAX_ORDER, check_coefficients

from ._kernels import cox_de_boor_py, locate_py

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

__all__ = [
    "cardinal_bspline",
    "cubic_sparse",
    "UniformBSplineBasis",
    "TensorBSplineBasis",
    "fit_interpolate",
    "fit_lstsq",
]


def cardinal_bspline(x: ArrayLike, k: int) -> FloatArray:
    """Cardinal B-spline ``g_k(x)`` of order ``k`` (2.1), vectorised.

    Uses the explicit form ``g_k(x) = 1/(k-1)! sum_i (-1)^i C(k, i) (x - i)_+^(k-1)`` on
    ``[0, k)`` (zero elsewhere), which is exact for the small orders used in control.

    Parameters
    ----------
    x : array_like
        Points.
    k : int
        Order, ``k >= 1``.
    """
    k = _check_order(k)
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    inside = (x >= 0.0) & (x < k)
    xi = x[inside]
    acc = np.zeros_like(xi)
    for i in range(k + 1):
        d = xi - i
        if k == 1:
            term = (d >= 0).astype(float)
        else:
            term = np.where(d > 0, d, 0.0) ** (k - 1)
        acc += (-1) ** i * math.comb(k, i) * term
    out[inside] = acc / math.factorial(k - 1)
    return out


def _check_order(k: int) -> int:
    if isinstance(k, bool) or int(k) != k or k < 1:
        raise ValueError(f"k: order must be an integer >= 1, got {k!r}")
    if k > MAX_ORDER:
        raise ValueError(f"k: order must be <= {MAX_ORDER}, got {k!r}")
    return int(k)


def _cubic_local(u: float) -> list[float]:
    """The four nonzero cubic (``k = 4``) values at local coordinate ``u``: closed form (2.2)."""
    v = 1.0 - u
    u2 = u * u
    u3 = u2 * u
    return [v * v * v / 6.0, (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
            (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0, u3 / 6.0]


def _local_values(u: float, k: int, nu: int) -> list[float]:
    """The ``k`` nonzero order-``k`` uniform B-spline values (or ``nu``-th derivatives w.r.t. the
    scaled variable) on one unit interval, at local coordinate ``u`` in ``[0, 1]``.

    Entry ``r`` belongs to the function whose support starts ``k - 1 - r`` intervals to the left
    (Cox-de Boor on unit knots, :func:`~spline_controller._kernels.cox_de_boor_py`; the cubic
    values by their closed form).
    """
    if k == 4 and nu == 0:  # the common case
        return _cubic_local(u)
    return cox_de_boor_py(u, k, nu, [0.0] * k, [0.0] * k)


def cubic_sparse(x: float, a: float, scale: float, n: int) -> tuple[int, list[float]]:
    """:meth:`UniformBSplineBasis.sparse` of an order-4 basis given by ``(a, scale, n)``."""
    i, u = locate_py(x, a, scale, n)
    return i, _cubic_local(u)


class UniformBSplineBasis:
    """Dilated cardinal B-spline basis (2.3) on ``[a, b]`` with ``n`` intervals, order ``k``.

    Parameters
    ----------
    a, b : float
        Interval, ``a < b``.
    n : int
        Number of intervals, ``n >= 1``. The basis has ``n + k - 1`` functions.
    k : int, default 4
        Order (degree ``k - 1``).
    """

    def __init__(self, a: float, b: float, n: int, k: int = 4) -> None:
        a = float(a)
        b = float(b)
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ValueError(f"a, b: must be finite, got a={a}, b={b}")
        if not a < b:
            raise ValueError(f"a, b: interval must be increasing, got a={a}, b={b}")
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ValueError(f"n: number of intervals must be an integer >= 1, got {n!r}")
        self.a = a
        self.b = b
        self.n = int(n)
        self.k = _check_order(k)
        self.size = check_coefficients("n", self.n + self.k - 1)  # before anything is allocated
        self.scale = self.n / (b - a)

    def __repr__(self) -> str:
        return f"UniformBSplineBasis(a={self.a}, b={self.b}, n={self.n}, k={self.k})"

    @property
    def degree(self) -> int:
        """Polynomial degree ``k - 1`` (scipy's ``k``)."""
        return self.k - 1

    @property
    def knots(self) -> FloatArray:
        """Full uniform knot vector (length ``n + 2k - 1``), scipy's ``t``."""
        h = (self.b - self.a) / self.n
        return self.a + h * np.arange(1 - self.k, self.n + self.k, dtype=float)

    def interpolation_nodes(self) -> FloatArray:
        """``size`` equally spaced points on ``[a, b]``: distinct, and each lies inside the
        support of its function (Schoenberg-Whitney), so (2.6) is uniquely solvable."""
        return np.linspace(self.a, self.b, self.size)

    def locate(self, x: float) -> tuple[int, float]:
        """Interval index ``i`` in ``0 .. n-1`` and local coordinate ``u`` in ``[0, 1]`` of the
        clamped input; the nonzero functions are ``i .. i + k - 1``."""
        return locate_py(x, self.a, self.scale, self.n)

    def sparse(self, x: float, nu: int = 0) -> tuple[int, list[float]]:
        """Nonzero basis values at scalar ``x``.

        Returns
        -------
        start : int
            Index of the first nonzero function.
        values : list of float, length k
            ``phi_start .. phi_{start+k-1}`` at ``x`` (or their ``nu``-th derivative w.r.t.
            ``x``; zero outside ``[a, b]`` because the input is clamped there).
        """
        i, u = locate_py(x, self.a, self.scale, self.n)
        vals = _local_values(u, self.k, nu)
        if nu:
            s = (x - self.a) * self.scale
            if s < 0.0 or s > self.n:
                return i, [0.0] * self.k
            f = self.scale**nu
            vals = [v * f for v in vals]
        return i, vals

    def __call__(self, x: ArrayLike, nu: int = 0) -> FloatArray:
        """Dense basis values, shape ``x.shape + (size,)``."""
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1)
        out = np.zeros((flat.size, self.size))
        for m, xm in enumerate(flat):
            start, vals = self.sparse(float(xm), nu)
            out[m, start : start + self.k] = vals
        return out.reshape(x.shape + (self.size,))

    def design_matrix(self, x: ArrayLike, nu: int = 0) -> FloatArray:
        """Collocation matrix ``Phi^T`` of (2.6), shape (m, size), for points ``x`` (m,)."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 1:
            raise ValueError(f"x: expected a 1-D array of points, got shape {x.shape}")
        return self(x, nu)


class TensorBSplineBasis:
    """Tensor-product basis (2.25) over ``d`` inputs, evaluated sparsely.

    ``B(x)_J = prod_i phi^(i)_{j_i}(x_i)`` with ``J`` the C-order flat index of
    ``(j_1, ..., j_d)``. Only the ``k_1 * ... * k_d`` nonzero products are formed, so the cost of
    :meth:`sparse` does not depend on the number of coefficients.

    Parameters
    ----------
    bases : sequence of UniformBSplineBasis
        One basis per input, each with its own interval, size and order.
    """

    def __init__(self, bases: Sequence[UniformBSplineBasis]) -> None:
        bases = tuple(bases)
        if not bases:
            raise ValueError("bases: need at least one input basis")
        for i, bb in enumerate(bases):
            if not isinstance(bb, UniformBSplineBasis):
                raise ValueError(f"bases[{i}]: expected UniformBSplineBasis, got {type(bb).__name__}")
        self.bases = bases
        self.d = len(bases)
        self.shape = tuple(bb.size for bb in bases)
        # Python integers (np.prod wraps around): the tensor product and its k_1 x ... x k_d block
        self.size = check_coefficients("axes", math.prod(self.shape))
        check_coefficients("axes (k_1 x ... x k_d)", math.prod(bb.k for bb in bases))
        self.strides = tuple(int(np.prod(self.shape[i + 1 :])) for i in range(self.d))
        # Offsets of the k_1 x ... x k_d block relative to its first flat index.
        grids = np.meshgrid(*[np.arange(bb.k) for bb in bases], indexing="ij")
        self._offsets = sum(g.ravel() * s for g, s in zip(grids, self.strides)).astype(np.intp)
        self.nnz = self._offsets.size
        # Parameters for the optional compiled kernel (see _kernels.py).
        self._ka = np.array([bb.a for bb in bases])
        self._ks = np.array([bb.scale for bb in bases])
        self._kn = np.array([bb.n for bb in bases], dtype=np.int64)
        self._kk = np.array([bb.k for bb in bases], dtype=np.int64)
        self._kst = np.array(self.strides, dtype=np.int64)

    def sparse_into(self, x: FloatArray, idx_out: NDArray[np.int64], val_out: FloatArray) -> None:
        """:meth:`sparse` into preallocated arrays (compiled kernel when numba is available)."""
        from . import _kernels

        if _kernels.tensor_sparse is not None:
            _kernels.tensor_sparse(x, self._ka, self._ks, self._kn, self._kk, self._kst, idx_out, val_out)
        else:
            idx, vals = self.sparse(x)
            idx_out[:] = idx
            val_out[:] = vals

    def __repr__(self) -> str:
        return f"TensorBSplineBasis({list(self.bases)!r})"

    def _check_x(self, x: ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != self.d:
            raise ValueError(f"x: expected {self.d} inputs, got {x.size}")
        return x

    def sparse(self, x: ArrayLike) -> tuple[IntArray, FloatArray]:
        """Flat indices and values of the nonzero basis products at ``x`` (d,)."""
        x = self._check_x(x)
        base = 0
        vals: FloatArray | None = None
        for xi, bb, st in zip(x, self.bases, self.strides):
            start, v = bb.sparse(float(xi))
            base += start * st
            vals = np.asarray(v) if vals is None else np.multiply.outer(vals, v)
        assert vals is not None
        return self._offsets + base, vals.reshape(-1)

    def sparse_grad(self, x: ArrayLike, axis: int) -> tuple[IntArray, FloatArray, FloatArray]:
        """Like :meth:`sparse`, plus the partial derivative of each product w.r.t. ``x[axis]``."""
        x = self._check_x(x)
        if not 0 <= axis < self.d:
            raise ValueError(f"axis: must be in [0, {self.d}), got {axis}")
        base = 0
        vals: FloatArray | None = None
        dvals: FloatArray | None = None
        for i, (xi, bb, st) in enumerate(zip(x, self.bases, self.strides)):
            start, v = bb.sparse(float(xi))
            dv = bb.sparse(float(xi), nu=1)[1] if i == axis else v
            base += start * st
            if vals is None:
                vals, dvals = np.asarray(v), np.asarray(dv)
            else:
                vals = np.multiply.outer(vals, v)
                dvals = np.multiply.outer(dvals, dv)
        assert vals is not None and dvals is not None
        return self._offsets + base, vals.reshape(-1), dvals.reshape(-1)

    def __call__(self, x: ArrayLike) -> FloatArray:
        """Dense basis vector, shape (size,)."""
        idx, vals = self.sparse(x)
        out = np.zeros(self.size)
        out[idx] = vals
        return out

    def grad(self, x: ArrayLike, axis: int) -> FloatArray:
        """Dense partial derivative ``dB/dx[axis]``, shape (size,)."""
        idx, _, dvals = self.sparse_grad(x, axis)
        out = np.zeros(self.size)
        out[idx] = dvals
        return out

    def design_matrix(self, X: ArrayLike) -> FloatArray:
        """Dense design matrix, shape (m, size), for points ``X`` (m, d)."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.d:
            raise ValueError(f"X: expected shape (m, {self.d}), got {X.shape}")
        out = np.zeros((X.shape[0], self.size))
        for m, xm in enumerate(X):
            idx, vals = self.sparse(xm)
            out[m, idx] = vals
        return out


Basis = UniformBSplineBasis | TensorBSplineBasis


def _design(basis: Basis, x: ArrayLike) -> FloatArray:
    if isinstance(basis, UniformBSplineBasis):
        return basis.design_matrix(np.asarray(x, dtype=float).reshape(-1))
    return basis.design_matrix(x)


def fit_interpolate(basis: Basis, x: ArrayLike, y: ArrayLike) -> FloatArray:
    """Coefficients matching ``y`` at exactly ``basis.size`` distinct points (2.6).

    Solves ``Phi^T theta = F``; raises ``ValueError`` if the collocation matrix is singular
    (Schoenberg-Whitney condition violated; Greville abscissae always satisfy it in 1-D).
    """
    A = _design(basis, x)
    y = np.asarray(y, dtype=float).reshape(-1)
    if A.shape[0] != basis.size:
        raise ValueError(f"x: interpolation needs exactly {basis.size} points, got {A.shape[0]}")
    if y.size != A.shape[0]:
        raise ValueError(f"y: expected {A.shape[0]} values, got {y.size}")
    cond = np.linalg.cond(A)
    if not np.isfinite(cond) or cond > 1e12:
        raise ValueError(f"x: collocation matrix is singular (cond={cond:.3g}); choose other points")
    return np.linalg.solve(A, y)


def fit_lstsq(basis: Basis, x: ArrayLike, y: ArrayLike, ridge: float = 0.0) -> FloatArray:
    """Least-squares coefficients from samples, optionally ridge-regularised.

    Minimises ``||Phi^T theta - y||^2 + ridge ||theta||^2`` (``scipy.linalg.lstsq`` when
    ``ridge == 0``).
    """
    from scipy.linalg import lstsq

    A = _design(basis, x)
    y = np.asarray(y, dtype=float).reshape(-1)
    if y.size != A.shape[0]:
        raise ValueError(f"y: expected {A.shape[0]} values, got {y.size}")
    if ridge < 0 or not math.isfinite(ridge):
        raise ValueError(f"ridge: must be finite and >= 0, got {ridge}")
    if ridge > 0:
        A = np.vstack([A, math.sqrt(ridge) * np.eye(basis.size)])
        y = np.concatenate([y, np.zeros(basis.size)])
    theta, *_ = lstsq(A, y)
    return theta
