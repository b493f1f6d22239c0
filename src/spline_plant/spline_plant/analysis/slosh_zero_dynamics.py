"""Zero-dynamics reports of the fuel-slosh models, with the seed's printed results for comparison.

``zero_dynamics_report(name)`` returns a JSON-serialisable dict: the analysis of
:class:`~.zero_dynamics.ZeroDynamics` at a point, the seed's printed values, independent checks
(invariant zeros of the linearisation, analytic mode frequencies, first integrals) and notes.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..models import SLOSH_MODELS, make_model
from ..models.slosh import SloshBodyModel, SloshParams, SloshSISO, seed
from .zero_dynamics import ZeroDynamics, ZeroDynamicsError, decoupling_analysis, decoupling_matrix, invariant_zeros, linearize

__all__ = [
    "REPORT_OUTPUTS",
    "zero_dynamics_report",
    "model_point",
    "siso_zero_dynamics_energy",
]

#: Outputs held at zero in the report of each model.
REPORT_OUTPUTS: dict[str, tuple[str, ...]] = {
    "slosh_siso": ("theta",),
    "slosh_mimo_full": ("v_z", "theta"),
    "slosh_mimo_reduced": ("v_z", "theta"),
    "slosh_gimbal": ("v_z", "theta"),
    "slosh_gimbal_full": ("v_z", "theta"),
    "slosh_multimass": ("v_z", "theta"),
}


def model_point(mdl: Any, point: ArrayLike | dict[str, float] | None) -> np.ndarray:
    """State of ``mdl`` from ``point``: an array, ``{state_name: value}`` over zeros, or None (zeros)."""
    x = np.zeros(mdl.n_states)
    if point is None:
        return x
    if isinstance(point, dict):
        for k, v in point.items():
            x[mdl.states.index(k)] = float(v)
        return x
    x = np.asarray(point, dtype=float)
    if x.shape != (mdl.n_states,):
        raise ValueError(f"point: expected {mdl.n_states} values {mdl.states.names}, got shape {x.shape}")
    return x


def _c(z: Any) -> list[list[float]]:
    return [[float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(z)]


def _fd_jac(fun: Any, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = h
        cols.append((np.asarray(fun(x + e)) - np.asarray(fun(x - e))) / (2 * h))
    return np.column_stack(cols)


def siso_zero_dynamics_energy(mdl: SloshSISO, psi: float, psi_dot: float) -> float:
    """First integral of the undamped SISO zero dynamics [J]: ``D(psi) psi_dot^2 / 2 - a k F_L cos psi``.

    On ``theta = theta_dot = 0`` the zero dynamics are ``D psi_ddot + D' psi_dot^2 / 2 + a k F_L sin psi = 0``
    with ``D(psi) = I_f + mu a^2 - mu a^2 b k cos^2 psi / (d + b k)``: a Lagrangian system, hence a centre.
    """
    p = mdl.params
    K = p.mu * p.a**2 * p.b * p.k / (p.d + p.b * p.k)
    D = p.I_f + p.mu * p.a**2 - K * math.cos(psi) ** 2
    return 0.5 * D * psi_dot**2 - p.a * p.k * p.F_L * math.cos(psi)


def _seed_cofactor_zero_dynamics(p: SloshParams) -> dict[str, Any]:
    """Full-order zero dynamics rebuilt from the seed's own printed cofactors (7.4) and G_x."""
    def zd(eta: np.ndarray) -> np.ndarray:
        vx, psi, psid = eta
        x = np.array([vx, 0.0, 0.0, 0.0, psi, psid])
        _, Gx, Gu = seed.full_N_Gx_Gu_printed(p, x)
        C = seed.full_cofactors_printed(p, psi)
        D = p.m_total * C[0, 0] + p.m_f * p.a * math.sin(psi) * C[3, 0]
        Ninv = C.T / D                     # adj(N) = cofactor matrix transposed, (7.3)
        a0, B = Ninv @ Gx, Ninv @ Gu
        u = np.linalg.solve(B[[1, 2]], -a0[[1, 2]])
        acc = a0 + B @ u
        return np.array([acc[0], psid, acc[3]])

    J = _fd_jac(zd, np.zeros(3))
    return {"jacobian": J.tolist(), "eigenvalues": _c(np.linalg.eigvals(J))}


def zero_dynamics_report(
    model_name: str,
    point: ArrayLike | dict[str, float] | None = None,
    *,
    params: dict[str, Any] | None = None,
    outputs: Sequence[str] | None = None,
    t: float = 0.0,
) -> dict[str, Any]:
    """Zero-dynamics report of slosh model ``model_name`` at ``point`` (default: the zero state).

    Parameters
    ----------
    model_name : str
        A key of :data:`spline_plant.models.SLOSH_MODELS`.
    point : array_like or dict, optional
        State (or ``{state_name: value}`` over zeros) where the analysis is done.
    params : dict, optional
        Keyword parameters of the model's factory (:func:`spline_plant.models.make_model`).
    outputs : sequence of str, optional
        Outputs to zero (default :data:`REPORT_OUTPUTS`).
    t : float
        Frozen time [s] (the reduced models' ``v_x(t)``).

    Returns
    -------
    dict
        JSON-serialisable; keys ``model, params, states, inputs, point, t, analysis`` (see
        :meth:`ZeroDynamicsResult.to_dict`), ``seed`` (printed results), ``checks`` and ``notes``.
    """
    if model_name not in SLOSH_MODELS:
        raise ValueError(f"model_name: unknown slosh model {model_name!r}; known: {sorted(SLOSH_MODELS)}")
    params = dict(params or {})
    mdl = make_model(model_name, **params)
    outs = tuple(outputs) if outputs is not None else REPORT_OUTPUTS[model_name]
    x0 = model_point(mdl, point)
    zd = ZeroDynamics(mdl, x0, outs, t=t)
    res = zd.analyze()
    p = mdl.params
    rep: dict[str, Any] = {
        "model": model_name,
        "params": {k: (v if isinstance(v, (int, float, str, bool)) else repr(v)) for k, v in params.items()},
        "physical_params": {k: float(getattr(p, k)) for k in ("m", "I", "m_f", "I_f", "b", "d", "a", "F_L", "eps")},
        "states": list(mdl.states.names),
        "inputs": list(mdl.inputs.names),
        "point": {n: float(v) for n, v in zip(mdl.states.names, x0)},
        "t": float(t),
        "analysis": res.to_dict(),
        "seed": seed.SEED_ZERO_DYNAMICS.get(model_name),
        "checks": {},
        "notes": [],
    }
    checks = rep["checks"]
    notes = rep["notes"]
    # independent route: invariant zeros of the linearisation at (x0, u*)
    if mdl.n_inputs == len(outs):
        A, B, C = linearize(mdl, res.x0, res.u_star, outs, t=t)
        z = invariant_zeros(A, B, C)
        checks["linearization_invariant_zeros"] = _c(np.sort_complex(z))
    if res.kind == "relative equilibrium":
        notes.append(
            f"relative equilibrium: {', '.join(res.cyclic)} drift(s) at "
            f"{', '.join(f'{res.drift[res.eta_names.index(c)]:.6g}' for c in res.cyclic)} per second "
            f"(cyclic: the field does not depend on them); stability refers to the other coordinates")

    if isinstance(mdl, SloshSISO):
        _siso_extras(mdl, zd, res, rep, params, t)
    elif isinstance(mdl, SloshBodyModel):
        _body_extras(mdl, model_name, res, rep, t)
    return json.loads(json.dumps(rep))   # normalise (tuples -> lists), proves serialisability


def _siso_extras(mdl: SloshSISO, zd: ZeroDynamics, res: Any, rep: dict[str, Any], params: dict[str, Any],
                 t: float) -> None:
    p = mdl.params
    checks, notes = rep["checks"], rep["notes"]
    K = p.mu * p.a**2 * p.b * p.k / (p.d + p.b * p.k)
    omega2 = p.a * p.k * p.F_L / (p.I_f + p.mu * p.a**2 - K)
    checks["analytic_omega2_undamped"] = omega2
    checks["analytic_formula"] = "omega^2 = a k F_L / (I_f + mu a^2 - mu a^2 b k / (d + b k))"
    if not mdl.damped:
        # nonlinear centre: the first integral is conserved along an orbit of the computed zero dynamics
        eta = np.zeros(2)
        eta[zd.eta_names.index("psi")] = 0.8
        _, traj = zd.simulate(eta, 10.0, 0.01)
        ip, ir = zd.eta_names.index("psi"), zd.eta_names.index("theta_f_dot")
        E = np.array([siso_zero_dynamics_energy(mdl, e[ip], e[ir]) for e in traj])
        checks["first_integral_relative_drift"] = float(np.max(np.abs(E - E[0])) / abs(E[0]))
        notes.append(
            "undamped (seed) model: eigenvalues +-j omega and a conserved first integral "
            "E = D(psi) psi_dot^2/2 - a k F_L cos psi: a nonlinear centre (Lyapunov stable, not asymptotically "
            "stable). Not minimum phase in the strict sense, but not nonminimum phase either (no unstable zero "
            "dynamics): 'weakly minimum phase'. The seed calls it nonminimum phase.")
        damped = SloshSISO(p, damped=True)
        rd = ZeroDynamics(damped, zd.x_ref, ("theta",), t=t).analyze()
        checks["damped_variant"] = {"eigenvalues": _c(rd.eigenvalues), "verdict": rd.verdict,
                                    "jacobian": rd.jacobian.tolist()}
    # the seed's own (wrong) closed forms give another frequency
    Js = _fd_jac(lambda e: seed.siso_zero_dynamics_printed(p, e), np.zeros(2))
    rep["seed_closed_form_zero_dynamics"] = {"eta": ["theta_f_dot", "psi"], "jacobian": Js.tolist(),
                                             "eigenvalues": _c(np.linalg.eigvals(Js))}


def _body_extras(mdl: SloshBodyModel, name: str, res: Any, rep: dict[str, Any], t: float) -> None:
    p = mdl.params
    checks, notes = rep["checks"], rep["notes"]
    a_x = p.F_L / mdl.m_tot
    # per-mode prediction: on Z* each mode is a damped pendulum in the field a_x
    modes = []
    for i, md in enumerate(mdl.mm.modes):
        J = md.I + md.m * md.l**2
        lam = np.roots([J, md.eps, md.m * md.l * a_x])
        modes.append({"mode": i + 1, "J": J, "omega0": math.sqrt(md.m * md.l * a_x / J),
                      "zeta": md.eps / (2 * math.sqrt(J * md.m * md.l * a_x)) if a_x > 0 else None,
                      "eigenvalues": _c(lam)})
    checks["analytic_modes"] = modes
    checks["analytic_formula"] = ("each mode: (I_i + m_i l_i^2) lambda^2 + eps_i lambda + m_i l_i F_L/(m + m_f) = 0 "
                                  "(body held: a_z = 0, theta_ddot = 0, a_x = F_L/(m + m_f) to first order)")
    if name == "slosh_mimo_full":
        rep["seed_own_cofactors"] = _seed_cofactor_zero_dynamics(p)
        notes.append("the seed's printed J_z (0.587, -0.002417: a saddle) follows neither from the model nor from "
                     "its printed cofactors (those give the saddle in seed_own_cofactors); the model gives a stable "
                     "focus in (psi, psi_dot) plus the cyclic v_x: locally minimum phase, like the reduced model")
    if name == "slosh_mimo_reduced":
        z = SloshParams(**{**{k: getattr(p, k) for k in ("m", "I", "m_f", "I_f", "b", "d", "a")}, "F_L": 0.0, "eps": 0.0})
        r0 = ZeroDynamics(type(mdl)(z), np.zeros(mdl.n_states), ("v_z", "theta"), t=t).analyze()
        checks["F_L_and_eps_zero_variant"] = {"jacobian": r0.jacobian.tolist(), "eigenvalues": _c(r0.eigenvalues)}
        notes.append("the seed's J_z ~ [[0, 1], [-0.0, -0.0]] with eigenvalues -1.19e-20 +- 2.056e-9 j is a double "
                     "zero eigenvalue perturbed by round-off: what this model gives with F_L = eps = 0 "
                     "(F_L_and_eps_zero_variant), not with the seed's parameters")
    if mdl.gimbal:
        outs3 = ("v_z", "theta", mdl.outputs.names[2] if len(mdl.outputs) > 2 else "psi")
        A3, _ = decoupling_matrix(mdl, res.x0, outs3, (1, 2, 2), t=t)
        info = decoupling_analysis(A3)
        Nin = info["input_null_space"]
        comb = (Nin[:, 0] / Nin[0, 0]).tolist() if Nin.size and abs(Nin[0, 0]) > 1e-12 else None
        try:
            ZeroDynamics(mdl, res.x0, outs3, t=t)
            three = "defined"
        except ZeroDynamicsError as exc:
            three = str(exc)
        rep["three_output_analysis"] = {
            "outputs": list(outs3),
            "relative_degree": [1, 2, 2],
            "decoupling_matrix": A3.tolist(),
            "rank": info["rank"],
            "singular_values": info["singular_values"].tolist(),
            "null_input_combination_delta_FT_M": comb,
            "expected_combination": [1.0, -p.F_L, -p.F_L * mdl.p],
            "zero_dynamics": three,
        }
        notes.append(f"g_delta = F_L g_FT + F_L p g_M exactly (p = l - b = {mdl.p}): the gimbal is a redundant "
                     "actuator; with outputs (v_z, theta, psi) the decoupling matrix has rank 2 for every state and "
                     "every l, so there is no vector relative degree. Reported here: outputs (v_z, theta), with the "
                     "minimum-norm u* (the null direction (1, -F_L, -F_L p) has no effect on the dynamics).")
