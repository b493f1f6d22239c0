"""Chapter 6: adaptive inverse compensation of synthetic-jet nonlinearities on the aircraft.

Independent routes: the jet's own ``u_range``/``f``/``inverse`` (spline_plant), the dense
B-spline path ``TensorBSplineBasis.grad`` and central differences for the compiled kernel, an exact
discrete Lyapunov identity for the signs of the laws, ``scipy.linalg.expm`` and ``solve_ivp`` for
the reference model, and the closed-loop scenarios for the acceptance claims (short horizons:
30 s instead of the shipped 60 s, settled window from 15 s).
"""
from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from spline_controller.bspline import fit_lstsq
from spline_controller.controllers import aircraft as ac
from spline_controller.controllers.aircraft import (
    AircraftControlParams,
    AircraftJetController,
    JetEnvelope,
    JetInverseCompensator,
    JetSplineSpec,
    zoh_reference_model,
)
from spline_controller.design import design_lqr
from spline_controller.references import ReferenceModel, SinusoidSum, SinusoidTerm
from spline_plant.description import describe
from spline_plant.engine import Signals
from spline_plant.models.aircraft import AIRCRAFT_A, AIRCRAFT_B, AircraftLinear, AircraftLinearParams, SyntheticJet
from spline_stack.aircraft_report import aircraft_metrics, aircraft_plot_signals, applied_deflections, state_tracking_error
from spline_stack.closed_loop import SimResult, simulate
from spline_stack.scenario import ScenarioError, load_scenario, parse_scenario, scenario_path
from spline_stack.simulate import run_scenario

T_SHORT = 30.0
SETTLE_SHORT = 15.0
DESIGN = design_lqr(np.array(AIRCRAFT_A), np.array(AIRCRAFT_B))
JET = SyntheticJet()
ENV = JetEnvelope.from_jet(JET)


# ----------------------------------------------------------------------------- helpers
_RUNS: dict[tuple, tuple] = {}


def _scenario(name: str, duration: float = T_SHORT, settle: float = SETTLE_SHORT, mutate=None):
    raw = yaml.safe_load(scenario_path(name).read_text())
    if mutate is not None:
        raw = copy.deepcopy(raw)
        mutate(raw)
    raw["timing"]["duration"] = duration
    raw["settle_time"] = settle
    return parse_scenario(raw, f"<{name}>")


def _run(name: str, duration: float = T_SHORT, settle: float = SETTLE_SHORT, mutate=None, key: str = ""):
    """(result, metrics, plant) of a shipped scenario on a short horizon, cached per test session.

    An unmodified scenario on a horizon shorter than ``T_SHORT`` is the prefix of the ``T_SHORT``
    run (same dt, deterministic), so it is sliced from it instead of being simulated again.
    """
    k = (name, duration, settle, key)
    if k not in _RUNS:
        if mutate is None and duration < T_SHORT:
            full, _, plant = _run(name)
            n = int(round(duration / full.t[1])) + 1
            res = dataclasses.replace(full, t=full.t[:n], x=full.x[:n], u=full.u[:n], y=full.y[:n], yd=full.yd[:n],
                                      e=full.e[:n], extras={kk: v[:n] for kk, v in full.extras.items()
                                                            if isinstance(v, np.ndarray)})
            _RUNS[k] = (res, aircraft_metrics(res, settle), plant)
        else:
            scn = _scenario(name, duration, settle, mutate)
            res = run_scenario(scn)
            _RUNS[k] = (res, aircraft_metrics(res, scn.settle_time), scn.build_plant())
    return _RUNS[k]


def _set_params(**kw):
    def mutate(raw):
        raw["controller"]["params"].update(kw)
    return mutate


def _set_spline(**kw):
    def mutate(raw):
        raw["controller"]["params"]["spline"].update(kw)
    return mutate


def _fits() -> tuple[np.ndarray, np.ndarray, JetInverseCompensator]:
    """Least-squares theta_N* (to f) and theta_s* (to the exact inverse on the reachable set)."""
    comp = JetInverseCompensator(ENV, JetSplineSpec())
    b_n, b_s = comp.n_hat.basis, comp.ni_hat.basis
    V, A = np.meshgrid(np.linspace(ENV.v_min, ENV.v_max, 80), np.linspace(3, 24, 29), indexing="ij")
    X = np.c_[V.ravel(), A.ravel()]
    th_n = fit_lstsq(b_n, X, JET.f(X[:, 0], X[:, 1]))
    pts, vals = [], []
    for a in np.linspace(3, 24, 29):
        lo, hi = JET.u_range(a)
        u = np.linspace(lo, hi, 90)
        pts.append(np.c_[u, np.full_like(u, a)])
        vals.append(JET.inverse(u, a))
    P = np.vstack(pts)
    th_s = fit_lstsq(b_s, P, np.concatenate(vals), ridge=1e-6)
    return th_n, th_s, comp


# ----------------------------------------------------------------------------- envelope
def test_envelope_equals_the_jets_reachable_range_for_every_alpha() -> None:
    for a in [-1e300, -5.0, 3.0, 4.2, 10.0, 17.3, 24.0, 30.0, 1e300, math.inf, -math.inf, math.nan]:
        lo, hi = ENV.u_range(a)
        jlo, jhi = JET.u_range(a)
        assert lo == pytest.approx(float(jlo), abs=1e-12) and hi == pytest.approx(float(jhi), abs=1e-12), a
    with pytest.raises(ValueError, match="v_min, v_max"):
        JetEnvelope(3.0, 2.0, 3.0, 24.0, 0.0, 1.0, 2.0, 3.0)


# ----------------------------------------------------------------------------- kernel
@pytest.mark.parametrize("compiled", [True, False])
def test_n_hat_slope_value_and_step_match_the_dense_basis_and_central_differences(compiled: bool) -> None:
    rng = np.random.default_rng(1)
    comp = JetInverseCompensator(ENV, JetSplineSpec(lower_N=-5.0, upper_N=5.0))
    nh = comp.n_hat
    basis = nh.basis
    kern = ac._n_law if compiled else ac._n_law_impl
    if compiled and not ac.HAVE_NUMBA_KERNEL:
        pytest.skip("numba not installed")
    out = np.zeros(2)
    for _ in range(60):
        theta = rng.uniform(-4.0, 4.0, basis.size)
        nh.theta = theta
        v = float(rng.uniform(ENV.v_min - 1.0, ENV.v_max + 1.0))
        a = float(rng.uniform(1.0, 26.0))
        kern(nh._w, nh.gamma, nh.lower, nh.upper, v, a, *comp._kargs, 0.0, out)
        np.testing.assert_allclose(out[0], theta @ basis.grad((v, a), 0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out[1], theta @ basis((v, a)), rtol=1e-12, atol=1e-12)
        if ENV.v_min + 1e-3 < v < ENV.v_max - 1e-3:  # dN_hat/dv by central differences
            h = 1e-6
            fd = (theta @ basis((v + h, a)) - theta @ basis((v - h, a))) / (2 * h)
            assert out[0] == pytest.approx(fd, rel=1e-6, abs=1e-6)
        gain = float(rng.normal()) * 3.0
        kern(nh._w, nh.gamma, nh.lower, nh.upper, v, a, *comp._kargs, gain, out)
        expect = np.clip(theta + gain * nh.gamma * basis.grad((v, a), 0), -5.0, 5.0)
        np.testing.assert_allclose(nh.theta, expect, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- signs (Lemma 1)
def test_control_error_has_the_sign_of_6_15_not_6_12() -> None:
    # u - u_d with theta_N = theta_N*, theta_s = theta_s* + delta (uniform: v rises by exactly delta,
    # partition of unity). (6.15): +(theta_N^T dB_N/dv) delta > 0.  (6.12): -(...) delta < 0.
    th_n, th_s, comp = _fits()
    b_n, b_s = comp.n_hat.basis, comp.ni_hat.basis
    delta = 0.05
    for a in (4.0, 6.0, 10.0):
        lo, hi = JET.u_range(a)
        for w in (0.2, 0.45, 0.7):
            u_d = lo + w * (hi - lo)
            v_star = th_s @ b_s((u_d, a))
            v_hat = v_star + delta
            assert (th_s + delta) @ b_s((u_d, a)) == pytest.approx(v_hat, abs=1e-12)
            measured = float(JET.f(v_hat, a) - JET.f(v_star, a))  # the true jet, independent route
            pred_615 = (th_n @ b_n.grad((v_hat, a), 0)) * delta
            assert measured > 0 and pred_615 > 0
            assert pred_615 == pytest.approx(measured, rel=0.25)
            assert -pred_615 < 0  # (6.12) predicts the opposite sign


def _ideal_error_system(law_signs: str, steps: int = 3000, dt: float = 1e-3):
    """e' = A_m e + B_1 [-(th~_N.dB_N)(th_s.B_s) + (th_N.dB_N)(th~_s.B_s)] under the laws, Euler."""
    th_n_star, th_s_star, _ = _fits()
    spec = JetSplineSpec(kappa_min=0.0, gamma_N=50.0, gamma_s=50.0, lower_N=-1e6, upper_N=1e6,
                         lower_s=-1e6, upper_s=1e6)
    comp = JetInverseCompensator(ENV, spec, law_signs=law_signs, freeze="never")  # type: ignore[arg-type]
    rng = np.random.default_rng(7)
    comp.n_hat.theta = th_n_star + rng.normal(0.0, 0.5, th_n_star.size)
    comp.ni_hat.theta = th_s_star + rng.normal(0.0, 0.05, th_s_star.size)
    b_n, b_s = comp.n_hat.basis, comp.ni_hat.basis
    Am, P, B1 = DESIGN.A_m, DESIGN.P_633, DESIGN.B[:, 0]
    e = np.array([0.01, 0.01, 0.0, 0.0, 0.0])  # small: the parameter errors dominate V
    a = 6.0
    lo, hi = JET.u_range(a)
    V = []
    resid = []
    for k in range(steps):
        u_d = lo + (0.5 + 0.3 * math.sin(0.002 * k)) * (hi - lo)
        tn, ts = comp.n_hat.theta, comp.ni_hat.theta
        v = comp.command(u_d, a)
        assert ENV.v_min < comp.v_raw < ENV.v_max  # no clipping: the identity below is exact
        dbn = b_n.grad((v, a), 0)
        bs = b_s((u_d, a))
        c_err = -((tn - th_n_star) @ dbn) * (ts @ bs) + (tn @ dbn) * ((ts - th_s_star) @ bs)
        de = dt * (Am @ e + B1 * c_err)
        s = float(e @ P @ B1)
        comp.adapt(dt, s)
        dn, ds = comp.n_hat.theta - tn, comp.ni_hat.theta - ts
        Vk = e @ P @ e + (tn - th_n_star) @ (tn - th_n_star) / 50.0 + (ts - th_s_star) @ (ts - th_s_star) / 50.0
        # exact: V_{k+1} - V_k = -dt e'Qe + de'P de + |dn|^2/G + |ds|^2/G + 2[dt s c_err + th~'dth/G]
        # and the laws make the bracket vanish (signs of (6.29)/(6.30) as derived)
        cross = 2 * (dt * s * c_err + (tn - th_n_star) @ dn / 50.0 + (ts - th_s_star) @ ds / 50.0)
        resid.append(cross)
        e = e + de
        V.append(Vk)
    return np.array(V), np.array(resid)


def test_derived_laws_cancel_every_cross_term_of_the_lyapunov_function_and_printed_signs_do_not() -> None:
    V, cross = _ideal_error_system("derived")
    assert np.max(np.abs(cross)) <= 1e-12 * max(1.0, V[0])
    assert np.all(np.diff(V) <= 1e-9 * V[0]) and V[-1] < V[0]  # only O(dt^2) terms remain: V decreases
    Vp, cross_p = _ideal_error_system("seed_printed")
    assert np.max(np.abs(cross_p)) > 1e6 * max(np.max(np.abs(cross)), 1e-18)
    assert Vp[-1] > V[0]  # printed signs: the cross terms add up (4 dt s c_err) and V grows


# ----------------------------------------------------------------------------- reference model
def _reference_model(xm0, dt: float, amplitude: float = 3.7, order: int = 1) -> ReferenceModel:
    """The sampled reference model (6.24) for ``r(t) = amplitude sin t`` on every channel."""
    Phi, Gam = zoh_reference_model(AIRCRAFT_A, AIRCRAFT_B, DESIGN.K, dt)
    return ReferenceModel(Phi, Gam, DESIGN.A_m, AIRCRAFT_B, xm0, SinusoidSum([SinusoidTerm(amplitude, 1.0)], order=0),
                          np.ones(3), dt, order)


def test_zoh_reference_model_is_exact_for_the_nominal_loop_and_close_to_continuous_6_24() -> None:
    plant = AircraftLinear()
    x0, xm0 = plant.seed_initial_states()
    p = AircraftControlParams(A=plant.A, B=plant.B, K=DESIGN.K, P=DESIGN.P_633, compensation="none")
    ctl = AircraftJetController(p)
    dt = 1e-3
    res = simulate(plant, ctl, _reference_model(xm0, dt), duration=10.0, dt=dt, x0=x0)
    E = state_tracking_error(res)
    np.testing.assert_array_equal(E, res.e)  # the generic tracking error is the state error
    Phi, _ = zoh_reference_model(plant.A, plant.B, DESIGN.K, dt)
    pred = np.empty_like(E)
    e = x0 - xm0
    for k in range(len(E)):
        pred[k] = e
        e = Phi @ e
    np.testing.assert_allclose(E, pred, rtol=0, atol=1e-12)  # e[k+1] = Phi e[k] (RK4 vs expm)
    # (6.24) in continuous time with r held over each period (scipy, independent route)
    Xm = res.yd
    np.testing.assert_array_equal(Xm, np.column_stack([res.extras[f"x_m_{n}"] for n in ac.STATE_NAMES]))
    x = xm0.copy()
    Am, B = DESIGN.A_m, plant.B
    for k in range(2000):
        rk = 3.7 * math.sin(k * dt) * np.ones(3)
        assert np.max(np.abs(Xm[k] - x)) < 1e-6
        x = solve_ivp(lambda t, z: Am @ z + B @ rk, (0, dt), x, rtol=1e-12, atol=1e-14).y[:, -1]


def test_reference_model_equals_the_controllers_former_internal_integration() -> None:
    """x_m[k+1] = Phi x_m[k] + Gamma r_vec[k] from x_m0 at t = 0 (the recursion the controller ran
    itself before the reference model became the reference), in numpy; and order 1's second
    column is xdot_m = A_m x_m + B r_vec, from which B^+ recovers r_vec."""
    _, xm0 = AircraftLinear().seed_initial_states()
    dt, n = 1e-3, 3000
    ref = _reference_model(xm0, dt)
    Phi, Gam = zoh_reference_model(AIRCRAFT_A, AIRCRAFT_B, DESIGN.K, dt)
    t = np.arange(n) * dt
    R = ref.evaluate_many(t)
    assert R.shape == (n, 5, 2) and ref.n_outputs == 5 and ref.tracked == (True,) * 5
    x = xm0.copy()
    for k in range(n):
        rk = 3.7 * math.sin(k * dt) * np.ones(3)
        np.testing.assert_allclose(R[k, :, 0], x, rtol=0, atol=1e-15)
        np.testing.assert_allclose(R[k, :, 1], DESIGN.A_m @ x + AIRCRAFT_B @ rk, rtol=0, atol=1e-14)
        np.testing.assert_allclose(np.linalg.pinv(AIRCRAFT_B) @ (R[k, :, 1] - DESIGN.A_m @ R[k, :, 0]), rk,
                                   rtol=0, atol=1e-11)
        x = Phi @ x + Gam @ rk
    # a stateful reference evaluated in any order gives the same numbers (checkpoints, no drift)
    fresh = _reference_model(xm0, dt)
    for k in (2999, 5, 1500, 1024, 1023, 0, 2047):
        np.testing.assert_array_equal(fresh.evaluate(k * dt), R[k])
    np.testing.assert_array_equal(_reference_model(xm0, dt, order=0).evaluate(7 * dt)[:, 0], R[7, :, 0])


@pytest.mark.parametrize("t", [0.5e-3, -1e-3, math.nan, math.inf, 1.0000001])
def test_reference_model_rejects_times_off_the_sample_grid(t: float) -> None:
    ref = _reference_model(np.zeros(5), 1e-3)
    with pytest.raises(ValueError, match="t: .* not a sample time"):
        ref.evaluate(t)


def test_controller_keeps_no_reference_state_and_reads_x_m_from_the_reference() -> None:
    """A rejected sample (non-finite state) holds the command and changes nothing else: the next
    sample uses the reference rows it is given, so nothing has to be caught up."""
    plant = AircraftLinear()
    _, xm0 = plant.seed_initial_states()
    p = AircraftControlParams(A=plant.A, B=plant.B, K=DESIGN.K, P=DESIGN.P_633, compensation="none")
    ctl = AircraftJetController(p)
    ctl.reset()
    dt = 0.01
    ref = _reference_model(xm0, dt)
    x = np.full(5, 0.01)
    u0 = ctl.update(0.0, dt, x, ref.evaluate(0.0))
    ctl.update(dt, dt, x, ref.evaluate(dt))
    held = ctl.update(2 * dt, dt, np.full(5, np.nan), ref.evaluate(2 * dt))  # "no data": command held
    np.testing.assert_array_equal(held, ctl._u)
    assert ctl.diagnostics()["rejected_inputs"] == 1 and np.all(np.isfinite(u0))
    u3 = ctl.update(3 * dt, dt, x, ref.evaluate(3 * dt))
    np.testing.assert_array_equal(ctl.x_m, ref.evaluate(3 * dt)[:, 0])
    r3 = 3.7 * math.sin(3 * dt) * np.ones(3)
    np.testing.assert_allclose(u3, r3 - DESIGN.K @ x, rtol=1e-12, atol=1e-13)  # (6.49): u = -K x + r_vec
    log = ctl.log()
    np.testing.assert_allclose([log[f"r_vec_{n}"] for n in ac.INPUT_NAMES], r3, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="r: expected the reference model"):
        ctl.compute(4 * dt, dt, x, np.zeros((1, 2)))  # a scalar command is not a reference model


# ----------------------------------------------------------------------------- never NaN / inf
BAD = [-math.inf, -1e300, -50.0, -1.0, 0.0, 1e-300, 1.0, 2.9, 3.0, 5.0, 8.0, 12.9, 13.5, 20.0, 24.0,
       25.0, 26.0, 100.0, 1e300, math.inf, math.nan]


def test_jet_command_is_finite_and_in_the_drive_range_over_the_whole_alpha_u_sweep() -> None:
    rng = np.random.default_rng(3)
    comp = JetInverseCompensator(ENV, JetSplineSpec())
    sp = comp.spec
    settings = [None, "lower", "upper", "random"]
    for st in settings:
        comp.reset()
        if st == "lower":
            comp.n_hat.theta, comp.ni_hat.theta = sp.lower_N, sp.lower_s
        elif st == "upper":
            comp.n_hat.theta, comp.ni_hat.theta = sp.upper_N, sp.upper_s
        elif st == "random":
            comp.n_hat.theta = rng.uniform(sp.lower_N, sp.upper_N, comp.n_hat.size)
            comp.ni_hat.theta = rng.uniform(sp.lower_s, sp.upper_s, comp.ni_hat.size)
        alphas = BAD + list(rng.uniform(-10, 40, 20))
        for a in alphas:
            for u in BAD + list(rng.uniform(-30, 40, 10)):
                v = comp.command(u, a)
                assert math.isfinite(v) and ENV.v_min <= v <= ENV.v_max, (st, a, u, v)
                lo, hi = ENV.u_range(a)
                assert comp.saturated == (0 if lo <= u <= hi else (1 if u > hi else -1)), (a, u)
                for s in (0.0, 1e-3, -2.0, 1e300, -math.inf, math.nan):
                    comp.adapt(1e-3, s)
                    assert math.isfinite(comp.slope) and math.isfinite(comp.u_hat) and math.isfinite(comp.bound())
        assert np.all(np.isfinite(comp.n_hat.theta)) and np.all(np.isfinite(comp.ni_hat.theta))


@pytest.mark.parametrize("compensation", ["adaptive", "exact", "none"])
def test_controller_command_is_never_nan_or_inf_for_any_state(compensation: str) -> None:
    plant = AircraftLinear(AircraftLinearParams(jet_channels=(0, 1, 2), jet_u_trim=8.0))
    _, xm0 = plant.seed_initial_states()
    p = AircraftControlParams(A=plant.A, B=plant.B, K=DESIGN.K, P=DESIGN.P_633, jet_channels=(0, 1, 2),
                              compensation=compensation, error_scale=ac.DEG_PER_RAD, u_trim=8.0)  # type: ignore[arg-type]
    comps = {i: JetInverseCompensator(ENV) for i in range(3)} if compensation == "adaptive" else None
    ctl = AircraftJetController(p, comps, exact_inverse=JET.inverse_scalar if compensation == "exact" else None)
    ctl.reset()
    rng = np.random.default_rng(5)
    t = 0.0
    for k in range(400):
        x = rng.choice(np.array(BAD), 5) if k % 2 else rng.normal(0, 10.0 ** rng.uniform(-3, 3), 5)
        r = np.column_stack([xm0, rng.normal(0, 0.1, 5)]) + (rng.choice(np.array(BAD), (5, 2)) if k % 5 == 0 else 0.0)
        u = ctl.update(t, 1e-3, x, r)
        assert u.shape == (3,) and np.all(np.isfinite(u)), (x, r, u)
        if compensation != "none" and np.all(np.isfinite(x)) and np.all(np.isfinite(r)):
            raw = ctl.compute(t, 1e-3, x, r)  # below update(): the jet channels themselves are finite
            assert np.all(np.isfinite(raw)) and np.all((ENV.v_min <= raw) & (raw <= ENV.v_max))
        t += 1e-3
    for c in (comps or {}).values():
        assert np.all((c.n_hat.theta >= c.spec.lower_N) & (c.n_hat.theta <= c.spec.upper_N))


def test_projection_keeps_every_estimate_in_its_box_under_adversarial_errors() -> None:
    rng = np.random.default_rng(11)
    spec = JetSplineSpec()
    comp = JetInverseCompensator(ENV, spec, freeze="never")
    for _ in range(4000):
        comp.command(float(rng.uniform(-5, 30)), float(rng.uniform(0, 27)))
        s = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-6, 300))
        comp.adapt(float(rng.choice([1e-3, 1.0])), s)
        tn, ts, b = comp.n_hat.theta, comp.ni_hat.theta, np.array(comp.beta)
        assert np.all((tn >= spec.lower_N) & (tn <= spec.upper_N))
        assert np.all((ts >= spec.lower_s) & (ts <= spec.upper_s))
        assert np.all((b >= spec.beta_lower) & (b <= spec.beta_upper))
    # the adversary really pushed: some coefficients sit on their bounds
    assert np.any(comp.ni_hat.theta == spec.upper_s) or np.any(comp.ni_hat.theta == spec.lower_s)


# ----------------------------------------------------------------------------- metrics, builder
def test_aircraft_metrics_of_a_hand_built_result() -> None:
    t = np.linspace(0.0, 4.0, 5)
    x = np.zeros((5, 5))
    x[:, 0] = [3.0, 0.0, 0.0, 0.0, 1.0]
    x[:, 1] = [4.0, 0.0, 0.0, 0.0, 0.0]
    extras = {f"x_m_{n}": np.zeros(5) for n in ac.STATE_NAMES}
    extras["sat_delta_e"] = np.array([1.0, 0.0, 0.0, -1.0, 0.0])
    sig = Signals(ac.STATE_NAMES, ("rad",) * 5)
    res = SimResult(t, x, np.zeros((5, 3)), x[:, :1], np.zeros((5, 1)), x[:, :1], sig,
                    Signals(ac.INPUT_NAMES, ("deg",) * 3), Signals(("alpha",), ("rad",)), extras)
    m = aircraft_metrics(res, settle_time=3.0)
    # norms per sample: 5, 0, 0, 0, 1
    assert m["rms_state_error"] == pytest.approx(math.sqrt(26 / 5), rel=1e-15)
    assert m["max_state_error"] == 5.0
    assert m["rms_state_error_settled"] == pytest.approx(math.sqrt(1 / 2), rel=1e-15)
    assert m["max_state_error_settled"] == 1.0
    assert m["saturated_fraction_delta_e"] == pytest.approx(0.4)
    assert m["rms_state_error_per_state"][1] == pytest.approx(math.sqrt(16 / 5), rel=1e-15)
    with pytest.raises(ValueError, match="x_m"):
        aircraft_metrics(dataclasses.replace(res, extras={}))


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d["controller"]["params"].__setitem__("compensation", "magic"), "controller.params.compensation"),
    (lambda d: d["controller"]["params"].__setitem__("rho", 0), "controller.params.rho"),
    (lambda d: d["controller"]["params"].__setitem__("gain", 3), "controller.params.gain"),
    (lambda d: d["controller"]["params"].__setitem__("adapt", "yes"), "controller.params.adapt"),
    (lambda d: d["controller"]["params"]["spline"].__setitem__("n_v", 0), "controller.params.spline.n_v"),
    (lambda d: d["controller"]["params"]["spline"].__setitem__("theta0_s", 99), "controller.params.spline.theta0_s"),
    (lambda d: d["controller"]["params"]["spline"].__setitem__("beta0", [1, 2]), "controller.params.spline.beta0"),
    (lambda d: d["reference"].__setitem__("x_m0", [1, 2, 3]), "reference.x_m0"),
    (lambda d: d["reference"].__setitem__("gains", [1, 2]), "reference.gains"),
    (lambda d: d["reference"].__setitem__("order", 2), "reference.order"),
    (lambda d: d["reference"].__setitem__("order", 0), "reference.order"),  # the controller needs xdot_m
    (lambda d: d["reference"].pop("command"), "reference.command"),
    (lambda d: d["reference"]["command"].__setitem__("tracked", False), "reference.command.tracked"),
    (lambda d: d["reference"].__setitem__("outputs", []), "reference.outputs"),
    (lambda d: d["controller"]["params"].__setitem__("x_m0", "seed"), "controller.params.x_m0"),  # moved
    (lambda d: d.__setitem__("reference", {"type": "sinusoids", "order": 1,
                                           "outputs": [{"terms": []}] * 5}), "reference.type"),
    (lambda d: d["plant"]["params"].__setitem__("jet_u_trim", "x"), "plant"),
])
def test_malformed_aircraft_scenario_fails_naming_the_field(mutate, field) -> None:
    d = yaml.safe_load(scenario_path("aircraft_nl_one_comp").read_text())
    mutate(d)
    with pytest.raises(ScenarioError) as ei:
        scn = parse_scenario(d)
        plant = scn.build_plant()
        scn.build_reference()
        scn.build_controller(describe(plant))
    assert ei.value.field == field, str(ei.value)


def test_builder_reads_the_plant_and_logs_the_reference_model() -> None:
    scn = load_scenario("aircraft_nl_all_comp")
    plant = scn.build_plant()
    ctl = scn.build_controller(describe(plant))
    assert ctl.jet_channels == (0, 1, 2) and sorted(ctl.compensators) == [0, 1, 2]
    assert ctl.params.u_trim == plant.params.jet_u_trim == 8.0
    assert ctl.params.error_scale == pytest.approx(180 / math.pi)
    ref = scn.build_reference(describe(plant))
    np.testing.assert_allclose(ref.x_m0, plant.seed_initial_states()[1])
    np.testing.assert_allclose(ctl.params.P @ DESIGN.A_m + DESIGN.A_m.T @ ctl.params.P, -np.eye(5), atol=1e-12)
    # one K for both: the reference model is the ZOH-matched loop of the controller's own gain
    Phi, Gam = zoh_reference_model(ctl.params.A, ctl.params.B, ctl.params.K, scn.dt)
    np.testing.assert_array_equal(ref.Phi, Phi)
    np.testing.assert_array_equal(ref.Gamma, Gam)
    np.testing.assert_allclose(ref.A_m, ctl.params.A - ctl.params.B @ ctl.params.K, rtol=0, atol=0)
    ctl.reset()
    ctl.update(0.0, 1e-3, plant.default_x0(), ref.evaluate(0.0))
    log = ctl.log()
    for key in ["x_m_alpha", "e_norm", "u_d_delta_e", "v_eta_delta_r", "u_hat_delta_a", "sat_delta_e", "bound_delta_e"]:
        assert key in log and math.isfinite(log[key])


# ----------------------------------------------------------------------------- acceptance
def test_nominal_case_error_only_decays_from_the_initial_mismatch() -> None:
    _, m, _ = _run("aircraft_nominal")
    assert m["max_state_error"] == pytest.approx(np.linalg.norm(
        AircraftLinear().seed_initial_states()[0] - AircraftLinear().seed_initial_states()[1]), rel=1e-9)
    assert m["rms_state_error_settled"] < 0.01 * m["max_state_error"]


def test_nl_one_comp_reduces_the_uncompensated_error_and_approaches_the_nominal_case() -> None:
    _, nom, _ = _run("aircraft_nominal")
    _, unc, _ = _run("aircraft_nl_one_uncomp")
    res, comp, plant = _run("aircraft_nl_one_comp")
    assert comp["rms_state_error_settled"] < 0.15 * unc["rms_state_error_settled"]
    assert comp["rms_state_error"] < 0.5 * unc["rms_state_error"]
    gap, gap_unc = (comp["rms_state_error_settled"] - nom["rms_state_error_settled"],
                    unc["rms_state_error_settled"] - nom["rms_state_error_settled"])
    assert gap < 0.15 * gap_unc
    assert comp["rms_state_error"] < 2.0 * nom["rms_state_error"]
    # still converging: the last quarter of the run is better than the third quarter
    nrm = np.linalg.norm(state_tracking_error(res), axis=1)
    q3, q4 = nrm[(res.t >= 15) & (res.t < 22.5)], nrm[res.t >= 22.5]
    assert np.sqrt(np.mean(q4**2)) < 0.8 * np.sqrt(np.mean(q3**2))
    # the applied elevator deflection stays in the jet's envelope and the drive in its range
    U = applied_deflections(plant, res)
    lo = np.array([ENV.u_range(plant.alpha_deg(x))[0] for x in res.x]) - 8.0
    assert np.all(U[:, 0] >= lo - 1e-9) and np.all((res.u[:, 0] >= ENV.v_min) & (res.u[:, 0] <= ENV.v_max))


@pytest.mark.parametrize("name,ratio", [
    ("aircraft_nl_one_comp", 0.2),
    ("aircraft_nl_one_comp_no_veta", 0.25),
    ("aircraft_regulation", 0.1),
    ("aircraft_nl_all_comp", 0.2),
])
def test_adaptive_scenario_beats_its_frozen_twin(name: str, ratio: float) -> None:
    _, ad, _ = _run(name)
    _, fr, _ = _run(f"{name}_frozen")
    assert ad["rms_state_error_settled"] < ratio * fr["rms_state_error_settled"]


def test_nl_all_comp_reduces_the_uncompensated_error_of_every_channel() -> None:
    _, unc, _ = _run("aircraft_nl_all_uncomp")
    res, comp, _ = _run("aircraft_nl_all_comp")
    assert comp["rms_state_error_settled"] < 0.2 * unc["rms_state_error_settled"]
    per_u, per_c = np.array(unc["rms_state_error_per_state_settled"]), np.array(comp["rms_state_error_per_state_settled"])
    assert np.all(per_c < 0.3 * per_u)


def test_v_eta_improves_the_adaptive_compensation_fig_6_9() -> None:
    _, with_v, _ = _run("aircraft_nl_one_comp")
    _, without, _ = _run("aircraft_nl_one_comp_no_veta")
    assert with_v["rms_state_error_settled"] < 0.8 * without["rms_state_error_settled"]
    assert with_v["rms_state_error"] < without["rms_state_error"]


def test_exact_inverse_baseline_matches_the_nominal_case() -> None:
    _, nom, _ = _run("aircraft_nominal")
    _, ex, _ = _run("aircraft_nl_one_exact")
    assert ex["rms_state_error_settled"] <= 1.5 * nom["rms_state_error_settled"] + 1e-4
    assert ex["rms_state_error"] <= nom["rms_state_error"]  # v_eta also shortens the transient


def test_estimates_stay_in_their_boxes_along_the_adaptive_runs() -> None:
    for name in ("aircraft_nl_one_comp", "aircraft_nl_all_comp"):
        scn = _scenario(name, duration=5.0, settle=1.0)
        ctl = scn.build_controller()
        res = simulate(scn.build_plant(), ctl, scn.build_reference(), duration=5.0, dt=scn.dt,
                       x0=scn.x0(scn.build_plant()))
        for c in ctl.compensators.values():
            sp = c.spec
            assert np.all((c.n_hat.theta >= sp.lower_N) & (c.n_hat.theta <= sp.upper_N))
            assert np.all((c.ni_hat.theta >= sp.lower_s) & (c.ni_hat.theta <= sp.upper_s))
            assert np.all((np.array(c.beta) >= sp.beta_lower) & (np.array(c.beta) <= sp.beta_upper))
        assert ctl.diagnostics()["nonfinite_commands"] == 0 and np.all(np.isfinite(res.u))
        plant = scn.build_plant()
        d = aircraft_plot_signals(res, plant)
        k = len(res.t) // 2
        np.testing.assert_allclose(d["u"][k], plant.effective_input(res.x[k], res.u[k]), rtol=0, atol=0)
        np.testing.assert_allclose(d["x_m"] + d["e"], res.x, rtol=0, atol=1e-15)
        assert d["u_d"].shape == d["v_eta"].shape == (len(res.t), 3) and np.all(np.isfinite(d["u_d"]))


# ----------------------------------------------------------------------------- seed departures
def test_literal_laws_cannot_learn_from_theta0_one_floor_and_derived_signs_can() -> None:
    # kappa_min = 0 (the literal (6.30)) or the printed signs: theta_s is only ever pushed down from
    # 1 (docs), the jet keeps v_min and the run equals the frozen twin; our laws learn.
    T, S = 15.0, 7.5
    _, frozen, _ = _run("aircraft_nl_one_comp_frozen", T, S)
    _, ours, _ = _run("aircraft_nl_one_comp", T, S)
    _, literal, _ = _run("aircraft_nl_one_comp", T, S, _set_spline(kappa_min=0.0), key="kappa0")
    _, printed, _ = _run("aircraft_nl_one_comp", T, S, _set_params(law_signs="seed_printed"), key="printed")
    assert ours["rms_state_error_settled"] < 0.5 * frozen["rms_state_error_settled"]
    for m in (literal, printed):
        assert m["rms_state_error_settled"] > 0.9 * frozen["rms_state_error_settled"]


def test_freezing_on_every_saturated_sample_deadlocks_with_v_eta() -> None:
    T, S = 15.0, 7.5
    _, frozen, _ = _run("aircraft_nl_one_comp_frozen", T, S)
    _, always, _ = _run("aircraft_nl_one_comp", T, S, _set_params(freeze="always"), key="always")
    assert always["rms_state_error_settled"] > 0.9 * frozen["rms_state_error_settled"]


def test_gamma_300_for_an_error_in_rad_learns_almost_nothing() -> None:
    T, S = 15.0, 7.5
    _, frozen, _ = _run("aircraft_nl_one_comp_frozen", T, S)
    _, rad, _ = _run("aircraft_nl_one_comp", T, S, _set_params(error_unit="rad"), key="rad")
    assert rad["rms_state_error_settled"] > 0.7 * frozen["rms_state_error_settled"]


def test_printed_rho_chatters_at_1_khz_and_the_scenario_rho_does_not() -> None:
    T, S = 10.0, 5.0
    res, m, _ = _run("aircraft_nl_one_comp", T, S)
    res_p, m_p, _ = _run("aircraft_nl_one_comp", T, S, _set_params(rho=0.00017), key="rho_printed")
    late = res.t >= 5.0
    tv = np.abs(np.diff(res.u[late, 0])).sum() / 5.0  # total variation of the drive [V^2/s]
    tv_p = np.abs(np.diff(res_p.u[late, 0])).sum() / 5.0
    assert tv < 30.0 and tv_p > 300.0
    assert m["rms_state_error_settled"] < 1.3 * m_p["rms_state_error_settled"]  # no loss in tracking


def test_without_a_trim_deflection_even_the_exact_inverse_cannot_track() -> None:
    # jet_u_trim = 0: u_i = f(v, alpha) >= u_min(alpha) > 0 for alpha > 3 deg, so u = 0 (trim) and
    # every negative deflection are unreachable.
    T, S = 15.0, 7.5
    _, nom, _ = _run("aircraft_nominal", T, S)

    def no_trim(raw):
        raw["plant"]["params"]["jet_u_trim"] = 0.0

    _, ex0, _ = _run("aircraft_nl_one_exact", T, S, no_trim, key="trim0")
    _, ex8, _ = _run("aircraft_nl_one_exact", T, S)
    assert ex0["rms_state_error_settled"] > 5.0 * ex8["rms_state_error_settled"]
    assert ex0["rms_state_error_settled"] > 5.0 * nom["rms_state_error_settled"]


def test_the_reference_model_is_built_from_the_plant_description_and_dt_only() -> None:
    from spline_controller.builders import build_reference
    from spline_controller.config import ReferenceConfig

    scn = load_scenario("aircraft_nl_one_comp")
    cfg = ReferenceConfig.parse(scn.doc.section("reference"))
    with pytest.raises(ScenarioError) as ei:
        build_reference(cfg)  # no description, no dt: cannot design K
    assert ei.value.field == "reference.type"
    with pytest.raises(ScenarioError) as ei:
        build_reference(cfg, describe(AircraftLinear()), 0.0)
    assert ei.value.field == "timing.dt"
    slosh = load_scenario("slosh_siso_sin")
    with pytest.raises(ScenarioError) as ei:
        build_reference(cfg, slosh.plant_description, 1e-3)  # not the aircraft
    assert ei.value.field == "reference.type"
    ref = build_reference(cfg, describe(scn.build_plant()), scn.dt)
    np.testing.assert_array_equal(ref.evaluate(0.25)[:, 0], scn.build_reference().evaluate(0.25)[:, 0])
