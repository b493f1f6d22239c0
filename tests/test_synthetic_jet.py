"""Synthetic-jet nonlinearity of Chapter 4: blend coefficients, monotonicity, inverse, domain rules.

Independent routes: the Chapter 4 formulas re-typed here in their printed sin^2 form (the module
uses the equivalent cosine form), central finite differences, and scipy.optimize.brentq for the
inverse.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from spline_plant.models.aircraft.synthetic_jet import (
    JetFlag,
    NonInvertibleError,
    SyntheticJet,
    SyntheticJetParams,
)

V_MIN = 33.335 / 15.0
V_MAX = 16.0


def f_ref(v: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(4.7) with a, b solved by hand from (4.8): a = (24 - alpha)/21, b = (alpha - 3)/21."""
    f_l = 15.0 - 33.335 / v
    f_h = 20.0 + 5.0 * np.sin(np.pi * v / 32.0) ** 2
    return (24.0 - alpha) / 21.0 * f_l + (alpha - 3.0) / 21.0 * f_h


@pytest.fixture(scope="module")
def jet() -> SyntheticJet:
    return SyntheticJet()


@pytest.fixture(scope="module")
def jet_printed() -> SyntheticJet:
    return SyntheticJet(SyntheticJetParams(blend="seed_printed"))


# ----------------------------------------------------------------------------- coefficients
def test_exact_blend_satisfies_constraints_4_8(jet: SyntheticJet) -> None:
    assert abs(jet.a(3.0) - 1.0) <= 1e-15
    assert abs(jet.a(24.0)) <= 1e-15
    assert abs(jet.b(3.0)) <= 1e-15
    assert abs(jet.b(24.0) - 1.0) <= 1e-15
    a0, a1, b0, b1 = jet.params.blend_coefficients
    assert a1 == pytest.approx(-1.0 / 21.0, rel=1e-15)
    assert b1 == pytest.approx(1.0 / 21.0, rel=1e-15)
    assert a0 == pytest.approx(24.0 / 21.0, rel=1e-15)  # 1.142857..., printed 1.1429 (ok)
    assert b0 == pytest.approx(-3.0 / 21.0, rel=1e-15)  # -0.142857..., printed -0.1429 (ok)


def test_printed_slope_0_0479_violates_a24_zero_and_is_not_a_rounding_of_1_over_21(
    jet: SyntheticJet, jet_printed: SyntheticJet,
) -> None:
    # a(24) = -0.0479*24 + 1.1429 = -0.0067, b(24) = 1.0067, a(3) = 0.9992, b(3) = 0.0008
    assert jet_printed.a(24.0) == pytest.approx(-0.0067, abs=1e-12)
    assert abs(jet_printed.a(24.0)) > 6e-3
    assert abs(jet_printed.b(24.0) - 1.0) > 6e-3
    assert abs(jet_printed.a(3.0) - 1.0) > 7e-4
    # At the printed 4 decimals the exact intercepts 24/21 = 1.142857 and -3/21 = -0.142857
    # round to the printed 1.1429 and -0.1429, but the exact slopes -+1/21 = -+0.047619 round
    # to -+0.0476: the printed -+0.0479 differ by more than half a unit of the 4th decimal.
    a0, a1, b0, b1 = jet.params.blend_coefficients
    a0p, a1p, b0p, b1p = jet_printed.params.blend_coefficients
    assert round(a0, 4) == a0p and round(b0, 4) == b0p
    assert round(a1, 4) != a1p and round(b1, 4) != b1p
    assert abs(a1p - a1) > 5e-5 and abs(b1p - b1) > 5e-5


# ----------------------------------------------------------------------------- f and derivatives
def test_f_matches_chapter4_formula_on_random_points(jet: SyntheticJet) -> None:
    rng = np.random.default_rng(11)
    v = rng.uniform(V_MIN, V_MAX, 5000)
    al = rng.uniform(3.0, 24.0, 5000)
    np.testing.assert_allclose(jet.f(v, al), f_ref(v, al), rtol=0, atol=2e-14)


def test_f_equals_measured_characteristics_at_alpha_l_and_alpha_h(jet: SyntheticJet) -> None:
    v = np.linspace(V_MIN, V_MAX, 301)
    np.testing.assert_allclose(jet.f(v, 3.0), 15.0 - 33.335 / v, rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        jet.f(v, 24.0), 20.0 + 5.0 * np.sin(np.pi * v / 32.0) ** 2, rtol=0, atol=1e-14
    )


def test_derivatives_match_central_finite_differences(jet: SyntheticJet) -> None:
    rng = np.random.default_rng(12)
    v = rng.uniform(V_MIN + 1e-3, V_MAX - 1e-3, 2000)
    al = rng.uniform(3.0 + 1e-3, 24.0 - 1e-3, 2000)
    h = 1e-5
    fd_v = (f_ref(v + h, al) - f_ref(v - h, al)) / (2 * h)
    fd_a = (f_ref(v, al + h) - f_ref(v, al - h)) / (2 * h)
    np.testing.assert_allclose(jet.dfdv(v, al), fd_v, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(jet.dfdalpha(v, al), fd_a, rtol=1e-7, atol=1e-9)


def test_exact_f_is_strictly_increasing_in_v_on_a_fine_grid(jet: SyntheticJet) -> None:
    al = np.linspace(3.0, 24.0, 211)[:, None]
    v = np.linspace(V_MIN, V_MAX, 4001)[None, :]
    F = f_ref(v, al)
    assert np.all(np.diff(F, axis=1) > 0)  # values: independent of the derivative formula
    near16 = V_MAX - np.logspace(-8, -1, 300)[None, :]
    assert np.all(jet.dfdv(v[:, :-1], al) > 0)
    assert np.all(jet.dfdv(near16, al) > 0)
    assert jet.monotone
    # the inverse is ill-conditioned near v = 16 at high alpha: df/dv -> 0 at (v=16, alpha=24)
    assert jet.dfdv(V_MAX, 24.0) == pytest.approx(0.0, abs=1e-15)
    assert jet.dfdv(V_MAX - 1e-3, 24.0) < 1e-3


def test_printed_blend_is_not_monotone_near_v16_at_high_alpha(jet_printed: SyntheticJet) -> None:
    assert not jet_printed.monotone
    # f(16, 24) < f(15.99, 24): dropping by about 3.9e-6
    assert jet_printed.f(16.0, 24.0) < jet_printed.f(15.99, 24.0)
    assert jet_printed.dfdv(16.0, 24.0) < 0
    assert jet_printed.dfdv(15.0, 20.0) > 0  # it is fine away from the corner
    with pytest.raises(NonInvertibleError, match="blend"):
        jet_printed.inverse(22.0, 24.0)
    with pytest.raises(NonInvertibleError):
        jet_printed.inverse_scalar(22.0, 24.0)


# ----------------------------------------------------------------------------- reachable range
@pytest.mark.parametrize("alpha", [3.0, 10.0, 24.0])
def test_reachable_range_at_documented_alphas(jet: SyntheticJet, alpha: float) -> None:
    lo, hi = jet.u_range(alpha)
    a, b = (24.0 - alpha) / 21.0, (alpha - 3.0) / 21.0
    f_h_vmin = 20.0 + 5.0 * math.sin(math.pi * V_MIN / 32.0) ** 2
    assert lo == pytest.approx(b * f_h_vmin, abs=1e-12)  # f_l(v_min) = 0
    assert hi == pytest.approx(a * (15.0 - 33.335 / 16.0) + b * 25.0, abs=1e-12)


def test_reachable_range_moves_with_alpha_and_excludes_negative_u(jet: SyntheticJet) -> None:
    al = np.linspace(3.0, 24.0, 500)
    lo, hi = jet.u_range(al)
    assert np.all(lo >= -1e-14) and abs(lo[0]) <= 1e-12
    assert np.all(np.diff(lo) > 0) and np.all(np.diff(hi) > 0)
    # dense check that no v reaches below u_min or above u_max
    v = np.linspace(V_MIN, V_MAX, 2000)[None, :]
    F = f_ref(v, al[:, None])
    assert np.all(F >= lo[:, None] - 1e-12) and np.all(F <= hi[:, None] + 1e-12)
    v_neg, flags = jet.inverse(-1.0, al, return_flags=True)
    assert np.all(v_neg == V_MIN) and np.all(flags & JetFlag.U_BELOW_RANGE)


# ----------------------------------------------------------------------------- inverse
def _random_reachable(jet: SyntheticJet, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    al = rng.uniform(3.0, 24.0, n)
    al[: n // 10] = 24.0  # the ill-conditioned edge
    lo, hi = jet.u_range(al)
    s = rng.uniform(size=n) ** rng.choice([0.2, 1.0, 5.0], n)  # crowd both ends
    return lo + (hi - lo) * s, al


def _brentq_inverse(u: float, al: float) -> float:
    g = lambda v: float(f_ref(np.float64(v), np.float64(al))) - u  # noqa: E731
    if g(V_MIN) >= 0:
        return V_MIN
    if g(V_MAX) <= 0:
        return V_MAX
    return brentq(g, V_MIN, V_MAX, xtol=1e-15, rtol=1e-15, maxiter=500)


def test_exact_inverse_matches_brentq_and_has_tiny_residual(jet: SyntheticJet) -> None:
    u, al = _random_reachable(jet, 1500, 21)
    v, flags = jet.inverse(u, al, return_flags=True)
    assert np.all(flags == 0)
    v_ref = np.array([_brentq_inverse(ui, ai) for ui, ai in zip(u, al)])
    assert np.abs(jet.f(v, al) - u).max() <= 1e-13
    well = jet.dfdv(v_ref, al) > 1e-3
    assert well.mean() > 0.8
    np.testing.assert_allclose(v[well], v_ref[well], rtol=0, atol=1e-10)
    # ill-conditioned points: agreement as good as sqrt(u resolution) allows
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-6)


def test_fast_scalar_inverse_matches_brentq(jet: SyntheticJet) -> None:
    u, al = _random_reachable(jet, 1500, 22)
    out = [jet.inverse_scalar(float(ui), float(ai)) for ui, ai in zip(u, al)]
    v = np.array([o[0] for o in out])
    assert all(o[1] == 0 for o in out)
    v_ref = np.array([_brentq_inverse(ui, ai) for ui, ai in zip(u, al)])
    assert np.abs(f_ref(v, al) - u).max() <= 1e-9
    well = jet.dfdv(v_ref, al) > 1e-3
    np.testing.assert_allclose(v[well], v_ref[well], rtol=0, atol=1e-8)


def test_inverse_round_trips_at_range_ends_and_ill_conditioned_corner(jet: SyntheticJet) -> None:
    for al in (3.0, 10.0, 24.0):
        lo, hi = jet.u_range(al)
        assert jet.inverse(lo, al) == V_MIN and jet.inverse_scalar(float(lo), al) == (V_MIN, 0)
        assert jet.inverse(hi, al) == V_MAX and jet.inverse_scalar(float(hi), al) == (V_MAX, 0)
    for du in (1e-12, 1e-9, 1e-6, 1e-3):
        u = 25.0 - du
        v = jet.inverse(u, 24.0)
        vs, _ = jet.inverse_scalar(u, 24.0)
        assert abs(jet.f(v, 24.0) - u) <= 1e-14
        assert abs(jet.f_scalar(vs, 24.0) - u) <= 1e-9
        # analytic: 5 sin^2(pi v/32) = 5 - du  ->  v = 32/pi * asin(sqrt(1 - du/5))
        v_true = 32.0 / math.pi * math.asin(math.sqrt(1.0 - du / 5.0))
        assert abs(v - v_true) <= 1e-6 + 1e-8 * v_true


def test_inverse_saturates_outside_the_reachable_range_with_flags(jet: SyntheticJet) -> None:
    al = 10.0
    lo, hi = jet.u_range(al)
    v, fl = jet.inverse([lo - 1.0, hi + 1.0, -1e300, 1e300], al, return_flags=True)
    np.testing.assert_array_equal(v, [V_MIN, V_MAX, V_MIN, V_MAX])
    np.testing.assert_array_equal(fl, [JetFlag.U_BELOW_RANGE, JetFlag.U_ABOVE_RANGE,
                                       JetFlag.U_BELOW_RANGE, JetFlag.U_ABOVE_RANGE])
    assert jet.inverse_scalar(lo - 1.0, al) == (V_MIN, JetFlag.U_BELOW_RANGE)
    assert jet.inverse_scalar(hi + 1.0, al) == (V_MAX, JetFlag.U_ABOVE_RANGE)
    # the achieved deflection is the reachable value closest to u_d
    assert jet.f(V_MIN, al) == pytest.approx(lo, abs=1e-14)


def test_inverse_table_is_monotone(jet: SyntheticJet) -> None:
    T = jet._table_np
    assert T.shape == (64, 128)
    assert np.all(np.diff(T, axis=1) < 0)  # v decreases with w = sqrt(normalised distance to u_max)


# ----------------------------------------------------------------------------- domain rules
SWEEP_ALPHA = np.array([-np.inf, -1e308, -1e6, -1.0, 0.0, 2.999, 3.0, 7.5, 10.0, 23.99, 24.0,
                        24.001, 90.0, 1e6, 1e308, np.inf, np.nan])
SWEEP_U = np.array([-np.inf, -1e308, -1e3, -1.0, 0.0, 1e-300, 5.0, 12.0, 17.0, 20.3, 24.9, 25.0,
                    25.1, 1e3, 1e308, np.inf, np.nan])
SWEEP_V = np.array([-np.inf, -1e308, -5.0, 0.0, 1e-300, 2.0, V_MIN, 5.0, 15.999, 16.0, 16.001, 1e6,
                    1e308, np.inf, np.nan])


def test_nothing_returns_nan_or_inf_over_a_sweep_far_beyond_the_valid_region(
    jet: SyntheticJet,
) -> None:
    U, A = np.meshgrid(SWEEP_U, SWEEP_ALPHA, indexing="ij")
    V, A2 = np.meshgrid(SWEEP_V, SWEEP_ALPHA, indexing="ij")
    with np.errstate(all="raise"):  # no floating-point warnings either
        v, fl = jet.inverse(U, A, return_flags=True)
        u, flv = jet.f(V, A2, return_flags=True)
        outs = [v, u, jet.dfdv(V, A2), jet.dfdalpha(V, A2), *jet.u_range(SWEEP_ALPHA)]
    for o in outs:
        assert np.all(np.isfinite(o))
    assert np.all((v >= V_MIN) & (v <= V_MAX))
    # NONFINITE is set exactly where an input was NaN or +-inf
    np.testing.assert_array_equal((fl & JetFlag.NONFINITE) != 0, ~(np.isfinite(U) & np.isfinite(A)))
    np.testing.assert_array_equal((flv & JetFlag.NONFINITE) != 0, ~(np.isfinite(V) & np.isfinite(A2)))
    # NaN is treated as -inf: NaN alpha -> alpha_l, NaN u_d -> v_min
    assert jet.f(5.0, np.nan) == jet.f(5.0, 3.0)
    assert jet.inverse(np.nan, 10.0) == V_MIN
    assert jet.f(np.nan, 10.0) == jet.f(V_MIN, 10.0)
    # scalar fast paths agree with the vectorised ones, value and flags
    for i in range(U.shape[0]):
        for k in range(U.shape[1]):
            vs, fs = jet.inverse_scalar(float(U[i, k]), float(A[i, k]))
            assert math.isfinite(vs) and fs == fl[i, k], (U[i, k], A[i, k], fs, fl[i, k])
            assert abs(vs - v[i, k]) <= 1e-8
    for i in range(V.shape[0]):
        for k in range(V.shape[1]):
            assert jet.f_scalar(float(V[i, k]), float(A2[i, k])) == pytest.approx(u[i, k], abs=1e-13)
            assert math.isfinite(jet.dfdv_scalar(float(V[i, k]), float(A2[i, k])))


def test_alpha_outside_3_24_is_clamped_with_flag(jet: SyntheticJet) -> None:
    u, fl = jet.f([5.0, 5.0], [0.0, 40.0], return_flags=True)
    np.testing.assert_allclose(u, [jet.f(5.0, 3.0), jet.f(5.0, 24.0)], atol=0)
    assert np.all(fl == JetFlag.ALPHA_CLAMPED)
    v, fl2 = jet.inverse(22.0, 40.0, return_flags=True)
    assert fl2 == JetFlag.ALPHA_CLAMPED and v == jet.inverse(22.0, 24.0)


def test_v_outside_valid_range_is_clamped_with_flag(jet: SyntheticJet) -> None:
    u, fl = jet.f([1.0, 20.0], 10.0, return_flags=True)
    np.testing.assert_allclose(u, [jet.f(V_MIN, 10.0), jet.f(V_MAX, 10.0)], atol=0)
    assert np.all(fl == JetFlag.V_CLAMPED)


def test_scalar_f_and_dfdv_equal_vectorised_on_valid_region(jet: SyntheticJet) -> None:
    rng = np.random.default_rng(13)
    v = rng.uniform(V_MIN, V_MAX, 500)
    al = rng.uniform(3.0, 24.0, 500)
    fv, dv = jet.f(v, al), jet.dfdv(v, al)
    for i in range(500):
        assert jet.f_scalar(float(v[i]), float(al[i])) == pytest.approx(fv[i], abs=1e-14)
        assert jet.dfdv_scalar(float(v[i]), float(al[i])) == pytest.approx(dv[i], abs=1e-14)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"alpha_l_deg": 24.0}, "alpha_l_deg"),
        ({"low_gain": -1.0}, "low_offset, low_gain"),
        ({"v_max": 17.0}, "v_max"),
        ({"v_max": 1.0}, "v_max"),
        ({"high_freq": float("nan")}, "high_freq"),
        ({"blend": "linear"}, "blend"),
        ({"blend": "seed_printed", "alpha_h_deg": 20.0}, "blend"),
    ],
)
def test_invalid_params_raise_value_error_naming_the_argument(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        SyntheticJetParams(**kwargs)


def test_table_shape_validation() -> None:
    with pytest.raises(ValueError, match="table_shape"):
        SyntheticJet(table_shape=(1, 10))
