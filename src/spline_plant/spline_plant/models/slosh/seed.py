"""The seed's printed slosh-model formulas and results, verbatim, for comparison only.

Nothing in the runtime models uses this module. Tests and the zero-dynamics report evaluate
these expressions to *assert* where the dissertation is right and where it is wrong; the
differences are written up in ``docs/slosh_models.md``. Equation numbers refer to the
dissertation (see the README).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .params import SloshParams

FloatArray = NDArray[np.float64]

__all__ = [
    "siso_N_G",
    "siso_closed_forms_printed",
    "siso_zero_dynamics_printed",
    "full_N_Gx_Gu_printed",
    "reduced_N_Gx_Gu_printed",
    "gimbal_Gu_printed",
    "full_cofactors_printed",
    "reduced_cofactors_printed",
    "SEED_ZERO_DYNAMICS",
]


def siso_N_G(p: SloshParams, x: FloatArray, F_T: float) -> tuple[FloatArray, FloatArray]:
    """``N`` and ``G`` of Sec. 3.1 as printed (correct), ``x = (theta, theta_dot, theta_f_dot, psi)``."""
    k = p.m_f / (p.m + p.m_f)
    m, a, b, d = p.m, p.a, p.b, p.d
    x2, x3, x4 = float(x[1]), float(x[2]), float(x[3])
    N = np.array([
        [p.I + m * k * b**2, -k * m * a * b * math.cos(x4)],
        [-k * m * a * b * math.cos(x4), p.I_f + m * k * a**2],
    ])
    G = np.array([
        (d + b * k) * F_T - a * b * k * m * x3**2 * math.sin(x4),
        -a * k * F_T * math.cos(x4) - a * k * p.F_L * math.sin(x4) + k * m * a * b * x2**2 * math.sin(x4),
    ])
    return N, G


def siso_closed_forms_printed(p: SloshParams, x: FloatArray) -> dict[str, float]:
    """``C, f2, f3, g2, g3`` exactly as printed after (3.14) (``c = m_f / (m + m_f)``)."""
    c = p.m_f / (p.m + p.m_f)
    m, a, b, d, I, If, FL = p.m, p.a, p.b, p.d, p.I, p.I_f, p.F_L
    x2, x3, x4 = float(x[1]), float(x[2]), float(x[3])
    s, co = math.sin(x4), math.cos(x4)
    C = 1.0 / (If * (I + m * c * b**2) + I * m * c * a**2 + (m * c * a * b) ** 2 * (1 - co**2))
    return {
        "C": C,
        "f2": C * ((m * c * b * x2) ** 2 * s - (If + m * c * a**2) * (a * b * m * c * x3 * s)
                   - (m * c**2 * a**2 * co * s) * FL),
        "f3": C * ((I + m * c * b**2) * (m * c * b * x2**2 * s - (m * c * b * x3) ** 2 * co * s)
                   - ((I + m * c * b**2) * a * c * s) * FL),
        "g2": C * ((If + m * c * a**2) * (d + b * c) - m * a**2 * c**2 * b * co**2),
        "g3": C * (m * c * b * co * (d + b * c) - (I + m * c * b**2) * a * c * co),
    }


def siso_zero_dynamics_printed(p: SloshParams, eta: FloatArray) -> FloatArray:
    """(3.15)-(3.17) as printed: ``eta = (x3, x4)``, ``x3_dot = f_z + g_z u*``, ``x4_dot = x3``.

    ``u* = -f2/g2`` on ``x1 = x2 = 0`` with the printed ``f2, g2``; ``g_z = g3`` (printed);
    ``f_z = C [-(m c a b x3)^2 cos x4 sin x4 - (I + m c b^2) a c sin x4 F_L]`` (the stray bracket
    of the print is dropped).
    """
    x3, x4 = float(eta[0]), float(eta[1])
    x = np.array([0.0, 0.0, x3, x4])
    cf = siso_closed_forms_printed(p, x)
    c = p.m_f / (p.m + p.m_f)
    m, a, b, I = p.m, p.a, p.b, p.I
    fz = cf["C"] * (-(m * c * a * b * x3) ** 2 * math.cos(x4) * math.sin(x4)
                    - (I + m * c * b**2) * a * c * math.sin(x4) * p.F_L)
    u_star = -cf["f2"] / cf["g2"]
    return np.array([fz + cf["g3"] * u_star, x3])


def full_N_Gx_Gu_printed(p: SloshParams, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``N, G_x, G_u`` of Sec. 3.2 / (7.1) as printed; ``x = (v_x, v_z, theta, theta_dot, psi, psi_dot)``.

    Row 3 of ``G_x`` lacks ``+eps psi_dot`` (the pitch equation's missing damping term).
    """
    m, mf, a, b, I, If, FL, e = p.m, p.m_f, p.a, p.b, p.I, p.I_f, p.F_L, p.eps
    vx, vz, thd, psi, psid = (float(x[i]) for i in (0, 1, 3, 4, 5))
    s, c = math.sin(psi), math.cos(psi)
    N = np.array([
        [m + mf, 0.0, mf * a * s, mf * a * s],
        [0.0, m + mf, mf * a * c + m * b, mf * a * c],
        [0.0, m * b, I + m * b**2, 0.0],
        [mf * a * s, mf * a * c, If + mf * a**2, If + mf * a**2],
    ])
    Gx = np.array([
        FL - m * b * thd**2 - (m + mf) * thd * vz - mf * a * (thd + psid) ** 2 * c,
        (m + mf) * thd * vx + mf * a * (thd + psid) ** 2 * s,
        m * b * thd * vx,
        -e * psid - mf * a * thd * vz * s + mf * a * thd * vx * c,
    ])
    Gu = np.array([[0.0, 0.0], [1.0, 0.0], [b, 1.0], [0.0, 0.0]])
    return N, Gx, Gu


def reduced_N_Gx_Gu_printed(
    p: SloshParams, x: FloatArray, v_x: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``N, G_x, G_u`` of (3.31)-(3.36) as printed; ``x = (v_z, theta, theta_dot, psi, psi_dot)``."""
    m, mf, a, b, I, If, FL, e = p.m, p.m_f, p.a, p.b, p.I, p.I_f, p.F_L, p.eps
    thd, psi, psid = float(x[2]), float(x[3]), float(x[4])
    s, c = math.sin(psi), math.cos(psi)
    N = np.array([
        [m + mf, mf * a * c + m * b, mf * a * c],
        [m * b, I + m * b**2, 0.0],
        [mf * a * c, If + mf * a**2, If + mf * a**2],
    ])
    Gx = np.array([
        (m + mf) * thd * v_x + mf * a * (thd + psid) ** 2 * s,
        m * b * thd * v_x,
        -e * psid - mf * a * FL / (m + mf) * s + mf * a * thd * v_x * c,
    ])
    Gu = np.array([[1.0, 0.0], [b, 1.0], [0.0, 0.0]])
    return N, Gx, Gu


def gimbal_Gu_printed(p: SloshParams, l: float, order: str = "reduced") -> FloatArray:
    """``G_u`` of (5.60) (full, 4x3) or (5.69) (reduced, 3x3), inputs ``(delta, F_T, M)``."""
    red = np.array([[p.F_L, 1.0, 0.0], [p.F_L * l, p.b, 1.0], [0.0, 0.0, 0.0]])
    if order == "reduced":
        return red
    return np.vstack([np.zeros(3), red])


def full_cofactors_printed(p: SloshParams, psi: float) -> FloatArray:
    """The cofactors ``N_ij`` of (7.4)-(7.5) as printed (``N_ij`` = cofactor of element (i, j))."""
    m, mf, a, b, I, If = p.m, p.m_f, p.a, p.b, p.I, p.I_f
    s, c = math.sin(psi), math.cos(psi)
    J = If + mf * a**2
    Ib = I + m * b**2
    M = m + mf
    C = np.empty((4, 4))
    C[0, 0] = M * Ib * J - m * b * (mf * a * c + m * b) * J + mf * a * c * (m * b * J - mf * a * c * Ib)
    C[0, 1] = mf**2 * a**2 * s * c * Ib
    C[0, 2] = -mf**2 * m * a * b * s * c
    C[0, 3] = mf * a * s * (M * Ib - m * b * (mf * a * c + m * b))
    C[1, 0] = mf * a**2 * s * c * Ib
    C[1, 1] = M * Ib * J - mf**2 * a**2 * s**2 * Ib
    C[1, 2] = mf**2 * a**2 * m * b * s**2 - (m**2 * b + mf * m * b) * J
    C[1, 3] = (m**2 * b + m * b * mf) * J - mf**2 * a**2 * m * b * s**2
    C[2, 0] = -mf**2 * a**2 * s * c * m * b
    C[2, 1] = mf**2 * a**2 * m * b * s**2 - (m**2 * b + mf * m * b) * J
    C[2, 2] = M**2 * J - M * mf**2 * a**2 * c**2 - M * mf**2 * a**2 * s**2
    C[2, 3] = M * mf**2 * a**2 * s**2 - M**2 * J + M * (mf**2 * a**2 * c**2 + m * b * mf * a * c)
    C[3, 0] = m**2 * b**2 * mf * a * s - Ib * (m * a * mf * s + mf**2 * a * s)
    C[3, 1] = -Ib * (m * mf * a * c + mf**2 * a * c)
    C[3, 2] = m**2 * b * mf * a * c + m * b * mf**2 * a * c
    C[3, 3] = M**2 * Ib - (m**2 * b + m * b * mf) * (mf * a * c + m * b)
    return C


def reduced_cofactors_printed(p: SloshParams, psi: float) -> FloatArray:
    """The cofactors ``N_ij`` of (7.8) / (5.68) as printed (they are right)."""
    m, mf, a, b, I, If = p.m, p.m_f, p.a, p.b, p.I, p.I_f
    c = math.cos(psi)
    J = If + mf * a**2
    Ib = I + m * b**2
    M = m + mf
    return np.array([
        [Ib * J, -m * b * J, m * b * J - Ib * mf * a * c],
        [-m * b * J, M * J - mf**2 * a**2 * c**2, (m * b + mf * a * c) * mf * a * c - J * M],
        [-Ib * mf * a * c, m * b * mf * a * c, Ib * M - m * b * (m * b + mf * a * c)],
    ])


#: The zero-dynamics results printed in Sec. 3.1 and 3.2.
SEED_ZERO_DYNAMICS: dict[str, dict[str, object]] = {
    "slosh_siso": {
        "eta": ["theta_f_dot", "psi"],
        "jacobian": None,
        "eigenvalues": None,
        "portrait": "center (Figure 3.4)",
        "conclusion": "nonminimum phase",
    },
    "slosh_mimo_full": {
        "eta": ["v_x", "psi", "psi_dot"],
        "jacobian": [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.587, -0.002417]],
        "eigenvalues": [[-0.76741, 0.0], [0.76499, 0.0], [0.0, 0.0]],
        "portrait": "saddle (Figure 3.6)",
        "conclusion": "nonminimum phase",
    },
    "slosh_mimo_reduced": {
        "eta": ["psi", "psi_dot"],
        "jacobian": [[0.0, 1.0], [-0.0, -0.0]],
        "eigenvalues": [[-1.19e-20, 2.056e-9], [-1.19e-20, -2.056e-9]],
        "portrait": "stable focus",
        "conclusion": "minimum phase",
    },
}
