"""LQR design, reference model and Lyapunov matrix of Sec 6.3.2 (pure numerics).

Conventions
-----------
- LQR: minimise ``int x'Qx + u'Ru dt`` for ``xdot = A x + B u``; ``X`` solves the continuous ARE
  ``A'X + XA - X B R^{-1} B' X + Q = 0`` and ``K = R^{-1} B' X``; the law is ``u = -K x``.
- Reference model ``A_m = A - B K`` ((6.24)).
- ``P`` of (6.33) solves ``P A_m + A_m' P = -Q`` (what the Lyapunov proof with ``V = e'Pe``
  needs). ``scipy.linalg.solve_continuous_lyapunov(a, q)`` solves ``a X + X a^H = q``, so (6.33)
  is ``solve_continuous_lyapunov(A_m.T, -Q)``.
- MATLAB's ``lyap(A, Q)`` solves ``A X + X A' + Q = 0``; ``lyap(A_m, Q)`` is
  ``solve_continuous_lyapunov(A_m, -Q)``. The seed's printed ``P`` is this one, not (6.33)'s
  (see ``docs/aircraft.md`` and ``tests/test_aircraft_design.py``).
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "LQRDesign",
    "SEED_PRINTED_AIRCRAFT",
    "are_residual",
    "design_lqr",
    "lqr_gain",
    "lqr_report",
    "lyapunov_633",
    "lyapunov_lyap_convention",
]

#: Numbers printed in Sec 6.3.2 (4 decimals), kept for the comparison in :func:`lqr_report`.
SEED_PRINTED_AIRCRAFT: dict[str, Any] = {
    "K": [
        [-0.0005, -0.0163, 0.0, 0.0, 0.0],
        [0.0, 0.0, -0.0046, 0.0061, 0.0033],
        [0.0, 0.0, 0.0090, 0.0016, -0.0434],
    ],
    "A_m": [
        [-0.5656, 0.9730, 0.0, 0.0, 0.0],
        [-0.8985, -0.4758, 0.0, 0.0, 0.0],
        [0.0, 0.0, -0.1178, 0.0501, -0.9881],
        [0.0, 0.0, -1.4828, -1.0675, 0.6123],
        [0.0, 0.0, 0.5365, -0.0644, -0.3060],
    ],
    "poles": [[-0.5207, 0.9339], [-0.5207, -0.9339], [-0.2179, 0.7904], [-0.2179, -0.7904],
              [-1.0555, 0.0]],
    "P": [
        [0.9728, 0.0516, 0.0, 0.0, 0.0],
        [0.0516, 0.9535, 0.0, 0.0, 0.0],
        [0.0, 0.0, 2.9439, -3.0056, 0.0026],
        [0.0, 0.0, -3.0056, 4.3034, -0.5925],
        [0.0, 0.0, 0.0026, -0.5925, 1.7631],
    ],
}


def _mat(name: str, a: ArrayLike, shape: tuple[int, int] | None = None) -> FloatArray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2 or (shape is not None and arr.shape != shape):
        raise ValueError(f"{name}: expected shape {shape or '(n, m)'}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: not finite")
    return arr


def _check_sym_pd(name: str, M: FloatArray, semi: bool) -> None:
    if not np.allclose(M, M.T, rtol=0, atol=1e-12 * max(1.0, float(np.abs(M).max()))):
        raise ValueError(f"{name}: not symmetric")
    w = np.linalg.eigvalsh(0.5 * (M + M.T))
    if (w.min() < -1e-12 * max(1.0, w.max())) if semi else (w.min() <= 0):
        raise ValueError(f"{name}: not positive {'semi' if semi else ''}definite (min eig {w.min():.3g})")


def lqr_gain(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Continuous-time LQR gain.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite.

    Returns
    -------
    K : ndarray, shape (m, n)
        ``R^{-1} B' X``; ``u = -K x``.
    X : ndarray, shape (n, n)
        Stabilising solution of the ARE (``scipy.linalg.solve_continuous_are``).
    """
    A = _mat("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A: must be square, got {A.shape}")
    B = _mat("B", B)
    if B.shape[0] != n:
        raise ValueError(f"B: expected {n} rows, got {B.shape}")
    m = B.shape[1]
    Q = _mat("Q", Q, (n, n))
    R = _mat("R", R, (m, m))
    _check_sym_pd("Q", Q, semi=True)
    _check_sym_pd("R", R, semi=False)
    import scipy.linalg  # noqa: PLC0415 - deferred: importing the builders must not pull in scipy

    X = scipy.linalg.solve_continuous_are(A, B, Q, R)
    X = 0.5 * (X + X.T)
    K = np.linalg.solve(R, B.T @ X)
    return K, X


def are_residual(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, X: ArrayLike) -> float:
    """Max-abs entry of ``A'X + XA - X B R^{-1} B' X + Q``."""
    A, B, Q, R, X = (np.asarray(M, dtype=float) for M in (A, B, Q, R, X))
    res = A.T @ X + X @ A - X @ B @ np.linalg.solve(R, B.T @ X) + Q
    return float(np.abs(res).max())


def lyapunov_633(A_m: ArrayLike, Q: ArrayLike) -> FloatArray:
    """``P`` solving (6.33), ``P A_m + A_m' P = -Q``, shape (n, n) (symmetrised)."""
    A_m = _mat("A_m", A_m)
    Q = _mat("Q", Q, A_m.shape)
    import scipy.linalg  # noqa: PLC0415 - deferred: importing the builders must not pull in scipy

    P = scipy.linalg.solve_continuous_lyapunov(A_m.T, -Q)
    return 0.5 * (P + P.T)


def lyapunov_lyap_convention(A_m: ArrayLike, Q: ArrayLike) -> FloatArray:
    """``P`` solving MATLAB's ``lyap(A_m, Q)``: ``A_m P + P A_m' = -Q`` (the seed's printed P)."""
    A_m = _mat("A_m", A_m)
    Q = _mat("Q", Q, A_m.shape)
    import scipy.linalg  # noqa: PLC0415 - deferred: importing the builders must not pull in scipy

    P = scipy.linalg.solve_continuous_lyapunov(A_m, -Q)
    return 0.5 * (P + P.T)


@dataclasses.dataclass(frozen=True)
class LQRDesign:
    """Result of :func:`design_lqr` (all arrays float64; ``poles`` complex, sorted)."""

    A: FloatArray
    B: FloatArray
    Q: FloatArray
    R: FloatArray
    K: FloatArray
    X: FloatArray
    A_m: FloatArray
    poles: NDArray[np.complex128]
    P_633: FloatArray
    P_lyap_convention: FloatArray

    def residuals(self) -> dict[str, float]:
        """Max-abs residuals of the ARE and of both Lyapunov equations."""
        Q, Am = self.Q, self.A_m
        P1, P2 = self.P_633, self.P_lyap_convention
        return {
            "are": are_residual(self.A, self.B, self.Q, self.R, self.X),
            "lyapunov_633": float(np.abs(P1 @ Am + Am.T @ P1 + Q).max()),
            "lyapunov_lyap_convention": float(np.abs(Am @ P2 + P2 @ Am.T + Q).max()),
        }


def _sorted_poles(A_m: FloatArray) -> NDArray[np.complex128]:
    ev = np.linalg.eigvals(A_m).astype(complex)
    # sort by real part descending, then imaginary part descending (conjugate pairs + first)
    order = np.lexsort((-np.round(ev.imag, 12), -np.round(ev.real, 12)))
    return ev[order]


def design_lqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike | None = None, R: ArrayLike | None = None,
    Q_lyap: ArrayLike | None = None,
) -> LQRDesign:
    """LQR gain, reference model ``A_m = A - BK``, its poles and both Lyapunov matrices.

    ``Q``/``R`` default to identities (Sec 6.3.2's ``Q = I_5, R = I_3``); ``Q_lyap`` (the ``Q``
    of (6.33)) defaults to the identity as in the seed.
    """
    A = _mat("A", A)
    B = _mat("B", B)
    n, m = B.shape
    Q = np.eye(n) if Q is None else _mat("Q", Q, (n, n))
    R = np.eye(m) if R is None else _mat("R", R, (m, m))
    Ql = np.eye(n) if Q_lyap is None else _mat("Q_lyap", Q_lyap, (n, n))
    _check_sym_pd("Q_lyap", Ql, semi=False)
    K, X = lqr_gain(A, B, Q, R)
    A_m = A - B @ K
    return LQRDesign(
        A=A, B=B, Q=Q, R=R, K=K, X=X, A_m=A_m, poles=_sorted_poles(A_m),
        P_633=lyapunov_633(A_m, Ql), P_lyap_convention=lyapunov_lyap_convention(A_m, Ql),
    )


def _matched_pole_distance(a: NDArray[np.complex128], b: NDArray[np.complex128]) -> float:
    """Max distance between two pole sets after optimal one-to-one matching."""
    from scipy.optimize import linear_sum_assignment  # noqa: PLC0415

    C = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(C)
    return float(C[r, c].max())


def lqr_report(A: ArrayLike, B: ArrayLike, model: str = "aircraft_linear") -> dict[str, Any]:
    """JSON-serialisable summary of the Sec 6.3.2 design for the model ``xdot = A x + B u``
    (called ``model`` in the report).

    Returns
    -------
    dict
        ``model``, ``Q``, ``R`` (as lists), ``K``, ``A_m``, ``poles`` (list of ``[re, im]``),
        ``P_633`` (solves ``P A_m + A_m' P = -I``), ``P_lyap_convention`` (solves
        ``A_m P + P A_m' = -I``), ``P_633_min_eig``, ``residuals`` (ARE and both Lyapunov
        equations, max-abs), and ``seed_comparison``: max-abs differences from the seed's printed
        ``K``, ``A_m``, poles and ``P`` (the printed ``P`` is compared with both solutions, and
        its own residual in each equation is given).
    """
    d = design_lqr(np.asarray(A, dtype=float), np.asarray(B, dtype=float))
    A = d.A
    seed = SEED_PRINTED_AIRCRAFT
    Pp = np.array(seed["P"])
    I = np.eye(A.shape[0])
    sp = np.array([complex(r, i) for r, i in seed["poles"]])
    return {
        "model": model,
        "Q": d.Q.tolist(),
        "R": d.R.tolist(),
        "K": d.K.tolist(),
        "A_m": d.A_m.tolist(),
        "poles": [[float(p.real), float(p.imag)] for p in d.poles],
        "P_633": d.P_633.tolist(),
        "P_lyap_convention": d.P_lyap_convention.tolist(),
        "P_633_min_eig": float(np.linalg.eigvalsh(d.P_633).min()),
        "residuals": d.residuals(),
        "seed_comparison": {
            "K_max_abs_diff": float(np.abs(d.K - np.array(seed["K"])).max()),
            "A_m_max_abs_diff": float(np.abs(d.A_m - np.array(seed["A_m"])).max()),
            "poles_max_abs_diff": _matched_pole_distance(d.poles, sp),
            "P_printed_vs_lyap_convention_max_abs_diff": float(np.abs(d.P_lyap_convention - Pp).max()),
            "P_printed_vs_633_max_abs_diff": float(np.abs(d.P_633 - Pp).max()),
            "P_printed_residual_633": float(np.abs(Pp @ d.A_m + d.A_m.T @ Pp + I).max()),
            "P_printed_residual_lyap_convention": float(np.abs(d.A_m @ Pp + Pp @ d.A_m.T + I).max()),
            "note": "the printed P solves A_m P + P A_m' = -I (MATLAB lyap), not (6.33)",
        },
    }
