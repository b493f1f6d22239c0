"""Sampled reference model (6.24) matched to the zero-order-hold loop."""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = ["zoh_reference_model"]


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
    import scipy.linalg  # noqa: PLC0415 - deferred: the scalar and slosh scenarios never need it

    E = scipy.linalg.expm(M)
    Ad, Bd = E[:n, :n], E[:n, n:]
    return Ad - Bd @ K, Bd
