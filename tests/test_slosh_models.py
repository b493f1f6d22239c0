"""Spacecraft fuel-slosh plant models (seed Ch. 3, Sec. 5.2): independent derivations and invariants.

Routes used:
- sympy Lagrange-Euler equations (3.20)-(3.22) built literally (hat maps) from the kinetic energy
  (3.18) / (3.42) and the Rayleigh function, solved numerically;
- an inertial-frame Lagrangian (no body-frame quasi-velocities) for the SISO model;
- the seed's printed N, G (right) and closed forms / cofactors (partly wrong);
- energy balance dT/dt = power of the external forces - dissipation along long RK4 runs;
- the SISO model against the full MIMO model driven by (F_T, M = d F_T).
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import sympy as sp

from spline_plant.engine import rk4_step
from spline_plant.models import SLOSH_MODELS as MODELS
from spline_plant.models import make_model
from spline_plant.models.slosh import (
    SloshGimbal,
    SloshMIMOFull,
    SloshMIMOReduced,
    SloshMode,
    SloshMultiMass,
    SloshParams,
    SloshSISO,
    closed_forms,
    default_modes,
    seed,
)

P0 = SloshParams()


# ----------------------------------------------------------------------------- helpers
def _rk4_run(rhs, x0, t_end, h):
    """Classical RK4 from 0 to t_end, returning the final state."""
    x = np.array(x0, dtype=float)
    n = int(round(t_end / h))
    for k in range(n):
        x = rk4_step(lambda t, y, u: rhs(t, y), k * h, x, None, h)
    return x


def _random_siso_states(rng, n):
    return np.column_stack([
        rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-1.0, 1.0, n), rng.uniform(-3, 3, n)
    ])


def _random_points(rng_seed, n, x_scale, u_scale):
    """``n`` pairs (x, u) drawn from N(0, scale) elementwise by ``default_rng(rng_seed)``, x before u."""
    rng = np.random.default_rng(rng_seed)
    for _ in range(n):
        yield rng.normal(0, x_scale), rng.normal(0, u_scale)


@functools.lru_cache(maxsize=None)
def _sympy_body_equations(n_modes: int, gimbal: bool):
    """Lagrange-Euler (3.20)-(3.22) from the kinetic energy (3.42), built literally with hat maps.

    Returns a 1-tuple holding a lambdified ``(nu, psi, u, par, modes) -> (Mass, rhs)`` with
    ``Mass @ nu_dot = rhs``, ``nu = (v_x, v_z, theta_dot, psi_dot_i)``.
    """
    vx, vz, w = sp.symbols("v_x v_z w", real=True)
    avx, avz, aw = sp.symbols("avx avz aw", real=True)
    m, I, b, FL, l_g = sp.symbols("m I b F_L l_g", real=True)
    m0, h0, I0 = sp.symbols("m0 h0 I0", real=True)
    FT, Mm, dl = sp.symbols("F_T M delta", real=True)
    ps = sp.symbols(f"psi0:{n_modes}", real=True)
    pd = sp.symbols(f"psid0:{n_modes}", real=True)
    ap = sp.symbols(f"apsi0:{n_modes}", real=True)
    mi = sp.symbols(f"mi0:{n_modes}", real=True)
    li = sp.symbols(f"li0:{n_modes}", real=True)
    Ii = sp.symbols(f"Ii0:{n_modes}", real=True)
    hi = sp.symbols(f"hi0:{n_modes}", real=True)
    ei = sp.symbols(f"ei0:{n_modes}", real=True)
    # kinetic energy (3.42)
    KE = (sp.Rational(1, 2) * m * (vx**2 + (vz + b * w) ** 2)
          + sp.Rational(1, 2) * m0 * (vx**2 + (vz + h0 * w) ** 2)
          + sp.Rational(1, 2) * (I + I0) * w**2)
    for i in range(n_modes):
        Om = w + pd[i]
        KE += sp.Rational(1, 2) * (mi[i] * ((vx + li[i] * Om * sp.sin(ps[i])) ** 2
                                            + (vz - hi[i] * w + li[i] * Om * sp.cos(ps[i])) ** 2)
                                   + Ii[i] * Om**2)
    R = sum(sp.Rational(1, 2) * ei[i] * pd[i] ** 2 for i in range(n_modes))
    vel = [vx, vz, w, *pd]
    acc = [avx, avz, aw, *ap]

    def ddt(expr):
        out = sum(sp.diff(expr, q) * qd for q, qd in zip(ps, pd))
        return out + sum(sp.diff(expr, v) * a for v, a in zip(vel, acc))

    def hat(o):
        return sp.Matrix([[0, -o[2], o[1]], [o[2], 0, -o[0]], [-o[1], o[0], 0]])

    v = sp.Matrix([vx, 0, vz])
    om = sp.Matrix([0, w, 0])
    dLdv = sp.Matrix([sp.diff(KE, vx), 0, sp.diff(KE, vz)])
    dLdw = sp.Matrix([0, sp.diff(KE, w), 0])
    if gimbal:  # small-angle gimbal as in Sec. 5.2: cos(delta) ~ 1, sin(delta) ~ delta
        tau_t = sp.Matrix([FL, 0, FT + FL * dl])
        tau_r = sp.Matrix([0, Mm + FT * b + FL * l_g * dl, 0])
    else:
        tau_t = sp.Matrix([FL, 0, FT])
        tau_r = sp.Matrix([0, Mm + FT * b, 0])
    e_t = dLdv.applyfunc(ddt) + hat(om) * dLdv - tau_t          # (3.20)
    e_r = dLdw.applyfunc(ddt) + hat(om) * dLdw + hat(v) * dLdv - tau_r   # (3.21)
    eqs = [e_t[0], e_t[2], e_r[1]]
    for i in range(n_modes):                                        # (3.22)
        eqs.append(ddt(sp.diff(KE, pd[i])) - sp.diff(KE, ps[i]) + sp.diff(R, pd[i]))
    Mass, rhs = sp.linear_eq_to_matrix(eqs, acc)
    args = (vel, ps, [dl, FT, Mm], [m, I, b, FL, l_g, m0, h0, I0], [mi, li, Ii, hi, ei])
    return (sp.lambdify(args, [Mass, rhs], "numpy"),)


def _sympy_nudot(model, t, x, u):
    """nu_dot of a body-frame model from the sympy derivation (full order)."""
    n = model.n_modes
    fun = _sympy_body_equations(n, model.gimbal)[0]
    nu = model.quasi_velocities(t, x)
    psi = [x[i] for i in model._i_psi]
    uu = [u[0], u[1], u[2]] if model.gimbal else [0.0, u[0], u[1]]
    par = model.params
    md = model.mm.modes
    Mass, rhs = fun(list(nu), psi, uu, [par.m, par.I, par.b, par.F_L, model.l, model.mm.m0, model.mm.h0,
                                         model.mm.I0],
                    [[q.m for q in md], [q.l for q in md], [q.I for q in md], [q.h for q in md],
                     [q.eps for q in md]])
    return np.linalg.solve(np.array(Mass, dtype=float), np.array(rhs, dtype=float).ravel())


def _nudot_of(model, xdot):
    """Pick nu_dot = (v_x_dot, v_z_dot, theta_ddot, psi_ddot_i) out of a full-order state derivative."""
    return np.array([xdot[0], xdot[1], xdot[3]] + [xdot[i] for i in model._i_psid])


# ----------------------------------------------------------------------------- parameters / factory
@pytest.mark.parametrize("field,value", [("m", -1.0), ("a", 0.0), ("eps", -0.1), ("F_L", float("nan")),
                                         ("I_f", -1.0), ("b", "x")])
def test_params_reject_bad_value_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        SloshParams(**{field: value})


def test_params_defaults_are_the_seed_values():
    p = SloshParams()
    assert (p.m, p.I, p.m_f, p.I_f, p.b, p.d, p.a, p.F_L, p.eps) == (480, 400, 50, 10, 1.5, 1.25, 0.21, 2300, 3.7)


def test_make_model_builds_every_registered_model_and_rejects_unknown_parameter():
    for name in MODELS:
        mdl = make_model(name, m=500.0)
        assert mdl.params.m == 500.0
        assert mdl.f(0.0, mdl.default_x0()).shape == (mdl.n_states,)
        assert mdl.g(0.0, mdl.default_x0()).shape == (mdl.n_states, mdl.n_inputs)
    with pytest.raises(ValueError, match="bogus"):
        make_model("slosh_siso", bogus=1.0)
    with pytest.raises(ValueError, match="model"):
        make_model("no_such_model")
    with pytest.raises(ValueError, match="modes"):
        make_model("slosh_multimass", modes=[{"m": 10.0, "l": 0.2, "colour": 1}])
    mm = make_model("slosh_multimass", modes=[{"m": 30.0, "l": 0.2, "I": 5.0}, {"m": 20.0, "l": 0.1}])
    assert mm.states.names[4:] == ("psi_1", "psi_dot_1", "psi_2", "psi_dot_2")


@pytest.mark.parametrize("name", sorted(MODELS))
def test_rhs_equals_f_plus_g_times_u_at_random_states(name):
    rng = np.random.default_rng(11)
    mdl = make_model(name)
    for _ in range(20):
        x = mdl.default_x0() + rng.normal(0.0, 0.5, mdl.n_states)
        u = rng.normal(0.0, 1.0, mdl.n_inputs) * np.array(
            [0.05 if n == "delta" else (30.0 if n == "M" else 50.0) for n in mdl.inputs.names])
        t = rng.uniform(0, 10)
        np.testing.assert_allclose(mdl.rhs(t, x, u), mdl.f(t, x) + mdl.g(t, x) @ u, rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- SISO (Sec. 3.1)
@functools.lru_cache(maxsize=None)
def _siso_inertial():
    """Inertial-frame Lagrangian of Sec. 3.1 with the translation kept: q = (X, Z, theta, theta_f).

    Vehicle CM at (X, Z); pivot b ahead of it: pivot = r_v - b u_b with u_b = (cos th, sin th)
    pointing aft; fuel at pivot + a (cos th_f, sin th_f). F_L pushes forward (-u_b) through the CM;
    F_T acts along n_b = (-sin th, cos th) at d aft of the CM. R = eps (th_f_dot - th_dot)^2 / 2.
    """
    X, Z, th, thf = sp.symbols("X Z th thf", real=True)
    Xd, Zd, thd, thfd = sp.symbols("Xd Zd thd thfd", real=True)
    Xa, Za, tha, thfa = sp.symbols("Xa Za tha thfa", real=True)
    m, I, mf, If, b, d, a, FL, eps, FT = sp.symbols("m I mf If b d a FL eps FT", real=True)
    q, qd, qa = [X, Z, th, thf], [Xd, Zd, thd, thfd], [Xa, Za, tha, thfa]
    ub = sp.Matrix([sp.cos(th), sp.sin(th)])
    nb = sp.Matrix([-sp.sin(th), sp.cos(th)])
    rv = sp.Matrix([X, Z])
    rf = rv - b * ub + a * sp.Matrix([sp.cos(thf), sp.sin(thf)])
    rT = rv + d * ub

    def vel(r):
        return r.jacobian(q) * sp.Matrix(qd)

    T = (sp.Rational(1, 2) * m * (vel(rv).T * vel(rv))[0] + sp.Rational(1, 2) * I * thd**2
         + sp.Rational(1, 2) * mf * (vel(rf).T * vel(rf))[0] + sp.Rational(1, 2) * If * thfd**2)
    R = sp.Rational(1, 2) * eps * (thfd - thd) ** 2
    Q = (FL * (-ub)).T * rv.jacobian(q) + (FT * nb).T * rT.jacobian(q)

    def ddt(e):
        return sum(sp.diff(e, qq) * v for qq, v in zip(q, qd)) + sum(sp.diff(e, v) * acc for v, acc in zip(qd, qa))

    eqs = [ddt(sp.diff(T, qd[j])) - sp.diff(T, q[j]) + sp.diff(R, qd[j]) - Q[j] for j in range(4)]
    Mass, rhs = sp.linear_eq_to_matrix(eqs, qa)
    return sp.lambdify((q, qd, [m, I, mf, If, b, d, a, FL, eps, FT]), [Mass, rhs], "numpy")


@pytest.mark.parametrize("damped", [False, True])
def test_siso_matches_inertial_frame_lagrangian_at_random_states(damped):
    rng = np.random.default_rng(1)
    mdl = SloshSISO(damped=damped)
    p = mdl.params
    fun = _siso_inertial()
    for x in _random_siso_states(rng, 25):
        F = rng.uniform(-100, 100)
        th, thd, thfd, psi = x
        q = [rng.normal(), rng.normal(), th, th + psi]
        qd = [rng.normal(), rng.normal(), thd, thfd]   # the CM velocity must not matter
        Mass, rhs = fun(q, qd, [p.m, p.I, p.m_f, p.I_f, p.b, p.d, p.a, p.F_L, p.eps if damped else 0.0, F])
        qa = np.linalg.solve(np.array(Mass, float), np.array(rhs, float).ravel())
        xd = mdl.rhs(0.0, x, np.array([F]))
        np.testing.assert_allclose(xd[1:3], qa[2:4], rtol=1e-9, atol=1e-12)


def test_siso_rhs_solves_the_printed_N_and_G():
    rng = np.random.default_rng(2)
    mdl = SloshSISO()
    for x in _random_siso_states(rng, 25):
        F = rng.uniform(-100, 100)
        N, G = seed.siso_N_G(P0, x, F)
        np.testing.assert_allclose(mdl.rhs(0.0, x, np.array([F]))[1:3], np.linalg.solve(N, G), rtol=1e-11, atol=1e-14)


def test_siso_correct_closed_forms_match_rhs_and_the_printed_f2_f3_g3_do_not():
    rng = np.random.default_rng(3)
    mdl = SloshSISO()
    worst = {"f2": 0.0, "f3": 0.0, "g2": 0.0, "g3": 0.0}
    for x in _random_siso_states(rng, 40):
        cf = closed_forms(P0, x)
        f = mdl.f(0.0, x)
        g = mdl.g(0.0, x)[:, 0]
        np.testing.assert_allclose([cf["f2"], cf["f3"], cf["g2"], cf["g3"]], [f[1], f[2], g[1], g[2]],
                                   rtol=1e-10, atol=1e-15)
        pr = seed.siso_closed_forms_printed(P0, x)
        assert pr["C"] == pytest.approx(cf["C"], rel=1e-12)     # 1/C (the determinant of N) is right
        for k in worst:
            worst[k] = max(worst[k], abs(pr[k] - cf[k]) / (abs(cf[k]) + 1e-30))
    # g2 as printed is right; f2, f3, g3 are not (errors of order one, not rounding)
    assert worst["g2"] < 1e-12
    assert worst["f2"] > 0.5 and worst["f3"] > 0.5 and worst["g3"] > 0.5
    # g3 as printed misses the factor a: ratio exactly independent of the state
    x = np.array([0.0, 0.0, 0.0, 0.4])
    cf, pr = closed_forms(P0, x), seed.siso_closed_forms_printed(P0, x)
    num_ok = P0.mu * P0.a * P0.b * (P0.d + P0.b * P0.k) - (P0.I + P0.mu * P0.b**2) * P0.a * P0.k
    num_seed = P0.mu * P0.b * (P0.d + P0.b * P0.k) - (P0.I + P0.mu * P0.b**2) * P0.a * P0.k
    assert pr["g3"] / cf["g3"] == pytest.approx(num_seed / num_ok, rel=1e-12)


def _siso_energy_run(mdl, x0, u_of_t, t_end, h):
    """RK4 on (x, W) with W_dot = power; returns arrays of T(t) and W(t) at the steps."""
    def rhs(t, y):
        u = u_of_t(t)
        return np.append(mdl.rhs(t, y[:4], u), mdl.power(y[:4], u))
    y = np.append(x0, 0.0)
    n = int(round(t_end / h))
    T, W = [mdl.kinetic_energy(y[:4])], [0.0]
    for k in range(n):
        y = rk4_step(lambda t, z, _u: rhs(t, z), k * h, y, None, h)
        T.append(mdl.kinetic_energy(y[:4]))
        W.append(y[4])
    return np.array(T), np.array(W), y


def test_siso_conserves_energy_and_angular_momentum_without_thrust_or_input():
    mdl = SloshSISO(SloshParams(F_L=0.0))
    x0 = np.array([0.1, 0.2, -0.5, 0.7])
    H0 = mdl.angular_momentum(x0)
    T, W, y = _siso_energy_run(mdl, x0, lambda t: np.zeros(1), 60.0, 0.01)
    assert np.max(np.abs(W)) == 0.0
    assert np.max(np.abs(T - T[0])) / T[0] < 1e-9
    assert abs(mdl.angular_momentum(y[:4]) - H0) / abs(H0) < 1e-10


def test_siso_energy_balance_with_follower_thrust_and_input():
    # With F_L the fuel sees the uniform field k F_L, but it is a follower force (fixed in the body),
    # not a potential: dT/dt = -a k F_L sin(psi) theta_f_dot + (d + b k) F_T theta_dot - a k F_T cos(psi) theta_f_dot.
    mdl = SloshSISO()
    x0 = mdl.default_x0() + np.array([0.0, 0.05, 0.3, 0.4])
    T, W, _ = _siso_energy_run(mdl, x0, lambda t: np.array([40.0 * math.sin(0.7 * t)]), 60.0, 0.005)
    assert np.max(np.abs(W)) > 1.0        # the thrust does real work on the slosh
    assert np.max(np.abs((T - T[0]) - W)) < 1e-7 * np.max(np.abs(W))


def test_siso_damping_dissipates_energy_but_keeps_angular_momentum():
    mdl = SloshSISO(SloshParams(F_L=0.0), damped=True)
    x0 = np.array([0.1, 0.2, -0.5, 0.7])
    H0 = mdl.angular_momentum(x0)
    T, W, y = _siso_energy_run(mdl, x0, lambda t: np.zeros(1), 30.0, 0.01)
    assert np.all(np.diff(T) <= 1e-12 * T[0])
    assert T[-1] < 0.9 * T[0]
    assert np.max(np.abs((T - T[0]) - W)) < 1e-8 * T[0]
    assert abs(mdl.angular_momentum(y[:4]) - H0) / abs(H0) < 1e-10  # damping is an internal torque


def test_siso_damped_coincides_with_full_mimo_driven_by_FT_and_M_equal_d_FT():
    # Galilean invariance: the relative motion does not depend on the initial velocity of the tank.
    siso = SloshSISO(damped=True)
    full = SloshMIMOFull()
    d = siso.params.d
    xs = np.array([0.1, 0.05, -0.1, 0.3])
    xf = np.array([3.0, -1.0, xs[0], xs[1], xs[3], xs[2] - xs[1]])
    h = 0.005
    for k in range(2000):
        t = k * h
        u = np.array([50.0 * math.sin(t)])
        xs = rk4_step(siso.rhs, t, xs, u, h)
        xf = rk4_step(full.rhs, t, xf, np.array([u[0], d * u[0]]), h)
    np.testing.assert_allclose([xf[2], xf[3], xf[4], xf[3] + xf[5]], [xs[0], xs[1], xs[3], xs[2]], atol=1e-9)


# ----------------------------------------------------------------------------- full MIMO (Sec. 3.2)
def test_mimo_full_matches_sympy_lagrange_euler_derivation():
    mdl = SloshMIMOFull()
    for x, u in _random_points(4, 20, [5, 2, 1, 0.5, 1.5, 1], [50, 20]):
        np.testing.assert_allclose(_nudot_of(mdl, mdl.rhs(0.0, x, u)), _sympy_nudot(mdl, 0.0, x, u),
                                   rtol=1e-9, atol=1e-11)


def test_mimo_full_equals_printed_N_and_Gx_once_the_pitch_row_gets_eps_psi_dot():
    mdl = SloshMIMOFull()
    for x, u in _random_points(5, 20, [5, 2, 1, 0.5, 1.5, 1], [50, 20]):
        N, Gx, Gu = seed.full_N_Gx_Gu_printed(P0, x)
        ours = _nudot_of(mdl, mdl.rhs(0.0, x, u))
        corrected = Gx + np.array([0.0, 0.0, P0.eps * x[5], 0.0])
        np.testing.assert_allclose(ours, np.linalg.solve(N, corrected + Gu @ u), rtol=1e-10, atol=1e-12)
        # as printed, the result is off by exactly N^-1 (0, 0, eps psi_dot, 0)
        diff = ours - np.linalg.solve(N, Gx + Gu @ u)
        np.testing.assert_allclose(diff, np.linalg.solve(N, [0, 0, P0.eps * x[5], 0]), rtol=1e-8, atol=1e-13)
        assert np.max(np.abs(diff)) > 1e-4 * abs(x[5])


def _cofactors(A):
    n = A.shape[0]
    C = np.empty_like(A)
    for i in range(n):
        for j in range(n):
            C[i, j] = (-1) ** (i + j) * np.linalg.det(np.delete(np.delete(A, i, 0), j, 1))
    return C


def test_seed_full_order_cofactors_N13_N14_N21_N24_are_wrong_and_the_rest_right():
    wrong = set()
    for psi in (0.3, 1.1, -0.7, 2.5):
        N, _, _ = seed.full_N_Gx_Gu_printed(P0, np.array([0, 0, 0, 0, psi, 0.0]))
        C = _cofactors(N)
        S = seed.full_cofactors_printed(P0, psi)
        for i in range(4):
            for j in range(4):
                if not np.isclose(S[i, j], C[i, j], rtol=1e-9, atol=1e-6 * np.abs(C).max()):
                    wrong.add(f"N{i + 1}{j + 1}")
        # the determinant expansion (7.4) is right with the right cofactors
        assert (P0.m_total * C[0, 0] + P0.m_f * P0.a * math.sin(psi) * C[3, 0]) == pytest.approx(np.linalg.det(N), rel=1e-10)
    assert wrong == {"N13", "N14", "N21", "N24"}
    # N14 has just a flipped sign
    N, _, _ = seed.full_N_Gx_Gu_printed(P0, np.array([0, 0, 0, 0, 0.3, 0.0]))
    assert seed.full_cofactors_printed(P0, 0.3)[0, 3] == pytest.approx(-_cofactors(N)[0, 3], rel=1e-10)


def test_seed_reduced_order_cofactors_are_right():
    for psi in (0.3, 1.1, -0.7, 2.5):
        N, _, _ = seed.reduced_N_Gx_Gu_printed(P0, np.array([0, 0, 0, psi, 0.0]), 0.0)
        np.testing.assert_allclose(seed.reduced_cofactors_printed(P0, psi), _cofactors(N), rtol=1e-10)


def _body_energy_run(mdl, x0, u_of_t, t_end, h):
    def rhs(t, y):
        u = u_of_t(t)
        return np.append(mdl.rhs(t, y[:-1], u), mdl.power(t, y[:-1], u))
    y = np.append(x0, 0.0)
    T, W = [mdl.kinetic_energy(0.0, x0)], [0.0]
    for k in range(int(round(t_end / h))):
        y = rk4_step(lambda t, z, _u: rhs(t, z), k * h, y, None, h)
        T.append(mdl.kinetic_energy((k + 1) * h, y[:-1]))
        W.append(y[-1])
    return np.array(T), np.array(W), y[:-1]


def test_mimo_full_energy_balance_with_thrust_and_inputs_undamped():
    mdl = SloshMIMOFull(SloshParams(eps=0.0))
    x0 = np.array([0.0, 0.1, 0.0, 0.05, 0.3, -0.2])
    T, W, _ = _body_energy_run(mdl, x0, lambda t: np.array([30.0 * math.sin(t), 10.0 * math.cos(0.5 * t)]), 40.0, 0.005)
    assert W[-1] > 1e5        # F_L keeps accelerating the vehicle
    assert np.max(np.abs((T - T[0]) - W)) < 1e-9 * np.max(np.abs(W))


def test_mimo_full_without_forces_conserves_energy_and_momentum_magnitude_and_damping_dissipates():
    x0 = np.array([1.0, 0.5, 0.0, 0.2, 0.7, -0.4])
    mdl = SloshMIMOFull(SloshParams(F_L=0.0, eps=0.0))
    p0 = np.linalg.norm(mdl.momentum(0.0, x0))
    T, W, y = _body_energy_run(mdl, x0, lambda t: np.zeros(2), 40.0, 0.005)
    assert np.max(np.abs(T - T[0])) < 1e-10 * T[0]
    assert np.linalg.norm(mdl.momentum(0.0, y)) == pytest.approx(p0, rel=1e-10)
    damped = SloshMIMOFull(SloshParams(F_L=0.0))
    T, W, y = _body_energy_run(damped, x0, lambda t: np.zeros(2), 40.0, 0.005)
    assert np.all(np.diff(T) <= 1e-12 * T[0]) and T[-1] < T[0] - 1e-3
    assert np.max(np.abs((T - T[0]) - W)) < 1e-9 * T[0]
    assert np.linalg.norm(damped.momentum(0.0, y)) == pytest.approx(p0, rel=1e-10)


# ----------------------------------------------------------------------------- reduced MIMO (3.30)-(3.36)
def test_mimo_reduced_satisfies_full_lagrange_euler_rows_with_axial_acceleration_F_L_over_m_total():
    rng = np.random.default_rng(6)
    vx_fun = lambda t: 3.0 + 2.0 * math.sin(t)   # noqa: E731
    mdl = SloshMIMOReduced(v_x=vx_fun)
    fun = _sympy_body_equations(1, False)[0]
    p = mdl.params
    for _ in range(20):
        x = rng.normal(0, [2, 1, 0.5, 1.5, 1])
        u = rng.normal(0, [50, 20])
        t = rng.uniform(0, 5)
        xd = mdl.rhs(t, x, u)
        vx = vx_fun(t)
        # with v_x_dot = F_L/m_tot - theta_dot v_z, rows z, theta, psi of the full equations vanish
        vxd = p.F_L / p.m_total - x[2] * x[0]
        M, r = fun([vx, x[0], x[2], x[4]], [x[3]], [0.0, u[0], u[1]],
                   [p.m, p.I, p.b, p.F_L, 0.0, 0.0, 0.0, 0.0], [[p.m_f], [p.a], [p.I_f], [0.0], [p.eps]])
        M = np.array(M, float)
        r = np.array(r, float).ravel()
        resid = M @ np.array([vxd, xd[0], xd[2], xd[4]]) - r
        np.testing.assert_allclose(resid[1:], 0.0, atol=1e-9 * np.abs(r).max())
        # ... while the dropped axial row does not vanish in general
        assert abs(resid[0]) > 0.0


def test_mimo_reduced_equals_printed_N_and_Gx_once_the_pitch_row_gets_eps_psi_dot():
    mdl = SloshMIMOReduced(v_x=12.0)
    for x, u in _random_points(7, 20, [2, 1, 0.5, 1.5, 1], [50, 20]):
        N, Gx, Gu = seed.reduced_N_Gx_Gu_printed(P0, x, 12.0)
        xd = mdl.rhs(0.0, x, u)
        ours = np.array([xd[0], xd[2], xd[4]])
        np.testing.assert_allclose(ours, np.linalg.solve(N, Gx + [0, P0.eps * x[4], 0] + Gu @ u), rtol=1e-10, atol=1e-12)
        assert np.max(np.abs(ours - np.linalg.solve(N, Gx + Gu @ u))) > 1e-4 * abs(x[4])


def test_mimo_reduced_default_v_x_is_the_thrust_ramp():
    mdl = SloshMIMOReduced(v_x0=7.0)
    assert mdl.v_x(10.0, mdl.default_x0()) == pytest.approx(7.0 + 10.0 * 2300.0 / 530.0)
    with pytest.raises(ValueError, match="v_x"):
        SloshMIMOReduced(v_x="fast")


def test_mimo_reduced_tracks_full_model_for_small_slosh_and_pitch():
    # The reduced model drops O(psi psi_ddot, rates^2) terms of the axial equation: errors are second order.
    full = SloshMIMOFull()
    red = SloshMIMOReduced()                      # v_x = F_L t / m_total, v_x(0) = 0
    amp = 1e-3
    xf = np.array([0.0, 0.0, amp, 0.0, amp, 0.0])
    xr = xf[1:].copy()
    h = 0.01
    for k in range(1000):
        t = k * h
        xf = rk4_step(full.rhs, t, xf, np.zeros(2), h)
        xr = rk4_step(red.rhs, t, xr, np.zeros(2), h)
    assert np.max(np.abs(xf[1:] - xr)) < 1e-2 * amp
    assert xf[0] == pytest.approx(red.v_x(10.0, xr), rel=1e-5)


# ----------------------------------------------------------------------------- gimbal (Sec. 5.2)
@pytest.mark.parametrize("p_gimbal", [-1.5, 0.0, 1.25, 4.0])
def test_gimbal_delta_column_is_F_L_times_FT_column_plus_F_L_p_times_M_column(p_gimbal):
    rng = np.random.default_rng(8)
    for order in ("reduced", "full"):
        mdl = SloshGimbal(p=p_gimbal, order=order)
        FL = mdl.params.F_L
        for _ in range(10):
            x = rng.normal(0, 0.7, mdl.n_states)
            G = mdl.g(0.0, x)
            np.testing.assert_allclose(G[:, 0], FL * G[:, 1] + FL * p_gimbal * G[:, 2], rtol=1e-11, atol=1e-15)
            # the 3x3 input matrix of the output rows (v_z_dot, theta_ddot, psi_ddot) is singular
            rows = [mdl.states.index(n) for n in ("v_z", "theta_dot", "psi_dot")]
            sv = np.linalg.svd(G[rows], compute_uv=False)
            assert sv[-1] < 1e-12 * sv[0]
            assert sv[1] > 1e-6 * sv[0]           # ... but of rank 2
    # the printed G_u has the same structure: column 1 = F_L (column 2 + p column 3) with l = b + p
    Gu = seed.gimbal_Gu_printed(P0, P0.b + 0.7)
    np.testing.assert_allclose(Gu[:, 0], P0.F_L * (Gu[:, 1] + 0.7 * Gu[:, 2]))


def test_gimbal_full_matches_sympy_lagrange_euler_derivation():
    mdl = SloshGimbal(order="full", p=0.8)
    for x, u in _random_points(9, 15, [5, 2, 1, 0.5, 1.5, 1], [0.05, 50, 20]):
        np.testing.assert_allclose(_nudot_of(mdl, mdl.rhs(0.0, x, u)), _sympy_nudot(mdl, 0.0, x, u),
                                   rtol=1e-9, atol=1e-11)


def test_gimbal_with_delta_zero_is_the_mimo_model():
    rng = np.random.default_rng(10)
    for g_mdl, m_mdl in ((SloshGimbal(order="full"), SloshMIMOFull()), (SloshGimbal(v_x=4.0), SloshMIMOReduced(v_x=4.0))):
        for _ in range(5):
            x = rng.normal(0, 0.5, g_mdl.n_states)
            u = rng.normal(0, [50, 20])
            np.testing.assert_allclose(g_mdl.rhs(0.0, x, np.r_[0.0, u]), m_mdl.rhs(0.0, x, u), rtol=1e-13, atol=1e-15)


# ----------------------------------------------------------------------------- multi-mass (Sec. 3.3)
def test_default_modes_keep_total_fuel_mass_and_first_mode_frequency():
    base = SloshParams()
    J = base.I_f + base.m_f * base.a**2
    w1 = math.sqrt(base.a_x * base.m_f * base.a / J)
    for n in (1, 2, 3, 5):
        modes = default_modes(base, n)
        assert sum(md.m for md in modes) == pytest.approx(base.m_f, rel=1e-12)
        w = [math.sqrt(base.a_x * md.m * md.l / (md.I + md.m * md.l**2)) for md in modes]
        assert w[0] == pytest.approx(w1, rel=1e-12)
        assert all(w[i] < w[i + 1] for i in range(n - 1))
        zeta = [md.eps / (2 * (md.I + md.m * md.l**2) * wi) for md, wi in zip(modes, w)]
        np.testing.assert_allclose(zeta, base.eps / (2 * J * w1), rtol=1e-12)
    one = default_modes(base, 1)[0]
    assert (one.m, one.l, one.I, one.h, one.eps) == pytest.approx((50.0, 0.21, 10.0, 0.0, 3.7))
    with pytest.raises(ValueError, match="n_modes"):
        default_modes(base, 0)


def test_multimass_with_one_default_mode_is_the_full_gimbal_model():
    rng = np.random.default_rng(12)
    mm = SloshMultiMass(n_modes=1)
    gf = SloshGimbal(order="full")
    for _ in range(10):
        x = rng.normal(0, 0.5, 6)
        u = rng.normal(0, [0.05, 50, 20])
        np.testing.assert_allclose(mm.rhs(0.0, x, u), gf.rhs(0.0, x, u), rtol=1e-12, atol=1e-14)


def _offset_multimass(order="full"):
    modes = (SloshMode(m=30.0, l=0.25, I=4.0, h=0.3, eps=2.0), SloshMode(m=12.0, l=0.12, I=0.5, h=-0.2, eps=1.0))
    return SloshMultiMass(modes=modes, m0=8.0, h0=0.4, I0=1.5, p=0.9, order=order)


def test_multimass_with_fixed_mass_and_pivot_offsets_matches_sympy_derivation_of_3_42():
    rng = np.random.default_rng(13)
    mdl = _offset_multimass()
    for _ in range(15):
        x = rng.normal(0, 0.7, mdl.n_states)
        u = rng.normal(0, [0.05, 50, 20])
        np.testing.assert_allclose(_nudot_of(mdl, mdl.rhs(0.0, x, u)), _sympy_nudot(mdl, 0.0, x, u),
                                   rtol=1e-9, atol=1e-11)


def test_multimass_printed_equations_3_44_to_3_47_hold_only_with_corrected_mb_bar():
    """(3.44)-(3.47) with m_f = m0 + sum m_i and m_bar b_bar = m b + m0 h0 - sum m_i h_i hold exactly;
    the printed m_bar b_bar = m b - sum m_i l_i leaves a residual."""
    rng = np.random.default_rng(14)
    mdl = _offset_multimass()
    par, mm = mdl.params, mdl.mm
    mf = mm.m0 + sum(md.m for md in mm.modes)
    for mbb, should_hold in ((mm.mb_bar(par), True), (par.m * par.b - sum(md.m * md.l for md in mm.modes), False)):
        worst = 0.0
        for _ in range(10):
            x = rng.normal(0, 0.7, mdl.n_states)
            u = rng.normal(0, [0.05, 50, 20])
            xd = mdl.rhs(0.0, x, u)
            vx, vz, thd = x[0], x[1], x[3]
            ax, az = xd[0] + thd * vz, xd[1] - thd * vx
            thdd = xd[3]
            dl, FT, M = u
            FL, b, l_g = par.F_L, par.b, mdl.l
            e1 = (mdl.m_tot * ax - FL
                  + sum(md.m * md.l * (thdd + xd[5 + 2 * i]) * math.sin(x[4 + 2 * i])
                        + md.m * md.l * (thd + x[5 + 2 * i]) ** 2 * math.cos(x[4 + 2 * i]) for i, md in enumerate(mm.modes))
                  + mbb * thd**2)
            e2 = (mdl.m_tot * az - FT - FL * dl + mbb * thdd
                  + sum(md.m * md.l * (thdd + xd[5 + 2 * i]) * math.cos(x[4 + 2 * i])
                        - md.m * md.l * (thd + x[5 + 2 * i]) ** 2 * math.sin(x[4 + 2 * i]) for i, md in enumerate(mm.modes)))
            e3 = []
            for i, md in enumerate(mm.modes):
                s, c = math.sin(x[4 + 2 * i]), math.cos(x[4 + 2 * i])
                e3.append((md.I + md.m * md.l**2) * (thdd + xd[5 + 2 * i])
                          - md.m * md.l * md.h * (thdd * c + thd**2 * s)
                          + md.m * md.l * (ax * s + az * c) + md.eps * x[5 + 2 * i])
            Ibar = mm.I_bar(par)
            e4 = (Ibar * thdd + mbb * az - M - FT * b - FL * l_g * dl
                  - sum(md.m * md.l * md.h * ((thdd + xd[5 + 2 * i]) * math.cos(x[4 + 2 * i])
                                               - (thd + x[5 + 2 * i]) ** 2 * math.sin(x[4 + 2 * i]))
                        + md.eps * x[5 + 2 * i] for i, md in enumerate(mm.modes)))
            worst = max(worst, abs(e1), abs(e2), abs(e4), *map(abs, e3))
        assert mf == pytest.approx(mdl.m_tot - par.m)
        if should_hold:
            assert worst < 1e-9
        else:
            assert worst > 1e-2


def test_multimass_energy_balance_and_reduced_variant_runs():
    mdl = _offset_multimass()
    mdl0 = SloshMultiMass(modes=[SloshMode(m=md.m, l=md.l, I=md.I, h=md.h, eps=0.0) for md in mdl.mm.modes],
                          m0=8.0, h0=0.4, I0=1.5, p=0.9)
    x0 = mdl0.default_x0() + np.array([0, 0.1, 0, 0.05, 0.3, -0.2, -0.4, 0.5])
    T, W, _ = _body_energy_run(mdl0, x0, lambda t: np.array([0.01 * math.sin(t), 30.0 * math.sin(t), 5.0]), 20.0, 0.005)
    assert np.max(np.abs((T - T[0]) - W)) < 1e-9 * np.max(np.abs(W))
    red = _offset_multimass("reduced")
    assert red.states.names == ("v_z", "theta", "theta_dot", "psi_1", "psi_dot_1", "psi_2", "psi_dot_2")
    x = _rk4_run(lambda t, y: red.rhs(t, y, np.zeros(3)), red.default_x0(), 5.0, 0.01)
    assert np.all(np.isfinite(x))
