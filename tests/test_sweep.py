"""Sweeps: spec validation, deterministic rows whatever the engine, resume, failed and diverged
runs recorded as rows."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from spline_stack.scenario import parse_scenario, scenario_path
from spline_stack.sweep import (
    LocalEngine, SweepResultsError, SweepSpecError, dask_available, parse_spec, run_sweep,
)
from spline_stack.sweep.results import read_runs

SPLINE_STACK = [sys.executable, "-m", "spline_stack.cli"]


@pytest.fixture
def short_scenario(tmp_path: Path) -> Path:
    """intro_spline_adaptive over 4 s (4000 steps): cheap, and still adapting."""
    d = yaml.safe_load(scenario_path("intro_spline_adaptive").read_text())
    d["name"] = "intro_short"
    d["timing"]["duration"] = 4
    d["settle_time"] = 2
    p = tmp_path / "intro_short.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def _spec(scenario: Path, **over) -> dict:
    spec = {"scenario": str(scenario), "samples": 6, "seed": 7,
            "vary": {"controller.params.f_hat.gamma": {"uniform": [10, 100]},
                     "plant.x0.0": {"normal": [0.0, 1.0]},
                     "controller.params.lam": {"choice": [0.5, 1.0, 2.0]}}}
    spec.update(over)
    return spec


@pytest.mark.parametrize("mutate, field", [
    (lambda s: s["vary"].update({"controller.params.f_hat.gama": {"uniform": [1, 2]}}), "vary.controller.params.f_hat.gama"),
    (lambda s: s["vary"].update({"plant.x0.3": {"uniform": [1, 2]}}), "vary.plant.x0.3"),
    (lambda s: s["vary"].update({"controller.params": {"uniform": [1, 2]}}), "vary.controller.params"),
    (lambda s: s["vary"].update({"plant.x0.0": {"beta": [1, 2]}}), "vary.plant.x0.0.beta"),
    (lambda s: s["vary"].update({"plant.x0.0": {"uniform": [1, "x"]}}), "vary.plant.x0.0.uniform[1]"),
    (lambda s: s["vary"].update({"plant.x0.0": {"uniform": [2, 1]}}), "vary.plant.x0.0.uniform"),
    (lambda s: s["vary"].update({"plant.x0.0": {"uniform": [1]}}), "vary.plant.x0.0.uniform"),
    (lambda s: s["vary"].update({"plant.x0.0": {"normal": [0, -1]}}), "vary.plant.x0.0.normal[1]"),
    (lambda s: s["vary"].update({"plant.x0.0": {"choice": []}}), "vary.plant.x0.0.choice"),
    (lambda s: s["vary"].update({"plant.x0.0": {"grid": [1, 2]}}), "vary.plant.x0.0"),
    (lambda s: s.update(samples=0), "samples"),
    (lambda s: s.update(samples="many"), "samples"),
    (lambda s: s.update(seed=-1), "seed"),
    (lambda s: s.update(scenario="no_such_scenario"), "scenario"),
    (lambda s: s.update(workers=3), "workers"),
])
def test_a_bad_spec_fails_at_start_up_naming_the_key(short_scenario, mutate, field):
    spec = _spec(short_scenario)
    mutate(spec)
    with pytest.raises(SweepSpecError) as err:
        parse_spec(spec)
    assert err.value.field == field, str(err.value)
    assert str(err.value).startswith(field)


def test_a_field_left_at_its_default_can_be_varied_and_reaches_the_plant(short_scenario):
    spec = parse_spec(_spec(short_scenario, vary={"plant.params.f_amp": {"uniform": [0.5, 1.5]}}))
    scn = parse_scenario(spec.scenario_for(0))
    assert scn.build_plant().params.f_amp == spec.values(0)[0]


def test_each_run_gets_its_own_noise_seed_unless_the_spec_varies_it():
    spec = parse_spec({"scenario": "adaptive_drift_sigma", "samples": 3, "seed": 1,
                       "vary": {"controller.params.lam": {"uniform": [0.5, 2]}}})
    seeds = [spec.scenario_for(r)["plant"]["noise"]["state"]["seed"] for r in range(3)]
    assert seeds == [spec.run_seed(r) for r in range(3)] and len(set(seeds)) == 3
    assert spec.scenario_data["plant"]["noise"]["state"]["seed"] == 3  # the shipped file's, untouched
    fixed = parse_spec({"scenario": "adaptive_drift_sigma", "samples": 2,
                        "vary": {"plant.noise.state.seed": {"choice": [5]}}})
    assert [fixed.scenario_for(r)["plant"]["noise"]["state"]["seed"] for r in range(2)] == [5, 5]
    for r in range(2):
        parse_scenario(spec.scenario_for(r)).build_plant()


def test_draws_depend_on_seed_and_run_only_and_grid_is_the_product(short_scenario):
    a, b = parse_spec(_spec(short_scenario)), parse_spec(_spec(short_scenario))
    assert [a.values(r) for r in range(6)] == [b.values(r) for r in range(6)]
    assert [a.run_seed(r) for r in range(6)] == [b.run_seed(r) for r in range(6)]
    assert len({a.run_seed(r) for r in range(6)}) == 6
    other = parse_spec(_spec(short_scenario, seed=8))
    assert other.values(0) != a.values(0)
    # uniform draws fall in their box; choice draws are among the choices
    vals = np.array([a.values(r)[0] for r in range(6)])
    assert np.all((vals >= 10) & (vals <= 100))
    assert {a.values(r)[2] for r in range(6)} <= {0.5, 1.0, 2.0}
    g = parse_spec({"scenario": str(short_scenario), "samples": "grid",
                    "vary": {"controller.params.lam": {"grid": [1, 2, 3]}, "plant.x0.0": {"grid": [0.0, 0.5]}}})
    assert g.runs == 6
    assert [g.values(r) for r in range(6)] == [[1, 0.0], [1, 0.5], [2, 0.0], [2, 0.5], [3, 0.0], [3, 0.5]]


def test_yaml_aliases_are_not_shared_between_varied_copies():
    spec = parse_spec({"scenario": "slosh_gimbal_track", "samples": 2,
                       "vary": {"controller.params.channels.0.g_hat.0.gamma": {"uniform": [0.02, 0.03]}}})
    doc = spec.scenario_for(0)
    g = doc["controller"]["params"]["channels"]
    assert 0.02 <= g[0]["g_hat"][0]["gamma"] <= 0.03
    assert g[0]["g_hat"][1]["gamma"] == 0.002  # merged from the same anchor, untouched
    assert spec.scenario_data["controller"]["params"]["channels"][0]["g_hat"][0]["gamma"] == 0.002
    parse_scenario(doc)  # the varied document is a valid scenario


def test_rows_equal_the_scenario_run_alone(short_scenario, tmp_path):
    from spline_stack.simulate import run_scenario, scenario_metrics

    spec = parse_spec(_spec(short_scenario, samples=2))
    run_sweep(spec, tmp_path / "out", workers=0, plots=False)
    _, rows = read_runs(tmp_path / "out" / "runs.csv")
    scn = parse_scenario(spec.scenario_for(1))
    m = scenario_metrics(scn, run_scenario(scn))
    assert rows[1]["status"] == "ok"
    assert float(rows[1]["rms_e_settled.y"]) == m["rms_e_settled"][0]
    assert float(rows[1]["max_abs_u.u"]) == m["max_abs_u"][0]
    assert float(rows[1]["controller.params.f_hat.gamma"]) == spec.values(1)[0]


@pytest.mark.skipif(not dask_available(), reason="Dask distributed not installed")
def test_rows_are_identical_in_process_on_two_workers_and_on_a_cluster_started_here(short_scenario, tmp_path):
    from distributed import LocalCluster

    spec = parse_spec(_spec(short_scenario))
    run_sweep(spec, tmp_path / "local", workers=0, plots=False)
    run_sweep(spec, tmp_path / "two", workers=2, plots=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        summary = run_sweep(spec, tmp_path / "cluster", scheduler=cluster.scheduler_address, plots=False)
    assert summary["engine"]["name"] == "dask"
    ref = (tmp_path / "local" / "runs.csv").read_bytes()
    assert (tmp_path / "two" / "runs.csv").read_bytes() == ref
    assert (tmp_path / "cluster" / "runs.csv").read_bytes() == ref
    _, rows = read_runs(tmp_path / "local" / "runs.csv")
    assert [int(r["run"]) for r in rows] == list(range(6))
    assert all(r["status"] == "ok" for r in rows)


class _Interrupt(Exception):
    pass


def test_resume_after_an_interrupted_sweep_loses_nothing_and_redoes_nothing(short_scenario, tmp_path):
    spec = parse_spec(_spec(short_scenario))
    full = tmp_path / "full"
    run_sweep(spec, full, workers=0, plots=False)
    part = tmp_path / "part"
    seen: list[int] = []

    def stop_after_three(row):
        seen.append(row["run"])
        if len(seen) == 3:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        run_sweep(spec, part, workers=0, plots=False, on_row=stop_after_three)
    _, rows = read_runs(part / "runs.csv")
    assert [int(r["run"]) for r in rows] == [0, 1, 2]
    with (part / "runs.csv").open("a") as f:
        f.write("3,123,ok,1.0")  # a torn line, as a kill mid-write leaves it
    with pytest.raises(SweepResultsError):
        run_sweep(spec, part, workers=0, plots=False)  # no silent overwrite without --resume
    redone: list[int] = []
    summary = run_sweep(spec, part, workers=0, plots=False, resume=True, on_row=lambda r: redone.append(r["run"]))
    assert redone == [3, 4, 5]
    assert summary["runs"] == 6 and summary["status"]["ok"] == 6
    assert (part / "runs.csv").read_bytes() == (full / "runs.csv").read_bytes()


def test_failing_and_diverging_runs_are_rows_not_crashes(short_scenario, tmp_path):
    spec = parse_spec({"scenario": str(short_scenario), "samples": "grid",
                       "vary": {"controller.params.lam": {"grid": [1.0, 1.0e+5]},
                                "controller.params.f_hat.gamma": {"grid": [50, -1]}}})
    summary = run_sweep(spec, tmp_path / "o", engine=LocalEngine(), plots=True)
    _, rows = read_runs(tmp_path / "o" / "runs.csv")
    assert [r["status"] for r in rows] == ["ok", "failed", "diverged", "failed"]
    assert "controller.params.f_hat.gamma" in rows[1]["error"]
    assert rows[1]["rms_e.y"] == ""
    assert summary["status"] == {"ok": 1, "failed": 2, "diverged": 1}
    assert summary["metrics"]["rms_e_settled.y"]["count"] == 1
    assert (tmp_path / "o" / "worst_runs.png").stat().st_size > 0
    assert (tmp_path / "o" / "hist_rms_e_settled.png").stat().st_size > 0


def test_cli_exit_codes_and_outputs(short_scenario, tmp_path):
    good = tmp_path / "spec.yaml"
    good.write_text(yaml.safe_dump(_spec(short_scenario, samples=3)))
    out = tmp_path / "out"
    p = subprocess.run([*SPLINE_STACK, "sweep", str(good), "--out", str(out), "--workers", "0", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout.splitlines()[-1])["status"]["ok"] == 3
    summary = json.loads((out / "summary.json").read_text())
    m = summary["metrics"]["rms_e_settled.y"]
    assert m["min"] <= m["q25"] <= m["median"] <= m["q75"] <= m["max"]
    for name in ("vs_controller_params_f_hat_gamma.png", "vs_plant_x0_0.png", "worst_runs.png"):
        assert (out / name).stat().st_size > 0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_spec(short_scenario, vary={"plant.x0.9": {"uniform": [0, 1]}})))
    p = subprocess.run([*SPLINE_STACK, "sweep", str(bad), "--out", str(tmp_path / "o2"), "--workers", "0"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "vary.plant.x0.9" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([*SPLINE_STACK, "sweep", str(good), "--out", str(out), "--workers", "0", "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 1 and "--resume" in p.stderr
