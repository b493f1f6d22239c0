"""Closed-loop engine: RK4 with zero-order hold against solve_ivp; plant step overrides."""
import math

import numpy as np
import pytest

from spline_controller.adaptation import AdaptiveSpline
from spline_controller.bspline import UniformBSplineBasis
from spline_controller.controllers import ScalarTrackingController
from spline_controller.references import SinusoidSum, SinusoidTerm
from spline_plant.engine import rk4_step, sample_times
from spline_plant.models import make_model
from spline_stack.closed_loop import simulate


def _loop():
    plant = make_model("scalar_affine", g0=2.0, g1=1.0)
    f_hat = AdaptiveSpline(UniformBSplineBasis(-4, 4, 5), 0.0, 50.0)
    g_hat = AdaptiveSpline(UniformBSplineBasis(-4, 4, 5), 1.0, 5.0, lower=0.5, upper=5.0)
    ctl = ScalarTrackingController(2.0, f_hat, g_hat)
    ref = SinusoidSum([SinusoidTerm(1.0, 1.0, math.pi / 2)], order=1)
    return plant, ctl, ref


def test_rk4_engine_matches_solve_ivp_on_adaptive_closed_loop():
    plant, ctl, ref = _loop()
    a = simulate(plant, ctl, ref, duration=5.0, dt=0.01, x0=[0.5], substeps=4)
    plant, ctl, ref = _loop()
    b = simulate(plant, ctl, ref, duration=5.0, dt=0.01, x0=[0.5], integrator="solve_ivp")
    # same sampled controller, same ZOH; RK4 local error O(h^5) with h = 2.5 ms
    np.testing.assert_allclose(a.x, b.x, atol=1e-8)
    np.testing.assert_allclose(a.u, b.u, atol=1e-7)


def test_rk4_converges_at_fourth_order_under_zoh():
    plant, ctl, ref = _loop()
    exact = simulate(plant, ctl, ref, duration=2.0, dt=0.05, x0=[0.5], integrator="solve_ivp").x[-1, 0]
    errs = []
    for sub in (1, 2, 4):
        plant, ctl, ref = _loop()
        errs.append(abs(simulate(plant, ctl, ref, duration=2.0, dt=0.05, x0=[0.5], substeps=sub).x[-1, 0] - exact))
    r = errs[0] / errs[1], errs[1] / errs[2]
    assert 10 < r[0] < 22 and 10 < r[1] < 22, (errs, r)


def test_scalar_plant_float_step_equals_generic_rk4():
    plant = make_model("scalar_affine", f_amp=0.8, f_freq=1.5, g0=2.0, g1=0.5)
    rng = np.random.default_rng(7)
    for _ in range(50):
        x = rng.normal(size=1)
        u = rng.normal(size=1)
        ref = x
        for j in range(3):
            ref = rk4_step(plant.rhs, 0.0, ref, u, 0.01)
        np.testing.assert_allclose(plant.step(0.0, x, u, 0.01, 3), ref, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(plant.rhs(0.0, x, u), plant.f(0.0, x) + plant.g(0.0, x) @ u, rtol=1e-14)


def test_sample_times_are_exact_multiples_and_duration_is_checked():
    t = sample_times(1.0, 0.001)
    assert len(t) == 1001 and t[-1] == 1.0 and t[17] == 17 * 0.001
    with pytest.raises(ValueError, match="^duration:"):
        sample_times(1.0005, 0.001)


def test_simulate_rejects_bad_x0_naming_it():
    plant, ctl, ref = _loop()
    with pytest.raises(ValueError, match="^x0:"):
        simulate(plant, ctl, ref, duration=1.0, dt=0.01, x0=[0.0, 1.0])
    with pytest.raises(ValueError, match="^x0:"):
        simulate(plant, ctl, ref, duration=1.0, dt=0.01, x0=[math.nan])
