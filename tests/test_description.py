"""The plant description and the controller's nominal model built from it."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from spline_controller.nominal import NominalJet
from spline_msgs_py.description import DescriptionError, PlantDescription
from spline_msgs_py.scenario import ScenarioError, list_scenarios
from spline_msgs_py.signals import Signals
from spline_plant.description import describe
from spline_plant.models import make_model
from spline_stack.closed_loop import simulate
from spline_stack.scenario import load_scenario

CLOSED_LOOP = [n for n in list_scenarios() if load_scenario(n).kind == "closed_loop"]


@pytest.mark.parametrize("name", CLOSED_LOOP)
def test_the_description_survives_json_and_gives_the_same_controller(name: str) -> None:
    """What goes over ``/plant/description`` rebuilds a controller that commands the same
    values, sample for sample, as the in-process one."""
    scn = load_scenario(name)
    desc = scn.plant_description
    wire = PlantDescription.from_json(desc.to_json())
    assert wire == desc
    assert json.loads(wire.to_json()) == json.loads(desc.to_json())
    plant = scn.build_plant()
    dur = round(min(scn.duration, 0.2) / scn.dt) * scn.dt
    runs = [simulate(scn.build_plant(), scn.build_controller(d), scn.build_reference(), duration=dur, dt=scn.dt,
                     x0=scn.x0(plant), substeps=scn.substeps) for d in (desc, wire)]
    np.testing.assert_array_equal(runs[0].u, runs[1].u)


def test_the_description_names_the_plant_signals() -> None:
    plant = make_model("slosh_gimbal")
    desc = describe(plant, "slosh_gimbal")
    assert desc.states == plant.states and desc.inputs == plant.inputs and desc.outputs == plant.outputs
    assert desc.x0 == tuple(plant.default_x0())
    assert desc.get("p") == plant.p and desc.get("F_L") == plant.params.F_L


def test_the_aircraft_description_holds_its_design_model() -> None:
    plant = make_model("aircraft_linear", jet_channels=[0])
    desc = describe(plant, "aircraft_linear")
    np.testing.assert_array_equal(desc.get("A"), plant.A)
    np.testing.assert_array_equal(desc.get("B"), plant.B)
    assert desc.get("jet_channels") == [0]
    np.testing.assert_array_equal(desc.get("seed_x_m0"), plant.seed_initial_states()[1])


def test_a_reduced_slosh_model_describes_its_prescribed_axial_velocity() -> None:
    plant = make_model("slosh_mimo_reduced")
    v0, a = describe(plant).get("v_x_law")
    for t in (0.0, 0.5, 3.0, 40.0):
        assert v0 + a * t == pytest.approx(float(plant.v_x_of_t(t)), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("text, field", [
    ("{", "<json>"),
    ("[]", "<json>"),
    ('{"format": 2}', "format"),
    ('{"format": 1, "model": "m", "inputs": {"names": [], "units": []}, "outputs": {"names": [], "units": []},'
     ' "x0": []}', "states"),
    ('{"format": 1, "model": "m", "states": {"names": ["x"], "units": ["1"]}, "inputs": {"names": [], "units": []},'
     ' "outputs": {"names": [], "units": []}, "x0": [0, 1]}', "x0"),
])
def test_a_malformed_description_is_rejected_naming_the_field(text: str, field: str) -> None:
    with pytest.raises(DescriptionError, match=f"^{field}"):
        PlantDescription.from_json(text)


def test_nominal_data_must_be_plain_and_finite() -> None:
    sig = Signals(("x",), ("1",))
    with pytest.raises(DescriptionError, match=r"nominal\.k: not finite"):
        PlantDescription("m", sig, sig, sig, (0.0,), {"k": math.nan})
    with pytest.raises(DescriptionError, match=r"nominal\.f: function is not plain data"):
        PlantDescription("m", sig, sig, sig, (0.0,), {"f": lambda x: x})


def test_a_controller_that_needs_missing_nominal_data_says_what_and_why() -> None:
    scn = load_scenario("slosh_gimbal_track")
    desc = scn.plant_description
    nominal = {k: v for k, v in desc.nominal.items() if k != "p"}
    stripped = PlantDescription(desc.model, desc.states, desc.inputs, desc.outputs, desc.x0, nominal)
    with pytest.raises(ScenarioError, match=r"input_map\.rule: gimbal_null_space needs .* no 'p'"):
        scn.build_controller(stripped)


# ------------------------------------------------------------------- the nominal jet map
@pytest.fixture(scope="module")
def jets():
    plant = make_model("aircraft_linear", jet_channels=[0])
    return plant.jet, NominalJet(describe(plant).get("jet"))


def test_the_nominal_jet_map_equals_the_plants(jets) -> None:  # type: ignore[no-untyped-def]
    truth, nominal = jets
    for v in np.linspace(0.0, 20.0, 41):
        for alpha in np.linspace(-5.0, 30.0, 36):
            assert nominal.f(v, alpha) == pytest.approx(truth.f_scalar(v, alpha), rel=1e-13, abs=1e-12)
    assert (nominal.v_min, nominal.v_max, nominal.alpha_l, nominal.alpha_h) == (
        truth.v_min, truth.v_max, truth.alpha_l, truth.alpha_h)


def test_the_nominal_inverse_agrees_with_the_plants_and_flags_the_same(jets) -> None:  # type: ignore[no-untyped-def]
    truth, nominal = jets
    alphas = [-math.inf, -3.0, 3.0, 7.5, 15.0, 24.0, 30.0, math.inf, math.nan]
    demands = [-math.inf, -1.0, 0.0, 5.0, 12.0, 18.0, 22.0, 24.9, 40.0, math.inf, math.nan]
    for alpha in alphas:
        for u in demands:
            v_t, f_t = truth.inverse_scalar(u, alpha)
            v_n, f_n = nominal.inverse_scalar(u, alpha)
            assert f_n == f_t, (u, alpha)
            a = alpha if alpha == alpha else truth.alpha_l
            lo, hi = nominal.u_range(a)
            if lo < u < hi:  # inside the reachable range: both residuals are tiny
                assert abs(nominal.f(v_n, a) - u) < 1e-12
                assert v_n == pytest.approx(v_t, abs=1e-7)
            else:
                assert v_n == v_t
