"""Active slosh damping in the gimbal controllers (docs/slosh_control.md section 4.7).

The v_z channel's sliding variable carries ``a (psi - c_q v_z_d')``. Checked here: the linearised
closed loop of the design (exact f and g, the shipped gains) has its slosh pole at the damping
ratio the first-order derivation predicts (0.30 for a = -1 m/s/rad, from 0.078 without the term),
every pole in the open left half-plane, on the reduced and the full-order 3-mode models; on the
shipped scenarios the 5 deg initial slosh dies out several times faster than without the term and
faster with adaptation than frozen; what is left of psi after the transient is the quasi-static
tilt psi_qs = -a_z / a_x that the lateral acceleration of the v_z manoeuvre demands (with the
attitude-hold reference of section 4.7 a floor above 1e-3 rad for any controller that also holds
theta; the shipped tilt-free reference of section 4.8 removes it, tests/test_slosh_tilt_free.py);
tracking stays within the stated bounds; malformed ``slosh_damping`` fields fail naming the field.
Section 4.9: on the shipped reference the adaptive runs are no worse than their frozen twins on
settled psi, v_z, theta and on whole-run v_z, theta; the v_z laws' dead zone holds their estimates
over the settled window, theta's laws (no dead zone) keep learning.
"""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from spline_controller.builders.slosh import gimbal_null_space_map
from spline_controller.controllers.slosh import SlidingChannel
from spline_plant.description import describe
from spline_plant.models import make_model
from spline_stack.closed_loop import simulate
from spline_stack.scenario import ScenarioError, load_scenario, parse_scenario
from spline_stack.simulate import scenario_metrics

SCENARIO_DIR = load_scenario("slosh_gimbal_track").source.rsplit("/", 1)[0]


def _raw(name: str) -> dict:
    with open(f"{SCENARIO_DIR}/{name}.yaml") as fh:
        return yaml.safe_load(fh)


# ----------------------------------------------------------------------------- linearisation
def _gains(name: str) -> dict[str, float]:
    """The shipped channel gains of a gimbal scenario (v_z channel 0, theta channel 1)."""
    ch = _raw(name)["controller"]["params"]["channels"]
    damp = ch[0].get("slosh_damping", {})
    return {"c": ch[0]["c_int"], "k1": ch[0]["k"], "lam": ch[1]["lam"], "k2": ch[1]["k"],
            "a": damp.get("gain", 0.0), "c_q": damp.get("tilt", 0.0)}


def _input_map(name: str) -> np.ndarray:
    d = _raw(name)
    p = float(d["plant"]["params"]["p"])
    return gimbal_null_space_map(2300.0, p, tuple(d["controller"]["params"]["input_map"]["actuator_scale"]))


def ideal_closed_loop_jacobian(mdl, P: np.ndarray, t: float, g: dict[str, float], v_x: float = 150.0):
    """Jacobian at the origin of the gimbal design with exact f and g (the ideal the adaptive loop
    approaches): ``v`` solves the v_z and theta_ddot rows for the demands

        W_vz = -c e_v - a psi_dot - k1 s1,  s1 = e_v + c int(e_v) + a psi
        W_th = -lam theta_dot - k2 s2,      s2 = theta_dot + lam theta

    (references zero; ``psi`` = the first mode). States: the model's states without ``v_x`` (held at
    ``v_x`` on the full-order model, which has it as a state), then ``int(e_v)``."""
    names = list(mdl.states.names)
    i_vz, i_th, i_thd = names.index("v_z"), names.index("theta"), names.index("theta_dot")
    i_psi = names.index("psi_1") if "psi_1" in names else names.index("psi")
    i_psid = names.index("psi_dot_1") if "psi_dot_1" in names else names.index("psi_dot")
    keep = [i for i, n in enumerate(names) if n != "v_x"]
    x_op = np.zeros(mdl.n_states)
    if "v_x" in names:
        x_op[names.index("v_x")] = v_x

    def rhs(X: np.ndarray) -> np.ndarray:
        x = x_op.copy()
        x[keep] = X[:-1]
        integ = X[-1]
        f = mdl.f(t, x)
        G = mdl.g(t, x) @ P
        e_v = x[i_vz]
        s1 = e_v + g["c"] * integ + g["a"] * x[i_psi]
        W1 = -g["c"] * e_v - g["a"] * x[i_psid] - g["k1"] * s1
        s2 = x[i_thd] + g["lam"] * x[i_th]
        W2 = -g["lam"] * x[i_thd] - g["k2"] * s2
        v = np.linalg.solve(G[[i_vz, i_thd]], np.array([W1 - f[i_vz], W2 - f[i_thd]]))
        xd = f + G @ v
        return np.concatenate([xd[keep], [e_v]])

    n = len(keep) + 1
    J = np.zeros((n, n))
    h = 1e-7
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        J[:, j] = (rhs(e) - rhs(-e)) / (2 * h)
    return J


def _slosh_pole(J: np.ndarray, near: float) -> complex:
    """The upper-half-plane eigenvalue whose imaginary part is closest to ``near`` [rad/s]."""
    ev = np.linalg.eigvals(J)
    up = ev[ev.imag > 0.3]
    return complex(up[np.argmin(np.abs(up.imag - near))])


def _zeta(z: complex) -> float:
    return -z.real / abs(z)


def test_undamped_design_leaves_the_pendulum_zero_dynamics_as_documented():
    """a = 0: the slosh pole is the zero-dynamics focus of docs/slosh_models.md (-0.1516 +- 1.9262j)."""
    mdl = make_model("slosh_gimbal", p=1.25, v_x0=0.0)
    g = dict(_gains("slosh_gimbal_track"), a=0.0)
    z = _slosh_pole(ideal_closed_loop_jacobian(mdl, _input_map("slosh_gimbal_track"), 30.0, g), 1.93)
    assert abs(z - complex(-0.1516, 1.9262)) < 2e-4, z
    assert abs(_zeta(z) - 0.0785) < 1e-3


@pytest.mark.parametrize("t", [0.0, 30.0, 60.0])
def test_shipped_damping_moves_the_slosh_pole_to_the_derived_damping_ratio(t):
    """Reduced model: zeta = zeta_0 + |a| omega_s / (2 a_x) to first order (docs 4.7): 0.300 for the
    shipped a = -1; the linearisation gives 0.302 at every v_x (the v_z channel cancels the
    theta_dot v_x kinematics), and every closed-loop pole is stable."""
    mdl = make_model("slosh_gimbal", p=1.25, v_x0=0.0)
    g = _gains("slosh_gimbal_track")
    # c_q = 0: the shipped tilt-free reference demands no settled tilt (docs 4.8); c_q does not
    # enter the linearisation (references zero)
    assert g["a"] == -1.0 and g["c_q"] == 0.0
    J = ideal_closed_loop_jacobian(mdl, _input_map("slosh_gimbal_track"), t, g)
    assert np.max(np.linalg.eigvals(J).real) < -0.4
    z = _slosh_pole(J, 1.8)
    zeta_0, omega_s = 0.0785, 1.9262
    predicted = zeta_0 + abs(g["a"]) * omega_s / (2 * mdl.a_x)
    assert abs(predicted - 0.300) < 2e-3
    assert _zeta(z) > 0.28 and abs(_zeta(z) - predicted) < 0.01, (z, predicted)


@pytest.mark.parametrize("a", [-0.25, -0.5, -1.0, -2.0])
def test_slosh_damping_ratio_grows_with_the_gain_and_positive_gains_destabilise(a):
    mdl = make_model("slosh_gimbal", p=1.25, v_x0=0.0)
    P = _input_map("slosh_gimbal_track")
    g = _gains("slosh_gimbal_track")
    z_neg = _slosh_pole(ideal_closed_loop_jacobian(mdl, P, 30.0, dict(g, a=a)), 1.8)
    z_half = _slosh_pole(ideal_closed_loop_jacobian(mdl, P, 30.0, dict(g, a=a / 2)), 1.8)
    assert _zeta(z_neg) > _zeta(z_half) > 0.0785
    # first-order prediction, good while |a| omega_s / a_x is small against 1
    if abs(a) <= 1.0:
        assert abs(_zeta(z_neg) - (0.0785 + abs(a) * 1.9262 / (2 * mdl.a_x))) < 0.01
    # the opposite sign removes damping: the pendulum is driven in phase with its own velocity
    z_pos = _slosh_pole(ideal_closed_loop_jacobian(mdl, P, 30.0, dict(g, a=-a)), 1.9)
    assert _zeta(z_pos) < 0.0785


def test_full_order_three_mode_model_is_stable_with_the_damped_first_mode():
    """slosh_multimass (v_x a state, three modes, only psi_1 fed back): every pole stable at
    v_x = 50, 150, 250 m/s and the first mode's damping ratio above 0.25 (0.078 without the term)."""
    mdl = make_model("slosh_multimass", n_modes=3, p=1.25)
    g = _gains("slosh_multimass_robust")
    P = _input_map("slosh_multimass_robust")
    for v_x in (50.0, 150.0, 250.0):
        J = ideal_closed_loop_jacobian(mdl, P, 0.0, g, v_x=v_x)
        ev = np.linalg.eigvals(J)
        assert np.max(ev.real) < 0.0, (v_x, ev)
        J0 = ideal_closed_loop_jacobian(mdl, P, 0.0, dict(g, a=0.0), v_x=v_x)
        z0 = _slosh_pole(J0, 1.93)
        z = _slosh_pole(J, z0.imag - 0.2)
        assert _zeta(z) > 0.25 and _zeta(z) > 3 * _zeta(z0), (v_x, z, z0)


# ----------------------------------------------------------------------------- scenarios
_RUNS: dict[str, tuple] = {}


def _built(name: str, mutate=None):
    """(scenario, plant, controller) of a shipped scenario, ``mutate`` applied to its document."""
    d = copy.deepcopy(_raw(name))
    if mutate is not None:
        mutate(d)
    scn = parse_scenario(d, name)
    plant = scn.build_plant()
    return scn, plant, scn.build_controller(describe(plant))


def _run(name: str, mutate=None, key: str | None = None):
    """(metrics, result, plant) of a shipped scenario (cached per module)."""
    key = key or name
    if key not in _RUNS:
        scn, plant, ctl = _built(name, mutate)
        res = simulate(plant, ctl, scn.build_reference(), duration=scn.duration, dt=scn.dt, x0=scn.x0(plant),
                       substeps=scn.substeps)
        _RUNS[key] = (scenario_metrics(scn, res), res, plant, scn)
    return _RUNS[key]


def _undamped(d: dict) -> None:
    d["controller"]["params"]["channels"][0].pop("slosh_damping")


def _attitude_hold(d: dict) -> None:
    """The attitude-hold reference of docs 4.7 (theta_d = 0: the v_z manoeuvre made by lateral
    force) with the damping term's matching tilt c_q = -1/a_x, instead of the shipped tilt-free one."""
    d["reference"] = {"type": "sinusoids", "order": 2, "outputs": [
        {"terms": [{"amplitude": 0.3, "omega": 0.2}]}, {"terms": []}, {"terms": [], "tracked": False}]}
    d["controller"]["params"]["channels"][0]["slosh_damping"]["tilt"] = -0.2304


def _psi(res) -> np.ndarray:
    names = list(res.states.names)
    return res.x[:, names.index("psi_1") if "psi_1" in names else names.index("psi")]


def _quasi_static_tilt(res, plant) -> np.ndarray:
    """psi_qs = -a_z / a_x, a_z = v_z' - theta_dot v_x (the lateral acceleration; v_z' by central
    differences of the sampled v_z)."""
    names = list(res.states.names)
    v_z, theta_dot = res.x[:, names.index("v_z")], res.x[:, names.index("theta_dot")]
    v_x = np.array([plant.v_x(t, x) for t, x in zip(res.t, res.x)])
    a_z = np.gradient(v_z, res.t) - theta_dot * v_x
    return -a_z / plant.a_x


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


GIMBAL = ["slosh_gimbal_track", "slosh_multimass_robust"]


@pytest.mark.parametrize("name", GIMBAL)
def test_initial_slosh_dies_out_faster_with_damping_and_with_adaptation(name):
    """From psi0 = 5 deg: max |psi| over 5-10 s is < 0.02 rad (0.059 without the term), and the
    adaptive run's is below its frozen twin's."""
    win = {}
    for key, mut in ((name, None), (name + "_frozen", None), (name + ":undamped", _undamped)):
        _, res, _, _ = _run(key.split(":")[0], mut, key)
        k = (res.t >= 5.0) & (res.t < 10.0)
        win[key] = float(np.max(np.abs(_psi(res)[k])))
    assert win[name] < 0.02
    assert win[name] < 0.4 * win[name + ":undamped"], win
    assert win[name] < win[name + "_frozen"], win


@pytest.mark.parametrize("name", GIMBAL)
def test_settled_psi_is_the_quasi_static_tilt_the_manoeuvre_demands(name):
    """With the attitude-hold reference (theta_d = 0, docs 4.7) settled psi (t >= 30 s) is the tilt
    -a_z/a_x the lateral acceleration demands (rms to 5 %; measured 1.0e-2 vs 1.01e-2), for the
    adaptive and the frozen run alike, so its rms is set by how much of v_z' comes from lateral
    acceleration rather than from theta_dot v_x, not by the slosh mode: above 5e-3 rad for the
    adaptive run, which holds theta (docs 4.7: the 1e-3 goal is below this floor for any controller
    meeting the theta bound on that reference). The shipped tilt-free reference (docs 4.8) makes
    v_z' by theta_dot v_x and the tilt is gone: settled psi < 1e-4 rad."""
    _, res, plant, scn = _run(name, _attitude_hold, name + ":hold")
    for run in (res, _run(name + "_frozen", _attitude_hold, name + "_frozen:hold")[1]):
        k = run.t >= scn.settle_time
        psi, qs = _psi(run)[k], _quasi_static_tilt(run, plant)[k]
        assert abs(_rms(psi) - _rms(qs)) < 0.05 * _rms(qs), (_rms(psi), _rms(qs))
    k = res.t >= scn.settle_time
    assert _rms(_quasi_static_tilt(res, plant)[k]) > 5e-3
    _, shipped, _, _ = _run(name)
    assert _rms(_psi(shipped)[shipped.t >= scn.settle_time]) < 1e-4


@pytest.mark.parametrize("name", GIMBAL)
def test_damped_tracking_stays_within_its_bounds_and_beats_frozen(name):
    """v_z and theta settled rms within 2x of the design before damping (k_theta = 2, no slosh
    term: 2.32e-4 m/s, 1.43e-4 rad; the damped design with k_theta = 6 is below both, docs 4.7),
    on the shipped (tilt-free) and the attitude-hold reference; with the attitude-hold reference,
    where the settled tilt excites the psi-dependent f the frozen twin cannot cancel, both are
    < 0.35x the frozen twin's (which uses the same law). On the tilt-free reference both sit near
    their floors (~1e-6 m/s, ~1e-7 rad) and the ordering is checked without a margin below
    (docs 4.9)."""
    for key, mut in ((name, None), (name + ":hold", _attitude_hold)):
        m, *_ = _run(name, mut, key)
        vz, th = m["rms_e_settled"][0], m["rms_e_settled"][1]
        assert vz < 2 * 2.32e-4 and th < 2 * 1.43e-4, (key, vz, th)
    f, *_ = _run(name + "_frozen", _attitude_hold, name + "_frozen:hold")
    assert vz < 0.35 * f["rms_e_settled"][0] and th < 0.35 * f["rms_e_settled"][1]


# ----------------------------------------------------------------------------- fields
def _build(mutate, base="slosh_gimbal_track"):
    d = copy.deepcopy(_raw(base))
    mutate(d)
    parse_scenario(d).build_controller()


def _damp(d: dict) -> dict:
    return d["controller"]["params"]["channels"][0]["slosh_damping"]


@pytest.mark.parametrize("mutate,field", [
    (lambda d: _damp(d).__setitem__("signal", "theta"), "controller.params.channels[0].slosh_damping.signal"),
    (lambda d: _damp(d).__setitem__("gain", "big"), "controller.params.channels[0].slosh_damping.gain"),
    (lambda d: _damp(d).pop("gain"), "controller.params.channels[0].slosh_damping.gain"),
    (lambda d: _damp(d).__setitem__("tilt", float("nan")), "controller.params.channels[0].slosh_damping.tilt"),
    (lambda d: _damp(d).__setitem__("washout", 0.5), "controller.params.channels[0].slosh_damping.washout"),
    (lambda d: d["controller"]["params"]["channels"][0].__setitem__("slosh_damping", -1.0),
     "controller.params.channels[0].slosh_damping"),
    (lambda d: d["controller"]["params"]["channels"][1].__setitem__("slosh_damping", {"signal": "psi_dot", "gain": 1.0}),
     "controller.params.channels[1].slosh_damping.signal"),
])
def test_malformed_slosh_damping_fails_naming_the_field(mutate, field):
    with pytest.raises(ScenarioError) as ei:
        _build(mutate)
    assert ei.value.field == field, str(ei.value)


def test_tilt_needs_the_second_derivative_of_the_reference():
    d = copy.deepcopy(_raw("slosh_gimbal_track"))
    d["reference"]["order"] = 1
    _damp(d)["tilt"] = -0.2304
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(d).build_controller()
    assert ei.value.field == "reference.order" and "tilt" in str(ei.value)


def test_sliding_channel_validates_the_damping_fields():
    with pytest.raises(ValueError, match="^damp_rate"):
        SlidingChannel("v_z", output=0, ref_row=0, damp_signal=1)
    with pytest.raises(ValueError, match="^damp_signal"):
        SlidingChannel("v_z", output=1, ref_row=0, damp_signal=1, damp_rate=2)
    with pytest.raises(ValueError, match="damp_gain"):
        SlidingChannel("v_z", output=0, ref_row=0, damp_signal=1, damp_rate=2, damp_gain=math.inf)
    ch = SlidingChannel("v_z", output=0, ref_row=0, damp_signal=1, damp_rate=2, damp_gain=-1.0, damp_tilt=-0.23)
    assert ch.damped and not SlidingChannel("v_z", output=0, ref_row=0).damped


# ----------------------------------------------------------------------------- SISO (not shipped)
def _siso_jacobian(mdl, a: float, lam: float = 1.0, k: float = 2.0) -> np.ndarray:
    """SISO design with exact f, g and the term a psi in s = theta_dot + lam theta + a psi."""
    def rhs(x):
        psid = x[2] - x[1]
        f, g = mdl.f(0.0, x), mdl.g(0.0, x)[:, 0]
        s = x[1] + lam * x[0] + a * x[3]
        u = (-lam * x[1] - a * psid - k * s - f[1]) / g[1]
        return f + g * u

    J = np.zeros((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-7
        J[:, j] = (rhs(e) - rhs(-e)) / 2e-7
    return J


def test_siso_slosh_is_the_zero_dynamics_and_a_psi_term_damps_it_only_through_the_theta_error():
    """One input, one tracked output: with a = 0 the slosh pole is the undamped model's zero-dynamics
    centre +-1.9656j (docs/slosh_models.md); a < 0 damps it (zeta 0.040 at a = -0.5, 0.30 at -4),
    and on s = 0 that damping is paid for by e = -a psi / (p + lam) (docs 4.7)."""
    mdl = make_model("slosh_siso")
    z0 = _slosh_pole(_siso_jacobian(mdl, 0.0), 1.97)
    assert abs(z0 - complex(0.0, 1.9656)) < 2e-4
    zetas = [_zeta(_slosh_pole(_siso_jacobian(mdl, a), 1.9)) for a in (-0.5, -1.0, -4.0)]
    assert zetas == sorted(zetas) and abs(zetas[0] - 0.040) < 2e-3 and abs(zetas[2] - 0.303) < 3e-3
    assert max(np.linalg.eigvals(_siso_jacobian(mdl, 0.5)).real) > 0  # the other sign destabilises


def test_siso_psi_damping_breaks_the_adaptive_over_frozen_ordering_so_it_is_not_shipped():
    """slosh_siso_sin with a = -0.5 (60 s): settled psi falls from 0.071 to < 0.01 rad, but the
    theta error rises above 1e-3 and the adaptive/frozen ratio above the 0.10 the shipped
    scenario must meet (tests/test_slosh_control.py)."""
    def damp(d):
        d["controller"]["params"]["channels"][0]["slosh_damping"] = {"signal": "psi", "gain": -0.5}

    m, res, _, scn = _run("slosh_siso_sin", damp, "siso:damped")
    mf, *_ = _run("slosh_siso_sin_frozen", damp, "siso_frozen:damped")
    k = res.t >= scn.settle_time
    assert _rms(_psi(res)[k]) < 0.01
    assert m["rms_e_settled"][0] > 1e-3 and m["rms_e_settled"][0] > 0.10 * mf["rms_e_settled"][0]


def test_tilt_floor_of_the_reference_is_above_the_psi_goal():
    """docs 4.7 (the attitude-hold reference, theta_d = 0): over the settled window (v_x = a_x t,
    130-260 m/s) the tilt -a_z/a_x with theta held has rms 9.6e-3 rad; cancelling it needs an attitude excursion theta_dot = v_z_d'/v_x of rms
    1.06e-3 rad; with theta rms <= 2.8e-4 (2x the pre-damping error) the best in-phase excursion
    leaves a tilt rms >= 7.3e-3 rad, above the 1e-3 goal."""
    mdl = make_model("slosh_gimbal", p=1.25, v_x0=0.0)
    ref = load_scenario("slosh_gimbal_track").build_reference()
    t = np.linspace(30.0, 60.0, 30001)
    vzd_dot = np.array([ref.evaluate(tk)[0][1] for tk in t[::100]])
    np.testing.assert_allclose(vzd_dot, 0.06 * np.cos(0.2 * t[::100]), atol=1e-12)
    v_x = np.array([mdl.v_x(tk, np.zeros(mdl.n_states)) for tk in t])
    acc = 0.06 * np.cos(0.2 * t)
    assert _rms(acc / mdl.a_x) == pytest.approx(9.6e-3, rel=0.01)
    theta = np.cumsum(acc / v_x) * (t[1] - t[0])
    assert _rms(theta - theta.mean()) == pytest.approx(1.06e-3, rel=0.01)
    beta = 2.8e-4 * math.sqrt(2)   # theta = beta sin(0.2 t): theta_dot v_x in phase with v_z_d'
    floor = _rms((acc - 0.2 * beta * np.cos(0.2 * t) * v_x) / mdl.a_x)
    assert floor == pytest.approx(7.3e-3, rel=0.01) and floor > 1e-3


# ----------------------------------------------------------------------------- adaptive vs frozen
DEAD_ZONE = ["slosh_gimbal_track", "slosh_multimass_robust", "slosh_multimass_heavy_robust"]


@pytest.mark.parametrize("name", DEAD_ZONE)
def test_adaptive_is_no_worse_than_its_frozen_twin_settled_and_over_the_whole_run(name):
    """On the shipped (tilt-free) reference: settled psi (t >= 30 s) <= 1e-3 rad, v_z <= 4.6e-4 m/s,
    theta <= 2.8e-4 rad, and the adaptive run's settled rms of psi, v_z and theta, and its whole-run
    rms of v_z and theta, are each no larger than its frozen twin's (docs 4.9)."""
    m, res, _, scn = _run(name)
    mf, resf, _, _ = _run(name + "_frozen")
    k, kf = res.t >= scn.settle_time, resf.t >= scn.settle_time
    psi, psi_f = _rms(_psi(res)[k]), _rms(_psi(resf)[kf])
    assert psi <= 1e-3 and m["rms_e_settled"][0] <= 4.6e-4 and m["rms_e_settled"][1] <= 2.8e-4
    assert psi <= psi_f, (psi, psi_f)
    for i in (0, 1):
        assert m["rms_e_settled"][i] <= mf["rms_e_settled"][i], (m["outputs"][i], m["rms_e_settled"], mf["rms_e_settled"])
        assert m["rms_e"][i] <= mf["rms_e"][i], (m["outputs"][i], m["rms_e"], mf["rms_e"])


def _spec(d: dict, ch: int, key: str, j: int = 0) -> dict:
    c = d["controller"]["params"]["channels"][ch]
    return c["f_hat"] if key == "f_hat" else c["g_hat"][j]


def test_v_z_laws_carry_the_dead_zone_and_theta_laws_none():
    """The shipped d0 = 1e-4 m/s sits on every v_z estimate (f_hat and both g_hat) and on no theta
    estimate; the twins share it (tests/test_scenarios.py checks the twins field by field)."""
    for name in DEAD_ZONE:
        d = _raw(name)
        assert all(_spec(d, 0, k, j).get("d0") == 1e-4 for k, j in (("f_hat", 0), ("g_hat", 0), ("g_hat", 1)))
        assert all(_spec(d, 1, k, j).get("d0", 0.0) == 0.0 for k, j in (("f_hat", 0), ("g_hat", 0), ("g_hat", 1)))


def _estimates_at(name: str, times: tuple[float, ...], mutate=None):
    """The bank's coefficients (per member) just before the samples at ``times`` and the channels'
    s over the run."""
    scn, plant, ctl = _built(name, mutate)
    snaps: dict[float, list[np.ndarray]] = {}
    s_log: list[list[float]] = []
    compute = ctl.compute

    def spy(t, dt, x, r):
        for tk in times:
            if abs(t - tk) < 0.5 * dt:
                snaps[tk] = [ctl.bank.theta(j) for j in range(ctl.bank.size)]
        u = compute(t, dt, x, r)
        s_log.append(list(ctl.sliding))
        return u

    ctl.compute = spy
    res = simulate(plant, ctl, scn.build_reference(), duration=scn.duration, dt=scn.dt, x0=scn.x0(plant),
                   substeps=scn.substeps)
    return ctl, snaps, np.array(s_log), res, scn


def test_dead_zone_holds_the_v_z_estimates_after_the_transient_and_theta_keeps_learning():
    """slosh_gimbal_track: d0 = 1e-4 m/s is above every settled |s_vz| (measured max 7.1e-5) and
    1/870 of the initial one (0.087), so the v_z laws run in the transient and are off over the
    whole settled window: the v_z estimates at 30 s and 60 s are equal bit for bit, while the theta
    f_hat (no dead zone: its law is the only integral action theta's s has) still moves."""
    ctl, snaps, s, res, scn = _estimates_at("slosh_gimbal_track", (30.0, 59.99))
    k = res.t >= scn.settle_time
    assert np.max(np.abs(s[k, 0])) < 1e-4 < 0.01 * np.max(np.abs(s[:, 0]))
    m_vz = [ctl._fm[0], *ctl._gm[0]]
    for j in range(ctl.bank.size):
        same = np.array_equal(snaps[30.0][j], snaps[59.99][j])
        assert same == (j in m_vz), (j, snaps[30.0][j] - snaps[59.99][j])


def test_a_dead_zone_wider_than_every_s_makes_the_run_its_frozen_twin_bit_for_bit():
    """The dead zone stops the whole law (leakage included) and reads the channel's s (not s v):
    with d0 above max |s| on every estimate, nothing adapts and the run equals the frozen twin's
    (the adaptive bounds removed from both: they have no dead zone)."""
    def wide(d):
        for c in d["controller"]["params"]["channels"]:
            c.pop("bound")
            for spec in [c["f_hat"], *c["g_hat"]]:
                spec["d0"] = 10.0
        d["timing"]["duration"], d["settle_time"] = 10.0, 5.0

    _, _, _, a, _ = _estimates_at("slosh_gimbal_track", (), wide)
    _, _, _, f, _ = _estimates_at("slosh_gimbal_track_frozen", (), wide)
    np.testing.assert_array_equal(a.x, f.x)
    np.testing.assert_array_equal(a.u, f.u)


@pytest.mark.parametrize("mutate,field", [
    (lambda d: _spec(d, 0, "f_hat").__setitem__("d0", -1e-4), "controller.params.channels[0].f_hat.d0"),
    (lambda d: _spec(d, 0, "g_hat", 1).__setitem__("d0", "wide"), "controller.params.channels[0].g_hat[1].d0"),
    (lambda d: _spec(d, 1, "f_hat").__setitem__("deadzone", "soft"), "controller.params.channels[1].f_hat.deadzone"),
    (lambda d: _spec(d, 1, "g_hat").__setitem__("nu", -0.1), "controller.params.channels[1].g_hat[0].nu"),
])
def test_malformed_dead_zone_fields_fail_naming_the_field(mutate, field):
    with pytest.raises(ScenarioError) as ei:
        _build(mutate)
    assert ei.value.field == field, str(ei.value)
