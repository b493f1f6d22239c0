"""Robust adaptive laws (e-modification, dead zone) against their discrete equations, seeded
measurement noise and input disturbances (deterministic, equal in-process and in the plant
node's stepper), parameter drift under noise, and the estimate metrics of ``metrics.json``."""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from spline_controller.adaptation import AdaptiveSpline, deadzone_weight
from spline_controller.bspline import UniformBSplineBasis, fit_lstsq
from spline_msgs_py.scenario import ScenarioError
from spline_plant.config import PlantConfig
from spline_plant.models import make_model
from spline_plant.noise import BLOCK, INPUT_STREAM, STATE_STREAM, Perturbations, SignalNoise
from spline_plant.stepper import PlantStepper, StepperConfig
from spline_stack.closed_loop import replay_parameters, simulate
from spline_stack.metrics import parameter_metrics
from spline_stack.scenario import load_scenario, parse_scenario
from spline_stack.simulate import run_scenario, scenario_metrics, write_outputs

DT = 0.01
LAWS = ("gradient", "sigma", "emod", "deadzone", "projection")


def _spline(**kw) -> AdaptiveSpline:
    return AdaptiveSpline(UniformBSplineBasis(-4, 4, 5, 4), kw.pop("theta0", 0.0), kw.pop("gamma", 50.0), **kw)


def _row(x: float) -> np.ndarray:
    return UniformBSplineBasis(-4, 4, 5, 4).design_matrix(np.array([x]))[0]


# -- the discrete laws, one step against the formula -----------------------------------------------

def test_emod_one_step_is_the_discrete_equation():
    """theta_1 = theta^0 + max(0, 1 - dt gamma (sigma + nu |s|)) (theta_0 - theta^0) + dt gamma phi s."""
    th0 = np.linspace(-1.0, 1.0, 8)
    anchor = np.full(8, 0.25)
    for sigma in (0.0, 0.3):
        a = _spline(theta0=th0, gamma=2.0, sigma=sigma, nu=0.5, anchor=anchor)
        a((0.7,))
        a.adapt(DT, -0.8)
        c = 1.0 - DT * 2.0 * (sigma + 0.5 * 0.8)
        np.testing.assert_allclose(a.theta, anchor + c * (th0 - anchor) + DT * 2.0 * _row(0.7) * -0.8,
                                   rtol=1e-14, atol=1e-15)
    # the g-law form: signal s u, leakage driven by |s| (error)
    a = _spline(theta0=th0, gamma=2.0, nu=0.5, anchor=anchor)
    a((0.7,))
    a.adapt_emod(DT, -0.8 * 3.0, error=-0.8)
    c = 1.0 - DT * 2.0 * 0.5 * 0.8
    np.testing.assert_allclose(a.theta, anchor + c * (th0 - anchor) + DT * 2.0 * _row(0.7) * -2.4, rtol=1e-14)


def test_emod_leakage_factor_is_floored_at_zero_for_a_large_error():
    """dt gamma nu |s| > 1: the leaked part goes to theta^0, not past it."""
    a = _spline(theta0=np.linspace(-1.0, 1.0, 8), gamma=2.0, nu=1.0, anchor=0.0)
    a((0.0,))
    a.adapt(DT, 100.0)  # dt gamma nu |s| = 2
    np.testing.assert_allclose(a.theta, DT * 2.0 * _row(0.0) * 100.0, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("kind", ["smooth", "switch"])
def test_deadzone_one_step_is_the_discrete_equation(kind):
    th0 = np.linspace(-1.0, 1.0, 8)
    a = _spline(theta0=th0, gamma=2.0, d0=0.2, deadzone=kind)
    a((0.3,))
    a.adapt(DT, 0.2)  # |s| <= d0: no update at all, bit for bit
    np.testing.assert_array_equal(a.theta, th0)
    a((0.3,))
    a.adapt(DT, -0.5)
    w = 1.0 if kind == "switch" else 1.0 - 0.2 / 0.5  # smooth: w s = sign(s) (|s| - d0) = -0.3
    np.testing.assert_allclose(a.theta, th0 + DT * 2.0 * _row(0.3) * w * -0.5, rtol=1e-14, atol=1e-15)
    assert deadzone_weight(-0.5, 0.2, "smooth") * -0.5 == pytest.approx(-0.3, rel=1e-15)


def test_deadzone_stops_the_leakage_too_and_composes_with_projection():
    th0 = np.full(8, 0.5)
    a = _spline(theta0=th0, gamma=2.0, sigma=0.3, nu=0.5, d0=0.2, anchor=0.0, lower=-0.6, upper=0.6)
    a((0.3,))
    a.adapt(DT, 0.1)  # inside the zone: neither gradient nor leakage
    np.testing.assert_array_equal(a.theta, th0)
    a((0.3,))
    a.adapt(DT, 50.0)  # smooth: w s = 49.8; the step leaves the box and is clipped onto it
    c = 1.0 - DT * 2.0 * (0.3 + 0.5 * 49.8)
    want = np.clip(c * th0 + DT * 2.0 * _row(0.3) * 49.8, -0.6, 0.6)
    np.testing.assert_allclose(a.theta, want, rtol=1e-13, atol=1e-15)
    assert np.max(a.theta) == 0.6


def test_adapt_without_robust_gains_is_the_gradient_and_sigma_law_bit_for_bit():
    rng = np.random.default_rng(1)
    for sigma in (0.0, 0.2):
        a, b = _spline(sigma=sigma, lower=-2, upper=2), _spline(sigma=sigma, lower=-2, upper=2)
        for _ in range(500):
            x, s = float(rng.uniform(-5, 5)), float(rng.normal())
            a((x,)), b((x,))
            a.adapt(DT, s)
            (b.adapt_sigma if sigma else b.adapt_gradient)(DT, s)
        np.testing.assert_array_equal(a.theta, b.theta)


def test_a_leakage_step_that_would_overshoot_is_refused():
    a = _spline(gamma=50.0, sigma=3.0, nu=0.1)
    a((0.0,))
    with pytest.raises(ValueError, match="dt \\* gamma \\* sigma >= 1"):
        a.adapt(DT, 0.1)


# -- scenario fields -------------------------------------------------------------------------------

def _drift(law: str = "gradient") -> dict:
    import yaml

    return yaml.safe_load(open(load_scenario(f"adaptive_drift_{law}").source).read())


@pytest.mark.parametrize("key,value,field", [
    ("nu", -1.0, "controller.params.f_hat.nu"),
    ("nu", "x", "controller.params.f_hat.nu"),
    ("d0", -0.1, "controller.params.f_hat.d0"),
    ("deadzone", "hard", "controller.params.f_hat.deadzone"),
    ("sigma", -0.1, "controller.params.f_hat.sigma"),
])
def test_bad_law_fields_fail_naming_the_field(key, value, field):
    d = _drift()
    d["controller"]["params"]["f_hat"][key] = value
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(d).build_controller()
    assert exc.value.field == field


@pytest.mark.parametrize("noise,field", [
    ({"state": {"kind": "pink", "bound": 0.1}}, "plant.noise.state.kind"),
    ({"state": {"kind": "uniform", "seed": 1}}, "plant.noise.state.bound"),
    ({"state": {"kind": "uniform", "bound": -0.1, "seed": 1}}, "plant.noise.state.bound"),
    ({"state": {"kind": "uniform", "bound": 0.1}}, "plant.noise.state.seed"),
    ({"state": {"kind": "uniform", "bound": 0.1, "seed": 1.5}}, "plant.noise.state.seed"),
    ({"state": {"kind": "gaussian", "std": 0.1, "seed": -1}}, "plant.noise.state.seed"),
    ({"state": {"kind": "sine", "amplitude": 0.1}}, "plant.noise.state.omega"),
    ({"state": {"kind": "sine", "amplitude": 0.1, "omega": 1.0, "seed": 2}}, "plant.noise.state.seed"),
    ({"output": {"kind": "uniform", "bound": 0.1, "seed": 1}}, "plant.noise.output"),
    ({"state": [1]}, "plant.noise.state"),
])
def test_bad_noise_fields_fail_naming_the_field(noise, field):
    d = _drift()
    d["plant"]["noise"] = noise
    with pytest.raises(ScenarioError) as exc:
        PlantConfig.parse(d["plant"])
    assert exc.value.field == field
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(d)
    assert exc.value.field == field


def test_bad_disturbance_fields_fail_naming_the_field():
    spec = {"model": "scalar_affine", "disturbance": {"input": {"kind": "constant", "value": [0.1, 0.2]}}}
    cfg = PlantConfig.parse(spec)
    with pytest.raises(ScenarioError) as exc:
        cfg.perturbations(cfg.build(), DT)
    assert exc.value.field == "plant.disturbance.input.value"
    with pytest.raises(ScenarioError) as exc:
        PlantConfig.parse({"model": "scalar_affine", "disturbance": {"state": {}}})
    assert exc.value.field == "plant.disturbance.state"


# -- noise: deterministic, the same in-process and in the stepper ------------------------------------

@pytest.mark.parametrize("kind,size", [("uniform", (0.1, 0.3)), ("gaussian", (0.2, 0.0))])
def test_noise_at_sample_k_depends_only_on_seed_and_k(kind, size):
    a, b = SignalNoise(kind, size, seed=7), SignalNoise(kind, size, seed=7)
    n = 3 * BLOCK + 17
    all_a = a.samples(n, DT)
    order = np.random.default_rng(0).permutation(n)  # any access order, fresh objects
    got = np.empty_like(all_a)
    for k in order:
        got[k] = b.sample(int(k), DT)
    np.testing.assert_array_equal(got, all_a)
    np.testing.assert_array_equal(SignalNoise(kind, size, seed=7).samples(n // 2, DT), all_a[:n // 2])
    assert not np.array_equal(SignalNoise(kind, size, seed=8).samples(n, DT), all_a)
    assert not np.array_equal(SignalNoise(kind, size, seed=7, stream=INPUT_STREAM).samples(n, DT), all_a)
    if kind == "uniform":
        assert np.all(np.abs(all_a) <= np.array(size)) and np.max(np.abs(all_a[:, 1])) > 0.99 * 0.3
        assert abs(np.mean(all_a[:, 0])) < 0.01
    else:
        assert np.std(all_a[:, 0]) == pytest.approx(0.2, rel=0.05) and np.all(all_a[:, 1] == 0.0)


def test_sine_and_constant_kinds():
    s = SignalNoise("sine", (0.5,), omega=2.0, phase=0.3)
    for k in (0, 5, 12345):
        assert s.sample(k, DT)[0] == 0.5 * math.sin(2.0 * (k * DT) + 0.3)
    assert SignalNoise("constant", (-0.2,)).sample(99, DT)[0] == -0.2


def _controller():
    from spline_controller.controllers import ScalarTrackingController

    return ScalarTrackingController(1.0, _spline(nu=0.1))


def test_in_process_loop_and_plant_stepper_apply_the_same_noise_and_disturbance():
    """Noise on the measured state, a disturbance on the applied input: the stepper the plant
    node runs and the in-process loop give the same measured and true states, bit for bit."""
    from spline_controller.references import ConstantReference

    plant = make_model("scalar_affine")
    pert = Perturbations(SignalNoise("uniform", (0.1,), seed=3, stream=STATE_STREAM),
                         SignalNoise("sine", (0.3,), omega=0.7), DT)
    ref = ConstantReference([1.0], order=1)
    n = 2500
    res = simulate(plant, _controller(), ref, duration=n * DT, dt=DT, x0=[0.0], perturbations=pert,
                   track_parameters=True)
    st = PlantStepper(plant, [0.0], StepperConfig(DT, 1, n * DT, 0.0, (0.0,)), pert)
    ctl = _controller()
    ctl.reset()
    X, XM = [], []
    while True:
        xm, ym = st.measured()
        X.append(st.x.copy()), XM.append(xm.copy())
        assert ym[0] == xm[0]
        u = ctl.update(st.t, DT, xm, np.array([[1.0, 0.0]]))
        if st.done:
            break
        st.command(st.t, u)
        st.advance()
    np.testing.assert_array_equal(np.array(X), res.x)
    np.testing.assert_array_equal(np.array(XM), res.x_meas)
    np.testing.assert_array_equal(res.x_meas - res.x, pert.state.samples(n + 1, DT) + res.x - res.x)
    assert np.max(np.abs(res.x_meas - res.x)) > 0.09  # the controller did see noise
    np.testing.assert_array_equal(ctl.parameters(), res.theta_final)


def test_the_input_disturbance_enters_the_integration_and_measurement_noise_does_not():
    plant = make_model("scalar_affine")
    d = 0.4
    cfg = StepperConfig(DT, 2, 1.0, 0.0, (0.0,))
    noisy = PlantStepper(plant, [0.2], cfg, Perturbations(SignalNoise("uniform", (0.5,), seed=1),
                                                          SignalNoise("constant", (d,)), DT))
    clean = PlantStepper(plant, [0.2], cfg)
    for _ in range(50):
        noisy.command(noisy.t, np.array([0.0]))
        clean.command(clean.t, np.array([d]))  # u = d without a disturbance
        noisy.advance(), clean.advance()
        np.testing.assert_array_equal(noisy.x, clean.x)  # the true state ignores the measurement noise
        assert noisy.measured()[0][0] != noisy.x[0]


def test_without_noise_the_stepper_publishes_the_true_state():
    plant = make_model("scalar_affine")
    st = PlantStepper(plant, [0.2], StepperConfig(DT, 1, 1.0, 0.0, (0.0,)),
                      PlantConfig.parse({"model": "scalar_affine"}).perturbations(plant, DT))
    xm, ym = st.measured()
    assert xm is st.x and st.perturbations is None


# -- drift: the gradient drifts, the robust laws do not --------------------------------------------

def _true_coefficients() -> np.ndarray:
    B = UniformBSplineBasis(-4, 4, 5, 4)
    xs = np.linspace(-4, 4, 400)
    return fit_lstsq(B, xs, np.cos(xs))


@pytest.fixture(scope="module")
def drift_runs():
    """Each law on its drift scenario, 400 s (40 000 samples)."""
    out = {}
    for law in LAWS:
        scn = load_scenario(f"adaptive_drift_{law}").replace(duration=400.0)
        out[law] = run_scenario(scn)
    return out


def test_the_pure_gradient_drifts_under_bounded_noise(drift_runs):
    res = drift_runs["gradient"]
    star = float(np.max(np.abs(_true_coefficients())))
    th = res.theta_max_abs
    half, full = float(np.max(th[: len(th) // 2])), float(np.max(th))
    assert full > 10 * star  # far beyond the true coefficients' size ...
    assert full > 1.6 * half  # ... and still growing with the horizon (about linearly)
    assert np.max(np.abs(res.e[len(th) // 2:])) < 0.2  # while the tracking error looks fine


@pytest.mark.parametrize("law", ["sigma", "emod", "deadzone", "projection"])
def test_the_robust_laws_keep_the_estimate_bounded_under_bounded_noise(drift_runs, law):
    res = drift_runs[law]
    th = res.theta_max_abs
    half, full = float(np.max(th[: len(th) // 2])), float(np.max(th))
    assert full <= half * (1 + 1e-9)  # the second half never exceeds the first half's peak
    assert full <= 5.0 + 1e-12 if law == "projection" else full < 4.5
    gradient = drift_runs["gradient"].theta_max_abs
    assert full < 0.2 * float(np.max(gradient))
    assert np.max(np.abs(res.e[len(th) // 2:])) < 0.2


def test_the_sigma_estimate_stays_inside_its_derived_invariant_bound(drift_runs):
    """limsup |theta_tilde|^2 <= 2 gamma C / c (docs/adaptive_laws.md) with the scenario's values."""
    res = drift_runs["sigma"]
    star = _true_coefficients()
    lam, gamma, sigma, nbar, L = 1.0, 50.0, 0.01, 0.1, 1.0
    xs = np.linspace(-4, 4, 4001)
    eps = float(np.max(np.abs(UniformBSplineBasis(-4, 4, 5, 4).design_matrix(xs) @ star - np.cos(xs))))
    dbar = eps + (L + lam) * nbar
    C = dbar**2 / (2 * lam) + nbar**2 / sigma + sigma / 2 * float(star @ star)
    c = min(lam, sigma * gamma / 2)
    bound = math.sqrt(2 * gamma * C / c)
    assert float(np.linalg.norm(res.theta_final - star)) < bound
    assert 5.0 < bound < 50.0  # (a finite, conservative bound: about 20.6)


# -- metrics.json ----------------------------------------------------------------------------------

def test_parameter_metrics_from_simulate(tmp_path):
    scn = load_scenario("adaptive_drift_emod").replace(duration=20.0)
    m = write_outputs(scn, run_scenario(scn), tmp_path)
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["max_abs_theta"] == m["max_abs_theta"] > 0
    res = run_scenario(scn)
    # recomputed independently: replay the controller on the measured states it saw
    th, final = replay_parameters(scn.build_controller(), res.t, scn.dt, res.x_meas, _refs(scn, res.t))
    np.testing.assert_array_equal(th, res.theta_max_abs)
    assert on_disk["max_abs_theta"] == float(max(np.max(th), np.max(np.abs(final))))
    assert on_disk["theta_norm_final"] == float(np.linalg.norm(final))
    for name in ("intro_no_approx", "intro_spline_adaptive_frozen"):
        s = load_scenario(name).replace(duration=1.0)
        mm = scenario_metrics(s, run_scenario(s))
        assert mm["max_abs_theta"] is None and mm["theta_norm_final"] is None
    assert parameter_metrics(np.array([1.0, 3.0]), np.array([-2.0, 0.0])) == {
        "max_abs_theta": 3.0, "theta_norm_final": 2.0}


def _refs(scn, t):
    from spline_controller.protocols import evaluate_reference

    return evaluate_reference(scn.build_reference(), t)


def test_parameters_of_the_slosh_and_aircraft_controllers_are_their_spline_coefficients():
    for name in ("slosh_gimbal_track", "aircraft_nl_one_comp"):
        ctl = load_scenario(name).build_controller()
        p = ctl.parameters()
        est = ctl.estimates()
        want = [np.ravel(v) for v in est.values() if isinstance(v, np.ndarray)]
        np.testing.assert_array_equal(p, np.concatenate(want))
        assert ctl.parameter_peak() == float(np.max(np.abs(p)))
        assert load_scenario(f"{name}_frozen").build_controller().parameters() is None


# -- the node stack: measured state on /plant/state, analyze recovers the truth and the estimates ---

def test_analyze_of_a_noisy_recording_gives_the_simulate_metrics(tmp_path, monkeypatch):
    from spline_stack.analyze import analyze
    from spline_stack.launch import launch

    from spline_stack.analyze import load_recording

    monkeypatch.setenv("ROS_DOMAIN_ID", str(120 + os.getpid() % 20))
    monkeypatch.setenv("SPLINE_STACK_DDS", "loopback")
    name, duration = "adaptive_drift_emod", 3.0
    bag = tmp_path / "bag"
    res = launch(name, mode="lockstep", duration=duration, bag=bag)
    assert res["returncodes"] == {"recorder": 0, "reference": 0, "controller": 0, "plant": 0}
    scn = load_scenario(name).replace(duration=duration)
    ref = run_scenario(scn)
    st = load_recording(bag).signals["/plant/state"]
    np.testing.assert_array_equal(st.t, ref.t)
    np.testing.assert_array_equal(st.column("x.x"), ref.x_meas[:, 0])  # /plant/state: what the controller saw
    rec = analyze(bag, tmp_path / "an")
    sim = write_outputs(scn, ref, tmp_path / "sim")
    for key in ("rms_e", "max_abs_e", "max_abs_u", "max_abs_x"):  # the true error, not the measured one
        np.testing.assert_allclose(rec[key], sim[key], rtol=1e-12, atol=1e-15)
    assert rec["max_abs_theta"] == sim["max_abs_theta"] and rec["theta_norm_final"] == sim["theta_norm_final"]
    measured_rms = float(np.sqrt(np.mean((ref.x_meas[:, 0] - ref.yd[:, 0]) ** 2)))
    assert abs(measured_rms - rec["rms_e"][0]) > 1e-4  # (so the comparison above is not vacuous)
