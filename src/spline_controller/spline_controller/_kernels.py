"""The uniform B-spline kernel (Cox-de Boor on unit knots) and the compiled loops built on it.

Every evaluation of a uniform B-spline basis in the package goes through :func:`locate_py` /
:func:`cox_de_boor_py` (plain Python, on lists or arrays) or their numba-compiled twins
:data:`locate` / :data:`cox_de_boor` (the same source; the plain functions when numba is absent):

- :class:`~spline_controller.bspline.UniformBSplineBasis` (pure Python, on lists);
- ``tensor_sparse(x, a, scale, n, k, strides, idx_out, val_out)``: flat indices and values of
  the nonzero products of a :class:`~spline_controller.bspline.TensorBSplineBasis`, in the same
  (C) order as the numpy path (``None`` without numba);
- ``sparse_dot`` / ``sparse_step``: ``theta^T phi`` and the projected step on the active
  coefficients (``None`` without numba);
- :data:`tensor2_slope_step`: slope, value and a gradient step of a 2-D tensor spline (compiled
  when numba is available, else :func:`tensor2_slope_step_py`).

Set ``SPLINE_STACK_NO_NUMBA=1`` to force the plain-Python fallbacks.
"""
from __future__ import annotations

import os

import numpy as np

__all__ = [
    "HAVE_NUMBA",
    "locate_py",
    "cox_de_boor_py",
    "tensor2_slope_step_py",
    "locate",
    "cox_de_boor",
    "tensor2_slope_step",
    "tensor_sparse",
    "sparse_dot",
    "sparse_step",
]


def locate_py(x, a, scale, n):  # pragma: no cover - also compiled
    """Interval ``j`` in ``0 .. n-1`` and local coordinate ``u`` in ``[0, 1]`` of ``x`` on the
    uniform grid ``a + j / scale``, the input clamped to ``[a, a + n / scale]``."""
    s = (x - a) * scale
    if s <= 0.0:
        return 0, 0.0
    if s >= n:
        return n - 1, 1.0
    j = int(s)
    return j, s - j


def cox_de_boor_py(u, k, nu, out, tmp):  # pragma: no cover - also compiled
    """The ``k`` nonzero order-``k`` uniform B-spline values (or ``nu``-th derivatives w.r.t. the
    scaled variable) on one unit interval at local coordinate ``u``, written to ``out[:k]``.

    Entry ``r`` belongs to the function whose support starts ``k - 1 - r`` intervals to the left.
    Cox-de Boor on unit knots: ``new[r] = ((u + p-1-r) old[r-1] + (r+1-u) old[r]) / (p-1)``;
    the derivative is ``d/ds B_{j,p} = B_{j,p-1} - B_{j+1,p-1}``. ``out`` and ``tmp`` are
    buffers (lists or arrays) of length ``>= k``; returns ``out``.
    """
    top = k - nu
    if top < 1:
        for r in range(k):
            out[r] = 0.0
        return out
    # the k - 1 steps alternate between the buffers; start so that the last one writes ``out``
    if (k - 1) % 2:
        old, new = tmp, out
    else:
        old, new = out, tmp
    old[0] = 1.0
    for p in range(2, k + 1):
        inv = 1.0 / (p - 1)
        deriv = p > top
        for r in range(p):
            left = old[r - 1] if r >= 1 else 0.0
            right = old[r] if r < p - 1 else 0.0
            new[r] = left - right if deriv else ((u + p - 1 - r) * left + (r + 1 - u) * right) * inv
        old, new = new, old
    return out


def tensor2_slope_step_py(w, gam, lo, hi, x0, x1, a0, sc0, n0, k0, a1, sc1, n1, k1, stride0, gain,
                          out):  # pragma: no cover - also compiled
    """Slope and value of a 2-D tensor spline at ``(x0, x1)``, then an optional step along ``dB/dx0``.

    ``out[0] = theta^T dB/dx0``, ``out[1] = theta^T B`` (before the step); if ``gain != 0``:
    ``theta[J] += gain * gam[J] * dB_J/dx0`` and clip to ``[lo, hi]`` for the ``k0 k1`` nonzero
    ``J``. Inputs are clamped to the domain like :meth:`UniformBSplineBasis.locate`; the
    derivative is zero outside ``[a0, b0]`` (as :meth:`UniformBSplineBasis.sparse`).
    """
    s = (x0 - a0) * sc0
    inside = s >= 0.0 and s <= n0
    j0, u0 = locate(x0, a0, sc0, n0)
    j1, u1 = locate(x1, a1, sc1, n1)
    kk = k0 if k0 > k1 else k1
    vals0 = np.zeros(kk)
    d0 = np.zeros(kk)
    vals1 = np.zeros(kk)
    tmp = np.zeros(kk)
    cox_de_boor(u0, k0, 0, vals0, tmp)
    cox_de_boor(u0, k0, 1, d0, tmp)
    cox_de_boor(u1, k1, 0, vals1, tmp)
    for r in range(k0):
        d0[r] = d0[r] * sc0 if inside else 0.0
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


def _tensor_sparse(x, a, scale, n, k, strides, idx_out, val_out):  # pragma: no cover - compiled
    d = x.shape[0]
    kmax = 0
    for i in range(d):
        if k[i] > kmax:
            kmax = k[i]
    loc = np.zeros((d, kmax))
    tmp = np.zeros(kmax)
    base = 0
    for i in range(d):
        j, u = locate(x[i], a[i], scale[i], n[i])
        base += j * strides[i]
        cox_de_boor(u, k[i], 0, loc[i], tmp)
    # odometer over the k_1 x ... x k_d block, last axis fastest (C order)
    cnt = np.zeros(d, np.int64)
    m = 0
    total = 1
    for i in range(d):
        total *= k[i]
    for _ in range(total):
        v = 1.0
        off = 0
        for i in range(d):
            v *= loc[i, cnt[i]]
            off += cnt[i] * strides[i]
        idx_out[m] = base + off
        val_out[m] = v
        m += 1
        i = d - 1
        while i >= 0:
            cnt[i] += 1
            if cnt[i] < k[i]:
                break
            cnt[i] = 0
            i -= 1


def _sparse_dot(w, idx, val):  # pragma: no cover - compiled
    acc = 0.0
    for m in range(idx.shape[0]):
        acc += w[idx[m]] * val[m]
    return acc


def _sparse_step(w, idx, val, gain, lo, hi):  # pragma: no cover - compiled
    # w[idx] += gain * val, then clip those entries to [lo, hi] (projection)
    for m in range(idx.shape[0]):
        i = idx[m]
        v = w[i] + gain * val[m]
        if v < lo[i]:
            v = lo[i]
        elif v > hi[i]:
            v = hi[i]
        w[i] = v


HAVE_NUMBA = False
# Names the kernels call: rebound to the compiled functions below when numba is available.
locate = locate_py
cox_de_boor = cox_de_boor_py
tensor2_slope_step = tensor2_slope_step_py
tensor_sparse = None
sparse_dot = None
sparse_step = None

if not os.environ.get("SPLINE_STACK_NO_NUMBA"):
    try:
        import numba
    except ImportError:  # pragma: no cover - optional dependency
        numba = None
    if numba is not None:
        _jit = numba.njit(cache=True, nogil=True)
        locate = _jit(locate_py)
        cox_de_boor = _jit(cox_de_boor_py)
        tensor2_slope_step = _jit(tensor2_slope_step_py)
        tensor_sparse = _jit(_tensor_sparse)
        sparse_dot = _jit(_sparse_dot)
        sparse_step = _jit(_sparse_step)
        HAVE_NUMBA = True
