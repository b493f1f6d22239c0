"""Optional compiled kernel for the tensor-product basis (numba), with a pure-numpy fallback.

``tensor_sparse(x, a, scale, n, k, strides, idx_out, val_out)`` writes the flat indices and
values of the nonzero products of a :class:`~spline_controller.bspline.TensorBSplineBasis` in the
same (C) order as the numpy path. Set ``SPLINE_STACK_NO_NUMBA=1`` to force the fallback.
"""
from __future__ import annotations

import os

import numpy as np

__all__ = ["HAVE_NUMBA", "tensor_sparse", "sparse_dot", "sparse_step"]

HAVE_NUMBA = False
tensor_sparse = None
sparse_dot = None
sparse_step = None

if not os.environ.get("SPLINE_STACK_NO_NUMBA"):
    try:
        import numba
    except ImportError:  # pragma: no cover - optional dependency
        numba = None
    if numba is not None:

        @numba.njit(cache=True, nogil=True)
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
                s = (x[i] - a[i]) * scale[i]
                if s <= 0.0:
                    j, u = 0, 0.0
                elif s >= n[i]:
                    j, u = n[i] - 1, 1.0
                else:
                    j = int(s)
                    u = s - j
                base += j * strides[i]
                # Cox-de Boor on unit knots (same recursion as bspline._local_values)
                loc[i, 0] = 1.0
                for p in range(2, k[i] + 1):
                    inv = 1.0 / (p - 1)
                    for r in range(p):
                        left = loc[i, r - 1] if r >= 1 else 0.0
                        right = loc[i, r] if r < p - 1 else 0.0
                        tmp[r] = ((u + p - 1 - r) * left + (r + 1 - u) * right) * inv
                    for r in range(p):
                        loc[i, r] = tmp[r]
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

        @numba.njit(cache=True, nogil=True)
        def _sparse_dot(w, idx, val):  # pragma: no cover - compiled
            acc = 0.0
            for m in range(idx.shape[0]):
                acc += w[idx[m]] * val[m]
            return acc

        @numba.njit(cache=True, nogil=True)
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

        tensor_sparse = _tensor_sparse
        sparse_dot = _sparse_dot
        sparse_step = _sparse_step
        HAVE_NUMBA = True
