"""Zero-dynamics tool (spline_plant.analysis.zero_dynamics) and the slosh models' zero dynamics.

Independent routes: zeros worked out by hand for transfer functions; scipy's ``ss2zpk`` and the
Rosenbrock-pencil invariant zeros for random linear MIMO systems; hand-derived characteristic
polynomials of the slosh zero dynamics; a first integral of the undamped SISO zero dynamics.
"""
from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import scipy.signal

from spline_plant.analysis import (
    ZeroDynamics,
    ZeroDynamicsError,
    decoupling_matrix,
    invariant_zeros,
    linearize,
    relative_degree,
    siso_zero_dynamics_energy,
    zero_dynamics_report,
)
from spline_plant.engine import ControlAffinePlant, Signals
from spline_plant.models import SLOSH_MODELS as MODELS
from spline_plant.models.slosh import (
    SloshGimbal,
    SloshMIMOFull,
    SloshMIMOReduced,
    SloshMultiMass,
    SloshParams,
    SloshSISO,
    seed,
)
from spline_stack.zero_dynamics_plots import write_zero_dynamics_artifacts


class LinearPlant(ControlAffinePlant):
    """``xdot = A x + B u``, ``y = C x`` (outputs are not states: exercises the generic FD route)."""

    def __init__(self, A, B, C):
        self.A, self.B, self.C = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, C))
        n, m = self.B.shape
        p = self.C.shape[0]
        self.states = Signals(tuple(f"x{i}" for i in range(n)), ("1",) * n)
        self.inputs = Signals(tuple(f"u{i}" for i in range(m)), ("1",) * m)
        self.outputs = Signals(tuple(f"y{i}" for i in range(p)), ("1",) * p)

    def f(self, t, x):
        return self.A @ x

    def g(self, t, x):
        return self.B

    def output(self, x):
        return self.C @ x


def _companion(den):
    """Controllable canonical form of 1/den(s), den monic of degree n (highest power first)."""
    n = len(den) - 1
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1] = -np.asarray(den[::-1][:-1], float)
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    return A, B


def _assert_same_roots(actual, desired, tol):
    """Multisets of complex numbers equal within ``tol`` (greedy nearest matching)."""
    actual = list(np.atleast_1d(actual))
    desired = list(np.atleast_1d(desired))
    assert len(actual) == len(desired), (actual, desired)
    for d in desired:
        k = int(np.argmin([abs(a - d) for a in actual]))
        assert abs(actual[k] - d) <= tol * max(1.0, abs(d)), (actual, desired)
        actual.pop(k)


DEN = np.polymul(np.polymul([1, 1], [1, 3]), [1, 4])      # (s+1)(s+3)(s+4) = s^3 + 8 s^2 + 19 s + 12


# ----------------------------------------------------------------------------- linear systems
def test_linear_minimum_phase_system_has_zero_dynamics_eigenvalue_minus_two():
    # (s + 2) / ((s+1)(s+3)(s+4)) in controllable canonical form: y = 2 x0 + x1, relative degree 2,
    # zero dynamics of dimension 1 with eigenvalue at the zero s = -2.
    A, B = _companion(DEN)
    C = np.array([[2.0, 1.0, 0.0]])
    plant = LinearPlant(A, B, C)
    x0 = np.zeros(3)
    assert relative_degree(plant, x0) == (2,)
    Ad, b = decoupling_matrix(plant, x0)
    np.testing.assert_allclose(Ad, C @ A @ B, rtol=1e-9)                  # L_g L_f h = C A B = 1
    np.testing.assert_allclose(b, 0.0, atol=1e-12)
    res = ZeroDynamics(plant, x0).analyze()
    assert res.eigenvalues.shape == (1,)
    assert res.eigenvalues[0] == pytest.approx(-2.0, abs=1e-7)
    assert res.kind == "equilibrium" and res.verdict == "minimum phase"
    with warnings.catch_warnings():   # leading numerator coefficients are ~0: scipy warns, harmlessly
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        z, _, _ = scipy.signal.ss2zpk(A, B, C, np.zeros((1, 1)))
    np.testing.assert_allclose(np.real(res.eigenvalues), np.real(z), atol=1e-7)


def test_linear_nonminimum_phase_system_has_zero_dynamics_eigenvalue_plus_two():
    A, B = _companion(DEN)
    plant = LinearPlant(A, B, [[-2.0, 1.0, 0.0]])                      # (s - 2) / den
    res = ZeroDynamics(plant, np.zeros(3)).analyze()
    assert res.eigenvalues[0] == pytest.approx(2.0, abs=1e-7)
    assert res.stability == "unstable" and res.verdict == "nonminimum phase"


def test_linear_system_without_finite_zeros_has_trivial_zero_dynamics():
    A, B = _companion(DEN)
    plant = LinearPlant(A, B, [[1.0, 0.0, 0.0]])                       # 1 / den: relative degree 3
    assert relative_degree(plant, np.zeros(3)) == (3,)
    res = ZeroDynamics(plant, np.zeros(3)).analyze()
    assert res.eta_names == () and res.eigenvalues.size == 0


def test_output_that_never_sees_the_input_has_no_relative_degree():
    A = np.diag([-1.0, -2.0])
    plant = LinearPlant(A, [[0.0], [1.0]], [[1.0, 0.0]])                # x0 is uncontrollable
    with pytest.raises(ZeroDynamicsError, match="relative degree"):
        relative_degree(plant, np.zeros(2))


@pytest.mark.parametrize("seed_", [0, 1, 2, 3])
def test_random_mimo_linear_zero_dynamics_match_rosenbrock_pencil_zeros(seed_):
    rng = np.random.default_rng(seed_)
    n, m = 6, 2
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    if seed_ % 2:
        # second output of relative degree 2: its row is orthogonal to B
        c1 = rng.normal(size=n)
        q, _ = np.linalg.qr(B, mode="complete")
        c2 = q[:, m:] @ rng.normal(size=n - m)
        C = np.vstack([c1, c2])
        expect_r = (1, 2)
    else:
        C = rng.normal(size=(m, n))
        expect_r = (1, 1)
    plant = LinearPlant(A, B, C)
    zd = ZeroDynamics(plant, np.zeros(n))
    assert zd.rel_deg == expect_r
    res = zd.analyze()
    ref = invariant_zeros(A, B, C)
    assert res.eigenvalues.shape == ref.shape == (n - sum(expect_r),)
    _assert_same_roots(res.eigenvalues, ref, 1e-6)


# ----------------------------------------------------------------------------- SISO slosh
def _siso_hand(p: SloshParams, damped: bool):
    """Linearised SISO zero dynamics on theta = theta_dot = 0 (derived in docs/slosh_models.md):
    D psi_ddot + eps (1 - a k/(d + b k)) psi_dot + a k F_L psi = 0, D = I_f + mu a^2 - mu a^2 b k/(d + b k)."""
    K = p.mu * p.a**2 * p.b * p.k / (p.d + p.b * p.k)
    D = p.I_f + p.mu * p.a**2 - K
    c = p.eps * (1 - p.a * p.k / (p.d + p.b * p.k)) if damped else 0.0
    return np.roots([D, c, p.a * p.k * p.F_L])


def test_siso_zero_dynamics_is_a_centre_with_the_hand_derived_frequency_and_a_first_integral():
    mdl = SloshSISO()
    zd = ZeroDynamics(mdl, np.zeros(4))
    res = zd.analyze()
    assert zd.rel_deg == (2,) and res.eta_names == ("theta_f_dot", "psi")
    _assert_same_roots(res.eigenvalues, _siso_hand(mdl.params, False), 1e-8)
    assert np.max(np.abs(res.eigenvalues.real)) < 1e-8
    assert res.stability == "critical"
    # nonlinear centre: E = D(psi) psi_dot^2 / 2 - a k F_L cos psi is conserved along the computed zero dynamics
    _, traj = zd.simulate(np.array([0.0, 1.2]), 8.0, 0.01)
    E = [siso_zero_dynamics_energy(mdl, e[1], e[0]) for e in traj]
    assert np.max(np.abs(np.array(E) - E[0])) < 1e-8 * abs(E[0])
    assert np.max(traj[:, 1]) == pytest.approx(1.2, abs=1e-6) and np.min(traj[:, 1]) == pytest.approx(-1.2, abs=1e-3)


def test_siso_zero_dynamics_from_the_printed_closed_forms_have_a_wrong_frequency():
    p = SloshParams()
    ours = ZeroDynamics(SloshSISO(p), np.zeros(4)).analyze().eigenvalues
    h = 1e-6
    Js = np.column_stack([(seed.siso_zero_dynamics_printed(p, e) - seed.siso_zero_dynamics_printed(p, -e)) / (2 * h)
                          for e in (np.array([h, 0.0]), np.array([0.0, h]))])
    w_seed = np.max(np.abs(np.linalg.eigvals(Js).imag))
    w_ours = np.max(np.abs(ours.imag))
    assert abs(w_seed - w_ours) / w_ours > 0.03      # 1.883 vs 1.966 rad/s


def test_siso_damped_zero_dynamics_are_asymptotically_stable():
    mdl = SloshSISO(damped=True)
    res = ZeroDynamics(mdl, np.zeros(4)).analyze()
    _assert_same_roots(res.eigenvalues, _siso_hand(mdl.params, True), 1e-7)
    assert res.verdict == "minimum phase"


def test_siso_inverted_fuel_is_a_saddle_and_a_displaced_point_is_no_equilibrium():
    mdl = SloshSISO()
    x = np.array([0.0, 0.0, 0.0, math.pi])
    res = ZeroDynamics(mdl, x).analyze()
    w = math.sqrt(abs(_siso_hand(mdl.params, False)[0]) ** 2)
    np.testing.assert_allclose(np.sort(res.eigenvalues.real), [-w, w], rtol=1e-7)
    assert res.verdict == "nonminimum phase"
    res2 = ZeroDynamics(mdl, np.array([0.0, 0.0, 0.0, 0.5])).analyze()
    assert res2.kind == "not an equilibrium"


# ----------------------------------------------------------------------------- MIMO slosh
def _mimo_hand(p: SloshParams):
    J = p.I_f + p.m_f * p.a**2
    return np.roots([J, p.eps, p.m_f * p.a * p.F_L / (p.m + p.m_f)])


def test_mimo_full_zero_dynamics_relative_equilibrium_with_accelerating_v_x_and_stable_slosh_focus():
    mdl = SloshMIMOFull()
    p = mdl.params
    res = ZeroDynamics(mdl, np.zeros(6)).analyze()
    assert res.relative_degree == (1, 2)
    assert res.eta_names == ("v_x", "psi", "psi_dot")
    assert res.kind == "relative equilibrium" and res.cyclic == ("v_x",)
    assert res.drift[0] == pytest.approx(p.F_L / (p.m + p.m_f), rel=1e-10)
    _assert_same_roots(res.block_eigenvalues, _mimo_hand(p), 1e-7)
    assert res.verdict == "minimum phase"
    # independent route: invariant zeros of the linearisation at (x0, u*) = zero-dynamics eigenvalues
    A, B, C = linearize(mdl, res.x0, res.u_star, ("v_z", "theta"))
    _assert_same_roots(invariant_zeros(A, B, C), res.eigenvalues, 1e-6)
    # the seed prints J32 = +0.587 (a saddle, eigenvalues -0.767, 0.765, 0); the model's J32 is negative
    Jseed = np.array(seed.SEED_ZERO_DYNAMICS["slosh_mimo_full"]["jacobian"])
    assert res.jacobian[2, 1] < 0 < Jseed[2, 1]
    assert abs(res.jacobian[2, 1] - Jseed[2, 1]) > 1.0


def test_mimo_full_zero_dynamics_do_not_depend_on_v_x():
    mdl = SloshMIMOFull()
    zd = ZeroDynamics(mdl, np.zeros(6), ("v_z", "theta"))
    for vx in (0.0, 50.0, 2000.0):
        np.testing.assert_allclose(zd.vector_field([vx, 0.3, -0.2]), zd.vector_field([0.0, 0.3, -0.2]), rtol=1e-9)


def test_reduced_model_shares_the_full_models_slosh_block_at_any_time():
    full = ZeroDynamics(SloshMIMOFull(), np.zeros(6)).analyze()
    red = SloshMIMOReduced()
    for t in (0.0, 100.0):
        r = ZeroDynamics(red, np.zeros(5), t=t).analyze()
        assert r.kind == "equilibrium" and r.eta_names == ("psi", "psi_dot")
        np.testing.assert_allclose(r.jacobian, full.jacobian[1:, 1:], rtol=1e-8, atol=1e-10)
    # the seed's reduced J_z ~ [[0, 1], [-0, -0]] is what F_L = eps = 0 gives: a double zero eigenvalue
    z = ZeroDynamics(SloshMIMOReduced(SloshParams(F_L=0.0, eps=0.0)), np.zeros(5)).analyze()
    np.testing.assert_allclose(z.jacobian, [[0.0, 1.0], [0.0, 0.0]], atol=1e-9)
    assert np.abs(r.jacobian[1]).min() > 0.3


def test_gimbal_three_outputs_have_no_vector_relative_degree_and_two_outputs_equal_the_reduced_model():
    for p_gimbal in (0.0, 1.25, 3.0):
        mdl = SloshGimbal(p=p_gimbal)
        with pytest.raises(ZeroDynamicsError, match="rank 2"):
            ZeroDynamics(mdl, np.zeros(5), ("v_z", "theta", "psi"))
        res = ZeroDynamics(mdl, np.zeros(5), ("v_z", "theta")).analyze()
        ref = ZeroDynamics(SloshMIMOReduced(), np.zeros(5)).analyze()
        np.testing.assert_allclose(res.jacobian, ref.jacobian, rtol=1e-8, atol=1e-10)
        n = res.redundant_inputs[:, 0] / res.redundant_inputs[0, 0]
        FL = mdl.params.F_L
        np.testing.assert_allclose(n, [1.0, -FL, -FL * p_gimbal], rtol=1e-8, atol=1e-6)
        assert res.redundant_inputs_effect < 1e-12


def test_multimass_zero_dynamics_are_the_individual_damped_pendulums():
    mdl = SloshMultiMass(n_modes=3)
    res = ZeroDynamics(mdl, np.zeros(mdl.n_states), ("v_z", "theta")).analyze()
    a_x = mdl.params.F_L / mdl.m_tot
    hand = np.concatenate([np.roots([md.I + md.m * md.l**2, md.eps, md.m * md.l * a_x]) for md in mdl.mm.modes])
    assert res.kind == "relative equilibrium" and res.cyclic == ("v_x",)
    _assert_same_roots(res.block_eigenvalues, hand, 1e-7)


# ----------------------------------------------------------------------------- reports and portraits
@pytest.mark.parametrize("name", sorted(MODELS))
def test_zero_dynamics_report_is_json_serialisable_and_consistent(name):
    rep = zero_dynamics_report(name)
    s = json.dumps(rep)
    back = json.loads(s)
    a = back["analysis"]
    assert back["model"] == name and a["verdict"]
    assert len(a["jacobian"]) == len(a["eta"])
    if "linearization_invariant_zeros" in back["checks"]:
        z = [complex(*v) for v in back["checks"]["linearization_invariant_zeros"]]
        e = [complex(*v) for v in a["eigenvalues"]]
        _assert_same_roots(z, e, 1e-6)
    if name in ("slosh_mimo_full", "slosh_multimass", "slosh_gimbal_full"):
        assert a["kind"] == "relative equilibrium" and any("relative equilibrium" in n for n in back["notes"])
    if name == "slosh_mimo_full":
        # with the seed's own printed cofactors the zero dynamics would be a saddle (one positive eigenvalue)
        assert max(v[0] for v in back["seed_own_cofactors"]["eigenvalues"]) > 1.0
    if name.startswith("slosh_gimbal") or name == "slosh_multimass":
        t3 = back["three_output_analysis"]
        assert t3["rank"] == 2
        np.testing.assert_allclose(t3["null_input_combination_delta_FT_M"], t3["expected_combination"], rtol=1e-8)


def test_report_accepts_a_point_by_state_name_and_params():
    rep = zero_dynamics_report("slosh_siso", {"psi": math.pi}, params={"damped": True})
    assert rep["point"]["psi"] == pytest.approx(math.pi)
    assert rep["analysis"]["verdict"] == "nonminimum phase"
    with pytest.raises(ValueError, match="model_name"):
        zero_dynamics_report("no_such_model")


def test_write_zero_dynamics_artifacts_writes_png_and_json(tmp_path):
    rep = write_zero_dynamics_artifacts("slosh_mimo_full", str(tmp_path), grid=9, orbits=[(1.0, 0.0)])
    png = tmp_path / "slosh_mimo_full_phase_portrait.png"
    js = tmp_path / "slosh_mimo_full_zero_dynamics.json"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    assert json.loads(js.read_text())["analysis"]["eta"] == ["v_x", "psi", "psi_dot"]
    assert rep["files"]["png"] == str(png)
