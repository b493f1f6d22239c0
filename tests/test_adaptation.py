"""Adaptive splines and update laws: projection, sigma-modification, normalised gradient, bounds,
and the Lyapunov property of the Sec 2.2 design."""
import math

import numpy as np
import pytest

from spline_controller.adaptation import AdaptiveBound, AdaptiveSpline
from spline_controller.bspline import TensorBSplineBasis, UniformBSplineBasis
from spline_controller.controllers import ScalarTrackingController
from spline_controller.references import SinusoidSum, SinusoidTerm
from spline_plant.engine import ControlAffinePlant, Signals
from spline_stack.closed_loop import simulate


@pytest.mark.parametrize("uniform_gain", [False, True])  # True: the compiled update path (d > 1)
@pytest.mark.parametrize("dims", [1, 2])
def test_projection_keeps_every_estimate_in_its_box_for_adversarial_inputs(dims, uniform_gain):
    rng = np.random.default_rng(3)
    T = TensorBSplineBasis([UniformBSplineBasis(-1, 1, 6), UniformBSplineBasis(0, 2, 5, 3)][:dims])
    if dims == 1:
        T = T.bases[0]  # the 1-D fast path
    lo = rng.uniform(-2, -0.1, T.size)
    hi = rng.uniform(0.1, 2, T.size)
    for sigma in (0.0, 0.5):
        gain = 1e3 if (sigma or uniform_gain) else rng.uniform(1, 1e4, T.size)
        a = AdaptiveSpline(T, 0.0, gamma=gain,
                           lower=lo, upper=hi, sigma=sigma)
        for _ in range(3000):
            x = rng.uniform([-3, -1][:dims], [3, 3][:dims])  # also outside the domain
            a(x)
            big = rng.choice([1e6, -1e6, 1e300, -1e300, rng.normal() * 1e3])
            law = rng.integers(3)
            if law == 0:
                a.adapt_gradient(0.01, big)
            elif law == 1:
                a.adapt_normalized(0.01, big, kappa=rng.uniform(0, 10))
            else:
                a.adapt_sigma(0.001, big)
            th = a.theta
            assert np.all(th >= lo) and np.all(th <= hi)
            assert np.all(np.isfinite(th))
        # e-modification and the dead zone compose with projection the same way
        r = AdaptiveSpline(T, 0.0, gamma=gain, lower=lo, upper=hi, sigma=sigma, nu=2.0, d0=0.5,
                           deadzone=("smooth", "switch")[int(uniform_gain)])
        for _ in range(1000):
            r(rng.uniform([-3, -1][:dims], [3, 3][:dims]))
            big = float(rng.choice([1e6, -1e6, 1e300, -1e300, rng.normal() * 1e3, 0.3]))
            r.adapt(0.001, big)
            th = r.theta
            th = a.theta
            assert np.all(th >= lo) and np.all(th <= hi)
            assert np.all(np.isfinite(th))


def test_sigma_modification_lazy_update_equals_dense_euler_step():
    rng = np.random.default_rng(4)
    B = UniformBSplineBasis(0, 1, 7)
    theta0 = rng.normal(size=B.size)
    a = AdaptiveSpline(B, theta0, gamma=2.0, sigma=0.3)
    ref = theta0.copy()
    dt = 0.01
    for _ in range(500):
        x = float(rng.uniform(0, 1))
        s = float(rng.normal())
        a((x,))
        a.adapt_sigma(dt, s)
        phi = B(np.array([x]))[0]
        # theta_dot = gamma (phi s - sigma (theta - theta0)), explicit Euler
        ref = ref + dt * 2.0 * (phi * s - 0.3 * (ref - theta0))
    np.testing.assert_allclose(a.theta, ref, rtol=1e-10, atol=1e-12)


def test_normalized_gradient_with_measured_target_learns_the_function():
    B = UniformBSplineBasis(0, 2 * math.pi, 8)
    a = AdaptiveSpline(B, 0.0, gamma=5.0)
    rng = np.random.default_rng(5)
    for dt in (0.01, 0.001):  # a coarse phase, then a fine one to average out the step noise
        for _ in range(20000):
            x = float(rng.uniform(0, 2 * math.pi))
            a((x,))
            a.adapt_normalized(dt, math.sin(x), kappa=1.0)
    xs = np.linspace(0, 2 * math.pi, 200)
    # RMS over the sampling distribution (the end coefficients are weakly excited: phi_0(a) = 1/6)
    rms = np.sqrt(np.mean((B(xs) @ a.theta - np.sin(xs)) ** 2))
    assert rms < 0.02  # from 0.707 at theta = 0


def test_seed_normalized_law_without_measurement_only_shrinks_the_estimate():
    # (5.46) with epsilon = theta_hat^T phi (no measured signal): the estimate decays to 0
    B = UniformBSplineBasis(0, 1, 4)
    a = AdaptiveSpline(B, 1.0, gamma=5.0)
    rng = np.random.default_rng(6)
    for _ in range(5000):
        a((float(rng.uniform(0, 1)),))
        a.adapt_normalized(0.01, 0.0, kappa=1.0)
    xs = np.linspace(0, 1, 101)
    assert np.sqrt(np.mean((B(xs) @ a.theta) ** 2)) < 0.05  # from 1.0: the estimate just decays


def test_adaptive_bound_grows_with_error_and_stays_in_range():
    b = AdaptiveBound(gamma=10.0, epsilon=0.1, sigma=0.1, eta0=0.0, upper=5.0)
    for _ in range(1000):
        b.adapt(0.01, 0.5)
    assert 0 < b.value <= 5.0
    assert b.term(0.5) == pytest.approx(b.value * math.tanh(5.0))
    for _ in range(100000):
        b.adapt(0.01, 0.0)  # leakage pulls it back to eta0 = 0 when the error is gone
    assert b.value < 1e-3


class IdealScalar(ControlAffinePlant):
    """xdot = theta*^T phi(x) + u: f lies exactly in the span of the basis (no approx error)."""

    states = Signals(("x",), ("1",))
    inputs = Signals(("u",), ("1",))
    outputs = Signals(("y",), ("1",))

    def __init__(self, basis, theta_star):
        self.basis, self.theta_star = basis, theta_star

    def f(self, t, x):
        return np.array([self.basis(np.array([x[0]]))[0] @ self.theta_star])

    def g(self, t, x):
        return np.array([[1.0]])

    def output(self, x):
        return x[:1].copy()


def _lyapunov_run(sign: float):
    basis = UniformBSplineBasis(-4, 4, 5)
    theta_star = np.cos(np.linspace(-4, 4, basis.size))
    plant = IdealScalar(basis, theta_star)
    gamma = 10.0
    approx = AdaptiveSpline(basis, 0.0, gamma)

    class Ctl(ScalarTrackingController):
        def compute(self, t, dt, x, r):
            # sign=+1: project convention e = y - y_d; sign=-1: seed's e = y_d - y in (2.15)
            e = float(x[0] - r[0, 0])
            fh = approx((float(x[0]),))
            u = -self.lam * e - fh + r[0, 1]
            approx.adapt_gradient(dt, sign * e)
            return np.array([u])

    ctl = Ctl(1.0, approx)
    ref = SinusoidSum([SinusoidTerm(math.pi, 0.2, math.pi / 2)], order=1)
    V = []
    res = simulate(plant, ctl, ref, duration=30.0, dt=1e-3, x0=[0.5])
    # replay the estimates to compute V along the run
    approx.reset()
    for k in range(len(res.t)):
        e = res.y[k, 0] - res.yd[k, 0]
        th_tilde = approx.theta - theta_star
        V.append(0.5 * e**2 + 0.5 * th_tilde @ th_tilde / gamma)
        approx((float(res.x[k, 0]),))
        approx.adapt_gradient(1e-3, sign * e)
    return np.array(V)


def test_lyapunov_function_does_not_increase_along_ideal_run():
    V = _lyapunov_run(+1.0)
    dV = np.diff(V)
    # Vdot = -lam e^2 <= 0 in continuous time; the sampled loop adds O(dt^2) per step
    assert dV.max() <= 1e-6 * V[0]
    assert V[-1] < 0.5 * V[0]  # and it does decrease (e -> 0 and part of theta_tilde is learnt)


def test_seed_sign_convention_makes_lyapunov_function_grow():
    V = _lyapunov_run(-1.0)
    assert V.max() > 2 * V[0]


@pytest.mark.parametrize("uniform", [True, False])  # False: the dense O(size) fallback
@pytest.mark.parametrize("d0,kind", [(0.0, "smooth"), (0.4, "smooth"), (0.4, "switch")])
def test_emod_and_deadzone_lazy_update_equals_dense_euler_step(uniform, d0, kind):
    """adapt() with sigma, nu and a dead zone: the O(nnz) lazy update equals the dense
    ``theta_{k+1} = theta^0 + c_k (theta_k - theta^0) + dt Gamma phi_k w_k s_k`` over many steps."""
    rng = np.random.default_rng(5)
    B = UniformBSplineBasis(0, 1, 7)
    theta0 = rng.normal(size=B.size)
    gamma = 2.0 if uniform else rng.uniform(1.0, 3.0, B.size)
    sigma, nu, dt = 0.2, 0.7, 0.01
    a = AdaptiveSpline(B, theta0, gamma=gamma, sigma=sigma, nu=nu, d0=d0, deadzone=kind)
    ref = theta0.copy()
    frozen = 0
    for _ in range(800):
        x = float(rng.uniform(0, 1))
        s = float(rng.normal())
        a((x,))
        a.adapt(dt, s)
        phi = B(np.array([x]))[0]
        if abs(s) <= d0:
            frozen += 1
            continue
        w = 1.0 if (d0 == 0.0 or kind == "switch") else 1.0 - d0 / abs(s)
        c = np.maximum(0.0, 1.0 - dt * gamma * (sigma + nu * w * abs(s)))
        ref = theta0 + c * (ref - theta0) + dt * gamma * phi * w * s
    np.testing.assert_allclose(a.theta, ref, rtol=1e-9, atol=1e-12)
    assert (frozen > 100) == (d0 > 0)


@pytest.mark.parametrize("kw,field", [
    (dict(gamma=0.0), "gamma"), (dict(gamma=math.nan), "gamma"), (dict(theta0=[1.0, 2.0]), "theta0"),
    (dict(lower=1.0, upper=0.0), "lower, upper"), (dict(theta0=3.0, upper=1.0), "theta0"),
    (dict(sigma=-1.0), "sigma"), (dict(nu=-0.1), "nu"), (dict(nu=math.inf), "nu"), (dict(d0=-1.0), "d0"),
    (dict(deadzone="hard"), "deadzone"),
])
def test_adaptive_spline_rejects_bad_arguments_naming_them(kw, field):
    with pytest.raises(ValueError, match=f"^{field}:"):
        AdaptiveSpline(UniformBSplineBasis(0, 1, 3), **kw)


def test_update_holds_command_on_nan_state_and_counts_it():
    c = ScalarTrackingController(2.0, 0.0)
    r = np.array([[1.0, 0.5]])
    u0 = c.update(0.0, 0.001, np.array([0.0]), r)
    # u = -lam e + yd_dot with e = 0 - 1 = -1: u = 2 + 0.5
    assert u0[0] == pytest.approx(2.5)
    for bad in (np.array([np.nan]), np.array([np.inf])):
        assert c.update(0.001, 0.001, bad, r)[0] == pytest.approx(2.5)
    assert c.update(0.002, 0.001, np.array([0.0]), np.array([[np.nan, 0.0]]))[0] == pytest.approx(2.5)
    assert c.diagnostics()["rejected_inputs"] == 3
    assert c.update(0.003, 0.001, np.array([1.0]), r)[0] == pytest.approx(0.5)


def test_adaptive_g_hat_needs_positive_lower_bound():
    g = AdaptiveSpline(UniformBSplineBasis(-1, 1, 3), 1.0, 1.0)
    with pytest.raises(ValueError, match="^g_hat:"):
        ScalarTrackingController(1.0, 0.0, g)
