"""The compiled scalar loop (spline_stack.fastloop) against the generic engine (closed_loop.simulate)."""
from __future__ import annotations

import copy
import inspect
import subprocess
import sys

import numpy as np
import pytest

from spline_msgs_py.scenario import ScenarioError, read_yaml, scenario_path
from spline_stack import fastloop
from spline_stack.closed_loop import simulate
from spline_stack.scenario import list_scenarios, load_scenario, parse_scenario

pytestmark = pytest.mark.skipif(not fastloop.numba_enabled(), reason="numba missing or disabled")

TOL = 1e-9
#: shipped scenarios the fast path must take (the scalar plant, constant or adaptive 1-D spline estimates)
ACCEPTED = {"intro_no_approx", "intro_spline_adaptive", "intro_spline_adaptive_frozen", "intro_spline_fixed",
            "adaptive_fg", "adaptive_fg_frozen", "adaptive_fg_slow", "adaptive_fg_slow_frozen"}


#: simulate() takes track_parameters (the estimate's peak per sample) in this build
TRACK = {"track_parameters": True} if "track_parameters" in inspect.signature(simulate).parameters else {}


def generic(scn):
    """The generic engine's run of ``scn`` (what run_scenario does without a fast path)."""
    plant, ctl, ref = scn.build_plant(), scn.build_controller(), scn.build_reference()
    res = simulate(plant, ctl, ref, duration=scn.duration, dt=scn.dt, x0=scn.x0(plant), substeps=scn.substeps,
                   **TRACK)
    return res, ctl


def fast(scn):
    run = fastloop.fast_path(scn)
    assert run is not None, scn.name
    return run(**TRACK), run.controller


def _close(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    same_nan = np.isnan(a) == np.isnan(b)
    assert same_nan.all()
    ok = ~np.isnan(a)
    return float(np.max(np.abs(a[ok] - b[ok]), initial=0.0))


def assert_same(r_fast, c_fast, r_gen, c_gen):
    for key in ("t", "x", "u", "y", "yd", "e"):
        assert _close(getattr(r_fast, key), getattr(r_gen, key)) <= TOL, key
    assert set(r_fast.extras) == set(r_gen.extras)
    for key in r_gen.extras:
        assert _close(r_fast.extras[key], r_gen.extras[key]) <= TOL, key
    for key in ("theta_max_abs", "theta_final", "x_meas", "y_meas"):
        a, b = getattr(r_fast, key, None), getattr(r_gen, key, None)
        assert (a is None) == (b is None), key
        if a is not None:
            assert _close(a, b) <= TOL, key
    assert r_fast.states == r_gen.states and r_fast.inputs == r_gen.inputs and r_fast.outputs == r_gen.outputs
    assert c_fast.diagnostics() == c_gen.diagnostics()
    p_f, p_g = getattr(c_fast, "parameters", lambda: None)(), getattr(c_gen, "parameters", lambda: None)()
    assert (p_f is None) == (p_g is None)
    if p_f is not None:
        assert _close(p_f, p_g) <= TOL


def scenario_with(name: str, edit, duration: float | None = None):
    data = copy.deepcopy(read_yaml(scenario_path(name)))
    edit(data)
    if duration is not None:
        data["timing"]["duration"] = duration
        data["settle_time"] = duration / 2
    return parse_scenario(data, f"{name} (edited)")


def shortened(scn, duration=5.0):
    return scn.replace(duration=duration, settle_time=duration / 2) if scn.duration > duration else scn


@pytest.mark.parametrize("name", sorted(list_scenarios()))
def test_every_accepted_scenario_equals_the_generic_engine(name):
    scn = load_scenario(name)
    if scn.kind != "closed_loop":
        return
    run = fastloop.fast_path(scn)
    if name in ACCEPTED:
        assert run is not None, f"{name} should take the fast path"
    if run is None:
        return
    scn = shortened(scn)
    assert_same(*fast(scn), *generic(scn))


def test_full_length_run_is_equal():
    scn = load_scenario("adaptive_fg_slow")  # 100 s, both estimates adapting and hitting their box
    r_fast, c_fast = fast(scn)
    r_gen, c_gen = generic(scn)
    assert_same(r_fast, c_fast, r_gen, c_gen)
    assert len(r_fast.t) == 100_001


def test_projection_is_active_and_equal():
    # a tight box on f_hat: the estimates sit on their bounds for much of the run
    def edit(d):
        d["controller"]["params"]["f_hat"].update(lower=-0.3, upper=0.3)

    scn = scenario_with("intro_spline_adaptive", edit, duration=20.0)
    r_fast, c_fast = fast(scn)
    theta = c_fast.f_hat.theta
    assert np.any(np.isclose(np.abs(theta), 0.3))
    assert_same(r_fast, c_fast, *generic(scn))


def test_sigma_modification_is_equal():
    def edit(d):
        d["controller"]["params"]["f_hat"]["sigma"] = 0.5
        d["controller"]["params"]["g_hat"]["sigma"] = 0.2

    scn = scenario_with("adaptive_fg", edit, duration=10.0)
    assert_same(*fast(scn), *generic(scn))


def test_other_orders_and_substeps_are_equal():
    def edit(d):
        d["controller"]["params"]["f_hat"].update(k=3, n=7)
        d["controller"]["params"]["g_hat"].update(k=5, n=4)
        d["timing"]["substeps"] = 3

    scn = scenario_with("adaptive_fg", edit, duration=5.0)
    assert_same(*fast(scn), *generic(scn))


def test_diverging_run_fails_or_diverges_alike():
    # g_hat of the wrong sign: the loop is unstable and x overflows; both engines must end alike
    def edit(d):
        d["controller"]["params"] = {"lam": 50.0, "f_hat": 0.0, "g_hat": -1.0}

    scn = scenario_with("intro_no_approx", edit, duration=20.0)
    outcome = []
    for runner in (fast, generic):
        try:
            res, ctl = runner(scn)
            outcome.append(("ok", res, ctl))
        except ValueError as exc:
            outcome.append(("error", str(exc), None))
    assert outcome[0][0] == outcome[1][0]
    if outcome[0][0] == "ok":
        assert not np.all(np.isfinite(outcome[1][1].x))
        assert_same(outcome[0][1], outcome[0][2], outcome[1][1], outcome[1][2])
    else:
        assert outcome[0][1] == outcome[1][1]


def test_run_twice_gives_the_same_result():
    run = fastloop.fast_path(shortened(load_scenario("adaptive_fg"), 3.0))
    a, b = run(), run()
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)
    assert run.controller.diagnostics()["updates"] == len(a.t)


def test_cosine_prior_is_not_taken():
    assert fastloop.fast_path(load_scenario("intro_prior_approx")) is None


@pytest.mark.parametrize("name", ["slosh_siso_sin", "aircraft_nl_one_comp"])
def test_other_controllers_are_not_taken(name):
    assert fastloop.fast_path(load_scenario(name)) is None


@pytest.mark.parametrize("key,value", [("nu", 0.5), ("d0", 0.01)])
def test_emodification_and_dead_zone_are_not_taken(key, value):
    def edit(d):
        d["controller"]["params"]["f_hat"][key] = value

    try:
        scn = scenario_with("intro_spline_adaptive", edit)
    except ScenarioError as exc:
        pytest.skip(f"this build has no {key}: {exc}")
    assert fastloop.fast_path(scn) is None


@pytest.mark.parametrize("section", [{"noise": {"state": {"kind": "uniform", "bound": 0.01, "seed": 1}}},
                                     {"disturbance": {"input": {"kind": "sine", "amplitude": 0.1, "omega": 1.0}}}])
def test_perturbed_plant_is_not_taken(section):
    def edit(d):
        d["plant"].update(section)

    try:
        scn = scenario_with("intro_spline_adaptive", edit)
    except ScenarioError as exc:
        pytest.skip(f"this build has no plant noise: {exc}")
    assert fastloop.fast_path(scn) is None


def test_numba_switches():
    scn = load_scenario("intro_spline_adaptive")
    assert fastloop.fast_path(scn, use_numba=False) is None
    assert fastloop.fast_path(scn, use_numba=True) is not None


def test_environment_switch_forces_the_generic_engine(monkeypatch):
    scn = load_scenario("intro_spline_adaptive")
    monkeypatch.setenv("SPLINE_STACK_NO_NUMBA", "1")
    assert not fastloop.numba_enabled()
    assert fastloop.fast_path(scn) is None


def test_without_numba_in_a_fresh_process():
    # numba unimportable (a None entry in sys.modules makes `import numba` raise ImportError)
    code = ("import sys; sys.modules['numba'] = None\n"
            "from spline_stack import fastloop\n"
            "from spline_stack.scenario import load_scenario\n"
            "assert not fastloop.numba_enabled()\n"
            "assert fastloop.fast_path(load_scenario('intro_spline_adaptive'), use_numba=True) is None\n"
            "print('generic')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "generic"


def test_metrics_are_the_same_as_run_scenarios():
    # what spline-stack simulate writes to metrics.json, from either engine
    from spline_stack.simulate import run_scenario, scenario_metrics

    scn = shortened(load_scenario("adaptive_fg"), 4.0)
    run = fastloop.fast_path(scn)
    res = run(**TRACK)
    res.extras["_diagnostics"] = run.controller.diagnostics()
    assert scenario_metrics(scn, res) == scenario_metrics(scn, run_scenario(scn))
