"""Aircraft model (6.48) and the LQR / Lyapunov design of Sec 6.3.2 against the seed's numbers.

Independent routes: the ARE's stable invariant subspace of the Hamiltonian (not scipy's ARE
solver), the Kronecker-vectorised Lyapunov equation, and the exact zero-order-hold
discretisation (augmented matrix exponential) for a closed-loop run through the engine.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from spline_controller.design import (
    design_lqr,
    lqr_gain,
    lyapunov_633,
    lyapunov_lyap_convention,
)
from spline_plant.models import MODELS, make_model
from spline_stack.cli import lqr_report_for_model
from spline_stack.closed_loop import simulate
from spline_plant.models.aircraft import (
    AIRCRAFT_A,
    AIRCRAFT_B,
    AircraftLinear,
    AircraftLinearParams,
    SyntheticJet,
)

# Transcribed from Sec 6.3.1-6.3.2 of the seed (printed to 4 decimals).
A_SEED = np.array([
    [-0.5656, 0.9730, 0, 0, 0],
    [-0.8985, -0.4755, 0, 0, 0],
    [0, 0, -0.1178, 0.0501, -0.9881],
    [0, 0, -1.4828, -1.0674, 0.6121],
    [0, 0, 0.5364, -0.0644, -0.3057],
])
B_SEED = np.array([
    [-0.0009, 0, 0],
    [-0.0161, 0, 0],
    [0, 0, 0.0007],
    [0, 0.0136, 0.0063],
    [0, 0.0003, -0.0079],
])
K_SEED = np.array([
    [-0.0005, -0.0163, 0, 0, 0],
    [0, 0, -0.0046, 0.0061, 0.0033],
    [0, 0, 0.0090, 0.0016, -0.0434],
])
AM_SEED = np.array([
    [-0.5656, 0.9730, 0, 0, 0],
    [-0.8985, -0.4758, 0, 0, 0],
    [0, 0, -0.1178, 0.0501, -0.9881],
    [0, 0, -1.4828, -1.0675, 0.6123],
    [0, 0, 0.5365, -0.0644, -0.3060],
])
POLES_SEED = np.array([-0.5207 + 0.9339j, -0.5207 - 0.9339j, -0.2179 + 0.7904j, -0.2179 - 0.7904j,
                       -1.0555])
P_SEED = np.array([
    [0.9728, 0.0516, 0, 0, 0],
    [0.0516, 0.9535, 0, 0, 0],
    [0, 0, 2.9439, -3.0056, 0.0026],
    [0, 0, -3.0056, 4.3034, -0.5925],
    [0, 0, 0.0026, -0.5925, 1.7631],
])
HALF_ULP_4DP = 0.5e-4 + 1e-12  # what "agrees to the printed rounding" means for 4 decimals
I5 = np.eye(5)


@pytest.fixture(scope="module")
def design():  # type: ignore[no-untyped-def]
    return design_lqr(AIRCRAFT_A, AIRCRAFT_B, np.eye(5), np.eye(3))


def test_model_matrices_are_the_printed_ones() -> None:
    np.testing.assert_array_equal(AIRCRAFT_A, A_SEED)
    np.testing.assert_array_equal(AIRCRAFT_B, B_SEED)
    assert not AIRCRAFT_A.flags.writeable and not AIRCRAFT_B.flags.writeable


# ----------------------------------------------------------------------------- LQR
def test_lqr_gain_matches_seed_printed_K_to_rounding(design) -> None:  # type: ignore[no-untyped-def]
    assert np.abs(design.K - K_SEED).max() <= HALF_ULP_4DP


def test_reference_model_matches_seed_printed_A_m_to_rounding(design) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_allclose(design.A_m, AIRCRAFT_A - AIRCRAFT_B @ design.K, atol=0)
    assert np.abs(design.A_m - AM_SEED).max() <= HALF_ULP_4DP


def test_closed_loop_poles_match_seed_printed_poles_to_rounding(design) -> None:  # type: ignore[no-untyped-def]
    C = np.abs(design.poles[:, None] - POLES_SEED[None, :])
    r, c = linear_sum_assignment(C)
    assert np.abs(design.poles[r].real - POLES_SEED[c].real).max() <= HALF_ULP_4DP
    assert np.abs(design.poles[r].imag - POLES_SEED[c].imag).max() <= HALF_ULP_4DP
    assert np.all(design.poles.real < 0)
    np.testing.assert_allclose(np.sort_complex(design.poles),
                               np.sort_complex(np.linalg.eigvals(design.A_m)), atol=1e-12)


def test_lqr_gain_satisfies_the_ARE_and_equals_the_hamiltonian_solution(design) -> None:  # type: ignore[no-untyped-def]
    A, B = AIRCRAFT_A, AIRCRAFT_B
    X = design.X
    res = A.T @ X + X @ A - X @ B @ B.T @ X + I5
    assert np.abs(res).max() <= 1e-12
    np.testing.assert_allclose(X, X.T, atol=1e-14)
    assert np.linalg.eigvalsh(X).min() > 0
    assert design.residuals()["are"] <= 1e-12
    # independent route: stable invariant subspace of H = [[A, -BB'], [-Q, -A']]
    H = np.block([[A, -B @ B.T], [-I5, -A.T]])
    w, V = np.linalg.eig(H)
    Vs = V[:, w.real < 0]
    assert Vs.shape[1] == 5
    X_h = np.real(Vs[5:] @ np.linalg.inv(Vs[:5]))
    np.testing.assert_allclose(X, X_h, rtol=0, atol=1e-9)
    np.testing.assert_allclose(design.K, B.T @ X_h, rtol=0, atol=1e-11)


def test_lqr_gain_rejects_bad_weights() -> None:
    with pytest.raises(ValueError, match="R"):
        lqr_gain(AIRCRAFT_A, AIRCRAFT_B, np.eye(5), -np.eye(3))
    with pytest.raises(ValueError, match="Q"):
        lqr_gain(AIRCRAFT_A, AIRCRAFT_B, np.eye(4), np.eye(3))
    with pytest.raises(ValueError, match="B"):
        lqr_gain(AIRCRAFT_A, AIRCRAFT_B[:4], np.eye(5), np.eye(3))


# ----------------------------------------------------------------------------- Lyapunov matrices
def test_seed_printed_P_is_the_lyap_convention_solution_not_6_33(design) -> None:  # type: ignore[no-untyped-def]
    Am = design.A_m
    # the printed P equals A_m P + P A_m' = -I's solution to the printed rounding ...
    assert np.abs(design.P_lyap_convention - P_SEED).max() <= HALF_ULP_4DP
    # ... and is far from (6.33)'s solution (max entry difference 3.857, at P[3, 3])
    assert np.abs(design.P_633 - P_SEED).max() > 3.0
    # residuals of the printed P itself: tiny (rounding) in the lyap convention, O(1) in (6.33)
    assert np.abs(Am @ P_SEED + P_SEED @ Am.T + I5).max() <= 2e-4
    assert np.abs(P_SEED @ Am + Am.T @ P_SEED + I5).max() > 1.0
    # so the two conventions genuinely differ here (A_m is not normal)
    assert np.abs(Am @ Am.T - Am.T @ Am).max() > 0.1


def test_P_of_6_33_is_symmetric_positive_definite_and_solves_its_equation(design) -> None:  # type: ignore[no-untyped-def]
    P = design.P_633
    Am = design.A_m
    assert np.abs(P @ Am + Am.T @ P + I5).max() <= 1e-10
    np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-14)
    assert np.linalg.eigvalsh(P).min() > 0.1
    # independent route: (I kron A_m' + A_m' kron I) vec(P) = -vec(I)  (column-major vec)
    M = np.kron(I5, Am.T) + np.kron(Am.T, I5)
    P_kron = np.linalg.solve(M, -I5.reshape(-1, order="F")).reshape(5, 5, order="F")
    np.testing.assert_allclose(P, P_kron, rtol=0, atol=1e-12)
    # and the integral form P = int_0^inf exp(A_m' t) exp(A_m t) dt (trapezoid on [0, 60] s;
    # the slowest mode decays as exp(-0.218 t), so the tail is ~1e-11)
    ts = np.linspace(0.0, 60.0, 6001)
    E1 = scipy.linalg.expm(Am * (ts[1] - ts[0]))
    Et, acc = I5.copy(), np.zeros((5, 5))
    for k in range(len(ts)):
        term = Et.T @ Et
        acc += term * (0.5 if k in (0, len(ts) - 1) else 1.0)
        Et = E1 @ Et
    np.testing.assert_allclose(lyapunov_633(Am, I5), acc * (ts[1] - ts[0]), rtol=0, atol=1e-4)
    P2 = lyapunov_lyap_convention(Am, I5)
    assert np.abs(Am @ P2 + P2 @ Am.T + I5).max() <= 1e-10
    assert design.residuals()["lyapunov_633"] <= 1e-10


def test_lyapunov_function_decreases_along_the_reference_model(design) -> None:  # type: ignore[no-untyped-def]
    # V = e'Pe with (6.33)'s P has dV/dt = -e'e along e' = A_m e; the printed P does not.
    rng = np.random.default_rng(5)
    E = rng.standard_normal((200, 5))
    Am = design.A_m
    Vdot_633 = np.einsum("ki,ij,kj->k", E, design.P_633 @ Am + Am.T @ design.P_633, E)
    np.testing.assert_allclose(Vdot_633, -np.einsum("ki,ki->k", E, E), rtol=1e-10)
    Vdot_seed = np.einsum("ki,ij,kj->k", E, P_SEED @ Am + Am.T @ P_SEED, E)
    assert np.any(Vdot_seed > 0)  # the printed P is not a Lyapunov matrix for e' = A_m e


def test_lqr_report_is_json_serialisable_and_consistent(design) -> None:  # type: ignore[no-untyped-def]
    rep = lqr_report_for_model("aircraft_linear")
    back = json.loads(json.dumps(rep))
    np.testing.assert_allclose(back["K"], design.K, atol=0)
    np.testing.assert_allclose(back["P_633"], design.P_633, atol=0)
    np.testing.assert_allclose(back["P_lyap_convention"], design.P_lyap_convention, atol=0)
    assert len(back["poles"]) == 5 and all(len(p) == 2 for p in back["poles"])
    assert back["residuals"]["are"] <= 1e-12
    assert back["residuals"]["lyapunov_633"] <= 1e-10
    sc = back["seed_comparison"]
    assert sc["K_max_abs_diff"] <= HALF_ULP_4DP and sc["poles_max_abs_diff"] <= 1e-4
    assert sc["P_printed_vs_lyap_convention_max_abs_diff"] <= HALF_ULP_4DP
    assert sc["P_printed_vs_633_max_abs_diff"] > 3.0
    assert back["P_633_min_eig"] > 0
    with pytest.raises(ValueError, match="model"):
        lqr_report_for_model("no_such_model")


# ----------------------------------------------------------------------------- plant
def test_linear_plant_signals_and_rhs_equal_f_plus_g_u() -> None:
    p = AircraftLinear()
    assert p.states.names == ("alpha", "q", "beta", "p", "r")
    assert p.states.units == ("rad", "rad/s", "rad", "rad/s", "rad/s")
    assert p.inputs.names == ("delta_e", "delta_a", "delta_r")
    assert p.inputs.units == ("deg", "deg", "deg")
    assert p.control_affine and p.jet is None
    rng = np.random.default_rng(7)
    for _ in range(20):
        x, u = rng.standard_normal(5), rng.standard_normal(3)
        np.testing.assert_allclose(p.rhs(0.0, x, u), p.f(0.0, x) + p.g(0.0, x) @ u, atol=1e-15)
        np.testing.assert_allclose(p.rhs(0.0, x, u), A_SEED @ x + B_SEED @ u, atol=1e-15)
    # the outputs are the tracked states themselves (x -> x_m), with the states' names and units
    assert p.outputs.names == p.states.names and p.outputs.units == p.states.units
    np.testing.assert_array_equal(p.output(np.arange(5.0)), np.arange(5.0))
    assert AircraftLinear(AircraftLinearParams(alpha_state_unit="deg")).outputs.units == ("deg", "deg/s", "deg", "deg/s",
                                                                                        "deg/s")


def test_jet_plant_applies_f_of_v_and_alpha_deg_on_jet_channels_only() -> None:
    p = make_model("aircraft_linear", jet_channels=["delta_e"], alpha_trim_deg=10.0)
    assert isinstance(p, AircraftLinear) and not p.control_affine
    assert p.inputs.names == ("v_delta_e", "delta_a", "delta_r")
    assert p.inputs.units == ("V^2", "deg", "deg")
    jet = SyntheticJet()
    rng = np.random.default_rng(8)
    for _ in range(50):
        x = rng.normal(0.0, 0.05, 5)
        v = np.array([rng.uniform(2.3, 16.0), rng.normal(), rng.normal()])
        al_deg = 10.0 + math.degrees(x[0])
        u = np.array([float(jet.f(v[0], al_deg)), v[1], v[2]])
        np.testing.assert_allclose(p.effective_input(x, v), u, atol=1e-14)
        np.testing.assert_allclose(p.rhs(0.0, x, v), A_SEED @ x + B_SEED @ u, atol=1e-14)
        np.testing.assert_allclose(p.rhs(0.0, x, v), p.f(0.0, x) + p.g(0.0, x) @ u, atol=1e-15)
    p3 = AircraftLinear(AircraftLinearParams(jet_channels=(2, 0, 1)))
    assert p3.jet_channels == (0, 1, 2)
    assert all(n.startswith("v_") for n in p3.inputs.names)


def test_jet_plant_rhs_is_finite_for_nonfinite_or_out_of_range_drive() -> None:
    p = AircraftLinear(AircraftLinearParams(jet_channels=(0, 1, 2)))
    x = np.array([0.3, 0.0, 0.0, 0.0, 0.0])  # alpha_deg = 5 + 17.2 deg
    for v in ([np.nan, np.inf, -np.inf], [1e300, -1e300, 0.0], [-5.0, 100.0, 3.0]):
        out = p.rhs(0.0, x, np.array(v))
        assert np.all(np.isfinite(out))
    x_far = np.array([10.0, 0, 0, 0, 0])  # alpha_deg far above 24 -> clamped
    assert np.all(np.isfinite(p.rhs(0.0, x_far, np.array([8.0, 8.0, 8.0]))))


def test_alpha_mapping_and_seed_initial_state_reading() -> None:
    p = AircraftLinear()
    assert p.alpha_deg(np.zeros(5)) == 5.0
    assert p.alpha_deg(np.array([math.radians(2.0), 0, 0, 0, 0])) == pytest.approx(7.0, abs=1e-13)
    x0, xm0 = p.seed_initial_states()
    np.testing.assert_allclose(x0, [0.0, 0.01, 0.01, 0.01, 0.001], atol=0)
    np.testing.assert_allclose(xm0, [math.radians(-1.0), 0.06, 0.05, 0.08, 0.009], atol=1e-15)
    assert p.alpha_deg(x0) == 5.0 and p.alpha_deg(xm0) == pytest.approx(4.0, abs=1e-13)
    np.testing.assert_array_equal(p.default_x0(), x0)
    # the literal reading: states in degrees, no trim -> the printed vectors unchanged
    q = AircraftLinear(AircraftLinearParams(alpha_state_unit="deg", alpha_trim_deg=0.0))
    x0d, xm0d = q.seed_initial_states()
    np.testing.assert_array_equal(x0d, [5.0, 0.01, 0.01, 0.01, 0.001])
    np.testing.assert_array_equal(xm0d, [4.0, 0.06, 0.05, 0.08, 0.009])
    assert q.alpha_deg(x0d) == 5.0
    assert q.states.units == ("deg", "deg/s", "deg", "deg/s", "deg/s")


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"jet_channels": (3,)}, "jet_channels"),
        ({"jet_channels": ("elevator",)}, "jet_channels"),
        ({"jet_channels": (0, 0)}, "jet_channels"),
        ({"alpha_trim_deg": float("inf")}, "alpha_trim_deg"),
        ({"alpha_state_unit": "grad"}, "alpha_state_unit"),
        ({"jet": 3}, "jet"),
    ],
)
def test_invalid_aircraft_params_raise_value_error_naming_the_argument(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        AircraftLinearParams(**kwargs)


def test_registry_builds_aircraft_with_nested_jet_params() -> None:
    assert "aircraft_linear" in MODELS
    p = make_model("aircraft_linear", jet_channels=[0], jet={"high_gain": 4.0})
    assert isinstance(p, AircraftLinear) and p.jet is not None
    assert p.jet.u_range(24.0)[1] == pytest.approx(24.0, abs=1e-12)  # 20 + 4


class _LQR:
    n_inputs = 3

    def __init__(self, K: np.ndarray) -> None:
        self.K = K

    def reset(self) -> None:
        pass

    def update(self, t: float, dt: float, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        return -self.K @ x


class _Zero:
    order = 0
    n_outputs = 5

    def evaluate(self, t: float) -> np.ndarray:
        return np.zeros((5, 1))


def test_lqr_closed_loop_through_engine_matches_exact_zoh_discretisation(design) -> None:  # type: ignore[no-untyped-def]
    p = AircraftLinear()
    dt, T = 0.01, 10.0
    x0 = np.array([0.05, 0.01, 0.01, 0.01, 0.001])
    res = simulate(p, _LQR(design.K), _Zero(), duration=T, dt=dt, x0=x0, substeps=2)
    # exact ZOH: expm([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, I]]
    M = np.zeros((8, 8))
    M[:5, :5], M[:5, 5:] = AIRCRAFT_A, AIRCRAFT_B
    E = scipy.linalg.expm(M * dt)
    Phi, Gam = E[:5, :5], E[:5, 5:]
    x = x0.copy()
    X = [x]
    for _ in range(len(res.t) - 1):
        x = Phi @ x + Gam @ (-design.K @ x)
        X.append(x)
    np.testing.assert_allclose(res.x, np.array(X), rtol=0, atol=1e-10)
    assert np.linalg.norm(res.x[-1]) < 0.2 * np.linalg.norm(x0)  # it regulates
