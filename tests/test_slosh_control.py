"""Slosh controllers (seed Ch. 5): the adaptive designs beat their frozen twins on every shipped
scenario, estimates stay in their boxes, commands stay finite and bounded for any estimate or
state, vanishing denominators are damped and counted, the seed's own SISO laws fail, and the
Lyapunov function decreases as derived on plants whose f and g are exactly splines.
Design and numbers: docs/slosh_control.md."""
from __future__ import annotations

import copy
import logging
import math

import numpy as np
import pytest
import yaml

from spline_controller.adaptation import AdaptiveSpline
from spline_controller.bspline import TensorBSplineBasis, UniformBSplineBasis
from spline_controller.builders.slosh import build_sliding_controller, gimbal_null_space_map
from spline_controller.config import BuildContext
from spline_controller.controllers.slosh import SeedSISOController, SlidingSplineController, SplineBank
from spline_plant.description import describe
from spline_plant.engine import ControlAffinePlant, Signals
from spline_plant.models import make_model
from spline_stack.closed_loop import simulate
from spline_stack.scenario import ScenarioError, list_scenarios, load_scenario, parse_scenario
from spline_stack.simulate import scenario_metrics

SCENARIO_DIR = load_scenario("slosh_siso_sin").source.rsplit("/", 1)[0]


def _raw(name: str) -> dict:
    with open(f"{SCENARIO_DIR}/{name}.yaml") as fh:
        return yaml.safe_load(fh)


def _run(scn):
    """Closed loop of a scenario; returns (metrics, controller)."""
    plant = scn.build_plant()
    ref = scn.build_reference()
    ctl = scn.build_controller(describe(plant))
    res = simulate(plant, ctl, ref, duration=scn.duration, dt=scn.dt, x0=scn.x0(plant), substeps=scn.substeps)
    return scenario_metrics(scn, res), ctl, res


# ----------------------------------------------------------------------------- scenarios
def attitude_hold(d: dict) -> None:
    """A gimbal scenario with the attitude-hold reference of docs/slosh_control.md 4.7 (theta_d = 0,
    the v_z manoeuvre made by lateral force, so the fuel hangs at the quasi-static tilt
    -v_z_d'/a_x over the settled window) and the damping term's matching tilt c_q = -1/a_x."""
    d["reference"] = {"type": "sinusoids", "order": 2, "outputs": [
        {"terms": [{"amplitude": 0.3, "omega": 0.2}]}, {"terms": []}, {"terms": [], "tracked": False}]}
    d["controller"]["params"]["channels"][0]["slosh_damping"]["tilt"] = -0.2304


#: The gimbal scenarios ship the tilt-free reference (docs 4.8): it removes the settled tilt, so
#: over the settled window psi ~ 1e-5 rad and the psi-dependent part of f, which the frozen twin
#: cannot cancel, is hardly excited; both runs sit near their floors (~1e-6 m/s / ~1e-7 rad,
#: adaptive 0.3-0.9x frozen, docs 4.9; tests/test_slosh_damping.py checks adaptive <= frozen
#: there). The margin this test asks for (0.35x) is checked where the uncertainty is excited: on
#: the same scenarios with the attitude-hold reference (``attitude_hold``).
ATTITUDE_HOLD = {"slosh_gimbal_track", "slosh_multimass_robust", "slosh_multimass_heavy_robust"}

# (scenario, tracked output indices, max ratio adaptive/frozen of rms_e_settled, horizon [s] or None)
ADAPTIVE = [
    ("slosh_siso_sin", [0], 0.10, None),
    ("slosh_siso_sincos", [0], 0.05, None),
    ("slosh_gimbal_track", [0, 1], 0.35, 40.0),
    ("slosh_multimass_robust", [0, 1], 0.35, 40.0),
    ("slosh_multimass_heavy_robust", [0, 1], 0.35, 40.0),
    ("slosh_multimass_siso_robust", [1], 0.05, 40.0),
]


@pytest.mark.parametrize("name,tracked,ratio,horizon", ADAPTIVE, ids=[a[0] for a in ADAPTIVE])
def test_adaptive_beats_its_frozen_twin_estimates_stay_in_boxes(name, tracked, ratio, horizon):
    out = {}
    for suffix in ("", "_frozen"):
        scn = load_scenario(name + suffix)
        if name in ATTITUDE_HOLD:
            d = _raw(name + suffix)
            attitude_hold(d)
            scn = parse_scenario(d, name + suffix)
        if horizon is not None:  # shortened: the settled window starts at half the horizon
            scn = scn.replace(duration=horizon, settle_time=horizon / 2)
        m, ctl, res = _run(scn)
        out[suffix] = m
        assert np.all(np.isfinite(res.u)) and np.all(np.isfinite(res.x))
        assert ctl.in_boxes()
        d = ctl.diagnostics()
        # nominal runs never need the safety nets
        assert d["saturated"] == 0 and d["singular_allocation"] == 0 and d["nonfinite_commands"] == 0
        # internal (slosh) dynamics stay bounded: |psi| < 0.2 rad (11.5 deg) from psi0 = 5 deg
        psi_cols = [i for i, n in enumerate(res.states.names) if n.startswith("psi") and "dot" not in n]
        assert np.max(np.abs(res.x[:, psi_cols])) < 0.2
    for i in tracked:
        a, f = out[""]["rms_e_settled"][i], out["_frozen"]["rms_e_settled"][i]
        assert a < ratio * f, (name, out[""]["outputs"][i], a, f)


def test_every_adaptive_slosh_scenario_has_a_frozen_twin():
    names = set(list_scenarios())
    adaptive = [n for n in names if n.startswith("slosh_") and not n.endswith("_frozen")]
    assert len(adaptive) >= 7
    for n in adaptive:
        assert f"{n}_frozen" in names, n
    tested = {a[0] for a in ADAPTIVE} | {"slosh_siso_seed_sin"}
    assert set(adaptive) == tested


def test_slosh_siso_seed_sin_learns_nothing_and_is_beaten_by_the_sliding_design():
    """The seed's laws with eps = theta_hat^T phi only shrink the estimates; (5.45) saturates."""
    m_seed, ctl, _ = _run(load_scenario("slosh_siso_seed_sin"))
    m_frozen, _, _ = _run(load_scenario("slosh_siso_seed_sin_frozen"))
    m_ours, _, _ = _run(load_scenario("slosh_siso_sin"))
    a, f, o = (m["rms_e_settled"][0] for m in (m_seed, m_frozen, m_ours))
    assert a > 0.9 * f                      # adaptation does not help (it learns nothing)
    assert o < a / 50                       # our design: 50x smaller settled error
    d = ctl.diagnostics()
    assert d["denominator_guard"] > 0 and d["saturated"] > 0.5 * d["updates"]
    est = ctl.estimates()
    theta0 = 0.0056
    assert np.all(est["g2"] <= theta0) and np.min(est["g2"]) < 0.9 * theta0   # decayed, never grew
    assert np.all(est["f2"] == 0.0)         # epsilon = theta^T phi = 0 at theta = 0: nothing moves
    assert a > 0.5 * (2 * math.pi / 180) / math.sqrt(2)   # error of the order of the reference itself


def test_slosh_siso_sin_sampled_loop_converges_at_first_order_in_dt():
    """Refinement in the control period h: the differences between runs at h, h/2, h/4 halve.

    Expected order p = 1. At t_k = k h the controller computes u_k from x_k and holds it over
    the period (zero-order hold), and every adaptive law is one explicit-Euler step per
    sample; both are consistent one-step methods of order 1 for the continuous-time closed
    loop (local error O(h^2): over one period the held u_k differs from the continuous
    feedback by O(h), and Euler's local error is O(h^2)). The plant's RK4 step adds only
    O(h^4). The loop is smooth along this run (tanh boundary layer, no saturation, no damped
    allocation, no skipped adaptation: asserted below), so the sampled trajectory expands as
    x_h(t) = x(t) + h c(t) + O(h^2), and D(h) = max_k |x_h(t_k) - x_{h/2}(t_k)| = h |c| / 2
    + O(h^2): D(h) / D(h/2) = 2^p + O(h) = 2 + O(h), closer to 2 as h shrinks. Richardson:
    the scenario's own 10 ms run is off the h -> 0 loop by about D(10 ms) / (2^p - 1).
    """
    T = 20.0
    hs = (0.02, 0.01, 0.005, 0.0025)
    x, e = {}, {}
    for h in hs:
        scn = load_scenario("slosh_siso_sin").replace(dt=h, duration=T, settle_time=T / 2)
        _, ctl, res = _run(scn)
        d = ctl.diagnostics()
        assert d["saturated"] == 0 and d["singular_allocation"] == 0 and d["adapt_skipped"] == 0
        step = int(round(hs[0] / h))  # compare on the coarsest grid t_k = k * 0.02
        x[h], e[h] = res.x[::step], res.e[::step, 0]
    D = {a: np.max(np.abs(x[a] - x[b]), axis=0) for a, b in zip(hs, hs[1:])}  # per state
    dev = []
    for a, b in zip(hs, hs[1:-1]):
        ratio = D[a] / D[b]
        np.testing.assert_allclose(ratio, 2.0 ** 1, atol=0.1, err_msg=f"h={a}: {ratio}")
        dev.append(np.max(np.abs(ratio - 2.0)))
    assert dev[1] < 0.75 * dev[0], dev  # the ratio approaches 2 as h shrinks
    # the scenario's dt = 10 ms: its extrapolated discretisation error in e is < 10 % of the
    # settled tracking error (measured here: 5 %)
    err_10ms = np.max(np.abs(e[0.01] - e[0.005])) / (2.0 ** 1 - 1.0)
    settled = np.max(np.abs(e[0.005][len(e[0.005]) // 2:]))
    assert err_10ms < 0.1 * settled, (err_10ms, settled)


# ----------------------------------------------------------------------------- bank
@pytest.mark.parametrize("dims,sigma,nu,d0,deadzone", [
    (1, 0.0, 0.0, 0.0, "smooth"), (1, 0.2, 0.0, 0.0, "smooth"), (2, 0.0, 0.0, 0.0, "smooth"),
    (2, 0.2, 0.0, 0.0, "smooth"), (3, 0.1, 0.0, 0.0, "smooth"), (4, 0.0, 0.0, 0.0, "smooth"),
    (2, 0.0, 0.0, 3.0, "smooth"), (2, 0.1, 0.0, 3.0, "switch"), (1, 0.0, 0.05, 0.0, "smooth"),
    (2, 0.1, 0.05, 2.0, "smooth"), (2, 0.0, 5.0, 0.0, "smooth")])
def test_spline_bank_matches_adaptive_spline_sample_by_sample(dims, sigma, nu, d0, deadzone):
    """Every law the bank runs (gradient, sigma- and e-modification, both dead zones; nu = 5
    makes dt gamma nu |s| > 1 on some samples, the floored leakage) is AdaptiveSpline.adapt's,
    with the dead zone and e-modification reading the error s (not the signal s v)."""
    rng = np.random.default_rng(10 + dims)
    axes = [UniformBSplineBasis(-1, 1, 4), UniformBSplineBasis(0, 2, 3), UniformBSplineBasis(-2, 1, 2, 3),
            UniformBSplineBasis(-1, 1, 1)][:dims]
    basis = axes[0] if dims == 1 else TensorBSplineBasis(axes)
    size = basis.size
    laws = dict(sigma=sigma, nu=nu, d0=d0, deadzone=deadzone)
    specs = [dict(theta0=rng.uniform(-0.5, 0.5, size), gamma=3.0, lower=-1.0, upper=1.0, **laws),
             dict(theta0=0.3, gamma=0.5, lower=rng.uniform(-2, -0.5, size), upper=rng.uniform(0.5, 2, size),
                  **laws)]
    ref = [AdaptiveSpline(basis, **s) for s in specs]
    bank = SplineBank([(AdaptiveSpline(basis, **s), tuple(range(dims))) for s in specs])
    for _ in range(400):
        z = list(rng.uniform(-2.5, 2.5, dims))  # also outside the domains (clamped)
        vals = bank.evaluate(z)
        want = [r(np.array(z)) if dims > 1 else r(z[0]) for r in ref]
        np.testing.assert_allclose(vals, want, rtol=1e-12, atol=1e-13)
        sig = list(rng.normal(0, 5, 2))
        err = [sig[0], sig[1] * rng.uniform(0.2, 2.0)]  # member 1: a g law, signal = s v
        bank.adapt(0.01, sig, err)
        for r, s, e in zip(ref, sig, err):
            r.adapt(0.01, s, e)
        for j, r in enumerate(ref):
            np.testing.assert_allclose(bank.theta(j), r.theta, rtol=1e-11, atol=1e-13)
    assert bank.in_boxes()


# ----------------------------------------------------------------------------- allocation
def test_gimbal_null_space_map_reproduces_the_lateral_force_and_moment_and_is_weighted_min_norm():
    rng = np.random.default_rng(2)
    for p in (-1.5, 0.0, 1.25, 4.0):
        plant = make_model("slosh_gimbal", p=p)
        scale = (0.035, 50.0, 50.0)
        P = gimbal_null_space_map(plant.params.F_L, p, scale)
        C = np.array([[plant.params.F_L, 1.0, 0.0], [plant.params.F_L * p, 0.0, 1.0]])
        Wi = np.diag(scale)
        for _ in range(20):
            v = rng.normal(0, 50, 2)
            u = P @ v
            np.testing.assert_allclose(C @ u, v, rtol=1e-12, atol=1e-9)     # F_z, M_c reproduced
            # independent route: min |W^-1 u| s.t. C u = v  <=>  u = W pinv(C W) v
            np.testing.assert_allclose(u, Wi @ np.linalg.pinv(C @ Wi) @ v, rtol=1e-9, atol=1e-12)
            x = plant.default_x0() + rng.normal(0, 0.05, plant.n_states)
            G = plant.g(rng.uniform(0, 50), x)
            # the plant feels only (F_z, M_c): g u = g_FT F_z + g_M M_c
            np.testing.assert_allclose(G @ u, G[:, 1] * v[0] + G[:, 2] * v[1], rtol=1e-9, atol=1e-15)


def test_v_z_drift_minus_the_kinematic_term_does_not_depend_on_v_x():
    """The ``kinematic`` channel option: v_z_dot = theta_dot v_x + a_z with a_z (and theta_ddot,
    psi_ddot) independent of v_x, so the spline learns a v_x-free function (reduced model, v_x(t))."""
    rng = np.random.default_rng(3)
    plant = make_model("slosh_gimbal")
    for _ in range(20):
        x = rng.normal(0, [0.5, 0.05, 0.05, 0.2, 0.5])
        fs = [plant.f(t, x) for t in (0.0, 17.0, 93.0)]
        vx = [plant.v_x_of_t(t) for t in (0.0, 17.0, 93.0)]
        az = [f[0] - x[2] * v for f, v in zip(fs, vx)]
        np.testing.assert_allclose(az, az[0], rtol=0, atol=1e-12)
        for row in (2, 4):
            np.testing.assert_allclose([f[row] for f in fs], fs[0][row], rtol=0, atol=1e-12)
        gs = [plant.g(t, x) for t in (0.0, 93.0)]
        np.testing.assert_allclose(gs[0], gs[1], rtol=1e-13, atol=0)


def test_siso_jet_map_makes_the_one_mode_body_model_the_damped_siso_model():
    """(delta, F_T, M) = (0, F_T, d F_T) on the body-frame model with one mode gives the damped SISO
    model's theta_ddot and theta_f_ddot for any translation (v_x, v_z): the SISO controller sees the
    plant it was designed for, plus damping, translation and (N > 1) the other modes."""
    rng = np.random.default_rng(4)
    siso = make_model("slosh_siso", damped=True)
    body = make_model("slosh_multimass", n_modes=1)
    d = _raw("slosh_multimass_siso_robust")
    scn = parse_scenario(dict(d, plant={"model": "slosh_multimass", "params": {"n_modes": 1}}))
    ctl = scn.build_controller(describe(body))
    P = ctl.input_map[:, 0]
    np.testing.assert_allclose(P, [0.0, 1.0, body.params.d])
    for _ in range(20):
        th, thd, thfd, psi = rng.normal(0, 0.3, 4)
        xs = np.array([th, thd, thfd, psi])
        xb = np.array([rng.normal(0, 100), rng.normal(0, 5), th, thd, psi, thfd - thd])
        F = rng.normal(0, 30)
        ds, db = siso.rhs(0.0, xs, np.array([F])), body.rhs(0.0, xb, P * F)
        np.testing.assert_allclose([db[3], db[3] + db[5]], [ds[1], ds[2]], rtol=1e-10, atol=1e-12)


def _alloc_ctl(n_rows: int, n_in: int, g_floor: float = 0.05) -> SlidingSplineController:
    from spline_controller.controllers.slosh import Feature, SlidingChannel
    feats = [Feature("y", 0)]
    chans = [SlidingChannel(f"c{i}", 0, 0, k=1.0) for i in range(n_rows)]
    return SlidingSplineController(feats, chans, [0.0] * n_rows, [(0,)] * n_rows,
                                   [[1.0] * n_in for _ in range(n_rows)], [[(0,)] * n_in] * n_rows,
                                   g_floor=g_floor)


@pytest.mark.parametrize("n_rows,n_in", [(1, 1), (1, 3), (2, 2), (2, 3), (3, 3)])
def test_allocation_is_exact_min_norm_when_conditioned_and_bounded_otherwise(n_rows, n_in):
    rng = np.random.default_rng(n_rows * 10 + n_in)
    ctl = _alloc_ctl(n_rows, n_in)
    for _ in range(300):
        A = rng.normal(0, 1, (n_rows, n_in))
        if rng.uniform() < 0.5:  # make it (nearly) rank deficient or tiny
            A[-1] = rng.uniform(0, 1e-3) * A[0] + rng.normal(0, 1e-9, n_in)
            if rng.uniform() < 0.3:
                A *= 1e-4
        w = rng.normal(0, 1, n_rows)
        y = np.array(ctl._allocate(A.tolist(), w.tolist()))
        smin = np.linalg.svd(A, compute_uv=False)[-1] if n_rows <= n_in else 0.0
        if smin**2 > ctl.g_floor**2 * (1 + 1e-9):
            assert ctl._mu == 0.0
            np.testing.assert_allclose(A @ y, w, rtol=1e-9, atol=1e-9)            # exact
            np.testing.assert_allclose(y, np.linalg.pinv(A) @ w, rtol=1e-7, atol=1e-9)  # min norm
        else:
            assert ctl._mu > 0.0
        assert np.linalg.norm(y) <= np.linalg.norm(w) / ctl.g_floor * (1 + 1e-9)


def test_slosh_gimbal_track_boxes_keep_the_allocation_away_from_singularity():
    """Sign-definite entries g(F_z->v_z) > 0, g(M_c->v_z) < 0, g(F_z->theta) >= 0, g(M_c->theta) > 0
    make det(G_hat) >= lo(v_z,F) lo(theta,M) > 0 for every estimate in the boxes (partition of
    unity), hence sigma_min of the normalised matrix stays above g_floor: the guard never fires."""
    scn = load_scenario("slosh_gimbal_track")
    plant = scn.build_plant()
    ctl = scn.build_controller(describe(plant))
    rng = np.random.default_rng(5)
    smins = []
    for _ in range(3000):
        for j in range(ctl.bank.size):
            a = ctl.bank.member(j)
            corner = rng.uniform() < 0.5
            th = np.where(rng.uniform(size=a.size) < 0.5, a.lower, a.upper) if corner else rng.uniform(a.lower, a.upper)
            ctl.bank.set_theta(j, th)
        vals = ctl.bank.evaluate([rng.uniform(-0.5, 0.5), rng.uniform(-1, 1)] + [0.0] * 3)
        G = np.array([[vals[ctl._gm[i][j]] for j in range(2)] for i in range(2)])
        A = np.diag([1 / c.accel_scale for c in ctl.channels]) @ G @ np.diag(ctl.input_scale)
        smins.append(np.linalg.svd(A, compute_uv=False)[-1])
    bound = ctl.sigma_min_bound()
    assert bound > ctl.g_floor                 # analytic: the guard can never fire
    assert min(smins) >= bound * (1 - 1e-12)   # and sampling never beats the analytic bound


# ----------------------------------------------------------------------------- robustness of commands
def _controllers():
    out = {}
    for name in ("slosh_siso_sin", "slosh_gimbal_track", "slosh_multimass_siso_robust", "slosh_siso_seed_sin"):
        scn = load_scenario(name)
        plant = scn.build_plant()
        out[name] = (scn.build_controller(describe(plant)), plant, scn.build_reference())
    # the seed-like allocation: all six g_hat_ij over (delta, F_T, M), weighted min norm
    d = _raw("slosh_gimbal_track")
    p = d["controller"]["params"]
    p["inputs"] = ["delta", "F_T", "M"]
    p.pop("input_map")
    p["input_scale"] = [0.035, 50.0, 50.0]
    p["u_max"] = [0.5, 5000.0, 5000.0]
    G0 = make_model("slosh_gimbal", m_f=1e-6, I_f=1e-6).g(0.0, np.zeros(5))
    for i, ch in enumerate(p["channels"]):
        base = dict(ch["g_hat"][0])
        row = G0[[0, 2][i]]
        ch["g_hat"] = [dict(base, theta0=float(v), lower=float(v - 0.5 * abs(v) - 1e-6),
                            upper=float(v + 0.5 * abs(v) + 1e-6), gamma=1e-4) for v in row]
    scn = parse_scenario(d)
    plant = scn.build_plant()
    out["gimbal_six_g"] = (scn.build_controller(describe(plant)), plant, scn.build_reference())
    return out


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_commands_are_finite_and_bounded_for_adversarial_estimates_states_and_references():
    rng = np.random.default_rng(7)
    for name, (ctl, plant, ref) in _controllers().items():
        ctl.reset()
        n = plant.n_states
        r0 = ref.evaluate(0.0)
        for trial in range(400):
            if isinstance(ctl, SlidingSplineController):
                for j in range(ctl.bank.size):   # any estimate in the box, corners included
                    a = ctl.bank.member(j)
                    ctl.bank.set_theta(j, np.where(rng.uniform(size=a.size) < 0.5, a.lower, a.upper)
                                       if trial % 2 else rng.uniform(a.lower, a.upper))
            scale = 10.0 ** rng.uniform(-3, 8 if trial % 7 else 300)
            x = rng.normal(0, 1, n) * scale
            r = r0 + rng.normal(0, 1, r0.shape) * 10.0 ** rng.uniform(-3, 4)
            u = ctl.update(float(trial) * 0.01, 0.01, x, r)
            assert u.shape == (plant.n_inputs,) and np.all(np.isfinite(u)), (name, x, u)
            if isinstance(ctl, SlidingSplineController) and ctl.counters["nonfinite_commands"] == 0:
                v = np.array(ctl.virtual_command) / ctl.input_scale
                wn = np.linalg.norm(ctl.normalised_demand)
                if np.isfinite(wn):
                    assert np.linalg.norm(v) <= wn / ctl.g_floor * (1 + 1e-9) + 1e-300
                assert np.all(np.abs(ctl.virtual_command) <= ctl.u_max)
            if isinstance(ctl, SeedSISOController):
                assert abs(u[0]) <= ctl.u_max
        if isinstance(ctl, SlidingSplineController):
            assert ctl.in_boxes()
        # a NaN state is "no data": the last command is held
        before = ctl.update(5.0, 0.01, plant.default_x0(), r0)
        held = ctl.update(5.01, 0.01, np.full(n, np.nan), r0)
        np.testing.assert_array_equal(before, held)


def test_vanishing_g_hat_yields_a_bounded_command_and_a_counted_warning(caplog):
    d = _raw("slosh_siso_sin")
    g = d["controller"]["params"]["channels"][0]["g_hat"][0]
    g.update(theta0=0.0, lower=0.0)            # the box admits g_hat = 0
    scn = parse_scenario(d)
    plant = scn.build_plant()
    with caplog.at_level(logging.WARNING, logger="spline_controller"):
        ctl = scn.build_controller(describe(plant))     # construction warns about the box
        assert any("admits |g_hat| -> 0" in r.getMessage() for r in caplog.records)
        caplog.clear()
        r = scn.build_reference().evaluate(0.0)
        u = ctl.update(0.0, 0.01, plant.default_x0(), r)
    # g_hat = 0: A = [0], mu = g_floor^2, y = 0 * w / mu = 0: a bounded (zero) command
    assert np.all(np.isfinite(u)) and abs(u[0]) <= 1e-12
    assert ctl.counters["singular_allocation"] == 1
    assert any("nearly singular" in rec.getMessage() for rec in caplog.records)
    # a tiny g_hat: |u| <= |W| / (g_floor * accel_scale / input_scale) instead of |W| / g_hat
    ctl.bank.set_theta(0, np.full(ctl.bank.member(0).size, 1e-9))
    ctl.bank.set_theta(1, np.full(ctl.bank.member(1).size, 0.0))
    u = ctl.update(0.01, 0.01, plant.default_x0(), r)
    W = ctl.normalised_demand[0] * ctl.channels[0].accel_scale
    assert abs(u[0]) <= abs(W) / (ctl.g_floor * ctl.channels[0].accel_scale / ctl.input_scale[0]) * (1 + 1e-9)
    assert ctl.counters["singular_allocation"] == 2


def test_rank_deficient_gimbal_estimate_yields_a_bounded_command_and_a_counted_warning(caplog):
    d = _raw("slosh_gimbal_track")
    for g in d["controller"]["params"]["channels"][1]["g_hat"]:
        g.update(lower=-1.0e-3)                # a box that admits a zero theta row
    scn = parse_scenario(d)
    plant = scn.build_plant()
    ctl = scn.build_controller(describe(plant))
    for j in ctl._gm[1]:
        ctl.bank.set_theta(j, np.zeros(ctl.bank.member(j).size))
    r = scn.build_reference().evaluate(0.0)
    with caplog.at_level(logging.WARNING, logger="spline_controller"):
        u = ctl.update(0.0, 0.01, plant.default_x0(), r)
    assert np.all(np.isfinite(u))
    assert ctl.counters["singular_allocation"] == 1 and ctl._mu > 0
    assert any("nearly singular" in rec.getMessage() for rec in caplog.records)
    v = np.array(ctl.virtual_command) / ctl.input_scale
    assert np.linalg.norm(v) <= np.linalg.norm(ctl.normalised_demand) / ctl.g_floor * (1 + 1e-9)


def test_seed_siso_vanishing_denominator_is_guarded_and_counted(caplog):
    d = _raw("slosh_siso_seed_sin")
    p = d["controller"]["params"]
    for k in ("g2", "g3"):
        p[k] = dict(p[k], theta0=0.0, lower=0.0)
    scn = parse_scenario(d)
    plant = scn.build_plant()
    ctl = scn.build_controller(describe(plant))
    r = scn.build_reference().evaluate(0.0)
    with caplog.at_level(logging.WARNING, logger="spline_controller"):
        u = ctl.update(0.0, 0.01, plant.default_x0(), r)
    assert np.isfinite(u[0]) and abs(u[0]) <= ctl.u_max
    assert ctl.counters["denominator_guard"] == 1
    assert any("guarded" in rec.getMessage() for rec in caplog.records)


# ----------------------------------------------------------------------------- Lyapunov, ideal plants
def _spline_value(basis, theta, z):
    if isinstance(basis, UniformBSplineBasis):
        start, v = basis.sparse(float(z[0]))
        return float(np.dot(theta[start:start + len(v)], v))
    idx, v = basis.sparse(np.asarray(z, dtype=float))
    return float(theta[idx] @ v)


class _IdealSISO(ControlAffinePlant):
    """theta_ddot = f*(psi, psi_dot) + g*(psi) F_T with f*, g* exactly splines; the fuel angle
    obeys theta_f_ddot = -4 psi - 0.5 psi_dot (psi_dot = theta_f_dot - theta_dot)."""

    states = Signals(("theta", "theta_dot", "theta_f_dot", "psi"), ("rad", "rad/s", "rad/s", "rad"))
    inputs = Signals(("F_T",), ("N",))
    outputs = Signals(("theta",), ("rad",))

    def __init__(self, Bf, tf, Bg, tg):
        self.Bf, self.tf, self.Bg, self.tg = Bf, tf, Bg, tg

    def f(self, t, x):
        psid = x[2] - x[1]
        return np.array([x[1], _spline_value(self.Bf, self.tf, (x[3], psid)), -4 * x[3] - 0.5 * psid, psid])

    def g(self, t, x):
        return np.array([[0.0], [_spline_value(self.Bg, self.tg, (x[3],))], [0.0], [0.0]])

    def output(self, x):
        return x[:1].copy()

    def default_x0(self):
        return np.array([0.03, 0.0, 0.0, 0.08])


class _IdealTwoOutput(ControlAffinePlant):
    """v_z_dot = f1*(psi, psi_dot) + g11* F_z + g12* M_c, theta_ddot = f2* + g21* F_z + g22* M_c
    (all exactly splines), psi_ddot = -4 psi - 0.5 psi_dot - 0.3 theta_ddot."""

    states = Signals(("v_z", "theta", "theta_dot", "psi", "psi_dot"), ("m/s", "rad", "rad/s", "rad", "rad/s"))
    inputs = Signals(("F_z", "M_c"), ("N", "N*m"))
    outputs = Signals(("v_z", "theta"), ("m/s", "rad"))

    def __init__(self, Bf, tf, Bg, tg):
        self.Bf, self.tf, self.Bg, self.tg = Bf, tf, Bg, tg  # tf: 2 vectors, tg: 2x2 vectors

    def _fg(self, x):
        f = [_spline_value(self.Bf, th, (x[3], x[4])) for th in self.tf]
        G = np.array([[_spline_value(self.Bg, th, (x[3],)) for th in row] for row in self.tg])
        return f, G

    def f(self, t, x):
        f, _ = self._fg(x)
        return np.array([f[0], x[2], f[1], x[4], -4 * x[3] - 0.5 * x[4] - 0.3 * f[1]])

    def g(self, t, x):
        _, G = self._fg(x)
        out = np.zeros((5, 2))
        out[0], out[2], out[4] = G[0], G[1], -0.3 * G[1]
        return out

    def output(self, x):
        return x[[0, 1]].copy()

    def default_x0(self):
        return np.array([0.05, 0.03, 0.0, 0.08, 0.0])


def _lyapunov_run(plant, ctl, ref, theta_star, duration, dt):
    """Run the loop by hand; V_k = sum s_i^2/2 + sum theta_tilde^T Gamma^-1 theta_tilde / 2 with
    theta_hat_k (before the update at sample k) and s_k (computed at sample k)."""
    x = plant.default_x0()
    ctl.reset()
    V, S2 = [], []
    gam = [ctl.bank.member(j).gamma for j in range(ctl.bank.size)]
    for k in range(int(round(duration / dt))):
        t = k * dt
        th = [ctl.bank.theta(j) for j in range(ctl.bank.size)]
        u = ctl.update(t, dt, x, ref.evaluate(t))
        s = np.array(ctl.sliding)
        V.append(0.5 * s @ s + sum(0.5 * np.sum((a - b) ** 2 / g) for a, b, g in zip(th, theta_star, gam)))
        S2.append(sum(ch.k * si**2 for ch, si in zip(ctl.channels, s)))
        x = plant.step(t, x, u, dt, 1)
    return np.array(V), np.array(S2)


def test_lyapunov_function_decreases_as_derived_on_an_ideal_siso_plant():
    """With f, g exactly splines on the controller's bases, sigma = 0, no bound and theta* inside
    the boxes, V' = -k s^2: V falls monotonically (up to O(dt^2) per step) and V(T) - V(0) equals
    -int k s^2 dt within 3 %."""
    rng = np.random.default_rng(11)
    Bf = TensorBSplineBasis([UniformBSplineBasis(-0.25, 0.25, 4), UniformBSplineBasis(-0.6, 0.6, 3)])
    Bg = UniformBSplineBasis(-0.25, 0.25, 2)
    tf = rng.uniform(-0.05, 0.05, Bf.size)
    tg = rng.uniform(0.002, 0.004, Bg.size)
    plant = _IdealSISO(Bf, tf, Bg, tg)
    d = _raw("slosh_siso_sin")
    p = d["controller"]["params"]
    ch = p["channels"][0]
    ch["g_hat"][0].update(theta0=0.005)
    ch["f_hat"].update(gamma=5.0)
    ctl = build_sliding_controller(p, describe(plant), BuildContext(), "controller.params")
    ref = parse_scenario(d).build_reference()
    dt = 1e-3
    V, S2 = _lyapunov_run(plant, ctl, ref, [tf, tg], 8.0, dt)
    assert np.max(np.diff(V)) <= 1e-6 * V[0]
    predicted = -np.sum(S2[:-1]) * dt
    assert abs((V[-1] - V[0]) - predicted) < 0.03 * abs(predicted), (V[-1] - V[0], predicted)


@pytest.mark.parametrize("g_gain,projection_active,horizon,damped", [
    (1e-3, False, 6.0, False), (1e-2, True, 2.0, False), (1e-3, False, 6.0, True), (1e-2, True, 2.0, True)])
def test_lyapunov_function_decreases_as_derived_on_an_ideal_two_output_plant(g_gain, projection_active, horizon,
                                                                            damped):
    """Two channels (v_z: s = e + c int e; theta: s = e_dot + lam e), two inputs, six exact
    splines. Without projection V(T) - V(0) = -int sum k_i s_i^2 dt (3 %); when a g estimate runs
    into its box (gain 1e-2: g(F_z -> theta) hits 0 within 0.05 s) projection only removes more:
    V(T) - V(0) <= -int sum k_i s_i^2 dt. V is monotone in both cases. ``damped``: with the shipped
    slosh-damping term in the v_z channel (s += a (psi - c_q v_z_d'), docs 4.7) the same holds, as
    derived (s' gets a chi', which is measured, so the error equation is unchanged); without it
    (the term removed) the design of section 4."""
    rng = np.random.default_rng(12)
    Bf = TensorBSplineBasis([UniformBSplineBasis(-0.25, 0.25, 4), UniformBSplineBasis(-0.6, 0.6, 3)])
    Bg = UniformBSplineBasis(-0.25, 0.25, 2)
    tf = [rng.uniform(-0.05, 0.05, Bf.size), rng.uniform(-0.01, 0.01, Bf.size)]
    lo = [[1e-3, -4e-3], [1e-4, 1.5e-3]]     # true values (sign pattern of slosh_gimbal_track)
    hi = [[3e-3, -2e-3], [5e-4, 3e-3]]
    tg = [[rng.uniform(lo[i][j], hi[i][j], Bg.size) for j in range(2)] for i in range(2)]
    box_lo = [[5e-4, -6e-3], [0.0, 1e-3]]    # the controller's boxes
    box_hi = [[5e-3, -5e-4], [1.5e-3, 5e-3]]
    plant = _IdealTwoOutput(Bf, tf, Bg, tg)
    d = _raw("slosh_gimbal_track")
    p = d["controller"]["params"]
    p.pop("input_map")
    p["inputs"] = ["F_z", "M_c"]
    assert "slosh_damping" in p["channels"][0]
    if not damped:
        p["channels"][0].pop("slosh_damping")
    # k_theta = 2 (the shipped 6 makes the O((k dt)^2) one-step residual 9x larger than the
    # monotonicity tolerance below was set for; the identity itself does not depend on k)
    p["channels"][1]["k"] = 2.0
    # the identity is the plain gradient law's: no leakage, no dead zone (the shipped v_z laws stop
    # while |s| <= d0, where V' = -k s^2 - s theta_tilde^T phi need not be negative); f gains 50
    # and 10 (the shipped 150 and 20 make the one-step Euler residual, O(dt^2 gamma |phi|^2 s^2),
    # larger than the monotonicity tolerance below; the identity does not depend on gamma)
    for i, ch in enumerate(p["channels"]):
        ch.pop("bound")
        ch["kinematic"] = False
        ch["f_hat"].update(sigma=0.0, d0=0.0, gamma=(50.0, 10.0)[i])
        for j, g in enumerate(ch["g_hat"]):
            g.update(sigma=0.0, d0=0.0, lower=box_lo[i][j], upper=box_hi[i][j], theta0=0.5 * (lo[i][j] + hi[i][j]),
                     gamma=g_gain)
    # the two outputs' reference: v_z_d = 0.3 sin 0.2t, theta_d = 0 (the ideal plant has no v_x to
    # pitch against); the damping term with the tilt c_q = -0.2304 of that reference (docs 4.7)
    d["reference"] = {"type": "sinusoids", "order": 2,
                      "outputs": [{"terms": [{"amplitude": 0.3, "omega": 0.2}]}, {"terms": []}]}
    if damped:
        p["channels"][0]["slosh_damping"]["tilt"] = -0.2304
    ctl = build_sliding_controller(p, describe(plant), BuildContext(), "controller.params")
    ref = parse_scenario(d).build_reference()
    dt = 1e-3
    V, S2 = _lyapunov_run(plant, ctl, ref, tf + [tg[0][0], tg[0][1], tg[1][0], tg[1][1]], horizon, dt)
    assert np.max(np.diff(V)) <= 1e-6 * V[0]
    predicted = -np.sum(S2[:-1]) * dt
    dV = V[-1] - V[0]
    if projection_active:
        assert dV < predicted
        if not damped:
            assert dV < predicted - 0.5 * abs(predicted)   # projection removed a lot more
    else:
        assert abs(dV - predicted) < 0.03 * abs(predicted), (dV, predicted)


# ----------------------------------------------------------------------------- scenario errors
def _bad(mutate, base="slosh_gimbal_track"):
    d = copy.deepcopy(_raw(base))
    mutate(d)
    scn = parse_scenario(d)
    scn.build_controller()


@pytest.mark.parametrize("base,mutate,field", [
    ("slosh_gimbal_track", lambda d: d["controller"]["params"]["channels"][0]["f_hat"].__setitem__("inputs", ["phi", "psi"]),
     "controller.params.channels[0].f_hat.inputs[0]"),
    ("slosh_gimbal_track", lambda d: d["controller"]["params"]["input_map"].__setitem__("rule", "magic"),
     "controller.params.input_map.rule"),
    ("slosh_gimbal_track", lambda d: d["controller"]["params"]["channels"][1]["g_hat"].pop(),
     "controller.params.channels[1].g_hat"),
    ("slosh_gimbal_track", lambda d: d["reference"].__setitem__("order", 1), "reference.order"),
    ("slosh_gimbal_track", lambda d: d["controller"]["params"]["channels"][0].__setitem__("lam", 1.0),
     "controller.params.channels[0]"),
    ("slosh_siso_sin", lambda d: d["controller"]["params"]["channels"][0].__setitem__("kinematic", True),
     "controller.params.channels"),
    ("slosh_siso_sin", lambda d: d["controller"]["params"]["channels"][0].__setitem__("output", "v_z"),
     "controller.params.channels[0].output"),
    ("slosh_siso_seed_sin", lambda d: d["reference"].__setitem__("order", 2), "reference.order"),
    ("slosh_siso_sin", lambda d: d["controller"]["params"].__setitem__("g_floor", 0), "controller.params.g_floor"),
])
def test_malformed_slosh_controller_params_fail_naming_the_field(base, mutate, field):
    with pytest.raises(ScenarioError) as ei:
        _bad(mutate, base)
    assert ei.value.field == field, str(ei.value)


def test_slosh_gimbal_track_is_reproducible_bit_for_bit_after_reset():
    scn = load_scenario("slosh_gimbal_track").replace(duration=5.0, settle_time=2.0)
    plant = scn.build_plant()
    ctl = scn.build_controller(describe(plant))
    ref = scn.build_reference()
    a, b = (simulate(plant, ctl, ref, duration=scn.duration, dt=scn.dt, x0=scn.x0(plant)) for _ in range(2))
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.x, b.x)
