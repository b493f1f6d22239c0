"""Shipped scenarios: they load, malformed ones fail naming the field, and the scalar examples
order as the seed says (adaptive spline < prior 0.7 cos x < no approximation)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from spline_plant.description import describe
from spline_stack.scenario import ScenarioError, list_scenarios, load_scenario, parse_scenario
from spline_stack.simulate import run_scenario, scenario_metrics

SCENARIOS = Path(__file__).resolve().parents[1] / "src/spline_stack/spline_stack/scenarios"


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_scenario_loads_and_builds(name):
    scn = load_scenario(name)
    assert scn.name == name
    if scn.kind == "closed_loop":
        plant = scn.build_plant()
        ref = scn.build_reference()
        ctl = scn.build_controller(describe(plant))
        assert ref.n_outputs == plant.n_outputs and ctl.n_inputs == plant.n_inputs


@pytest.mark.parametrize("name", [n for n in list_scenarios() if n.endswith("_frozen")])
def test_frozen_twin_differs_from_its_adaptive_scenario_only_in_adapt(name):
    a = yaml.safe_load((SCENARIOS / f"{name[:-len('_frozen')]}.yaml").read_text())
    b = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    assert b["controller"]["params"].pop("adapt") is False
    for d in (a, b):
        d.pop("name"), d.pop("description")
    assert a == b


def _settled(name):
    scn = load_scenario(name)
    return scenario_metrics(scn, run_scenario(scn))["rms_e_settled"][0]


def test_intro_examples_order_adaptive_beats_prior_beats_none():
    none, prior, fixed, adaptive = (_settled(n) for n in (
        "intro_no_approx", "intro_prior_approx", "intro_spline_fixed", "intro_spline_adaptive"))
    assert prior < 0.5 * none
    assert adaptive < 0.5 * prior
    assert fixed < 0.5 * prior


@pytest.mark.parametrize("name", ["adaptive_fg", "adaptive_fg_slow", "intro_spline_adaptive"])
def test_adaptive_scalar_scenario_beats_its_frozen_twin(name):
    assert _settled(name) < 0.5 * _settled(f"{name}_frozen")


def _base():
    return yaml.safe_load((SCENARIOS / "intro_spline_adaptive.yaml").read_text())


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d["timing"].__setitem__("dt", -1), "timing.dt"),
    (lambda d: d["timing"].__setitem__("duration", 0.0105), "timing.duration"),
    (lambda d: d["controller"]["params"].__setitem__("lam", "fast"), "controller.params.lam"),
    (lambda d: d["controller"]["params"]["f_hat"].__setitem__("n", 0), "controller.params.f_hat.n"),
    (lambda d: d["controller"]["params"]["f_hat"].__setitem__("domain", [1, 1]), "controller.params.f_hat"),
    (lambda d: d["controller"]["params"]["f_hat"].__setitem__("gain", 3), "controller.params.f_hat.gain"),
    (lambda d: d["reference"]["outputs"][0]["terms"][0].pop("omega"), "reference.outputs[0].terms[0].omega"),
    (lambda d: d["plant"].__setitem__("x0", [0.0, 1.0]), "plant.x0"),
    (lambda d: d["plant"].__setitem__("model", "nope"), "plant"),
    (lambda d: d.__setitem__("setle_time", 3), "setle_time"),
    (lambda d: d.__setitem__("settle_time", 1000), "settle_time"),
    (lambda d: d["controller"].__setitem__("type", "pid"), "controller.type"),
])
def test_malformed_scenario_fails_with_message_naming_the_field(mutate, field):
    d = _base()
    mutate(d)
    with pytest.raises(ScenarioError) as ei:
        scn = parse_scenario(d)
        plant = scn.build_plant()
        scn.x0(plant)
        scn.build_reference()
        scn.build_controller(describe(plant))
    assert ei.value.field == field, str(ei.value)


def test_cli_simulate_writes_metrics_trajectories_and_plots(tmp_path):
    out = tmp_path / "fit"
    subprocess.run([sys.executable, "-m", "spline_stack.cli", "simulate", "spline_fit_cos2x", "--out", str(out)],
                   check=True, capture_output=True)
    m = json.loads((out / "metrics.json").read_text())
    assert m["n_coefficients"] == 8 and len(m["theta_interpolation"]) == 8
    assert (out / "fit.png").stat().st_size > 10000
    out = tmp_path / "fg"
    subprocess.run([sys.executable, "-m", "spline_stack.cli", "simulate", "adaptive_fg", "--out", str(out)],
                   check=True, capture_output=True)
    m = json.loads((out / "metrics.json").read_text())
    for key in ("rms_e", "max_abs_e", "rms_e_settled", "max_abs_e_settled", "max_abs_u"):
        assert len(m[key]) == 1
    assert m["settle_time"] == 30.0
    for png in ("tracking.png", "inputs.png", "states.png"):
        assert (out / png).stat().st_size > 10000
    assert (out / "trajectories.npz").exists()


def test_cli_reports_bad_scenario_file_naming_the_field(tmp_path):
    d = _base()
    d["timing"]["dt"] = "abc"
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    r = subprocess.run([sys.executable, "-m", "spline_stack.cli", "simulate", str(p)], capture_output=True, text=True)
    assert r.returncode == 2 and "timing.dt" in r.stderr
