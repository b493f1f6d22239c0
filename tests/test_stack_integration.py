"""The node stack as real processes on loopback DDS: lockstep equals in-process, rates, recording
completeness, replay, bad-input rejection, controller death and return, SIGINT and kill -9.

Every test runs once per backend (real rclpy with Fast DDS, and the Cyclone DDS adapter): the
``backend`` fixture sets ``SPLINE_STACK_BACKEND`` for every process the test starts. Mixed
stacks (the plant on one backend, controller and reference on the other) are in
``test_mixed_backends.py``. Every test runs on its own ROS_DOMAIN_ID so concurrent runs do not
see each other, and synchronises on events (READY lines, observed messages, process exits),
not on sleeps.
"""
from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from spline_msgs_py.bag import read_messages, recover, summary
from spline_msgs_py.diagnostics import ERROR, OK, WARN, decode_statuses
from spline_msgs_py.msg import deserialize
from spline_stack.launch import NodeProcess, launch
from spline_stack.replay import replay_controller
from spline_stack.scenario import load_scenario
from spline_stack.simulate import run_scenario

HELPERS = Path(__file__).parent / "helpers"
SCN = "intro_spline_adaptive"
_domain = iter(list(range(150 + os.getpid() % 50, 232)) * 4)


@pytest.fixture(autouse=True, params=["rclpy", "cyclone"])
def backend(request, monkeypatch):
    """Every process of the test on one backend, on a domain of its own, loopback only."""
    monkeypatch.setenv("SPLINE_STACK_BACKEND", request.param)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(next(_domain)))
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    monkeypatch.setenv("SPLINE_STACK_DDS", "loopback")
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    return request.param


class Proc:
    """A helper process whose stdout JSON lines are queued."""

    def __init__(self, args: list[str]):
        self.p = subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True, env=dict(os.environ))
        self.q: queue.Queue = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.p.stdout:
            try:
                self.q.put(json.loads(line))
            except json.JSONDecodeError:
                pass

    def wait_for(self, pred, timeout=60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                ev = self.q.get(timeout=0.2)
            except queue.Empty:
                if self.p.poll() is not None:
                    raise AssertionError(f"helper exited: {self.p.stderr.read()[-2000:]}")
                continue
            if pred(ev):
                return ev
        raise AssertionError("event not seen in time")

    def stop(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(10)
            except subprocess.TimeoutExpired:
                self.p.kill()


def observer(*topics: str) -> Proc:
    p = Proc([str(HELPERS / "stack_observer.py"), *topics])
    p.wait_for(lambda e: e.get("ready"))
    return p


def states(bag: Path) -> np.ndarray:
    """The plant's own state messages (its layout label, its length, finite): injected ones are
    recorded too, and filtered out here. A repeat of an earlier sample (the plant repeats x_0 until
    u_0 arrives, a state retransmit) is left out once it is checked to be an exact copy."""
    rows, label, first = [], None, {}
    for m in read_messages(bag, ["/plant/state"]):
        msg = deserialize(m.data, m.type_name)
        if not msg.layout.dim:
            continue
        lab = msg.layout.dim[0].label
        if label is None and lab.startswith("t[s],x."):
            label = lab
        data = list(msg.data)
        if lab == label and len(data) == len(lab.split(",")) and np.all(np.isfinite(data)):
            if data[0] in first:
                assert first[data[0]] == data, f"two different states for t = {data[0]}"
                continue
            first[data[0]] = data
            rows.append(data)
    return np.array(rows)


def in_bag_counts(bag: Path) -> dict[str, int]:
    return {k: v.message_count for k, v in summary(bag).topics.items()}


def test_lockstep_networked_run_equals_in_process_and_every_message_is_recorded(tmp_path):
    bag = tmp_path / "lock"
    res = launch(SCN, mode="lockstep", duration=1.0, bag=bag)
    assert res["returncodes"] == {"recorder": 0, "reference": 0, "controller": 0, "plant": 0}
    A = states(bag)
    ref = run_scenario(load_scenario(SCN).replace(duration=1.0))
    assert A.shape == (1001, 3)
    np.testing.assert_array_equal(A[:, 0], ref.t)  # exact sample times
    assert np.max(np.abs(A[:, 1] - ref.x[:, 0])) <= 1e-9
    # every published message is recorded: the nodes' own counters against the bag
    counts = in_bag_counts(bag)
    plant = res["plant"]
    assert counts["/plant/state"] == plant["states_published"] == 1001
    assert counts["/clock"] == plant["states_published"]
    diag, levels = {}, {}
    for m in read_messages(bag, ["/diagnostics"]):
        for st in decode_statuses(deserialize(m.data, m.type_name)):
            diag[st.name] = st.values  # the last status of each node: its final counters
            levels.setdefault(st.name, set()).add(st.level)
    assert counts["/controller/command"] == diag["controller"]["commands_published"] == 1001
    assert counts["/reference"] == diag["reference"]["references_published"]
    assert diag["plant"]["steps"] == 1000 and diag["plant"]["states_published"] == 1001
    assert plant["deadline_misses"] == 0 and plant["safe_steps"] == 0
    assert levels == {"plant": {OK}, "controller": {OK}, "reference": {OK}}  # a clean run is OK throughout
    # each node's last status is its final one, sent on the way out (end of run for the plant,
    # SIGINT from the launcher for the others) and received before its writer went
    assert all(d.get("final") == 1 for d in diag.values()), diag
    # controller replay: the regression check reproduces every recorded command exactly
    rep = replay_controller(bag)
    assert rep["compared"] == 1001 and rep["max_abs_diff"] == 0.0


def test_realtime_topic_rate_and_commands_on_time(tmp_path):
    bag = tmp_path / "rt"
    res = launch(SCN, mode="realtime", duration=2.0, rate_hz=200.0, bag=bag)
    plant = res["plant"]
    # (+ the repeats of x_0 while the plant waited for u_0: state retransmits, 0 on a quiet host)
    assert plant["steps"] == 2000 and plant["states_published"] == 2001 + plant["state_retransmits"]
    rx = [(m.log_time_ns, deserialize(m.data, m.type_name).data[0]) for m in read_messages(bag, ["/plant/state"])]
    first = max(i for i, (_, t) in enumerate(rx) if t == 0.0)  # the fixed rate starts after x_0's last copy
    t_log = np.array([lt for lt, _ in rx[first:]]) / 1e9
    assert len(t_log) == 2001
    period = np.diff(t_log)
    # 200 Hz: the median period is 5 ms (loose bound: a loaded 2-core CI machine), and the run
    # takes its nominal 2000 periods' worth of wall time
    assert abs(np.median(period) - 0.005) < 0.0005
    assert abs((t_log[-1] - t_log[0]) - 2000 * 0.005) < 0.5
    # misses are a load figure (bench/loop.py reports them); here only: the loop is not starved
    assert plant["deadline_misses"] <= 0.2 * plant["steps"]


def start_launch(tmp_path: Path, name: str, *args: str) -> tuple[subprocess.Popen, Path]:
    bag = tmp_path / name
    p = subprocess.Popen([sys.executable, "-m", "spline_stack.cli", "launch", SCN, *args, "--bag", str(bag)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    for line in p.stderr:  # event: the launcher reports the plant is running
        if line.startswith("RUNNING"):
            break
    threading.Thread(target=p.stderr.read, daemon=True).start()
    return p, bag


@pytest.mark.parametrize("kind", ["wrong_length", "nonfinite", "bad_label", "no_layout"])
def test_bad_messages_on_every_input_topic_are_rejected_and_counted(tmp_path, kind):
    from spline_msgs_py.node import layouts_for

    scn = load_scenario(SCN)
    lay = layouts_for(scn.build_plant(), 1)
    launcher, bag = start_launch(tmp_path, kind, "--mode", "lockstep", "--duration", "600")
    try:
        _bad_messages_run(launcher, bag, scn, lay, kind)
    finally:
        if launcher.poll() is None:  # a failed check: stop the stack, never leave it running
            launcher.send_signal(signal.SIGINT)
            launcher.wait(60)


def _bad_messages_run(launcher, bag, scn, lay, kind):
    obs = observer("/diagnostics")
    # (topic, layout, subscribers to wait for: the node(s) under attack plus the recorder)
    targets = (("/controller/command", lay.command, 2), ("/plant/state", lay.state, 3), ("/reference", lay.reference, 2))
    injectors = [Proc([str(HELPERS / "injector.py"), topic, kind, "30", "100", layout.label, str(len(layout.names)),
                       str(subs)]) for topic, layout, subs in targets]
    for inj in injectors:
        assert "sent" in inj.wait_for(lambda e: "sent" in e or "error" in e)
    # events: each node's counters show every injected message rejected
    # (a node's keep-last-10 reader may drop a sample when the host stalls it for ~0.1 s; a
    # dropped sample is never accepted either, which the exactness check below confirms)
    need = {"plant": 27, "controller": 54, "reference": 27}
    seen, level = {}, {}

    def enough(e):
        if "diag" in e:
            seen[e["node"]] = e["diag"]
            level[e["node"]] = e["level"]
        return all(seen.get(t, {}).get("rejected_total", 0) >= n for t, n in need.items())

    try:
        obs.wait_for(enough)
    except AssertionError:
        raise AssertionError(f"rejections seen: { {t: d.get('rejected_total') for t, d in seen.items()} }") from None
    plant_steps = seen["plant"]["steps"]
    assert level == {"plant": WARN, "controller": WARN, "reference": WARN}  # >= REJECTED_WARN rejections
    obs.stop()
    for inj in injectors:
        inj.stop()
    launcher.send_signal(signal.SIGINT)
    assert launcher.wait(60) == 0
    reasons = {"wrong_length": "wrong_length", "nonfinite": "non_finite", "bad_label": "label_mismatch",
               "no_layout": "malformed_layout"}
    assert any(reasons[kind] in k for k in seen["plant"]), seen["plant"]
    # the loop kept running during the attack, and it is still exactly the in-process run
    A = states(bag)
    _, first = np.unique(A[:, 0], return_index=True)  # lockstep retransmissions repeat a sample
    A = A[np.sort(first)]
    assert len(A) > plant_steps > 100
    ref = run_scenario(scn.replace(duration=round((len(A) - 1) * scn.dt, 6)))
    diff = np.abs(A[:, 1] - ref.x[:, 0])
    assert np.max(diff) <= 1e-9, (
        f"first sample off the in-process run: t = {A[int(np.argmax(diff > 1e-9)), 0]:.3f} s; plant counters at the "
        f"last status: { {k: v for k, v in seen['plant'].items() if 'safe' in k or 'retr' in k or 'miss' in k} }")


def test_plant_applies_safe_command_when_controller_dies_and_resumes_with_a_new_one(tmp_path):
    # Loop rate 100 Hz (sample time dt = 1 ms): the controller answers x_k once it also holds
    # r(t_k), which the reference node sends on x_{k-1}; when that reference comes after x_{k+1}
    # (a stall of about one period), x_k gets no command and the controller counts it as a
    # dropped state. At 100 Hz a stall has to last ~10 ms for that.
    rate, dt = 100.0, 0.001
    bag = tmp_path / "death"
    events = {}

    def chaos(procs):
        def run():
            plant_proc = next(p for p in procs if p.name == "plant")
            obs = None
            try:
                obs = observer("/diagnostics", "/controller/command:50")
                first = obs.wait_for(lambda e: e.get("topic") == "/controller/command" and e["n"] > 200)
                ctl = next(p for p in procs if p.name == "controller")
                ctl.proc.kill()  # kill -9
                events["killed"] = first["t"]  # the controller answered up to here at least
                # the plant reports the safe command as ERROR (a status stamped after the kill)
                safe = obs.wait_for(lambda e: e.get("node") == "plant" and e["t"] > first["t"]
                                    and e["diag"]["safe_command_active"] == 1 and e["level"] == ERROR)
                new = NodeProcess.start("controller", {
                    "scenario": str(Path(load_scenario(SCN).source).resolve()), "mode": "realtime",
                    "duration": 120.0, "rate_hz": rate}, dict(os.environ), None)
                procs.insert(2, new)
                # event: the new controller took over, the plant left the safe command ...
                back = obs.wait_for(lambda e: e.get("node") == "plant" and e["t"] > safe["t"]
                                    and e["diag"]["safe_command_active"] == 0, timeout=120.0)
                events["resumed"] = (back["t"], back["diag"]["safe_steps"])
                # ... and its commands cover 1.2 s of sample time after that
                obs.wait_for(lambda e: e.get("topic") == "/controller/command" and e["t"] >= back["t"] + 1.2)
                events["covered"] = True
            except BaseException as exc:  # reported by the test's assertion
                events["error"] = repr(exc)
                raise
            finally:
                if obs is not None:
                    obs.stop()
                plant_proc.proc.send_signal(signal.SIGINT)  # ends the run (also when a wait failed)
        threading.Thread(target=run, daemon=True).start()

    res = launch(SCN, mode="realtime", duration=120.0, rate_hz=rate, bag=bag, on_started=chaos)
    assert events.get("killed") and events.get("resumed") and events.get("covered"), events
    plant = res["plant"]
    assert res["returncodes"]["plant"] == 0 and plant["safe_steps"] > 0
    A = states(bag)
    n = len(A) - 1  # x_0 .. x_n, every one recorded, in order
    assert plant["steps"] == n and np.allclose(A[:, 0], np.arange(n + 1) * dt, rtol=0, atol=1e-9)
    t_end = A[-1, 0]
    cmds = np.array([deserialize(m.data, m.type_name).data[0] for m in read_messages(bag, ["/controller/command"])])
    have = set(np.round(cmds, 9))
    # the plant's statuses (stamped with their sample time): ERROR from its first safe step on,
    # and a status at once when it leaves the safe command ("controller back")
    status = sorted(((st.stamp_ns / 1e9, st.values) for m in read_messages(bag, ["/diagnostics"])
                     for st in decode_statuses(deserialize(m.data, m.type_name)) if st.name == "plant"),
                    key=lambda sv: sv[0])
    t_back, safe_back = events["resumed"]  # the plant's first status after the outage
    outage = [(t, v) for t, v in status if events["killed"] < t < t_back and v["safe_command_active"] == 1]
    assert outage, status
    (t_enter, v_enter), (t_last, v_last) = outage[0], outage[-1]
    assert t_back < t_end - 1.2
    # the last second is clean: every state sample t_k in [t_end - 1, t_end) has its own command
    # tagged t_k in the bag, except samples the new controller itself counted as dropped states
    # (nothing lost between the nodes and the recorder). Undisturbed 100 Hz runs on a shared
    # 2-core host drop 0-0.5 % of the samples; more than 5 % would mean the loop did not recover.
    last = A[-1001:-1, 0]
    unanswered = [round(t, 3) for t in last if round(t, 9) not in have]
    ctl_final = [st.values for m in read_messages(bag, ["/diagnostics"])  # bag order: the new one's last
                 for st in decode_statuses(deserialize(m.data, m.type_name)) if st.name == "controller"][-1]
    assert ctl_final.get("final") == 1
    assert len(unanswered) <= min(ctl_final["states_dropped"], 50), (
        f"{len(unanswered)} of the last 1000 samples (t_end = {t_end:.3f}, takeover at {t_back:.3f}) without a "
        f"command: {unanswered[:20]}; the controller dropped {ctl_final['states_dropped']:.0f} states")
    # ... and no safe step came after the new controller took over: no later plant status in the
    # bag and not the final report counts more safe steps than the outage did (late commands
    # within command_timeout are deadline misses, a load figure that bench/loop.py reports)
    after = [v for t, v in status if t >= t_back]
    assert after and all(v["safe_command_active"] == 0 and v["safe_steps"] == safe_back for v in after), after
    assert plant["safe_steps"] == safe_back
    # the outage: the plant held the last command for command_timeout (default 20 periods of the
    # loop = 0.2 s = 200 samples of sample time; the first safe step is the 200th after that
    # command's sample, +-2 for a command in flight at the kill that only the plant or only the
    # recorder got) ...
    k_enter, k_last = round(t_enter / dt), round(t_last / dt)
    k_cmd = round(max(c for c in cmds if c < t_enter) / dt)
    assert abs((k_enter - 1 - k_cmd) - round(20.0 / rate / dt)) <= 2, (k_cmd, k_enter)
    # ... then applied the safe command at every step until the new controller answered: between
    # its first and last ERROR status every step was a safe step (a restart of the controller
    # process, imports and discovery, takes well over 0.2 s = 20 periods) ...
    assert v_last["safe_steps"] - v_enter["safe_steps"] == k_last - k_enter > 20
    assert safe_back >= v_last["safe_steps"]
    # ... and the safe command is u = 0 exactly: x_{k+1} = RK4(x_k, 0) (the step into t_enter was safe)
    from spline_plant.models import make_model

    plant_model = make_model("scalar_affine")
    for k in range(k_enter - 1, k_last):
        np.testing.assert_allclose(plant_model.step(0.0, A[k, 1:2], np.zeros(1), dt, 1), A[k + 1, 1:2], atol=1e-12,
                                   err_msg=f"t = {A[k, 0]:.3f} in the outage {t_enter:.3f}..{t_last:.3f}")


def test_sigint_to_launch_leaves_a_finalised_recording(tmp_path):
    p, bag = start_launch(tmp_path, "sigint", "--mode", "realtime", "--rate", "200", "--duration", "60")
    obs = observer("/plant/state:100")
    obs.wait_for(lambda e: e.get("topic") == "/plant/state" and e["n"] > 200)
    obs.stop()
    p.send_signal(signal.SIGINT)
    p.wait(60)
    assert p.returncode == 0
    s = summary(bag)
    assert not s.unlisted_files  # nothing left for recovery
    n = s.topics["/plant/state"].message_count
    assert n > 200
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        assert sum(1 for _ in r.messages()) == s.message_count
    assert recover(bag).changed is False


def test_kill_9_of_recorder_loses_at_most_the_last_second_and_recovery_repairs_it(tmp_path):
    bag = tmp_path / "kill"
    seen: list[float] = []
    box = {}

    def chaos(procs):
        def run():
            obs = observer("/plant/state")
            try:
                obs.wait_for(lambda e: e.get("topic") == "/plant/state" and (seen.append(e["t"]) or e["n"] > 2500))
                rec = next(p for p in procs if p.name == "recorder")
                rec.proc.kill()
                box["t_kill"] = seen[-1]
            finally:
                obs.stop()
        threading.Thread(target=run, daemon=True).start()

    launch(SCN, mode="realtime", duration=4.0, rate_hz=1000.0, bag=bag, on_started=chaos)
    assert "t_kill" in box
    r = subprocess.run([sys.executable, "-m", "spline_stack.cli", "bag", "recover", str(bag)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    A = states(bag)
    kept = set(np.round(A[:, 0], 9))
    must = [t for t in seen if t <= box["t_kill"] - 1.0]
    print(f"recorder kill -9 at t={box['t_kill']:.3f} s (last state seen): newest recovered state "
          f"t={A[:, 0].max():.3f} s, loss {box['t_kill'] - A[:, 0].max():.3f} s")
    assert len(must) > 100
    assert all(round(t, 9) in kept for t in must)
    from rosbags.rosbag2 import Reader

    with Reader(bag) as rd:  # an independent reader sees the same states (x_0's repeats included)
        assert sum(1 for c, *_ in rd.messages() if c.topic == "/plant/state") == sum(
            1 for _ in read_messages(bag, ["/plant/state"])) >= len(A)


def test_replay_reproduces_the_recording(tmp_path):
    src = tmp_path / "src"
    launch(SCN, mode="lockstep", duration=0.5, bag=src)
    dst = tmp_path / "dst"
    scn_path = str(Path(load_scenario(SCN).source).resolve())
    rec = NodeProcess.start("recorder", {"scenario": scn_path, "bag": str(dst)}, dict(os.environ), None)
    rec.wait_line("READY", 60)
    r = subprocess.run([sys.executable, "-m", "spline_stack.cli", "replay", str(src), "--rate", "2",
                        "--wait-subscribers", "1"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rec.stop()
    for topic in ("/plant/state", "/reference", "/controller/command", "/clock"):
        a = [deserialize(m.data, m.type_name) for m in read_messages(src, [topic])]
        b = [deserialize(m.data, m.type_name) for m in read_messages(dst, [topic])]
        assert len(a) == len(b) > 0, topic
        assert a == b, topic  # same messages, same order, every field
    # recorded timing, halved by --rate 2
    ta = np.array([m.log_time_ns for m in read_messages(src, ["/plant/state"])]) / 1e9
    tb = np.array([m.log_time_ns for m in read_messages(dst, ["/plant/state"])]) / 1e9
    assert abs((tb[-1] - tb[0]) - (ta[-1] - ta[0]) / 2) < 0.25 * (ta[-1] - ta[0]) + 0.05


@pytest.mark.parametrize("module", ["spline_plant.nodes.plant_node", "spline_controller.nodes.controller_node",
                                    "spline_controller.nodes.reference_node"])
@pytest.mark.parametrize("arg,field", [("mode:=bogus", "mode"), ("scenario:=/nonexistent/x.yaml", "scenario"),
                                       ("duration:=0.0005", "duration")])
def test_bad_parameter_fails_at_start_up_naming_it(module, arg, field):
    r = subprocess.run([sys.executable, "-m", module, "--ros-args", "-p", arg], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2
    assert f"{field}:" in r.stderr, r.stderr


def test_nodes_read_a_ros2_parameter_file(tmp_path):
    params = Path(__file__).resolve().parents[1] / "src/spline_stack/config/intro_spline_adaptive.params.yaml"
    bad = tmp_path / "bad.yaml"
    bad.write_text(params.read_text().replace("mode: realtime", "mode: sideways"))
    r = subprocess.run([sys.executable, "-m", "spline_plant.nodes.plant_node", "--ros-args", "--params-file",
                        str(bad)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "mode:" in r.stderr
    # the shipped file is valid: the reference node starts and reports READY (no subscribers needed)
    with description_source():
        p = subprocess.Popen([sys.executable, "-m", "spline_controller.nodes.reference_node", "--ros-args",
                              "--params-file", str(params)], stdout=subprocess.PIPE, text=True)
        try:
            assert p.stdout.readline().startswith("READY")
        finally:
            p.send_signal(signal.SIGINT)
            assert p.wait(30) == 0


@pytest.mark.parametrize("name,duration", [("adaptive_fg", 0.5), ("slosh_siso_sin", 2.0), ("slosh_gimbal_track", 2.0),
                                           ("aircraft_nl_one_comp", 1.0)])
def test_every_system_runs_as_the_node_stack_and_equals_in_process(tmp_path, name, duration):
    bag = tmp_path / name
    res = launch(name, mode="lockstep", duration=duration, bag=bag)
    assert res["returncodes"] == {"recorder": 0, "reference": 0, "controller": 0, "plant": 0}
    scn = load_scenario(name)
    ref = run_scenario(scn.replace(duration=duration))
    A = states(bag)
    assert A.shape[0] == len(ref.t)
    np.testing.assert_array_equal(A[:, 0], ref.t)
    n = ref.x.shape[1]
    assert np.max(np.abs(A[:, 1:1 + n] - ref.x)) <= 1e-9 * max(1.0, np.max(np.abs(ref.x)))
    assert replay_controller(bag)["max_abs_diff"] == 0.0


def test_analyze_of_a_recording_gives_the_simulate_metrics(tmp_path):
    from spline_stack.analyze import analyze
    from spline_stack.simulate import write_outputs

    name, duration = "aircraft_nl_all_comp", 1.0
    bag = tmp_path / "bag"
    launch(name, mode="lockstep", duration=duration, bag=bag)
    rec = analyze(bag, tmp_path / "an")
    scn = load_scenario(name).replace(duration=duration)
    sim = write_outputs(scn, run_scenario(scn), tmp_path / "sim")
    for key in ("rms_e", "max_abs_e", "max_abs_u", "max_abs_x"):
        np.testing.assert_allclose(rec[key], sim[key], rtol=1e-9, atol=1e-12)
    # controller-internal figures (x_m) recovered by replaying the controller on the recording
    for key in ("rms_state_error", "max_state_error"):
        assert rec["aircraft"][key] == pytest.approx(sim["aircraft"][key], rel=1e-9)
    assert rec["message_counts"]["/plant/state"] == 1001
    assert (tmp_path / "an" / "state_errors.png").exists() and (tmp_path / "an" / "alpha.png").exists()


@pytest.mark.parametrize("name,sig", [("plant", signal.SIGTERM), ("controller", signal.SIGINT),
                                      ("controller", signal.SIGTERM), ("reference", signal.SIGTERM)])
def test_node_ends_on_a_signal_with_exit_0_a_final_status_and_no_traceback(name, sig):
    from spline_stack.launch import NODE_MODULES

    obs = observer("/diagnostics", "/plant/state")
    source = description_source() if name != "plant" else contextlib.nullcontext()
    source.__enter__()
    p = subprocess.Popen([sys.executable, "-m", NODE_MODULES[name], "--ros-args", "-p", f"scenario:={SCN}",
                          "-p", "mode:=lockstep"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # event: the node runs and its diagnostics writer has matched the observer (a first,
        # periodic status arrived; the plant starts once the observer subscribes to its state)
        if name != "plant":
            assert p.stdout.readline().startswith("READY")
        obs.wait_for(lambda e: e.get("node") == name and "final" not in e["diag"], timeout=30)
        p.send_signal(sig)
        _, err = p.communicate(timeout=30)
        assert p.returncode == 0, err
        assert "Traceback" not in err and "Error" not in err, err
        final = obs.wait_for(lambda e: e.get("node") == name and e["diag"].get("final") == 1, timeout=30)
        assert final["level"] == OK
    finally:
        obs.stop()
        if p.poll() is None:
            p.kill()
        source.__exit__(None, None, None)


@contextlib.contextmanager
def description_source():
    """A process that publishes the scenario's plant description (latched), as the plant node
    does, for tests of the controller or reference alone."""
    p = subprocess.Popen([sys.executable, str(Path(__file__).parent / "helpers" / "plant_description.py"), SCN],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().startswith("READY"), p.stderr.read() if p.poll() is not None else ""
        yield p
    finally:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(30)
        except subprocess.TimeoutExpired:
            p.kill()


def test_nodes_may_start_in_any_order_the_controller_and_reference_wait_for_the_description(tmp_path):
    """Controller and reference first, the plant last: they wait for ``/plant/description`` and the
    lockstep run still equals the in-process one."""
    from spline_stack.launch import NODE_MODULES

    scn_path = str(Path(load_scenario(SCN).source).resolve())
    common = ["-p", f"scenario:={scn_path}", "-p", "mode:=lockstep", "-p", "duration:=0.5"]
    procs = {n: subprocess.Popen([sys.executable, "-m", NODE_MODULES[n], "--ros-args", *common],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for n in ("controller", "reference")}
    try:
        plant = subprocess.run([sys.executable, "-m", NODE_MODULES["plant"], "--ros-args", *common,
                                "-p", "wait_for_subscribers:=2", "-p", "wait_for_command_publishers:=1",
                                "-p", "wait_for_nodes:=[controller,reference]"],
                               capture_output=True, text=True, timeout=120)
        assert plant.returncode == 0, plant.stderr
        for n in ("controller", "reference"):  # both were READY: they had built from the description
            assert procs[n].stdout.readline().startswith("READY"), n
        done = json.loads(next(ln for ln in plant.stdout.splitlines() if "plant_done" in ln))["plant_done"]
        assert done["steps"] == round(0.5 / load_scenario(SCN).dt)
        assert done["safe_steps"] == 0 and done["deadline_misses"] == 0
    finally:
        for p in procs.values():
            p.send_signal(signal.SIGINT)
            p.wait(30)


def test_a_controller_without_a_plant_fails_naming_the_description_topic():
    r = subprocess.run([sys.executable, "-m", "spline_controller.nodes.controller_node", "--ros-args",
                        "-p", f"scenario:={SCN}", "-p", "description_timeout:=1.0"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "/plant/description: no plant description within description_timeout=1.0 s" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_plant_rejects_a_safe_command_of_the_wrong_length_at_start_up():
    n_inputs = load_scenario(SCN).build_plant().n_inputs
    values = [float(i + 1) for i in range(n_inputs + 1)]  # neither one value nor one per input
    r = subprocess.run([sys.executable, "-m", "spline_plant.nodes.plant_node", "--ros-args", "-p", f"scenario:={SCN}",
                        "-p", f"safe_command:=[{','.join(map(str, values))}]"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, r.stderr
    assert "safe_command:" in r.stderr and f"expected {n_inputs} value" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr, r.stderr
