"""Body-frame (Lagrange-Euler) fuel-slosh models: seed Sec. 3.2, 3.3 and 5.2.

One core, :class:`SloshBodyModel`, implements the Lagrange-Euler equations (3.20)-(3.22) for the
kinetic energy (3.42) (which is (3.18) when there is one mode, ``m_0 = 0`` and ``h_1 = 0``) with
the Rayleigh function ``R = sum eps_i psi_dot_i^2 / 2``. With the quasi-velocities
``nu = (v_x, v_z, theta_dot, psi_dot_1 .. psi_dot_N)`` and ``T = nu^T Mbb(psi) nu / 2`` they read

    d/dt (Mbb nu) + c(nu) - (0, 0, 0, dT/dpsi_i - eps_i psi_dot_i) = tau,

    c = (theta_dot p_z, -theta_dot p_x, v_z p_x - v_x p_z, 0, ..),   p = (Mbb nu)[0:2],

    tau = (F_L, F_T + F_L delta, M + b F_T + F_L l delta, 0, ..)

(body frame ``x`` forward, ``z`` transverse; ``omega = (0, theta_dot, 0)``; the gimbal uses the
seed's small-angle form ``cos delta ~ 1``, ``sin delta ~ delta``, which keeps the model control
affine). Because ``dT/dt = tau . nu - sum eps_i psi_dot_i^2`` exactly (the gyroscopic vector ``c``
does no work), energy checks are available (:meth:`SloshBodyModel.power`).

Differences from the printed equations, all derived and tested (``docs/slosh_models.md``):

- the pitch equation (3.26) / (3.33) / (5.57) / (5.65) and row 3 of ``G_x`` miss ``-eps psi_dot``:
  the body's pitch equation is ``M + F_T b = (I + m b^2) theta_ddot + m b a_z - eps psi_dot``,
  i.e. the fuel's damping torque acts back on the body (as (3.47) has it);
- in (3.44)-(3.47), ``m_bar b_bar = m b + m_0 h_0 - sum m_i h_i`` and ``m_f = m_0 + sum m_i``.

The reduced order models (3.30)-(3.33), (5.62)-(5.65) drop the axial equation: the axial
acceleration of the tank centre is set to ``a_x = v_x_dot + theta_dot v_z = F_L / (m + m_f)``, and
``v_x(t)`` becomes an exogenous input (a parameter of the model).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from spline_msgs_py.validate import finite_number

from ...engine import ControlAffinePlant, Signals
from .params import MultiMassParams, SloshMode, SloshParams, default_modes

FloatArray = NDArray[np.float64]

__all__ = [
    "SloshBodyModel",
    "SloshMIMOFull",
    "SloshMIMOReduced",
    "SloshGimbal",
    "SloshMultiMass",
    "DEFAULT_GIMBAL_P",
]

_DEG = math.pi / 180.0

#: Default distance ``p`` of the gimbal aft of the vehicle's centre of mass [m]: the seed gives
#: none; we put the nozzle at the station of the SISO model's transverse jets, ``p = d``.
DEFAULT_GIMBAL_P = 1.25


def _vx_function(v_x: float | Callable[[float], float] | None, v_x0: float, a_x: float) -> Callable[[float], float]:
    if v_x is None:
        if not math.isfinite(v_x0):
            raise ValueError(f"v_x0: must be finite, got {v_x0!r}")
        return lambda t: v_x0 + a_x * t
    if callable(v_x):
        return v_x
    if isinstance(v_x, bool) or not isinstance(v_x, (int, float)) or not math.isfinite(float(v_x)):
        raise ValueError(f"v_x: must be None, a finite number or a callable of t, got {v_x!r}")
    c = float(v_x)
    return lambda t: c


class SloshBodyModel(ControlAffinePlant):
    """Generic body-frame slosh plant; use the named subclasses or :func:`make_model`.

    Parameters
    ----------
    params : SloshParams, optional
        Vehicle parameters; with ``modes=None`` its ``m_f, a, I_f, eps`` define the single mode.
    modes : sequence of SloshMode, optional
        Pendulum modes (default: one mode from ``params``).
    m0, h0, I0 : float
        Fixed fuel mass [kg], its position aft of the origin [m], its inertia [kg m^2].
    order : {"full", "reduced"}
        ``"full"``: states ``v_x, v_z, theta, theta_dot, psi.., psi_dot..``;
        ``"reduced"``: ``v_x`` is exogenous, states ``v_z, theta, theta_dot, psi.., psi_dot..``.
    gimbal : bool
        Add the gimbal deflection ``delta`` [rad] as the first input.
    p : float
        Gimbal position aft of the vehicle's centre of mass [m]; ``l = b + p``.
    v_x : float or callable or None
        Reduced order only: exogenous axial velocity [m/s]. ``None``: ``v_x0 + (F_L / m_tot) t``;
        a number: constant; a callable: ``v_x(t)``.
    v_x0 : float
        Initial axial velocity of the default ramp [m/s].
    outputs : sequence of str, optional
        Output state names (default ``("v_z", "theta")``, plus ``psi`` / ``psi_1`` with the gimbal).
    """

    def __init__(
        self,
        params: SloshParams | None = None,
        *,
        modes: Sequence[SloshMode] | None = None,
        m0: float = 0.0,
        h0: float = 0.0,
        I0: float = 0.0,
        order: str = "full",
        gimbal: bool = False,
        p: float = DEFAULT_GIMBAL_P,
        v_x: float | Callable[[float], float] | None = None,
        v_x0: float = 0.0,
        outputs: Sequence[str] | None = None,
    ) -> None:
        self.params = params if params is not None else SloshParams()
        if not isinstance(self.params, SloshParams):
            raise ValueError(f"params: expected SloshParams, got {type(self.params).__name__}")
        par = self.params
        single = modes is None
        if single:
            modes = (SloshMode(m=par.m_f, l=par.a, I=par.I_f, h=0.0, eps=par.eps),)
        self.mm = MultiMassParams(modes=tuple(modes), m0=m0, h0=h0, I0=I0)
        if order not in ("full", "reduced"):
            raise ValueError(f"order: must be 'full' or 'reduced', got {order!r}")
        if not isinstance(gimbal, bool):
            raise ValueError(f"gimbal: must be a bool, got {gimbal!r}")
        self.p = finite_number("p", p)
        self.order = order
        self.gimbal = gimbal
        self.l = par.b + self.p
        n = self.mm.n_modes
        self.n_modes = n
        self.m_tot = par.m + self.mm.m_fuel
        self.a_x = par.F_L / self.m_tot
        self.v_x_of_t = _vx_function(v_x, v_x0, self.a_x) if order == "reduced" else None

        # ----- signals
        sfx = [""] if single else [f"_{i + 1}" for i in range(n)]
        slosh_names: list[str] = []
        slosh_units: list[str] = []
        for s in sfx:
            slosh_names += [f"psi{s}", f"psi_dot{s}"]
            slosh_units += ["rad", "rad/s"]
        base_names = ["v_x", "v_z", "theta", "theta_dot"] if order == "full" else ["v_z", "theta", "theta_dot"]
        base_units = ["m/s", "m/s", "rad", "rad/s"] if order == "full" else ["m/s", "rad", "rad/s"]
        self.states = Signals(tuple(base_names + slosh_names), tuple(base_units + slosh_units))
        in_names = (["delta"] if gimbal else []) + ["F_T", "M"]
        in_units = (["rad"] if gimbal else []) + ["N", "N*m"]
        self.inputs = Signals(tuple(in_names), tuple(in_units))
        if outputs is None:
            outputs = ("v_z", "theta") + ((f"psi{sfx[0]}",) if gimbal else ())
        out_idx = [self.states.index(o) for o in outputs]
        self.outputs = Signals(tuple(outputs), tuple(self.states.units[i] for i in out_idx))
        self._out_idx = np.array(out_idx, dtype=int)

        # ----- index maps into the state vector
        off = 1 if order == "full" else 0
        self._i_vz = off
        self._i_th = off + 1
        self._i_thd = off + 2
        self._i_psi = [off + 3 + 2 * i for i in range(n)]
        self._i_psid = [off + 4 + 2 * i for i in range(n)]
        acc_rows = ([0] if order == "full" else []) + [self._i_vz, self._i_thd] + self._i_psid
        self._acc_rows = np.array(acc_rows, dtype=int)

        # ----- constants
        md = self.mm.modes
        self._hi = [x.h for x in md]
        self._ei = [x.eps for x in md]
        self._ml = [x.m * x.l for x in md]
        self._Ji = [x.m * x.l * x.l + x.I for x in md]
        self._mb0 = self.mm.mb_bar(par)      # m b + m0 h0 - sum m_i h_i
        self._M22_0 = (par.I + self.mm.I0 + par.m * par.b**2 + self.mm.m0 * self.mm.h0**2
                       + sum(x.m * (x.l**2 + x.h**2) + x.I for x in md))
        # generalized-force input matrix in nu coordinates (n_nu, n_inputs)
        nnu = 3 + n
        B = np.zeros((nnu, len(self.inputs)))
        j = 0
        if gimbal:
            B[1, j] = par.F_L
            B[2, j] = par.F_L * self.l
            j += 1
        B[1, j] = 1.0
        B[2, j] = par.b
        B[2, j + 1] = 1.0
        self._Btau_full = B
        self._Bz = B[1].tolist()
        self._Bth = B[2].tolist()
        self._F_L = par.F_L
        self._b = par.b

    # ------------------------------------------------------------------ core
    # The mass matrix has the block structure [[A, B], [B^T, diag(J_i)]]: the modes couple only to
    # the body (base) velocities, never to each other. The solve therefore eliminates the modes
    # (Schur complement S = A - sum B_i B_i^T / J_i, SPD) and inverts a 3x3 (full) or 2x2
    # (reduced) matrix in closed form: no LAPACK call, O(N) work.
    def _unpack(self, t: float, x: FloatArray) -> tuple[float, float, float, list[float], list[float]]:
        xl = x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]
        vx = xl[0] if self.order == "full" else float(self.v_x_of_t(t))  # type: ignore[misc]
        return (vx, xl[self._i_vz], xl[self._i_thd],
                [xl[i] for i in self._i_psi], [xl[i] for i in self._i_psid])

    def _blocks(
        self, vx: float, vz: float, thd: float, psi: list[float], psid: list[float]
    ) -> tuple[list[list[float]], list[list[float]], list[float], list[float]]:
        """Full-order blocks: base mass ``A`` (3x3), couplings ``B_i`` (3,), base drift (3,), mode drifts (N,).

        The drift is ``tau0 - Mbb_dot nu - c + (0, 0, 0, dT/dpsi_i - eps_i psi_dot_i)``.
        """
        mt = self.m_tot
        m02 = 0.0
        m12 = self._mb0
        m22 = self._M22_0
        px = mt * vx
        pz = mt * vz + self._mb0 * thd
        r0 = r1 = r2 = 0.0          # Mbb_dot nu, base rows
        Bc: list[list[float]] = []
        dpsi: list[float] = []
        sin, cos = math.sin, math.cos
        for i in range(self.n_modes):
            s = sin(psi[i])
            c = cos(psi[i])
            ml = self._ml[i]
            h = self._hi[i]
            w = psid[i]
            om = thd + w
            mls = ml * s
            mlc = ml * c
            m02 += mls
            m12 += mlc
            m22 -= 2.0 * ml * h * c
            Bc.append([mls, mlc, self._Ji[i] - ml * h * c])
            px += mls * om
            pz += mlc * om
            q = c * vx - s * vz
            r0 += w * mlc * om
            r1 -= w * mls * om
            r2 += w * ml * (q + h * s * (thd + om))
            # -(Mdot nu)_psi + dT/dpsi - eps psi_dot, with dT/dpsi = ml om (q + h s thd)
            dpsi.append(ml * thd * (q + h * s * thd) - self._ei[i] * w)
        A = [[mt, 0.0, m02], [0.0, mt, m12], [m02, m12, m22]]
        db = [self._F_L - r0 - thd * pz, -r1 + thd * px, -r2 - (vz * px - vx * pz)]
        return A, Bc, db, dpsi

    def _reduced_blocks(
        self, t: float, x: FloatArray
    ) -> tuple[list[list[float]], list[list[float]], list[float], list[float]]:
        """Blocks in the model's own unknowns (full: ``v_x, v_z, theta``; reduced: ``v_z, theta``)."""
        vx, vz, thd, psi, psid = self._unpack(t, x)
        A, Bc, db, dpsi = self._blocks(vx, vz, thd, psi, psid)
        if self.order == "full":
            return A, Bc, db, dpsi
        vxd = self.a_x - thd * vz     # (3.30): v_x_dot + theta_dot v_z = F_L / m_tot
        A2 = [A[1][1:], A[2][1:]]
        db2 = [db[1] - A[1][0] * vxd, db[2] - A[2][0] * vxd]
        dpsi2 = [dpsi[i] - Bc[i][0] * vxd for i in range(self.n_modes)]
        Bc2 = [b[1:] for b in Bc]
        return A2, Bc2, db2, dpsi2

    def _schur(self, A: list[list[float]], Bc: list[list[float]]) -> list[list[float]]:
        """Inverse of the Schur complement ``S = A - sum B_i B_i^T / J_i`` (closed form, symmetric)."""
        if len(A) == 2:
            s00, s01, s11 = A[0][0], A[0][1], A[1][1]
            for (b0, b1), J in zip(Bc, self._Ji):
                s00 -= b0 * b0 / J
                s01 -= b0 * b1 / J
                s11 -= b1 * b1 / J
            inv = 1.0 / (s00 * s11 - s01 * s01)
            return [[s11 * inv, -s01 * inv], [-s01 * inv, s00 * inv]]
        a, b_, c = A[0]
        e, f = A[1][1], A[1][2]
        i = A[2][2]
        for (b0, b1, b2), J in zip(Bc, self._Ji):
            a -= b0 * b0 / J
            b_ -= b0 * b1 / J
            c -= b0 * b2 / J
            e -= b1 * b1 / J
            f -= b1 * b2 / J
            i -= b2 * b2 / J
        c00 = e * i - f * f
        c01 = c * f - b_ * i
        c02 = b_ * f - c * e
        inv = 1.0 / (a * c00 + b_ * c01 + c * c02)
        c11 = (a * i - c * c) * inv
        c12 = (b_ * c - a * f) * inv
        c22 = (a * e - b_ * b_) * inv
        c00 *= inv
        c01 *= inv
        c02 *= inv
        return [[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]]

    def _solve(
        self, Sinv: list[list[float]], Bc: list[list[float]], rb: list[float], rpsi: list[float]
    ) -> tuple[list[float], list[float]]:
        """Solve ``[[A, B], [B^T, diag J]] (y, z) = (rb, rpsi)`` given ``S^-1``."""
        if len(rb) == 2:
            r0, r1 = rb
            for (b0, b1), r, J in zip(Bc, rpsi, self._Ji):
                rj = r / J
                r0 -= b0 * rj
                r1 -= b1 * rj
            (s00, s01), (_, s11) = Sinv
            y0 = s00 * r0 + s01 * r1
            y1 = s01 * r0 + s11 * r1
            return [y0, y1], [(r - b0 * y0 - b1 * y1) / J for (b0, b1), r, J in zip(Bc, rpsi, self._Ji)]
        r0, r1, r2 = rb
        for (b0, b1, b2), r, J in zip(Bc, rpsi, self._Ji):
            rj = r / J
            r0 -= b0 * rj
            r1 -= b1 * rj
            r2 -= b2 * rj
        (s00, s01, s02), (_, s11, s12), (_, _, s22) = Sinv
        y0 = s00 * r0 + s01 * r1 + s02 * r2
        y1 = s01 * r0 + s11 * r1 + s12 * r2
        y2 = s02 * r0 + s12 * r1 + s22 * r2
        return ([y0, y1, y2],
                [(r - b0 * y0 - b1 * y1 - b2 * y2) / J for (b0, b1, b2), r, J in zip(Bc, rpsi, self._Ji)])

    def _tau_base(self, u: FloatArray) -> tuple[float, float]:
        """Input generalized forces on the ``v_z`` and ``theta`` rows."""
        ul = u.tolist() if isinstance(u, np.ndarray) else [float(v) for v in u]
        if self.gimbal:
            dl, FT, M = ul
            FLd = self._F_L * dl
            return FT + FLd, M + self._b * FT + self.l * FLd
        FT, M = ul
        return FT, M + self._b * FT

    def _derivative(self, x: FloatArray, y: list[float], z: list[float]) -> FloatArray:
        xl = x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]
        if self.order == "full":
            out = [y[0], y[1], xl[3], y[2]]
        else:
            out = [y[0], xl[2], y[1]]
        for i in range(self.n_modes):
            out.append(xl[self._i_psid[i]])
            out.append(z[i])
        return np.array(out)

    # ------------------------------------------------------------------ plant interface
    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        A, Bc, db, dpsi = self._reduced_blocks(t, x)
        tz, tth = self._tau_base(u)
        db[-2] += tz
        db[-1] += tth
        y, z = self._solve(self._schur(A, Bc), Bc, db, dpsi)
        return self._derivative(x, y, z)

    def f(self, t: float, x: FloatArray) -> FloatArray:
        A, Bc, db, dpsi = self._reduced_blocks(t, x)
        y, z = self._solve(self._schur(A, Bc), Bc, db, dpsi)
        return self._derivative(x, y, z)

    def g(self, t: float, x: FloatArray) -> FloatArray:
        A, Bc, _, _ = self._reduced_blocks(t, x)
        Sinv = self._schur(A, Bc)
        k = len(A)
        zeros_psi = [0.0] * self.n_modes
        G = np.zeros((self.n_states, len(self.inputs)))
        for j in range(len(self.inputs)):
            rb = [0.0] * k
            rb[-2] = self._Bz[j]
            rb[-1] = self._Bth[j]
            y, z = self._solve(Sinv, Bc, rb, zeros_psi)
            G[self._acc_rows, j] = y + z
        return G

    def output(self, x: FloatArray) -> FloatArray:
        return np.asarray(x)[self._out_idx]

    def default_x0(self) -> FloatArray:
        """Sec. 5.1's initial attitude and slosh: theta = 2 deg, theta_dot = 0.037 deg/s, psi(_1) = 5 deg,
        psi_dot_i = -theta_dot (fuel not rotating inertially, as theta_f_dot = 0 there), velocities 0."""
        x = np.zeros(self.n_states)
        x[self._i_th] = 2.0 * _DEG
        x[self._i_thd] = 0.037 * _DEG
        x[self._i_psi[0]] = 5.0 * _DEG
        for i in self._i_psid:
            x[i] = -0.037 * _DEG
        return x

    # ------------------------------------------------------------------ structure and invariants
    def v_x(self, t: float, x: FloatArray) -> float:
        """Axial velocity of the tank centre [m/s]: the state (full) or the exogenous ``v_x(t)`` (reduced)."""
        return self._unpack(t, x)[0]

    def quasi_velocities(self, t: float, x: FloatArray) -> FloatArray:
        """``nu = (v_x, v_z, theta_dot, psi_dot_1..N)``, shape (3 + N,)."""
        vx, vz, thd, _, psid = self._unpack(t, x)
        return np.array([vx, vz, thd] + psid)

    def mass_matrix(self, t: float, x: FloatArray) -> FloatArray:
        """Full-order ``Mbb(psi)`` of ``T = nu^T Mbb nu / 2``, shape (3 + N, 3 + N)."""
        A, Bc, _, _ = self._blocks(*self._unpack(t, x))
        n = self.n_modes
        M = np.zeros((3 + n, 3 + n))
        M[:3, :3] = A
        for i in range(n):
            M[:3, 3 + i] = Bc[i]
            M[3 + i, :3] = Bc[i]
            M[3 + i, 3 + i] = self._Ji[i]
        return M

    def kinetic_energy(self, t: float, x: FloatArray) -> float:
        """``T = nu^T Mbb nu / 2`` [J] (for the reduced order model, with the exogenous ``v_x(t)``)."""
        nu = self.quasi_velocities(t, x)
        return float(0.5 * nu @ self.mass_matrix(t, x) @ nu)

    def momentum(self, t: float, x: FloatArray) -> FloatArray:
        """Body-frame linear momentum ``(p_x, p_z)`` [kg m/s]; ``|p|`` is conserved without forces."""
        nu = self.quasi_velocities(t, x)
        return (self.mass_matrix(t, x) @ nu)[:2]

    def generalized_input_forces(self, u: FloatArray) -> FloatArray:
        """``tau`` in ``nu`` coordinates, shape (3 + N,): ``(F_L, F_T + F_L delta, M + b F_T + F_L l delta, 0..)``."""
        tau = self._Btau_full @ np.asarray(u, dtype=float)
        tau[0] += self.params.F_L
        return tau

    def power(self, t: float, x: FloatArray, u: FloatArray) -> float:
        """``dT/dt = tau . nu - sum eps_i psi_dot_i^2`` [W] (exact for the full order model)."""
        nu = self.quasi_velocities(t, x)
        diss = sum(e * w * w for e, w in zip(self._ei, nu[3:]))
        return float(self.generalized_input_forces(u) @ nu - diss)


# ---------------------------------------------------------------------- named models
class SloshMIMOFull(SloshBodyModel):
    """``slosh_mimo_full`` (Sec. 3.2, (3.23)-(3.29)): 6 states, inputs ``(F_T, M)``, outputs ``(v_z, theta)``."""

    def __init__(self, params: SloshParams | None = None) -> None:
        super().__init__(params, order="full", gimbal=False)


class SloshMIMOReduced(SloshBodyModel):
    """``slosh_mimo_reduced`` ((3.30)-(3.36)): 5 states, ``v_x(t)`` exogenous, inputs ``(F_T, M)``."""

    def __init__(
        self,
        params: SloshParams | None = None,
        *,
        v_x: float | Callable[[float], float] | None = None,
        v_x0: float = 0.0,
    ) -> None:
        super().__init__(params, order="reduced", gimbal=False, v_x=v_x, v_x0=v_x0)


class SloshGimbal(SloshBodyModel):
    """``slosh_gimbal`` (Sec. 5.2): inputs ``(delta, F_T, M)``, outputs ``(v_z, theta, psi)``.

    ``order="reduced"`` (default) is (5.62)-(5.69), the model the seed's MIMO controller uses;
    ``order="full"`` is (5.54)-(5.60). ``p`` places the nozzle ``l = b + p`` aft of the pivot.
    """

    def __init__(
        self,
        params: SloshParams | None = None,
        *,
        p: float = DEFAULT_GIMBAL_P,
        order: str = "reduced",
        v_x: float | Callable[[float], float] | None = None,
        v_x0: float = 0.0,
    ) -> None:
        super().__init__(params, order=order, gimbal=True, p=p, v_x=v_x, v_x0=v_x0)


class SloshMultiMass(SloshBodyModel):
    """``slosh_multimass`` (Sec. 3.3, (3.42)-(3.47)): ``N`` pendulum modes plus the gimbal.

    Parameters
    ----------
    n_modes : int
        ``N``, used when ``modes`` is None (then :func:`default_modes` chooses them).
    modes : sequence of SloshMode, optional
        Explicit mode parameters.
    m0, h0, I0 : float
        Fixed fuel mass, position, inertia (default 0: all fuel sloshes, as in the single model).
    """

    def __init__(
        self,
        params: SloshParams | None = None,
        *,
        n_modes: int = 3,
        modes: Sequence[SloshMode] | None = None,
        m0: float = 0.0,
        h0: float = 0.0,
        I0: float = 0.0,
        p: float = DEFAULT_GIMBAL_P,
        order: str = "full",
        v_x: float | Callable[[float], float] | None = None,
        v_x0: float = 0.0,
    ) -> None:
        params = params if params is not None else SloshParams()
        if modes is None:
            modes = default_modes(params, n_modes)
        # name the modes psi_1..psi_N even when N = 1
        super().__init__(params, modes=tuple(modes), m0=m0, h0=h0, I0=I0, order=order,
                         gimbal=True, p=p, v_x=v_x, v_x0=v_x0)
