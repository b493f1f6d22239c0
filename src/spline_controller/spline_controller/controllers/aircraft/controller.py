"""Adaptive inverse compensation of synthetic-jet actuator nonlinearities (Chapter 6).

Plant (6.21)/(6.48): ``xdot = A x + B u`` with ``x = (alpha, q, beta, p, r)`` [rad, rad/s] and
deflections ``u = (delta_e, delta_a, delta_r)`` [deg]. On a *jet channel* ``i`` the plant input
is the jet drive ``v_i`` [V^2] and the airframe receives ``u_i = f(v_i, alpha) - u_trim``
(``u_trim``: the jet's absolute deflection at trim). ``f`` is unknown to the controller; its
envelope (:class:`~.envelope.JetEnvelope`) is known actuator data.

Control law, in the project's conventions (``e = x - x_m``, ``theta_tilde = theta_hat - theta*``;
derivation in ``docs/aircraft_control.md``)::

    x_m, xdot_m : the reference (6.24), sampled (ZOH-matched), rows of r (reference order 1)
    r_vec     = B^+ (xdot_m - A_m x_m)      (exact: xdot_m = A_m x_m + B r_vec, B full column rank)
    u_d       = -K x + r_vec(t) + v_eta                                   (6.22)/(6.50)
    v_i       = clip(NI_hat_i(sat_i(u_d_i + u_trim), alpha), v_min, v_max)  (6.8)
    s_i       = c e^T P B_i        P solves (6.33); c = error_scale (180/pi: e in deg)
    theta_N  += dt Gamma_N s_i (theta_s^T B_s) dB_N/dv                    (6.29), sign derived
    theta_s  += -dt Gamma_s s_i kappa_i B_s,
                kappa_i = max(theta_N^T dB_N/dv, kappa_min)               (6.30), sign derived
    beta     += dt Gamma_beta |s_i| Omega_i,
                Omega_i = [1, |theta_N|, |theta_s|, |theta_s|^2]          (6.31)
    v_eta_i   = -eps_i s_i / (rho + |s_i|),  eps_i = max(eps, beta^T Omega) (6.47)

Every law is one explicit Euler step over ``dt`` (all increments from the estimates of the same
sample) followed by the box projection (6.34)-(6.36) (component-wise clipping).

Saturation rule: a demand outside the reachable range ``[u_min(alpha), u_max(alpha)]`` is
saturated to the nearest end before the inverse; the laws of that channel are frozen while the
demand is saturated *and* the inverse already asks for the drive limit on that side
(``v_raw >= v_max`` above, ``v_raw <= v_min`` below), where further adaptation could only wind up.
The command is clipped to ``[v_min, v_max]``. No command is ever NaN or inf: every input to the
approximators is sanitised first (NaN takes the lower bound, as in
:mod:`spline_plant.models.aircraft.synthetic_jet`), and every estimate lives in a finite box.

B-spline convention: the seed's order ``k`` (degree ``k - 1``); ``k = 4`` is cubic.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spline_msgs_py.validate import finite_fields

from ..base import ControllerBase, Tunable
from .compensator import JetInverseCompensator

FloatArray = NDArray[np.float64]

__all__ = ["STATE_NAMES", "INPUT_NAMES", "DEG_PER_RAD", "AircraftControlParams", "AircraftJetController"]

STATE_NAMES: tuple[str, ...] = ("alpha", "q", "beta", "p", "r")
INPUT_NAMES: tuple[str, ...] = ("delta_e", "delta_a", "delta_r")
DEG_PER_RAD = 180.0 / math.pi

Compensation = Literal["adaptive", "exact", "none"]


@dataclasses.dataclass(frozen=True)
class AircraftControlParams:
    """Configuration of :class:`AircraftJetController`.

    Parameters
    ----------
    A : array_like, shape (5, 5)
    B : array_like, shape (5, 3)
        Plant matrices (6.48).
    K : array_like, shape (3, 5)
        State-feedback gain (LQR of Sec 6.3.2).
    P : array_like, shape (5, 5)
        Solution of (6.33), ``P A_m + A_m^T P = -Q`` (symmetric positive definite).
    jet_channels : sequence of int
        Inputs implemented by synthetic jets (the plant input is ``v`` [V^2] there).
    compensation : {"adaptive", "exact", "none"}
        ``"adaptive"``: the spline inverse of Ch 6. ``"exact"``: the true inverse (an oracle
        baseline; needs ``exact_inverse``). ``"none"``: the jet is driven with ``v = u_d``
        (Figs 6.2, 6.4).
    adapt : bool
        Run the laws (``False``: the ``*_frozen`` twins keep the initial estimates).
    v_eta : bool
        Add the robustifying term (6.47) on the compensated jet channels.
    epsilon, rho : float
        ``eps`` (floor of ``eps_i(t)``) [deg] and ``rho`` of (6.47) (in the unit of ``s``).
    error_scale : float
        ``s_i = error_scale * e^T P B_i`` (laws and ``v_eta``): 180/pi expresses a rad-based
        state error in degrees, the unit the seed's numbers are for (see docs); 1 keeps the
        plant's unit.
    alpha_trim_deg, alpha_scale : float
        ``alpha_deg = alpha_trim_deg + alpha_scale * x[0]``: the jets' angle of attack [deg].
    u_trim : float
        Jet deflection at trim [deg]: the absolute demand is ``u_d_i + u_trim``.
    """

    A: FloatArray
    B: FloatArray
    K: FloatArray
    P: FloatArray
    jet_channels: tuple[int, ...] = ()
    compensation: Compensation = "adaptive"
    adapt: bool = True
    v_eta: bool = True
    epsilon: float = 20.0
    rho: float = 0.00017
    error_scale: float = 1.0
    alpha_trim_deg: float = 5.0
    alpha_scale: float = DEG_PER_RAD
    u_trim: float = 0.0

    def __post_init__(self) -> None:
        def mat(name: str, shape: tuple[int, ...]) -> FloatArray:
            try:
                a = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: not a numeric array") from None
            if a.shape != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: not finite")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
            return a

        mat("A", (5, 5))
        if np.linalg.matrix_rank(mat("B", (5, 3))) < 3:
            raise ValueError("B: must have full column rank 3 (r_vec is recovered from the reference model)")
        mat("K", (3, 5))
        P = mat("P", (5, 5))
        if not np.allclose(P, P.T, atol=1e-10) or np.linalg.eigvalsh(0.5 * (P + P.T)).min() <= 0:
            raise ValueError("P: must be symmetric positive definite")
        try:
            chans = tuple(int(c) for c in self.jet_channels)
        except (TypeError, ValueError):
            raise ValueError(f"jet_channels: expected indices 0..2, got {self.jet_channels!r}") from None
        if any(c not in (0, 1, 2) for c in chans) or len(set(chans)) != len(chans):
            raise ValueError(f"jet_channels: expected distinct indices 0..2, got {self.jet_channels!r}")
        object.__setattr__(self, "jet_channels", tuple(sorted(chans)))
        if self.compensation not in ("adaptive", "exact", "none"):
            raise ValueError(f"compensation: must be adaptive, exact or none, got {self.compensation!r}")
        for name in ("adapt", "v_eta"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: expected true or false, got {getattr(self, name)!r}")
        finite_fields(self, ("epsilon", "rho", "alpha_trim_deg", "alpha_scale", "u_trim", "error_scale"))
        if self.error_scale <= 0:
            raise ValueError(f"error_scale: must be > 0, got {self.error_scale}")
        if self.epsilon < 0:
            raise ValueError(f"epsilon: must be >= 0, got {self.epsilon}")
        if self.rho <= 0:
            raise ValueError(f"rho: must be > 0, got {self.rho}")


class AircraftJetController(ControllerBase):
    """State feedback (6.50) with (adaptive) inverse compensation of the synthetic-jet channels.

    Parameters
    ----------
    params : AircraftControlParams
    compensators : mapping of int to JetInverseCompensator, optional
        One per jet channel; required for (and only used with) ``compensation="adaptive"``.
    exact_inverse : callable, optional
        ``exact_inverse(u_demand, alpha_deg) -> (v, flags)`` (``SyntheticJet.inverse_scalar``)
        for ``compensation="exact"``; flags bits 4/8 mark a saturated demand.

    Notes
    -----
    ``update(t, dt, x, r)``: ``x`` shape (5,) in the plant's state convention, ``r`` shape
    (5, order + 1) with ``order >= 1``: row ``i`` is ``[x_m_i(t), xdot_m_i(t), ...]``, the
    reference model (6.24) at the sample (``reference.type: aircraft_reference_model``,
    :class:`spline_controller.references.ReferenceModel`). The controller keeps no reference
    state of its own; ``r_vec = B^+ (xdot_m - A_m x_m)`` with ``A_m = A - B K``. The command
    has shape (3,): ``v_i`` [V^2] on jet channels (in ``[v_min, v_max]`` when compensated),
    ``u_i`` [deg] elsewhere.

    Tunable gains (:meth:`~..base.ControllerBase.set_tunable`): with ``v_eta`` on compensated
    channels, ``epsilon`` (``>= 0``) and ``rho`` (``> 0``) of (6.47); with adaptive compensation
    and ``adapt``, per jet channel ``<input>.gamma_N`` and ``<input>.gamma_s`` (``Gamma_1``,
    ``Gamma_2`` of (6.29)/(6.30), ``>= 0``; 0 freezes that estimate).
    """

    def __init__(self, params: AircraftControlParams,
                 compensators: Mapping[int, JetInverseCompensator] | None = None,
                 exact_inverse: Callable[[float, float], tuple[float, int]] | None = None) -> None:
        if not isinstance(params, AircraftControlParams):
            raise ValueError(f"params: expected AircraftControlParams, got {type(params).__name__}")
        self.params = p = params
        self.jet_channels = p.jet_channels
        comps = dict(compensators or {})
        if p.compensation == "adaptive":
            if sorted(comps) != list(p.jet_channels):
                raise ValueError(f"compensators: need one per jet channel {p.jet_channels}, got {sorted(comps)}")
            for i, c in comps.items():
                if not isinstance(c, JetInverseCompensator):
                    raise ValueError(f"compensators[{i}]: expected JetInverseCompensator, got {type(c).__name__}")
        elif comps:
            raise ValueError(f"compensators: only used with compensation='adaptive' (got {p.compensation!r})")
        if p.compensation == "exact" and p.jet_channels and exact_inverse is None:
            raise ValueError("exact_inverse: required for compensation='exact'")
        self.compensators = comps
        self.exact_inverse = exact_inverse
        self._A, self._B, self._K = np.array(p.A), np.array(p.B), np.array(p.K)
        self._Kl = self._K.tolist()
        self._Aml = (self._A - self._B @ self._K).tolist()
        self._Bpl = np.linalg.pinv(self._B).tolist()
        PB = (p.P @ p.B) * p.error_scale
        self._PBcols = [PB[:, i].tolist() for i in range(3)]
        self._use_veta = p.v_eta and p.compensation != "none"
        super().__init__(n_inputs=3)

    # -- tunable gains ---------------------------------------------------------------------
    def _set_param(self, name: str, v: float) -> None:
        self.params = dataclasses.replace(self.params, **{name: v})

    def _tunable_gains(self) -> list[Tunable]:
        out: list[Tunable] = []
        if self._use_veta:
            out.append(Tunable("epsilon", "eps [deg] of v_eta (6.47), the floor of eps_i(t) = max(eps, beta^T Omega), "
                               ">= 0", lambda: self.params.epsilon, lambda v, dt: self._set_param("epsilon", v)))
            out.append(Tunable("rho", "rho of v_eta (6.47) [unit of s = c e^T P B_i], > 0", lambda: self.params.rho,
                               lambda v, dt: self._set_param("rho", v), 0.0, strict=True))
        if self.params.adapt:
            for i, c in sorted(self.compensators.items()):
                nm = INPUT_NAMES[i]
                for key, a, law in (("gamma_N", c.n_hat, "(6.29) of N_hat"), ("gamma_s", c.ni_hat, "(6.30) of NI_hat")):
                    if a.uniform_gamma is not None:
                        out.append(Tunable(f"{nm}.{key}", f"adaptation gain Gamma = gamma I of {law} on {nm}, >= 0; "
                                           "0 freezes it", lambda a=a: float(a.gamma[0]),
                                           lambda v, dt, a=a: a.set_gamma(v)))
        return out

    # -- state -----------------------------------------------------------------------------
    def reset_state(self) -> None:
        self._xm = [math.nan] * 5
        for c in self.compensators.values():
            c.reset()
        self._last: dict[str, float] = {}
        self.counters_extra = {f"saturated_{INPUT_NAMES[i]}": 0 for i in self.jet_channels}
        self.counters_extra["adapt_steps"] = 0

    @property
    def x_m(self) -> FloatArray:
        """Reference-model state of the last sample (NaN before the first), shape (5,)."""
        return np.array(self._xm)

    def estimates(self) -> dict[str, FloatArray]:
        """Coefficients of ``N_hat`` and ``NI_hat`` per jet channel while adapting (else none)."""
        if not self.params.adapt:
            return {}
        return {f"{INPUT_NAMES[i]}.{nm}": a.theta for i, c in sorted(self.compensators.items())
                for nm, a in (("n_hat", c.n_hat), ("ni_hat", c.ni_hat))}

    def diagnostics(self) -> dict[str, int]:
        d = super().diagnostics()
        d.update(self.counters_extra)
        return d

    def alpha_deg(self, x: ArrayLike) -> float:
        """Angle of attack the jets see [deg] (not clamped)."""
        return self.params.alpha_trim_deg + self.params.alpha_scale * float(np.asarray(x, dtype=float)[0])

    # -- law -------------------------------------------------------------------------------
    def compute(self, t: float, dt: float, x: FloatArray, r: FloatArray) -> FloatArray:
        p = self.params
        if r.shape[0] != 5 or r.shape[1] < 2:
            raise ValueError(f"r: expected the reference model's x_m and xdot_m, shape (5, >= 2), got {r.shape}")
        xl = x.tolist()
        rl = r.tolist()
        xm = self._xm = [rl[0][0], rl[1][0], rl[2][0], rl[3][0], rl[4][0]]
        Am = self._Aml
        d = [rl[i][1] - (Am[i][0] * xm[0] + Am[i][1] * xm[1] + Am[i][2] * xm[2] + Am[i][3] * xm[3]
                         + Am[i][4] * xm[4]) for i in range(5)]  # B r_vec
        Bp = self._Bpl
        r_vec = [Bp[i][0] * d[0] + Bp[i][1] * d[1] + Bp[i][2] * d[2] + Bp[i][3] * d[3] + Bp[i][4] * d[4]
                 for i in range(3)]
        e = [xl[0] - xm[0], xl[1] - xm[1], xl[2] - xm[2], xl[3] - xm[3], xl[4] - xm[4]]
        K = self._Kl
        u_d = [r_vec[i] - (K[i][0] * xl[0] + K[i][1] * xl[1] + K[i][2] * xl[2] + K[i][3] * xl[3] + K[i][4] * xl[4])
               for i in range(3)]
        out = list(u_d)
        alpha = p.alpha_trim_deg + p.alpha_scale * xl[0]
        log = self._last = {
            "alpha_deg": alpha,
            "e_norm": math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3] + e[4] * e[4]),
            "x_m_alpha": xm[0], "x_m_q": xm[1], "x_m_beta": xm[2], "x_m_p": xm[3], "x_m_r": xm[4],
        }
        comp_mode = p.compensation
        for i in self.jet_channels:
            nm = INPUT_NAMES[i]
            pb = self._PBcols[i]
            s = e[0] * pb[0] + e[1] * pb[1] + e[2] * pb[2] + e[3] * pb[3] + e[4] * pb[4]
            comp = self.compensators.get(i)
            eps = p.epsilon
            if comp is not None:
                bnd = comp.bound()
                if bnd > eps:
                    eps = bnd
            v_eta = 0.0
            if self._use_veta:
                if s - s == 0.0:  # finite
                    v_eta = -eps * s / (p.rho + abs(s))
                elif s == s:  # +-inf
                    v_eta = -eps if s > 0 else eps
            ud = u_d[i] + v_eta
            demand = ud + p.u_trim
            if comp_mode == "none":
                v = ud  # the jet driven with the desired deflection, no inverse (plant clamps it)
            elif comp_mode == "exact":
                assert self.exact_inverse is not None
                v, flags = self.exact_inverse(demand, alpha)
                sat = 1.0 if flags & 8 else (-1.0 if flags & 4 else 0.0)
                if sat:
                    self.counters_extra[f"saturated_{nm}"] += 1
                log[f"sat_{nm}"] = sat
            else:
                assert comp is not None
                v = comp.command(demand, alpha)
                if comp.saturated:
                    self.counters_extra[f"saturated_{nm}"] += 1
                if comp.adapt(dt, s, enabled=p.adapt):
                    self.counters_extra["adapt_steps"] += 1
                om = comp.omega()
                log[f"u_hat_{nm}"] = comp.u_hat - p.u_trim
                log[f"slope_{nm}"] = comp.slope
                log[f"sat_{nm}"] = float(comp.saturated)
                log[f"bound_{nm}"] = comp.bound()
                log[f"theta_N_norm_{nm}"] = om[1]
                log[f"theta_s_norm_{nm}"] = om[2]
            out[i] = v
            u_d[i] = ud
            log[f"v_eta_{nm}"] = v_eta
            log[f"s_{nm}"] = s
        log["u_d_delta_e"], log["u_d_delta_a"], log["u_d_delta_r"] = u_d
        log["r_vec_delta_e"], log["r_vec_delta_a"], log["r_vec_delta_r"] = r_vec
        return np.array(out)

    def log(self) -> dict[str, float]:
        """Signals of the last sample (all floats).

        ``x_m_<state>`` (reference model at the sample time), ``e_norm`` (``||x - x_m||``),
        ``alpha_deg``, ``r_vec_<input>`` (the command recovered from the reference [deg]),
        ``u_d_<input>`` (desired deflection incl. ``v_eta`` [deg]); per jet
        channel ``v_eta_<input>``, ``s_<input>`` (``c e^T P B_i``); per exact/adaptive channel
        ``sat_<input>`` (-1/0/+1); per adaptive channel ``u_hat_<input>``
        (``N_hat(v, alpha) - u_trim`` [deg]), ``slope_<input>`` (``dN_hat/dv``),
        ``bound_<input>`` (``beta_hat^T Omega``), ``theta_N_norm_<input>``,
        ``theta_s_norm_<input>``.
        """
        return dict(self._last)
