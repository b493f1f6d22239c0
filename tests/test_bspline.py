"""B-spline bases (Sec 2.1): definitions, scipy equality, derivatives, fits, convergence order."""
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import BSpline

from spline_controller.bspline import (
    TensorBSplineBasis, UniformBSplineBasis, cardinal_bspline, fit_interpolate, fit_lstsq,
)


def g_convolution(x: float, k: int) -> float:
    """g_k by the recursive convolution (2.1), integrated numerically."""
    if k == 1:
        return 1.0 if 0.0 <= x < 1.0 else 0.0
    lo, hi = max(0.0, x - (k - 1)), min(1.0, x)
    if hi <= lo:
        return 0.0
    pts = [p for p in (x - j for j in range(k)) if lo < p < hi]
    return quad(lambda lam: g_convolution(x - lam, k - 1), lo, hi, points=pts or None, epsabs=1e-13)[0]


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_cardinal_bspline_equals_convolution_definition(k):
    xs = np.linspace(-0.5, k + 0.5, 23) + 1e-3
    ours = cardinal_bspline(xs, k)
    ref = np.array([g_convolution(float(x), k) for x in xs])
    np.testing.assert_allclose(ours, ref, atol=1e-9)


def test_cardinal_cubic_equals_closed_form_2_2():
    x = np.linspace(0, 4, 401)[:-1]
    closed = np.piecewise(x, [x < 1, (1 <= x) & (x < 2), (2 <= x) & (x < 3), x >= 3], [
        lambda x: x**3 / 6, lambda x: -x**3 / 2 + 2 * x**2 - 2 * x + 4 / 6,
        lambda x: x**3 / 2 - 4 * x**2 + 10 * x - 44 / 6, lambda x: -x**3 / 6 + 2 * x**2 - 8 * x + 64 / 6])
    np.testing.assert_allclose(cardinal_bspline(x, 4), closed, atol=1e-12)


@pytest.mark.parametrize("k,n,a,b", [(1, 4, 0, 1), (2, 3, -1, 2), (3, 7, 0, 5), (4, 5, 0, 5), (5, 6, -3, 3)])
def test_basis_is_partition_of_unity_and_matches_dilated_cardinal(k, n, a, b):
    basis = UniformBSplineBasis(a, b, n, k)
    assert basis.size == n + k - 1
    x = np.linspace(a, b, 301)
    D = basis(x)
    np.testing.assert_allclose(D.sum(axis=1), 1.0, atol=1e-13)
    assert np.all(D >= -1e-15)
    # (2.3): phi_j(x) = g_k(n (x - a)/(b - a) - j), j = 1-k .. n-1
    s = n * (x - a) / (b - a)
    for i in range(basis.size):
        j = i + 1 - k
        inner = x < b  # the right end belongs to the last interval (clamped), not g_k's open end
        np.testing.assert_allclose(D[inner, i], cardinal_bspline(s[inner] - j, k), atol=1e-12)


@pytest.mark.parametrize("k", [1, 2, 3, 4, 6])
def test_basis_equals_scipy_design_matrix(k):
    basis = UniformBSplineBasis(-2.0, 3.0, 6, k)
    x = np.linspace(-2.0, 3.0, 157)[:-1]
    S = BSpline.design_matrix(x, basis.knots, k - 1).toarray()
    np.testing.assert_allclose(basis(x), S, atol=1e-12)


def test_outside_domain_is_clamped_and_still_sums_to_one():
    basis = UniformBSplineBasis(0.0, 1.0, 4, 4)
    for x in (-10.0, -1e-9, 1.0 + 1e-9, 42.0):
        v = basis(np.array([x]))[0]
        assert v.sum() == pytest.approx(1.0, abs=1e-13)
        edge = basis(np.array([0.0 if x < 0 else 1.0]))[0]
        np.testing.assert_allclose(v, edge, atol=1e-12)
        assert np.all(basis(np.array([x]), nu=1) == 0.0)


@pytest.mark.parametrize("k,nu", [(2, 1), (3, 1), (4, 1), (4, 2), (5, 3)])
def test_derivatives_match_finite_differences(k, nu):
    basis = UniformBSplineBasis(-1.0, 2.0, 5, k)
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.95, 1.95, 40)
    h = 1e-5
    lo = basis(x - h, nu - 1)
    hi = basis(x + h, nu - 1)
    fd = (hi - lo) / (2 * h)
    # away from knots (where lower-order derivatives are only piecewise smooth)
    s = basis.n * (x - basis.a) / (basis.b - basis.a)
    ok = np.abs(s - np.round(s)) > 1e-3
    np.testing.assert_allclose(basis(x, nu)[ok], fd[ok], rtol=1e-5, atol=1e-5 * basis.scale**nu)


def test_tensor_basis_is_sparse_product_and_partition_of_unity():
    b1, b2, b3 = UniformBSplineBasis(0, 1, 5, 4), UniformBSplineBasis(-2, 2, 9, 3), UniformBSplineBasis(0, 3, 3, 2)
    T = TensorBSplineBasis([b1, b2, b3])
    assert T.size == 8 * 11 * 4 and T.nnz == 4 * 3 * 2
    rng = np.random.default_rng(2)
    for _ in range(20):
        x = rng.uniform([0, -2, 0], [1, 2, 3])
        dense = np.einsum("i,j,k->ijk", b1(np.array([x[0]]))[0], b2(np.array([x[1]]))[0], b3(np.array([x[2]]))[0]).ravel()
        np.testing.assert_allclose(T(x), dense, atol=1e-14)
        assert T(x).sum() == pytest.approx(1.0, abs=1e-13)
        for axis in range(3):
            h = 1e-6
            xp, xm = x.copy(), x.copy()
            xp[axis] += h
            xm[axis] -= h
            np.testing.assert_allclose(T.grad(x, axis), (T(xp) - T(xm)) / (2 * h), atol=2e-4)


def test_fit_cos2x_figure_2_2_interpolates_at_nodes_and_lstsq_is_close():
    basis = UniformBSplineBasis(0.0, 5.0, 5, 4)
    nodes = basis.interpolation_nodes()
    theta = fit_interpolate(basis, nodes, np.cos(2 * nodes))
    assert theta.shape == (8,)
    np.testing.assert_allclose(basis(nodes) @ theta, np.cos(2 * nodes), atol=1e-12)
    xs = np.linspace(0, 5, 400)
    th_ls = fit_lstsq(basis, xs, np.cos(2 * xs))
    # 5 intervals for 1.6 periods of cos 2x: a coarse but recognisable fit (Fig 2.2)
    assert np.max(np.abs(basis(xs) @ th_ls - np.cos(2 * xs))) < 0.25


def test_fit_error_shrinks_16x_per_halving_for_cubic():
    f = lambda x: np.sin(1.3 * x) + 0.3 * np.cos(3.1 * x)  # noqa: E731
    errs = []
    ns = [16, 32, 64, 128]
    xe = np.linspace(0, 4, 4001)
    for n in ns:
        basis = UniformBSplineBasis(0.0, 4.0, n, 4)
        xs = np.linspace(0, 4, 10 * n + 1)
        th = fit_lstsq(basis, xs, f(xs))
        errs.append(np.max(np.abs(basis(xe) @ th - f(xe))))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    # O(h^4): about 16x per halving (asymptotic regime)
    assert np.all(ratios > 13) and np.all(ratios < 19), ratios


@pytest.mark.parametrize("kwargs,field", [
    (dict(a=1.0, b=1.0, n=4), "a, b"), (dict(a=2.0, b=1.0, n=4), "a, b"), (dict(a=0.0, b=1.0, n=0), "n"),
    (dict(a=0.0, b=1.0, n=4, k=0), "k"), (dict(a=0.0, b=math.inf, n=4), "a, b"), (dict(a=0.0, b=1.0, n=2.5), "n"),
])
def test_constructor_rejects_bad_arguments_naming_them(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}:"):
        UniformBSplineBasis(**kwargs)


def test_tensor_rejects_wrong_input_length():
    T = TensorBSplineBasis([UniformBSplineBasis(0, 1, 3)] * 2)
    with pytest.raises(ValueError, match="^x:"):
        T.sparse([0.1, 0.2, 0.3])
