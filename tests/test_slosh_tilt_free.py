"""The tilt-free reference of the gimbal slosh scenarios (docs/slosh_control.md section 4.8).

In body axes v_z' = theta' v_x + a_z. ``slosh_tilt_free`` makes the lateral-velocity manoeuvre by
pitching, theta_d' v_x(t) = w v_z_d'(t) after a switch time t0, so the lateral specific force the
reference demands, and with it the fuel's quasi-static tilt -a_z/a_x, vanishes. Checked here: the
closed form (sine and cosine integrals) against quadrature and finite differences; the defining
property; the switch time and the continuity of theta_d'; the axial velocity law it reads from
the plant's description (reduced and full-order models); the goals on the shipped scenarios
(settled psi rms <= 1e-3 rad from psi0 = 5 deg, v_z and theta within 2x of 2.3e-4 m/s and
1.4e-4 rad, adaptive psi not above frozen wherever psi is above the 1e-4 rad level); malformed
fields fail naming the field.
"""
from __future__ import annotations

import copy
import functools
import math

import numpy as np
import pytest
import yaml
from scipy.integrate import quad

from spline_controller.builders.slosh import reference_v_x_law
from spline_controller.references_slosh import TiltFreeReference, first_cos_zero
from spline_plant.description import describe
from spline_stack.closed_loop import simulate
from spline_stack.scenario import ScenarioError, load_scenario, parse_scenario
from spline_stack.simulate import scenario_metrics

SCENARIO_DIR = load_scenario("slosh_gimbal_track").source.rsplit("/", 1)[0]
SHIPPED = ["slosh_gimbal_track", "slosh_multimass_robust", "slosh_multimass_heavy_robust"]


def _raw(name: str) -> dict:
    with open(f"{SCENARIO_DIR}/{name}.yaml") as fh:
        return yaml.safe_load(fh)


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


# ----------------------------------------------------------------------------- the reference
CASES = [  # (amplitude, omega, phase, offset, v_x0, a_x, weight, pitch_from)
    (0.3, 0.2, 0.0, 0.0, 0.0, 2300.0 / 530.0, 1.0, 0.0),       # the shipped one
    (0.5, 0.7, 0.4, 0.1, 20.0, 3.0, 0.6, 2.0),                # phase, offset, v_x0 > 0, w < 1
    (0.2, 1.3, -1.0, 0.0, 80.0, 0.0, 1.0, 0.0),               # constant v_x (the a_x = 0 branch)
]


@pytest.mark.parametrize("case", CASES)
def test_closed_form_matches_quadrature_and_finite_differences(case):
    A, om, ph, off, v0, a, w, t_from = case
    ref = TiltFreeReference(3, 0, 1, amplitude=A, omega=om, phase=ph, offset=off, v_x0=v0, a_x=a, weight=w,
                            pitch_from=t_from)
    assert ref.t0 >= t_from and abs(math.cos(om * ref.t0 + ph)) < 1e-12
    assert ref.t0 - t_from < math.pi / om  # the first zero, not a later one
    for t in (ref.t0 + 0.3, ref.t0 + 7.1, 35.0, 59.0):
        r = ref.evaluate(t)
        # theta_d = integral of w A omega cos(omega tau + phase) / v_x(tau) from t0 (independent of Ci, Si)
        val, _ = quad(lambda s: w * A * om * math.cos(om * s + ph) / (v0 + a * s), ref.t0, t, limit=200,
                      epsabs=1e-14, epsrel=1e-12)
        assert abs(r[1, 0] - val) < 1e-11, (t, r[1, 0], val)
        h = 1e-4  # central differences, O(h^2): derivatives to ~1e-9 of their size
        d = (ref.evaluate(t + h) - ref.evaluate(t - h)) / (2 * h)
        np.testing.assert_allclose(d[:, :2], r[:, 1:], rtol=0, atol=1e-9 * max(1.0, np.abs(r).max()))
        assert r[0, 0] == pytest.approx(off + A * math.sin(om * t + ph), abs=1e-15)
        assert np.all(r[2] == 0.0)


@pytest.mark.parametrize("case", CASES)
def test_pitch_makes_the_lateral_velocity_after_t0_and_theta_dot_is_continuous(case):
    """The defining property theta_d' v_x = w v_z_d' for t >= t0, i.e. the lateral specific force
    a_z,d = v_z_d' - theta_d' v_x is (1 - w) v_z_d'; before t0 theta_d = 0 and a_z,d = v_z_d'."""
    A, om, ph, off, v0, a, w, t_from = case
    ref = TiltFreeReference(3, 0, 1, amplitude=A, omega=om, phase=ph, offset=off, v_x0=v0, a_x=a, weight=w,
                            pitch_from=t_from)
    t = np.linspace(0.0, 60.0, 6001)
    R = ref.evaluate_many(t)
    after, before = t >= ref.t0, t < ref.t0
    vzd = R[:, 0, 1]
    np.testing.assert_allclose(R[after, 1, 1] * (v0 + a * t[after]), w * vzd[after], rtol=0, atol=1e-14)
    np.testing.assert_allclose(ref.lateral_specific_force(t), np.where(after, (1 - w) * vzd, vzd), atol=1e-14)
    assert np.all(R[before, 1] == 0.0)
    eps = 1e-9  # theta_d and theta_d' are continuous at the switch; theta_d'' steps by -w A omega^2 sin / v_x
    lo, hi = ref.evaluate(ref.t0 - eps)[1], ref.evaluate(ref.t0 + eps)[1]
    assert abs(hi[0] - lo[0]) < 1e-12 and abs(hi[1] - lo[1]) < 1e-8
    step = -w * A * om**2 * math.sin(om * ref.t0 + ph) / (v0 + a * ref.t0)
    assert hi[2] - lo[2] == pytest.approx(step, rel=1e-6)


def test_shipped_reference_numbers():
    """t0 = pi / (2 omega) = 7.854 s; theta_d = (A omega / a_x)(Ci(omega t) - Ci(omega t0)) reaches
    -9.27e-3 rad (0.53 deg). For large t, Ci(x) = sin(x)/x - cos(x)/x^2 + ..., so theta_d tends to
    theta_inf + v_z_d / v_x with theta_inf = -(A omega / a_x) Ci(pi/2) = -6.53e-3 rad (the integral
    of the start-up) and the oscillation v_z_d / v_x of amplitude A / v_x (2.3e-3 ... 1.2e-3 rad over
    the settled window); settled rms 6.46e-3 rad."""
    ref = load_scenario("slosh_gimbal_track").build_reference()
    assert isinstance(ref, TiltFreeReference) and ref.tracked == (True, True, False)
    assert ref.t0 == pytest.approx(math.pi / 0.4, abs=1e-12)
    t = np.linspace(0.0, 60.0, 60001)
    R = ref.evaluate_many(t)
    th = R[:, 1, 0]
    assert th.min() == pytest.approx(-9.27e-3, abs=1e-5) and th.max() <= 0.0
    k = t >= 30.0
    assert _rms(th[k]) == pytest.approx(6.46e-3, abs=1e-5)
    scale = 0.3 * 0.2 / ref.a_x
    theta_inf = -scale * 0.47200065143956865  # Ci(pi/2)
    resid = th[k] - theta_inf - R[k, 0, 0] / ref.v_x(t[k])
    assert np.all(np.abs(resid) <= 1.01 * scale / (0.2 * t[k]) ** 2)


@pytest.mark.parametrize("name", SHIPPED)
def test_axial_velocity_law_comes_from_the_plant_description(name):
    """Reduced model: its v_x_law; full order (v_x a state): v_x0 from the described state and
    a_x = F_L / (m + m_f), the simulator model's own constant."""
    scn = load_scenario(name)
    plant = scn.build_plant()
    v0, a = reference_v_x_law(scn.plant_description, "reference.type")
    assert v0 == 0.0 and a == pytest.approx(plant.a_x, rel=1e-14)
    assert (scn.plant_description.get("v_x_law") is None) == ("v_x" in plant.states.names)


def test_first_cos_zero():
    assert first_cos_zero(0.2, 0.0, 0.0) == pytest.approx(7.853981633974483, abs=1e-12)
    assert first_cos_zero(0.2, 0.0, 7.853981633974483) == pytest.approx(7.853981633974483, abs=1e-12)
    assert first_cos_zero(0.2, 0.0, 8.0) == pytest.approx(3 * math.pi / 0.4, abs=1e-12)
    assert first_cos_zero(1.0, math.pi / 2, 0.0) == pytest.approx(0.0, abs=1e-12)


# ----------------------------------------------------------------------------- closed loop
@functools.lru_cache(maxsize=None)
def _run(name: str):
    scn = load_scenario(name)
    plant = scn.build_plant()
    res = simulate(plant, scn.build_controller(describe(plant)), scn.build_reference(), duration=scn.duration,
                   dt=scn.dt, x0=scn.x0(plant), substeps=scn.substeps)
    return scenario_metrics(scn, res), res, scn


def _psi(res) -> np.ndarray:
    names = list(res.states.names)
    return res.x[:, names.index("psi_1") if "psi_1" in names else names.index("psi")]


@pytest.mark.parametrize("name", ["slosh_gimbal_track", "slosh_multimass_robust"])
def test_goals_on_the_shipped_scenarios(name):
    """From psi0 = 5 deg: settled psi rms <= 1e-3 rad (measured 2.8e-5; 9.9e-3 with the attitude-hold
    reference), v_z and theta settled errors (w.r.t. their references) within 2x of 2.3e-4 m/s and
    1.4e-4 rad, for the adaptive run and its frozen twin; adaptive psi not above frozen over the
    whole run and over the decay of the initial slosh (5-10 s)."""
    out = {}
    for key in (name, name + "_frozen"):
        m, res, scn = _run(key)
        psi = _psi(res)
        k = res.t >= scn.settle_time
        out[key] = (_rms(psi[k]), _rms(psi), float(np.max(np.abs(psi[(res.t >= 5) & (res.t < 10)]))))
        assert out[key][0] <= 1e-3, (key, out[key])
        vz, th = m["rms_e_settled"][:2]
        assert vz <= 2 * 2.3e-4 and th <= 2 * 1.4e-4, (key, vz, th)
        assert np.max(np.abs(psi)) <= abs(psi[0]) + 1e-3  # never above the 5 deg initial slosh
    a, f = out[name], out[name + "_frozen"]
    assert a[1] <= f[1] and a[2] <= f[2], (a, f)


@pytest.mark.parametrize("name", ["slosh_gimbal_track", "slosh_multimass_robust"])
def test_settled_lateral_specific_force_is_gone(name):
    """The closed loop realises the pitch program: over t >= 30 s the lateral specific force
    a_z = v_z' - theta_dot v_x (measured) is < 2 % of v_z_d' (rms 0.042 m/s^2), against 100 %
    with theta held."""
    _, res, scn = _run(name)
    plant = scn.build_plant()
    names = list(res.states.names)
    v_z, thd = res.x[:, names.index("v_z")], res.x[:, names.index("theta_dot")]
    v_x = np.array([plant.v_x(t, x) for t, x in zip(res.t, res.x)])
    a_z = np.gradient(v_z, res.t) - thd * v_x
    k = res.t >= scn.settle_time
    assert _rms(a_z[k]) < 0.02 * _rms(0.06 * np.cos(0.2 * res.t[k]))


# ----------------------------------------------------------------------------- fields
def _ref(d: dict) -> dict:
    return d["reference"]


@pytest.mark.parametrize("mutate,field", [
    (lambda d: _ref(d).__setitem__("wobble", 1), "reference.wobble"),
    (lambda d: _ref(d).__setitem__("order", 3), "reference.order"),
    (lambda d: _ref(d).pop("outputs"), "reference.outputs"),
    (lambda d: _ref(d)["outputs"].pop(), "reference.outputs"),
    (lambda d: _ref(d)["outputs"][0]["terms"].append({"amplitude": 0.1, "omega": 0.5}), "reference.outputs[0].terms"),
    (lambda d: _ref(d)["outputs"][0]["terms"][0].__setitem__("omega", 0.0), "reference.outputs[0].terms[0].omega"),
    (lambda d: _ref(d)["outputs"][0]["terms"][0].__setitem__("amplitude", "big"),
     "reference.outputs[0].terms[0].amplitude"),
    (lambda d: _ref(d)["outputs"][1].pop("pitch"), "reference.outputs[1].pitch"),
    (lambda d: _ref(d)["outputs"][1].__setitem__("pitch", 1.0), "reference.outputs[1].pitch"),
    (lambda d: _ref(d)["outputs"][1]["pitch"].__setitem__("weight", 1.5), "reference.outputs[1].pitch.weight"),
    (lambda d: _ref(d)["outputs"][1]["pitch"].__setitem__("weight", -0.1), "reference.outputs[1].pitch.weight"),
    (lambda d: _ref(d)["outputs"][1]["pitch"].__setitem__("pitch_from", -1.0),
     "reference.outputs[1].pitch.pitch_from"),
    (lambda d: _ref(d)["outputs"][1]["pitch"].__setitem__("start", 1.0), "reference.outputs[1].pitch.start"),
    (lambda d: _ref(d)["outputs"][1].__setitem__("tracked", "yes"), "reference.outputs[1].tracked"),
    (lambda d: _ref(d)["outputs"][2].__setitem__("tracked", "no"), "reference.outputs[2].tracked"),
    (lambda d: [o.__setitem__("tracked", False) for o in _ref(d)["outputs"]], "reference.outputs"),
    # v_x(t0) must be > 0: a burn from v_x0 = -50 m/s reaches 0 at 11.5 s, after t0 = 7.85 s
    (lambda d: d["plant"]["params"].__setitem__("v_x0", -50.0), "reference.outputs[1].pitch.pitch_from"),
])
def test_malformed_tilt_free_reference_fails_naming_the_field(mutate, field):
    d = copy.deepcopy(_raw("slosh_gimbal_track"))
    mutate(d)
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(d).build_reference()
    assert ei.value.field == field, str(ei.value)


def test_tilt_free_reference_needs_a_plant_with_v_z_and_theta_outputs():
    d = copy.deepcopy(_raw("slosh_gimbal_track"))
    d["plant"] = {"model": "slosh_siso"}
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(d).build_reference()
    assert ei.value.field == "reference.type" and "v_z" in str(ei.value)


def test_pitching_later_is_accepted_when_v_x_starts_negative():
    d = copy.deepcopy(_raw("slosh_gimbal_track"))
    d["plant"]["params"]["v_x0"] = -50.0
    d["reference"]["outputs"][1]["pitch"]["pitch_from"] = 12.0
    ref = parse_scenario(d).build_reference()
    assert ref.t0 == pytest.approx(3 * math.pi / 0.4) and ref.v_x(ref.t0) > 0


def test_reference_class_validates_its_arguments():
    kw = dict(amplitude=0.3, omega=0.2, v_x0=0.0, a_x=4.34)
    for bad, name in ((dict(omega=-0.2), "omega"), (dict(a_x=-1.0), "a_x"), (dict(weight=2.0), "weight"),
                      (dict(order=3), "order"), (dict(amplitude=math.nan), "amplitude"),
                      (dict(pitch_from=-1.0), "pitch_from")):
        with pytest.raises(ValueError, match=f"^{name}"):
            TiltFreeReference(3, 0, 1, **{**kw, **bad})
    with pytest.raises(ValueError, match="^rows"):
        TiltFreeReference(3, 1, 1, **kw)
