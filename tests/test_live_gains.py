"""Live gains: tunable controller gains changed between updates, in the numerics and over ROS.

Numerics (no ROS): each controller type lists its tunable gains (``tunables()``) and changes one
with ``set_tunable`` from the next update on; ``gamma = 0`` freezes estimates bit for bit; a bad
value raises ``ValueError`` naming the gain and changes nothing; setting a gain to its current
value leaves a run bit-identical.

Over ROS (rclpy / Fast DDS, real processes): the stack in lockstep, and a separate rclpy client
that calls ``/controller/set_parameters`` as ``ros2 param set`` does, synchronised on ``/clock``
and on service responses. The recording then shows each accepted change in the controller's
status on ``/diagnostics``, stamped with the sample it applies from, and the recorded commands are
reproduced exactly offline by applying the same changes at those samples (and depart from an
unchanged replay).
"""
from __future__ import annotations

import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "helpers"))

from procs import NodeProcess  # noqa: E402

from spline_controller.adaptation import AdaptiveSpline  # noqa: E402
from spline_controller.bspline import TensorBSplineBasis, UniformBSplineBasis  # noqa: E402
from spline_controller.controllers.slosh import SplineBank  # noqa: E402
from spline_plant.description import describe
from spline_stack.scenario import load_scenario  # noqa: E402

SCN = "intro_spline_adaptive"
_rng = random.Random(os.getpid() ^ time.time_ns())


# ============================================================================ numerics
def _closed_loop(name: str, n: int, changes: dict[int, dict[str, float]] | None = None, probe=None):
    """``n`` samples of the scenario's loop, in process (the ``simulate`` recursion); before the
    update of sample ``k`` the gains ``changes[k]`` are set. Returns (commands, states, probes, ctl)."""
    scn = load_scenario(name)
    plant = scn.build_plant()
    ctl = scn.build_controller(describe(plant))
    ref = scn.build_reference()
    ctl.reset()
    x = np.asarray(scn.x0(plant), float)
    U, X, probes = [], [], []
    for k in range(n):
        t = k * scn.dt
        for gname, v in (changes or {}).get(k, {}).items():
            ctl.set_tunable(gname, v, dt=scn.dt)
        u = ctl.update(t, scn.dt, x, ref.evaluate(t))
        U.append(u.copy())
        X.append(x.copy())
        if probe is not None:
            probes.append(probe(ctl))
        x = plant.step(t, x, u, scn.dt / scn.substeps, scn.substeps)
    return np.array(U), np.array(X), probes, ctl


def _slosh_thetas(ctl) -> np.ndarray:
    parts = [ctl.bank.theta(j) for j in range(ctl.bank.size)]
    parts.append(np.array([b.value for b in ctl.bounds if b is not None]))
    return np.concatenate(parts)


def _jet_thetas(ctl) -> np.ndarray:
    c = ctl.compensators[0]
    return np.concatenate([c.n_hat.theta, c.ni_hat.theta])


@pytest.mark.parametrize("name, expected", [
    ("intro_spline_adaptive", {"lam", "f_hat.gamma"}),
    ("intro_spline_adaptive_frozen", {"lam"}),
    ("adaptive_fg", {"lam", "f_hat.gamma", "g_hat.gamma"}),
    ("slosh_siso_sin", {"theta.k", "theta.lam", "theta.c_int", "theta.f_hat.gamma", "theta.f_hat.sigma",
                        "theta.g_hat_0.gamma", "theta.g_hat_0.sigma"}),
    ("slosh_gimbal_track_frozen", {"v_z.k", "v_z.c_int", "theta.k", "theta.lam", "theta.c_int"}),
    ("slosh_siso_seed_sin", {"lam_1", "lam_2", "lam_3", "lam_4", "kappa", "f2.gamma", "f3.gamma", "g2.gamma",
                             "g3.gamma"}),
    ("aircraft_nl_one_comp", {"epsilon", "rho", "delta_e.gamma_N", "delta_e.gamma_s"}),
    ("aircraft_nl_one_comp_no_veta", {"delta_e.gamma_N", "delta_e.gamma_s"}),
    ("aircraft_nominal", set()),
])
def test_each_controller_type_lists_its_live_gains_with_the_scenario_values(name, expected):
    scn = load_scenario(name)
    ctl = scn.build_controller()
    gains = ctl.tunables()
    assert set(gains) == expected
    desc = ctl.tunable_descriptions()
    assert set(desc) == expected and all(desc.values())
    for g, v in gains.items():  # names usable as ROS parameter and diagnostics names
        assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]*", g) and math.isfinite(v)
    params = scn.controller.params
    if name.startswith("intro"):
        assert gains["lam"] == params["lam"]
        if "f_hat.gamma" in gains:
            assert gains["f_hat.gamma"] == params["f_hat"]["gamma"]
    if name == "aircraft_nl_one_comp":
        assert gains["rho"] == params["rho"] and gains["delta_e.gamma_N"] == params["spline"]["gamma_N"]


@pytest.mark.parametrize("name, n", [("intro_spline_adaptive", 400), ("adaptive_fg", 400), ("slosh_gimbal_track", 150),
                                     ("slosh_siso_seed_sin", 150), ("aircraft_nl_one_comp", 150)])
def test_setting_every_gain_to_its_current_value_keeps_the_run_bit_identical(name, n):
    U0, _, _, ctl = _closed_loop(name, n)
    same = {g: v for g, v in ctl.tunables().items()}
    U1, _, _, _ = _closed_loop(name, n, {0: same, n // 2: same})
    np.testing.assert_array_equal(U1, U0)


@pytest.mark.parametrize("name, gains, probe, k0, departs", [
    ("intro_spline_adaptive", ["f_hat.gamma"], lambda c: c.f_hat.theta, 60, True),
    ("adaptive_fg", ["f_hat.gamma", "g_hat.gamma"], lambda c: np.concatenate([c.f_hat.theta, c.g_hat.theta]), 60,
     True),
    # sigma-modified members and adaptive bounds: gamma = 0 stops the leakage too
    ("slosh_gimbal_track", None, _slosh_thetas, 60, True),
    # the jet's laws start ~0.45 s into this run; the drive is then still at v_max, so the
    # command itself does not show the estimates in this window
    ("aircraft_nl_one_comp", ["delta_e.gamma_N", "delta_e.gamma_s"], _jet_thetas, 520, False),
])
def test_gamma_zero_freezes_the_estimates_from_the_next_update(name, gains, probe, k0, departs):
    n = k0 + 60
    scn = load_scenario(name)
    ctl = scn.build_controller()
    gains = gains or [g for g in ctl.tunables() if g.endswith(".gamma")]
    U0, _, P0, _ = _closed_loop(name, n, probe=probe)
    U, _, P, ctl = _closed_loop(name, n, {k0: {g: 0.0 for g in gains}}, probe=probe)
    assert all(ctl.tunables()[g] == 0.0 for g in gains)
    np.testing.assert_array_equal(U[:k0], U0[:k0])  # nothing changes before the change
    assert not np.array_equal(P[k0 - 1], P[k0 - 2])  # the estimates were moving ...
    for k in range(k0, n):                            # ... and stand still from sample k0 on
        np.testing.assert_array_equal(P[k], P[k0 - 1])
    assert not np.array_equal(P0[n - 1], P0[k0 - 1])  # (the unchanged run kept learning)
    assert departs == (not np.array_equal(U[k0 + 1:], U0[k0 + 1:]))


def test_lam_change_applies_exactly_at_the_next_update_of_the_scalar_law():
    k0, n = 200, 230
    U0, X0, _, _ = _closed_loop(SCN, n)
    U, X, logs, _ = _closed_loop(SCN, n, {k0: {"lam": 4.0}}, probe=lambda c: (c.log(), c.lam))
    np.testing.assert_array_equal(U[:k0], U0[:k0])
    np.testing.assert_array_equal(X[: k0 + 1], X0[: k0 + 1])
    # u_k = (-lam e - f_hat + yd_dot) / g_hat with the new lam at sample k0 (same x_k0 and f_hat)
    scn = load_scenario(SCN)
    r = scn.build_reference().evaluate(k0 * scn.dt)
    e = float(X[k0, 0] - r[0, 0])
    fh, gh = logs[k0][0]["f_hat"], logs[k0][0]["g_hat"]
    assert logs[k0][1] == 4.0 and logs[k0 - 1][1] == 1.0
    assert U[k0, 0] == pytest.approx((-4.0 * e - fh + r[0, 1]) / gh, rel=1e-12, abs=1e-12)
    assert abs(U[k0, 0] - U0[k0, 0]) > 1e-6


@pytest.mark.parametrize("value, why", [(-1.0, ">= 0"), (math.nan, "finite"), (math.inf, "finite"),
                                        (True, "expected a number"), ("10", "expected a number"),
                                        (None, "expected a number")])
def test_a_bad_gain_value_raises_naming_the_gain_and_changes_nothing(value, why):
    scn = load_scenario("adaptive_fg")
    ctl = scn.build_controller()
    before = ctl.tunables()
    with pytest.raises(ValueError, match=rf"^f_hat\.gamma: .*{re.escape(why)}"):
        ctl.set_tunable("f_hat.gamma", value)
    assert ctl.tunables() == before
    with pytest.raises(ValueError, match=r"^lam: must be > 0"):
        ctl.set_tunable("lam", 0.0)
    with pytest.raises(ValueError, match=r"^theta0: not a tunable gain .*'f_hat.gamma'"):
        ctl.set_tunable("theta0", 1.0)
    assert ctl.tunables() == before
    assert ctl.set_tunable("lam", 3) == 3.0 and ctl.tunables()["lam"] == 3.0  # an int is a number


def test_an_unstable_leakage_step_is_refused_for_the_control_period():
    scn = load_scenario("slosh_gimbal_track")  # dt = 0.01, v_z.f_hat: gamma 100, sigma 0.001
    ctl = scn.build_controller()
    before = ctl.tunables()
    with pytest.raises(ValueError, match=r"^v_z\.f_hat\.sigma: dt \* gamma \* sigma = 1 >= 1"):
        ctl.set_tunable("v_z.f_hat.sigma", 1.0, dt=scn.dt)
    with pytest.raises(ValueError, match=r"^v_z\.f_hat\.gamma: dt \* gamma \* sigma"):
        ctl.set_tunable("v_z.f_hat.gamma", 1e5, dt=scn.dt)
    with pytest.raises(ValueError, match=r"^v_z\.bound\.sigma: dt \* gamma \* sigma"):
        ctl.set_tunable("v_z.bound.sigma", 100.0, dt=scn.dt)
    assert ctl.tunables() == before
    ctl.set_tunable("v_z.f_hat.sigma", 0.5, dt=scn.dt)
    assert ctl.bank.member(ctl._fm[0]).sigma == 0.5 == ctl.tunables()["v_z.f_hat.sigma"]


@pytest.mark.parametrize("dims", [1, 2])
def test_switching_sigma_on_keeps_the_estimate_and_then_runs_the_sigma_law(dims):
    rng = np.random.default_rng(3)
    axes = [UniformBSplineBasis(-1.0, 1.0, 5, 4) for _ in range(dims)]
    basis = axes[0] if dims == 1 else TensorBSplineBasis(axes)
    live = AdaptiveSpline(basis, 0.2, 3.0, lower=-1.0, upper=1.0)  # sigma = 0
    xs = rng.uniform(-1, 1, (80, dims))
    sig = rng.normal(0.0, 1.0, 80)
    for x, s in zip(xs[:40], sig[:40]):
        live(x)
        live.adapt_sigma(0.01, s)
    theta = live.theta
    live.set_sigma(0.5)
    np.testing.assert_array_equal(live.theta, theta)
    # the same law from here as a spline built with this estimate, sigma and anchor theta0 = 0.2
    ref = AdaptiveSpline(basis, theta, 3.0, lower=-1.0, upper=1.0, sigma=0.5, anchor=0.2)
    for x, s in zip(xs[40:], sig[40:]):
        assert live(x) == pytest.approx(ref(x), abs=1e-12)
        live.adapt_sigma(0.01, s)
        ref.adapt_sigma(0.01, s)
    np.testing.assert_allclose(live.theta, ref.theta, atol=1e-12)
    live.set_sigma(0.0)  # and back: the plain gradient law, estimate kept
    theta = live.theta
    np.testing.assert_allclose(live.theta, theta, atol=0)
    grad = AdaptiveSpline(basis, theta, 3.0, lower=-1.0, upper=1.0)
    for x, s in zip(xs[:20], sig[:20]):
        live(x), grad(x)
        live.adapt_sigma(0.01, s)
        grad.adapt_gradient(0.01, s)
    np.testing.assert_allclose(live.theta, grad.theta, atol=1e-12)


def test_bank_gain_changes_match_the_adaptive_spline_laws():
    rng = np.random.default_rng(5)
    basis = UniformBSplineBasis(-1.0, 1.0, 4, 4)
    a = AdaptiveSpline(basis, 0.1, 2.0, lower=-1.0, upper=1.0, sigma=0.2)
    ref = AdaptiveSpline(basis, 0.1, 2.0, lower=-1.0, upper=1.0, sigma=0.2)
    bank = SplineBank([(a, (0,))])
    for k in range(60):
        if k == 20:
            bank.set_gamma(0, 0.0)
            ref.set_gamma(0.0)
            frozen = bank.theta(0)
        if k == 40:
            bank.set_gamma(0, 5.0)
            bank.set_sigma(0, 0.05)
            ref.set_gamma(5.0)
            ref.set_sigma(0.05)
        z = [float(rng.uniform(-1, 1))]
        s = float(rng.normal())
        assert bank.evaluate(z)[0] == pytest.approx(ref(z), abs=1e-12)
        bank.adapt(0.01, [s])
        ref.adapt_sigma(0.01, s)
        if 20 <= k < 40:
            np.testing.assert_array_equal(bank.theta(0), frozen)
        np.testing.assert_allclose(bank.theta(0), ref.theta, atol=1e-12)
    assert bank.gamma(0) == 5.0 and bank.sigma(0) == 0.05 and bank.member(0).sigma == 0.05


# ============================================================================ over ROS
def ros_env(backend: str = "rclpy", domain: int | None = None) -> dict[str, str]:
    """Every process's environment: own domain in [150, 229], localhost-only discovery."""
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    env.update(SPLINE_STACK_BACKEND=backend, SPLINE_STACK_DDS="loopback", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(domain if domain is not None else _rng.randint(150, 229)), PYTHONUNBUFFERED="1")
    return env


def controller_diagnostics(bag: Path) -> list[tuple[float, dict[str, float]]]:
    """``(t, {name: value})`` of every recorded status of the controller node, in order (``t``:
    the sample time the status is stamped with)."""
    from spline_msgs_py import topics
    from spline_msgs_py.bag import read_messages
    from spline_msgs_py.diagnostics import decode_statuses
    from spline_msgs_py.msg import deserialize

    out = []
    for m in read_messages(bag, [topics.DIAGNOSTICS_TOPIC.name]):
        for st in decode_statuses(deserialize(m.data, m.type_name)):
            if st.name == "controller":
                out.append((st.stamp_ns * 1e-9, st.values))
    return out


def recorded_samples(bag: Path):
    """Scenario and ``{t: x}``, ``{t: r}``, ``{t: u}`` of a recording (first message per sample)."""
    from spline_msgs_py.bag import read_messages
    from spline_msgs_py.convert import decode
    from spline_msgs_py.msg import deserialize
    from spline_msgs_py.node import layouts_for
    from spline_stack.replay import scenario_from_bag

    scn = scenario_from_bag(bag)
    plant = scn.build_plant()
    order = scn.build_reference().order
    lay = layouts_for(plant, order)
    got: dict[str, dict[float, np.ndarray]] = {"/plant/state": {}, "/reference": {}, "/controller/command": {}}
    layouts = {"/plant/state": lay.state, "/reference": lay.reference, "/controller/command": lay.command}
    for m in read_messages(bag, list(got)):
        t, v = decode(deserialize(m.data, m.type_name), layouts[m.topic])
        got[m.topic].setdefault(t, v)
    x = {t: v[: plant.n_states] for t, v in got["/plant/state"].items()}
    r = {t: v.reshape(plant.n_outputs, order + 1) for t, v in got["/reference"].items()}
    return scn, plant, x, r, got["/controller/command"]


def replay(scn, plant, x, r, u, changes: dict[int, dict[str, float]]):
    """Per recorded command (sample order): |u_replay - u_recorded| and f_hat's estimate."""
    ctl = scn.build_controller(describe(plant))
    ctl.reset()
    diff, theta = [], []
    for t in sorted(u):
        k = round(t / scn.dt)
        for g, v in changes.get(k, {}).items():
            ctl.set_tunable(g, v, dt=scn.dt)
        diff.append(float(np.max(np.abs(ctl.update(t, scn.dt, x[t], r[t]) - u[t]))))
        theta.append(ctl.f_hat.theta)
    return np.array(diff), np.array(theta)


def test_gains_set_over_ros_are_validated_recorded_and_apply_from_the_next_sample(tmp_path):
    env = ros_env("rclpy")
    bag = tmp_path / "live"
    nan = float("nan")
    plan = [
        {"after_t": 0.2},
        {"set": {"gain.f_hat.gamma": 0.0}},        # accepted: freezes f_hat
        {"set": {"gain.f_hat.gamma": -1.0}},       # rejected: out of range
        {"set": {"gain.f_hat.gamma": nan}},        # rejected: not finite
        {"set": {"gain.f_hat.gamma": "fast"}},     # rejected: wrong type
        {"set": {"gain.lam": 0.0}},                # rejected: lam > 0
        {"set": {"scenario": "adaptive_fg"}},      # refused: read-only
        {"get": ["gain.f_hat.gamma", "gain.lam", "scenario"]},
        {"confirm": {"gain.f_hat.gamma": 0.0}},    # seen in /diagnostics
        {"after_confirmed": 0.2},
        {"set": {"gain.lam": 3.0}},                # accepted
        {"confirm": {"gain.lam": 3.0, "gain.f_hat.gamma": 0.0}},
        {"after_confirmed": 0.2},
    ]
    out, err = open(tmp_path / "launch.out", "w+"), open(tmp_path / "launch.err", "w+")  # noqa: SIM115
    client = NodeProcess("gains_client.py", "/controller", json.dumps(plan), env=env)
    launcher = subprocess.Popen([sys.executable, "-m", "spline_stack.cli", "launch", SCN, "--mode", "lockstep",
                                 "--duration", "600", "--bag", str(bag)], stdout=out, stderr=err, text=True, env=env)
    try:
        try:
            client.expect('{"ready"', timeout=120)
            events = []
            while True:
                ev = json.loads(client.expect("{", timeout=90))
                events.append(ev)
                assert "error" not in ev, ev
                if ev.get("done"):
                    break
        except AssertionError:
            err.seek(0)
            raise AssertionError(f"client events {client.seen[-8:]}; launcher: {err.read()[-3000:]}") from None
    finally:
        if launcher.poll() is None:
            launcher.send_signal(signal.SIGINT)
        assert launcher.wait(90) == 0
        client.kill()
    out.seek(0)
    assert json.loads(out.read())["returncodes"] == {"recorder": 0, "reference": 0, "controller": 0, "plant": 0}
    sets = [e for e in events if "set" in e]
    res = {json.dumps(e["set"]): e["results"] for e in sets}
    assert res['{"gain.f_hat.gamma": 0.0}'] == [[True, ""]]
    ok, why = res['{"gain.f_hat.gamma": -1.0}'][0]
    assert not ok and "gain.f_hat.gamma" in why and ">= 0" in why
    ok, why = res['{"gain.f_hat.gamma": NaN}'][0]
    assert not ok and "gain.f_hat.gamma" in why and "finite" in why
    ok, why = res['{"gain.f_hat.gamma": "fast"}'][0]
    assert not ok and why  # rclpy's static typing: a string for a double
    ok, why = res['{"gain.lam": 0.0}'][0]
    assert not ok and "gain.lam" in why and "> 0" in why
    ok, why = res['{"scenario": "adaptive_fg"}'][0]
    assert not ok and "read-only" in why
    assert res['{"gain.lam": 3.0}'] == [[True, ""]]
    got = next(e["get"] for e in events if "get" in e)
    assert got["gain.f_hat.gamma"] == 0.0 and got["gain.lam"] == 1.0  # the rejected values left them
    assert got["scenario"].endswith(f"{SCN}.yaml")

    # -- the recording: the controller's diagnostics carry the gains; the first status with a new
    # value is published at the change, stamped with the sample from which the value applies
    dt = load_scenario(SCN).dt
    diags = controller_diagnostics(bag)
    assert diags and diags[0][1]["gain.f_hat.gamma"] == 50.0 and diags[0][1]["gain.lam"] == 1.0
    i1 = next(i for i, (_, d) in enumerate(diags) if d["gain.f_hat.gamma"] == 0.0)
    i2 = next(i for i, (_, d) in enumerate(diags) if d["gain.lam"] == 3.0)
    k1, k2 = round(diags[i1][0] / dt), round(diags[i2][0] / dt)
    assert diags[i1][1]["gain_changes"] == 1 and diags[i2][1]["gain_changes"] == 2
    assert all(d["gain.f_hat.gamma"] == 50.0 for _, d in diags[:i1])
    assert all(d["gain.f_hat.gamma"] == 0.0 and d["gain.lam"] == 3.0 for _, d in diags[i2:])
    # what the client saw live is what was recorded; each change came after the client's clock event
    assert [e["t"] for e in events if "confirmed" in e] == [diags[i1][0], diags[i2][0]]
    assert 0.2 <= k1 * dt and k1 + 200 <= k2
    # the node logged each accepted change once, naming that sample, and nothing for the rest
    log = (tmp_path / ".live.logs" / "controller.log").read_text()
    assert log.count("gain.f_hat.gamma: ") == 1 and f"gain.f_hat.gamma: 50.0 -> 0.0 from sample {k1} " in log
    assert log.count("gain.lam: ") == 1 and f"gain.lam: 1.0 -> 3.0 from sample {k2} " in log

    # -- behaviour: replaying the recorded inputs with the same changes at k1, k2 reproduces every
    # recorded command exactly; f_hat is frozen from k1; an unchanged replay departs at k1
    scn, plant, x, r, u = recorded_samples(bag)
    ts = sorted(u)
    assert ts == [k * dt for k in range(len(ts))] and len(ts) > k2 + 100
    diff, theta = replay(scn, plant, x, r, u, {k1: {"f_hat.gamma": 0.0}, k2: {"lam": 3.0}})
    assert diff.max() == 0.0
    assert not np.array_equal(theta[k1 - 1], theta[k1 - 2])
    assert np.all(theta[k1:] == theta[k1 - 1])
    plain, theta0 = replay(scn, plant, x, r, u, {})
    assert plain[:k1].max() == 0.0 and plain[k1:].max() > 1e-9
    assert not np.array_equal(theta0[-1], theta0[k1 - 1])
    late, _ = replay(scn, plant, x, r, u, {k1 + 1: {"f_hat.gamma": 0.0}, k2: {"lam": 3.0}})
    assert late.max() > 0.0  # not one sample late either


@pytest.mark.parametrize("backend, param, value, why", [
    ("rclpy", "gain.f_hat.gamma", "-1.0", "must be >= 0"),
    ("rclpy", "gain.lam", "fast", "expected"),
    ("cyclone", "gain.f_hat.gamma", ".nan", "must be finite"),
])
def test_a_bad_gain_at_startup_fails_naming_the_parameter(backend, param, value, why):
    env = ros_env(backend)  # one domain for both processes
    with NodeProcess("plant_description.py", SCN, env=env) as source:
        source.expect("READY", timeout=60)
        r = subprocess.run([sys.executable, "-m", "spline_controller.nodes.controller_node", "--ros-args",
                            "-p", f"scenario:={SCN}", "-p", f"{param}:={value}"],
                           capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2, r.stderr[-2000:]
    line = r.stderr.strip().splitlines()[-1]
    assert f"'{param}'" in line and why in line, r.stderr[-2000:]


@pytest.mark.parametrize("backend", ["rclpy", "cyclone"])
def test_controller_node_vets_and_applies_gains_in_process_on_both_backends(backend):
    r = subprocess.run([sys.executable, str(Path(__file__).parent / "helpers" / "gains_inprocess.py"), SCN],
                       capture_output=True, text=True, env=ros_env(backend), timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads(next(ln for ln in r.stdout.splitlines() if ln.startswith("RESULT "))[len("RESULT "):])
    assert res["backend"] == backend
    assert res["start"] == {"lam": 1.0, "f_hat.gamma": 50.0}
    out = res["results"]
    assert out["valid"] == [True, ""] and out["lam"] == [True, ""]
    for key, text in (("negative", ">= 0"), ("nan", "finite"), ("zero_lam", "> 0"), ("atomic", "gain.lam")):
        assert out[key][0] is False and text in out[key][1], (key, out[key])
    assert out["string"][0] is False and out["read_only"][0] is False and "read-only" in out["read_only"][1]
    assert res["params"]["gain.f_hat.gamma"] == 0.0 and res["params"]["gain.lam"] == 2.5  # atomic: both kept
    assert res["tunables"] == {"lam": 2.5, "f_hat.gamma": 0.0}
    c = res["counters"]
    assert c["gain.lam"] == 2.5 and c["gain.f_hat.gamma"] == 0.0 and c["gain_changes"] == 2
    assert res["params"]["scenario"] == SCN
    # the accepted changes, and only those, were logged once each
    assert r.stderr.count("gain.f_hat.gamma: 50.0 -> 0.0") == 1 and r.stderr.count("gain.lam: 1.0 -> 2.5") == 1
    assert r.stderr.count("gain.") == 2
