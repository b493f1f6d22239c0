"""SISO spacecraft with one fuel-slosh pendulum (seed Sec. 3.1, eqs. (3.4)-(3.17)).

States ``x = (theta, theta_dot, theta_f_dot, psi)`` with ``psi = theta_f - theta`` (3.7), input
``u = F_T`` (the seed's "u = f" in (3.14) means ``u = F_T``), output ``y = theta``.

The translation of the vehicle is eliminated exactly through the system's centre of mass, which
is why the reduced mass ``mu = k m = m m_f / (m + m_f)`` appears. The equations are

    N(psi) [theta_ddot, theta_f_ddot]^T = G(x, F_T)

with ``N`` and ``G`` as printed in Sec. 3.1 (they are right). The runtime solves this 2x2 system
in closed form; the seed's printed closed forms of ``f2``, ``f3``, ``g3`` are wrong (see
:func:`closed_forms` for the correct ones and ``docs/slosh_models.md``).

Damping. The seed lists ``eps`` among the parameters but its SISO model has no damping term. By
default (``damped=False``) this model follows the seed (``eps`` ignored). With ``damped=True`` the
Rayleigh function ``R = eps (theta_f_dot - theta_dot)^2 / 2`` of Sec. 3.2 is added, giving the
generalized forces ``+eps psi_dot`` on ``theta`` and ``-eps psi_dot`` on ``theta_f``; the model then
coincides with ``slosh_mimo_full`` driven by ``(F_T, M = d F_T)``.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...engine import ControlAffinePlant, Signals
from .params import SloshParams

FloatArray = NDArray[np.float64]

__all__ = ["SloshSISO", "closed_forms"]

_DEG = math.pi / 180.0


class SloshSISO(ControlAffinePlant):
    """SISO slosh plant ``xdot = f(x) + g(x) F_T``, ``y = theta`` (model ``slosh_siso``).

    Parameters
    ----------
    params : SloshParams, optional
        Physical parameters (seed defaults).
    damped : bool
        Add the Rayleigh slosh damping ``eps`` (default False: the seed's undamped model).
    """

    states = Signals(("theta", "theta_dot", "theta_f_dot", "psi"), ("rad", "rad/s", "rad/s", "rad"))
    inputs = Signals(("F_T",), ("N",))
    outputs = Signals(("theta",), ("rad",))

    def __init__(self, params: SloshParams | None = None, *, damped: bool = False) -> None:
        if not isinstance(damped, bool):
            raise ValueError(f"damped: must be a bool, got {damped!r}")
        self.params = params if params is not None else SloshParams()
        if not isinstance(self.params, SloshParams):
            raise ValueError(f"params: expected SloshParams, got {type(self.params).__name__}")
        self.damped = damped
        p = self.params
        k = p.k
        mu = p.mu
        self._n11 = p.I + mu * p.b * p.b
        self._n22 = p.I_f + mu * p.a * p.a
        self._mab = mu * p.a * p.b
        self._gF1 = p.d + p.b * k          # theta-row gain of F_T
        self._ak = p.a * k                 # theta_f-row gain of -F_T cos psi
        self._akFL = p.a * k * p.F_L
        self._eps = p.eps if damped else 0.0

    # ------------------------------------------------------------------ structure
    def mass_matrix(self, x: FloatArray) -> FloatArray:
        """``N(psi)``, shape (2, 2) [kg m^2]."""
        c = math.cos(float(x[3]))
        n12 = -self._mab * c
        return np.array([[self._n11, n12], [n12, self._n22]])

    def generalized_forces(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """``G(x, F_T)``, shape (2,) [N m], including the damping term when ``damped``."""
        th_d, thf_d, psi = float(x[1]), float(x[2]), float(x[3])
        s, c = math.sin(psi), math.cos(psi)
        F = float(u[0])
        e = self._eps * (thf_d - th_d)
        g1 = self._gF1 * F - self._mab * thf_d * thf_d * s + e
        g2 = -self._ak * F * c - self._akFL * s + self._mab * th_d * th_d * s - e
        return np.array([g1, g2])

    # ------------------------------------------------------------------ dynamics
    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        th_d = float(x[1])
        thf_d = float(x[2])
        psi = float(x[3])
        F = float(u[0])
        s = math.sin(psi)
        c = math.cos(psi)
        mab = self._mab
        n12 = -mab * c
        n11 = self._n11
        n22 = self._n22
        e = self._eps * (thf_d - th_d)
        g1 = self._gF1 * F - mab * thf_d * thf_d * s + e
        g2 = -self._ak * F * c - self._akFL * s + mab * th_d * th_d * s - e
        inv = 1.0 / (n11 * n22 - n12 * n12)
        return np.array([
            th_d,
            (n22 * g1 - n12 * g2) * inv,
            (n11 * g2 - n12 * g1) * inv,
            thf_d - th_d,
        ])

    def f(self, t: float, x: FloatArray) -> FloatArray:
        return self.rhs(t, x, _ZERO1)

    def g(self, t: float, x: FloatArray) -> FloatArray:
        c = math.cos(float(x[3]))
        n12 = -self._mab * c
        inv = 1.0 / (self._n11 * self._n22 - n12 * n12)
        b1 = self._gF1
        b2 = -self._ak * c
        return np.array([[0.0], [(self._n22 * b1 - n12 * b2) * inv], [(self._n11 * b2 - n12 * b1) * inv], [0.0]])

    def output(self, x: FloatArray) -> FloatArray:
        return np.array([x[0]])

    def default_x0(self) -> FloatArray:
        """Sec. 5.1's initial state: theta = 2 deg, theta_dot = 0.037 deg/s, theta_f_dot = 0, psi = 5 deg."""
        return np.array([2.0 * _DEG, 0.037 * _DEG, 0.0, 5.0 * _DEG])

    # ------------------------------------------------------------------ invariants
    def kinetic_energy(self, x: FloatArray) -> float:
        """Kinetic energy of the motion relative to the system's centre of mass [J]."""
        q = np.array([x[1], x[2]])
        return float(0.5 * q @ self.mass_matrix(x) @ q)

    def angular_momentum(self, x: FloatArray) -> float:
        """Angular momentum about the system's centre of mass [kg m^2/s] (conserved if ``F_L = F_T = 0``).

        It is ``dT/dtheta_dot + dT/dtheta_f_dot`` (rotating both angles together is a symmetry).
        """
        q = np.array([x[1], x[2]])
        return float(np.sum(self.mass_matrix(x) @ q))

    def power(self, x: FloatArray, u: FloatArray) -> float:
        """``dT/dt``: power of ``F_L`` and ``F_T`` in the relative motion minus the dissipation [W]."""
        th_d, thf_d, psi = float(x[1]), float(x[2]), float(x[3])
        s, c = math.sin(psi), math.cos(psi)
        F = float(u[0])
        q_th = self._gF1 * F
        q_thf = -self._ak * F * c - self._akFL * s
        return q_th * th_d + q_thf * thf_d - self._eps * (thf_d - th_d) ** 2


_ZERO1 = np.zeros(1)


def closed_forms(params: SloshParams, x: FloatArray) -> dict[str, float]:
    """Correct closed forms of ``f2, f3, g2, g3`` of (3.14) (undamped, as in the seed).

    With ``mu = m k``, ``k = m_f / (m + m_f)`` and
    ``1 / C = I I_f + I mu a^2 + mu b^2 I_f + (mu a b)^2 sin^2 psi`` (as printed):

    - ``f2 = C [(mu a b)^2 th_d^2 s c - (I_f + mu a^2) mu a b thf_d^2 s - mu a^2 b k F_L s c]``
    - ``f3 = C [(I + mu b^2) mu a b th_d^2 s - (mu a b)^2 thf_d^2 s c - (I + mu b^2) a k F_L s]``
    - ``g2 = C [(I_f + mu a^2)(d + b k) - mu a^2 b k c^2]`` (as printed)
    - ``g3 = C [mu a b (d + b k) - (I + mu b^2) a k] c``

    Returns
    -------
    dict with keys ``C, f2, f3, g2, g3`` (units 1/(kg^2 m^4), rad/s^2, rad/s^2, rad/(N s^2) x2).
    """
    p = params
    k, mu = p.k, p.mu
    th_d, thf_d, psi = float(x[1]), float(x[2]), float(x[3])
    s, c = math.sin(psi), math.cos(psi)
    mab = mu * p.a * p.b
    Ib = p.I + mu * p.b**2
    Jf = p.I_f + mu * p.a**2
    C = 1.0 / (p.I * p.I_f + p.I * mu * p.a**2 + mu * p.b**2 * p.I_f + mab**2 * s * s)
    return {
        "C": C,
        "f2": C * (mab**2 * th_d**2 * s * c - Jf * mab * thf_d**2 * s - mu * p.a**2 * p.b * k * p.F_L * s * c),
        "f3": C * (Ib * mab * th_d**2 * s - mab**2 * thf_d**2 * s * c - Ib * p.a * k * p.F_L * s),
        "g2": C * (Jf * (p.d + p.b * k) - mu * p.a**2 * p.b * k * c * c),
        "g3": C * (mab * (p.d + p.b * k) - Ib * p.a * k) * c,
    }
