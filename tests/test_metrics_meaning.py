"""The generic tracking metrics mean what they say (``docs/scenarios.md``).

- For the aircraft the outputs are the five states and the reference is the reference model's
  state, so ``rms_e`` etc. measure ``x - x_m``: tiny for the nominal loop (a bound derived from the
  sampled error dynamics ``e[k+1] = Phi e[k]``), and ordered uncompensated >> compensated >
  nominal, as the ``aircraft`` block (which they equal state by state).
- Outputs that are only reported are marked ``tracked: false`` and get null error fields.
- ``analyze`` of a lockstep recording gives the ``simulate`` numbers.
- Every shipped scenario is documented in ``docs/scenarios.md`` with the plant's output names.
"""
from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from spline_controller.controllers.aircraft import zoh_reference_model
from spline_controller.design import design_lqr
from spline_plant.models.aircraft import AIRCRAFT_A, AIRCRAFT_B, AircraftLinear
from spline_stack.metrics import tracking_metrics
from spline_stack.scenario import ScenarioError, list_scenarios, load_scenario, parse_scenario, scenario_path
from spline_stack.simulate import run_scenario, scenario_metrics, write_outputs

ROOT = Path(__file__).resolve().parents[1]
T_SHORT, SETTLE_SHORT = 30.0, 15.0
_CACHE: dict[str, dict] = {}


def _metrics(name: str) -> dict:
    """``metrics.json`` fields (generic and aircraft block) of a 30 s run, settled from 15 s."""
    if name not in _CACHE:
        scn = load_scenario(name).replace(duration=T_SHORT, settle_time=SETTLE_SHORT)
        res = run_scenario(scn)
        from spline_stack.aircraft_report import aircraft_metrics

        m = scenario_metrics(scn, res)
        m["aircraft"] = aircraft_metrics(res, scn.settle_time)
        _CACHE[name] = m
    return _CACHE[name]


# ----------------------------------------------------------------------------- the aircraft
def test_aircraft_outputs_are_the_tracked_states_and_the_reference_is_x_m() -> None:
    scn = load_scenario("aircraft_nominal")
    plant = scn.build_plant()
    ref = scn.build_reference()
    assert plant.outputs.names == plant.states.names == ("alpha", "q", "beta", "p", "r")
    assert plant.outputs.units == plant.states.units
    assert ref.n_outputs == 5 and ref.order == 1 and ref.tracked == (True,) * 5
    _, xm0 = plant.seed_initial_states()
    np.testing.assert_array_equal(ref.evaluate(0.0)[:, 0], xm0)  # y_d(0) = x_m0, not r(0)


def test_nominal_rms_e_settled_is_within_the_bound_of_the_sampled_error_dynamics() -> None:
    """Without a nonlinearity the ZOH-matched model gives ``e[k] = Phi^k e[0]`` exactly, so
    ``|e_i[k]| <= |e[k]| <= cond(V) rho^k |e[0]|`` (``Phi = V diag(lambda) V^-1``,
    ``rho = max |lambda| = exp(-0.218 dt)``): for ``k >= 15 s / dt`` about ``1.1e-2``, against
    ``|e[0]| = 0.107``; the RK4 integration adds < 1e-9."""
    m = _metrics("aircraft_nominal")
    design = design_lqr(np.array(AIRCRAFT_A), np.array(AIRCRAFT_B))
    dt = load_scenario("aircraft_nominal").dt
    Phi, _ = zoh_reference_model(AIRCRAFT_A, AIRCRAFT_B, design.K, dt)
    lam, V = np.linalg.eig(Phi)
    rho = float(np.max(np.abs(lam)))
    x0, xm0 = AircraftLinear().seed_initial_states()
    e0 = float(np.linalg.norm(x0 - xm0))
    bound_settled = float(np.linalg.cond(V)) * rho ** round(SETTLE_SHORT / dt) * e0 + 1e-9
    assert rho < 1 and bound_settled < 0.02
    assert m["tracked"] == [True] * 5
    assert max(m["max_abs_e_settled"]) <= bound_settled
    assert max(m["rms_e_settled"]) <= bound_settled
    assert max(m["max_abs_e"]) <= float(np.linalg.cond(V)) * e0 + 1e-9
    # the error really starts at x0 - x_m0 (the generic field is no longer y - r(t))
    assert max(m["max_abs_e"]) == pytest.approx(float(np.max(np.abs(x0 - xm0))), rel=1e-12)
    # (alpha, q) is a decoupled block of Phi with faster poles: the same bound on it is far smaller
    assert np.max(np.abs(Phi[:2, 2:])) < 1e-20 and np.max(np.abs(Phi[2:, :2])) < 1e-20
    lam_l, V_l = np.linalg.eig(Phi[:2, :2])
    bound_lon = (float(np.linalg.cond(V_l)) * float(np.max(np.abs(lam_l))) ** round(SETTLE_SHORT / dt)
                 * float(np.linalg.norm((x0 - xm0)[:2])) + 1e-9)
    assert bound_lon < 0.01 * bound_settled
    assert max(m["max_abs_e_settled"][:2]) <= bound_lon


def test_generic_fields_order_uncompensated_above_compensated_above_nominal() -> None:
    def norm(m: dict, key: str) -> float:
        return float(np.linalg.norm(m[key]))

    nom, unc, comp = _metrics("aircraft_nominal"), _metrics("aircraft_nl_one_uncomp"), _metrics("aircraft_nl_one_comp")
    frozen = _metrics("aircraft_nl_one_comp_frozen")
    assert norm(comp, "rms_e_settled") < 0.15 * norm(unc, "rms_e_settled")
    assert norm(comp, "rms_e_settled") < 0.2 * norm(frozen, "rms_e_settled")
    # the nominal loop's residue is the slow lateral transient (poles -0.218); on alpha, where the
    # jet acts, it is far below the compensated error
    assert norm(nom, "rms_e_settled") < 0.2 * norm(comp, "rms_e_settled")
    assert nom["rms_e_settled"][0] < 0.02 * comp["rms_e_settled"][0]
    assert comp["rms_e_settled"][0] < 0.15 * unc["rms_e_settled"][0]  # alpha, the jet's own channel
    assert norm(comp, "rms_e") < 0.5 * norm(unc, "rms_e")


@pytest.mark.parametrize("name", ["aircraft_nominal", "aircraft_nl_one_uncomp", "aircraft_nl_one_comp"])
def test_generic_fields_equal_the_aircraft_block_state_by_state(name: str) -> None:
    m = _metrics(name)
    ac = m["aircraft"]
    np.testing.assert_allclose(m["rms_e_settled"], ac["rms_state_error_per_state_settled"], rtol=1e-12, atol=0)
    np.testing.assert_allclose(m["rms_e"], ac["rms_state_error_per_state"], rtol=1e-12, atol=0)
    assert np.linalg.norm(m["rms_e_settled"]) == pytest.approx(ac["rms_state_error_settled"], rel=1e-12)


# ----------------------------------------------------------------------------- tracked marking
def test_tracking_metrics_nulls_the_error_fields_of_untracked_outputs() -> None:
    t = np.linspace(0.0, 3.0, 4)
    e = np.array([[1.0, 2.0, 9.0], [1.0, -2.0, 9.0], [3.0, 2.0, 9.0], [-3.0, 2.0, 9.0]])
    u = np.ones((4, 1))
    m = tracking_metrics(t, e, u, 2.0, output_names=("a", "b", "c"), tracked=[True, True, False])
    assert m["tracked"] == [True, True, False]
    assert m["rms_e"] == [pytest.approx(np.sqrt(5.0)), pytest.approx(2.0), None]
    assert m["max_abs_e"] == [3.0, 2.0, None]
    assert m["rms_e_settled"] == [3.0, 2.0, None] and m["max_abs_e_settled"] == [3.0, 2.0, None]
    assert tracking_metrics(t, e, u, 2.0)["tracked"] == [True] * 3  # default: every output counts
    with pytest.raises(ValueError, match="tracked"):
        tracking_metrics(t, e, u, 2.0, tracked=[True])


@pytest.mark.parametrize("name,flags", [("slosh_gimbal_track", [True, True, False]),
                                        ("slosh_multimass_robust", [True, True, False]),
                                        ("aircraft_regulation", [True] * 5),
                                        ("intro_spline_adaptive", [True])])
def test_metrics_json_marks_the_scenarios_untracked_outputs(tmp_path, name: str, flags: list[bool]) -> None:
    scn = load_scenario(name)
    scn = scn.replace(duration=100 * scn.dt, settle_time=50 * scn.dt)
    m = write_outputs(scn, run_scenario(scn), tmp_path)
    assert json.loads((tmp_path / "metrics.json").read_text())["tracked"] == m["tracked"] == flags
    for key in ("rms_e", "max_abs_e", "rms_e_settled", "max_abs_e_settled"):
        assert [v is not None for v in m[key]] == flags, key


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d["reference"]["outputs"][2].__setitem__("tracked", "no"), "reference.outputs[2].tracked"),
    (lambda d: [o.__setitem__("tracked", False) for o in d["reference"]["outputs"]], "reference.outputs"),
])
def test_bad_tracked_marks_fail_naming_the_field(mutate, field: str) -> None:
    d = yaml.safe_load(scenario_path("slosh_gimbal_track").read_text())
    mutate(d)
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(d).build_reference()
    assert ei.value.field == field, str(ei.value)


# ----------------------------------------------------------------------------- analyze = simulate
@pytest.mark.parametrize("name,duration,settle", [("aircraft_nl_one_comp", 2.0, 1.0), ("slosh_gimbal_track", 2.0, 1.0)])
def test_analyze_of_a_lockstep_recording_gives_the_simulate_generic_fields(tmp_path, name, duration, settle) -> None:
    from spline_stack.analyze import analyze
    from spline_stack.launch import launch

    raw = copy.deepcopy(yaml.safe_load(scenario_path(name).read_text()))
    raw["settle_time"] = settle
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw))
    bag = tmp_path / "bag"
    res = launch(str(path), mode="lockstep", duration=duration, bag=bag)
    assert set(res["returncodes"].values()) == {0}
    rec = analyze(bag, tmp_path / "an")
    scn = load_scenario(name).replace(duration=duration, settle_time=settle)
    sim = scenario_metrics(scn, run_scenario(scn))
    assert rec["outputs"] == sim["outputs"] and rec["tracked"] == sim["tracked"]
    assert rec["samples"] == sim["samples"]
    for key in ("rms_e", "max_abs_e", "rms_e_settled", "max_abs_e_settled"):
        a, b = rec[key], sim[key]
        assert [v is None for v in a] == [v is None for v in b], key
        np.testing.assert_allclose([v for v in a if v is not None], [v for v in b if v is not None],
                                   rtol=1e-9, atol=1e-15, err_msg=key)


# ----------------------------------------------------------------------------- docs/scenarios.md
def _doc_rows() -> dict[str, list[str]]:
    rows: dict[str, list[str]] = {}
    for line in (ROOT / "docs" / "scenarios.md").read_text().splitlines():
        m = re.match(r"^\| `([a-z0-9_]+)` \|(.*)\|\s*$", line)
        if m:
            assert m.group(1) not in rows, f"docs/scenarios.md: {m.group(1)} listed twice"
            rows[m.group(1)] = [c.strip() for c in m.group(2).split("|")]
    return rows


def test_every_shipped_scenario_is_documented_with_its_outputs_and_tracked_marks() -> None:
    rows = _doc_rows()
    shipped = list_scenarios()
    assert shipped, "no shipped scenarios found"
    missing = [n for n in shipped if n not in rows]
    assert not missing, f"docs/scenarios.md has no row for {missing}"
    for name in shipped:
        model, outputs, reference, figures = rows[name][:4]
        scn = load_scenario(name)
        if scn.kind != "closed_loop":
            continue
        plant = scn.build_plant()
        assert f"`{scn.plant.model}`" == model, (name, model)
        listed = re.findall(r"`([A-Za-z0-9_]+)` \[([^\]]*)\]", outputs)
        assert [n for n, _ in listed] == list(plant.outputs.names), (name, outputs)
        assert [u for _, u in listed] == list(plant.outputs.units), (name, outputs)
        for out_name, tracked in zip(plant.outputs.names, scn.build_reference().tracked):
            if not tracked:
                assert re.search(rf"`{out_name}` reported, not tracked", reference), (name, out_name)
        for fig in scn.figures:
            assert fig in figures, (name, fig)
