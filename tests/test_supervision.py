"""Supervision of the node stack: stop signals to the launcher, the launcher's death, a node's
death, a plant that gives up at start-up, a node that loses the plant for good.

Stacks run as real processes on loopback DDS (each test on its own ROS_DOMAIN_ID), at 100 Hz (the
scenario's dt is 1 ms: a run of 0.5 s takes 5 s of wall time), and synchronise on events (the launcher's RUNNING line, states seen by an
observer, process exits), not on sleeps. Process checks poll ``/proc``.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from spline_msgs_py.bag import summary
from spline_msgs_py.runtime.supervision import SUPERVISOR_ENV
from spline_stack.launch import NODE_MODULES, launch

sys.path.insert(0, str(Path(__file__).parent))
from test_stack_integration import observer  # noqa: E402  (the same observer helper process)

SCN = "intro_spline_adaptive"
_domain = iter(list(range(100 + os.getpid() % 40, 150)) * 4)


@pytest.fixture(autouse=True)
def dds_env(monkeypatch):
    """Own domain, loopback only, as the other integration tests."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(next(_domain)))
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    monkeypatch.setenv("SPLINE_STACK_DDS", "loopback")
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    monkeypatch.delenv(SUPERVISOR_ENV, raising=False)


def alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False


def children(pid: int) -> dict[str, int]:
    """Node name -> pid of the launcher's node processes (from ``/proc``)."""
    modules = {m: n for n, m in NODE_MODULES.items()}
    found = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{d}/cmdline", "rb") as f:
                args = f.read().decode(errors="replace").split("\0")
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid and "-m" in args:
            mod = args[args.index("-m") + 1]
            if mod in modules:
                found[modules[mod]] = int(d)
    return found


class Launch:
    """``spline-stack launch`` as a process; its stderr lines collected."""

    def __init__(self, tmp_path: Path, name: str, *args: str) -> None:
        self.bag = tmp_path / name
        self.p = subprocess.Popen([sys.executable, "-m", "spline_stack.cli", "launch", SCN, "--mode", "realtime",
                                   "--rate", "100", *args, "--bag", str(self.bag)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
        self.err: list[str] = []
        for line in self.p.stderr:  # event: the launcher reports the plant is running
            self.err.append(line.rstrip("\n"))
            if line.startswith("RUNNING"):
                break
        else:
            raise AssertionError(f"launcher ended before RUNNING: {self.err[-5:]}")
        self._reader = threading.Thread(target=self._pump, daemon=True)
        self._reader.start()
        threading.Thread(target=self.p.stdout.read, daemon=True).start()
        self.nodes = children(self.p.pid)
        assert set(self.nodes) == set(NODE_MODULES), self.nodes

    def _pump(self) -> None:
        for line in self.p.stderr:
            self.err.append(line.rstrip("\n"))

    def wait(self, timeout: float = 60.0) -> int:
        rc = self.p.wait(timeout)
        self._reader.join(5.0)  # the stderr lines up to the end
        return rc

    def last_line(self) -> str:
        lines = [ln for ln in self.err if ln.startswith("spline-stack:")]
        return lines[-1] if lines else ""

    def kill_all(self) -> None:
        for pid in [*self.nodes.values(), self.p.pid]:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)


def wait_states(n: int) -> None:
    """Event: an observer has seen ``n`` plant states (the run is under way)."""
    obs = observer("/plant/state:10")
    try:
        obs.wait_for(lambda e: e.get("topic") == "/plant/state" and e["n"] > n)
    finally:
        obs.stop()


def wait_gone(pids, timeout: float) -> float:
    t0 = time.monotonic()
    while any(alive(p) for p in pids):
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"still running {timeout} s on: {[p for p in pids if alive(p)]}")
        time.sleep(0.02)
    return time.monotonic() - t0


def assert_finalised(bag: Path, at_least: int) -> None:
    s = summary(bag)  # reads the bag as it is: no recovery
    assert not s.unlisted_files, s.unlisted_files
    assert s.topics["/plant/state"].message_count > at_least


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_to_launch_stop_the_run_in_order_like_sigint(tmp_path, sig):
    run = Launch(tmp_path, sig.name, "--duration", "60")
    try:
        wait_states(50)
        run.p.send_signal(sig)
        assert run.wait() == 0, run.err[-5:]  # as after SIGINT
        wait_gone(run.nodes.values(), 5.0)
        assert_finalised(run.bag, 50)
        assert "interrupted" in run.last_line() or "done" in run.last_line(), run.err[-5:]
    finally:
        run.kill_all()


def test_kill_9_of_launch_stops_every_node_and_the_recorder_finalises_the_bag(tmp_path):
    run = Launch(tmp_path, "kill_launcher", "--duration", "60")
    try:
        wait_states(50)
        run.p.kill()
        run.p.wait(10)
        took = wait_gone(run.nodes.values(), 5.0)
        print(f"every node gone {took:.2f} s after kill -9 of the launcher")
        assert took < 3.0  # notice within 1 s, then the orderly stop (the recorder drains 0.3 s)
        assert_finalised(run.bag, 50)
    finally:
        run.kill_all()


@pytest.mark.parametrize("name", ["controller", "reference", "recorder", "plant"])
def test_kill_9_of_a_node_fails_the_launch_naming_it_and_nothing_survives(tmp_path, name):
    run = Launch(tmp_path, f"kill_{name}", "--duration", "0.5")  # dt 1 ms at 100 Hz: 5 s of wall time
    try:
        wait_states(20)
        os.kill(run.nodes[name], signal.SIGKILL)
        assert run.wait() == 1, run.err[-5:]
        wait_gone(run.nodes.values(), 5.0)
        last = run.last_line()
        assert f"{name}: killed by SIGKILL" in last, run.err[-5:]
        others = [n for n in NODE_MODULES if n != name]
        assert not any(f"{n}: killed" in last or f"{n}: exit" in last.split("(")[0] for n in others), last
        if name != "recorder":  # the recorder outlived the failure: a finalised bag
            assert_finalised(run.bag, 20)
    finally:
        run.kill_all()


def test_a_node_that_loses_the_plant_ends_after_peer_timeout_and_the_launch_names_it(tmp_path):
    """The plant is stopped (SIGSTOP) mid-run: the controller and the reference see no new state
    for their ``peer_timeout`` and end with exit 1 and the reason; the plant, resumed, finishes
    its run on the safe command; the launcher names both nodes."""
    box: dict[str, object] = {}

    def chaos(procs):
        def run():
            try:
                wait_states(20)
                plant = next(p for p in procs if p.name == "plant")
                watchers = [p for p in procs if p.name in ("controller", "reference")]
                os.kill(plant.proc.pid, signal.SIGSTOP)
                t0 = time.monotonic()
                try:
                    for p in watchers:
                        p.proc.wait(20)
                    box["ended_after_s"] = time.monotonic() - t0
                finally:
                    os.kill(plant.proc.pid, signal.SIGCONT)
            except Exception as exc:  # noqa: BLE001 - reported by the assertions below
                box["error"] = repr(exc)
        threading.Thread(target=run, daemon=True).start()

    timeout = 1.0
    res = launch(SCN, mode="realtime", duration=1.0, rate_hz=100.0, bag=tmp_path / "peer",
                 extra_params={"controller": {"peer_timeout": timeout}, "reference": {"peer_timeout": timeout}},
                 on_started=chaos)
    assert "error" not in box, box
    assert timeout <= box["ended_after_s"] < timeout + 5.0, box
    for n in ("controller", "reference"):
        assert res["returncodes"][n] == 1, res
        assert res["failed"][n].startswith("exit 1: no new sample for 1 s (peer_timeout"), res["failed"]
    assert res["returncodes"]["plant"] == 0 and res["returncodes"]["recorder"] == 0, res
    assert res["plant"]["safe_steps"] > 0  # the rest of the run on the safe command


def test_plant_that_gives_up_at_start_up_exits_1_with_the_reason_and_no_wall_time():
    p = subprocess.run([sys.executable, "-m", NODE_MODULES["plant"], "--ros-args", "-p", f"scenario:={SCN}",
                        "-p", "wait_for_subscribers:=1", "-p", "startup_timeout:=0.5"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 1, p.stderr
    report = next(json.loads(ln) for ln in p.stdout.splitlines() if ln.startswith('{"plant_done"'))
    assert report["plant_done"]["wall_s"] == 0.0
    assert "0 of 1 subscribers" in report["plant_done"]["error"]


@pytest.mark.parametrize("value", [".nan", ".inf", "-1.0"])
def test_startup_timeout_must_be_finite_and_not_negative(value):
    p = subprocess.run([sys.executable, "-m", NODE_MODULES["plant"], "--ros-args", "-p", f"scenario:={SCN}",
                        "-p", f"startup_timeout:={value}"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert "startup_timeout" in p.stderr and "Traceback" not in p.stderr, p.stderr


# -- the parent watch, without DDS ---------------------------------------------------------------

CHILD = r"""
import os, sys, time
from spline_msgs_py.runtime import supervision
done = []
print("attached" if supervision.attach(lambda: done.append(1)) else "unsupervised", flush=True)
t0 = time.monotonic()
while not done and time.monotonic() - t0 < 10:
    time.sleep(0.01)
sys.stderr.write(f"stopped {bool(done)}\n")
"""

PARENT = r"""
import os, subprocess, sys
env = dict(os.environ, {key}=str(os.getpid()))
c = subprocess.Popen([sys.executable, "-c", sys.argv[1]], env=env, stdout=subprocess.PIPE, stderr=open(sys.argv[2], "w"),
                     text=True, start_new_session=True)
print(c.pid, c.stdout.readline().strip(), flush=True)
c.stdout.close()
import time; time.sleep(60)
"""


def test_a_supervised_process_stops_within_a_second_of_its_supervisors_kill_9(tmp_path):
    log = tmp_path / "child.err"
    parent = subprocess.Popen([sys.executable, "-c", PARENT.format(key=SUPERVISOR_ENV), CHILD, str(log)],
                              stdout=subprocess.PIPE, text=True)
    try:
        pid, state = parent.stdout.readline().split()
        assert state == "attached"
        parent.kill()
        parent.wait()
        took = wait_gone([int(pid)], 5.0)
        print(f"supervised process stopped {took:.2f} s after its supervisor's kill -9")
        assert took < 1.0
        assert "stopped True" in log.read_text()  # the orderly path ran (not the default SIGTERM death)
        assert "is gone: stopping" in log.read_text()
    finally:
        if parent.poll() is None:
            parent.kill()


def test_a_process_started_by_hand_is_not_supervised():
    p = subprocess.run([sys.executable, "-c", CHILD.replace("< 10", "< 0.2")], capture_output=True, text=True,
                       timeout=30, env={k: v for k, v in os.environ.items() if k != SUPERVISOR_ENV})
    assert p.stdout.strip() == "unsupervised"
    assert "stopped False" in p.stderr


# -- pure parts -----------------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0])
def test_start_gate_refuses_a_timeout_that_is_not_finite_naming_startup_timeout(bad):
    from spline_plant.lockstep import StartGate

    with pytest.raises(ValueError, match="startup_timeout"):
        StartGate(1, 0, (), bad, 0.0)


def test_the_launcher_reads_a_nodes_error_from_its_final_report_line():
    from spline_stack.launch import NodeProcess

    class Done:
        returncode = 1

    p = NodeProcess("recorder", Done())  # type: ignore[arg-type]
    p.output += ["READY recorder", '{"recorder_done": {"/plant/state": 3}, "error": "disk full at t = 33.2 s"}']
    assert p.why() == "recorder: exit 1: disk full at t = 33.2 s"
    p.output += ['{"controller_done": {"cpu_s": 1.0, "error": "no new sample"}}']
    assert p.error() == "no new sample"  # nested in the report, the last line wins
    Done.returncode = -9
    q = NodeProcess("controller", Done())  # type: ignore[arg-type]
    q.output += ['{"controller_done": {"cpu_s": 1.0}}', "not json {"]
    assert q.error() is None and q.why() == "controller: killed by SIGKILL"


def test_per_node_prefix_and_environment_name_known_nodes_only(tmp_path):
    from spline_stack.launch import LaunchError

    for kw in ({"command_prefix": {"plantt": ["taskset", "-c", "0"]}}, {"node_env": {"recoder": {"A": "1"}}}):
        with pytest.raises(LaunchError, match=r"unknown node\(s\) \['(plantt|recoder)'\]; nodes are"):
            launch(SCN, bag=tmp_path / "never", **kw)
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("name", ["controller", "reference"])
def test_a_lockstep_run_stops_at_once_when_its_controller_or_reference_dies(tmp_path, name):
    # without the controller (or the reference, which the controller's samples need) each lockstep
    # step would wait the plant's whole retry budget: the launcher stops the run instead
    run = Launch(tmp_path, f"lockstep_kill_{name}", "--mode", "lockstep", "--duration", "600")
    try:
        wait_states(50)
        t0 = time.monotonic()
        os.kill(run.nodes[name], signal.SIGKILL)
        assert run.wait() == 1, run.err[-5:]
        took = time.monotonic() - t0
        wait_gone(run.nodes.values(), 5.0)
        assert any(f"{name}: killed by SIGKILL during the run; a lockstep run cannot go on without it: stopping"
                   in ln for ln in run.err), run.err[-5:]
        assert f"{name}: killed by SIGKILL" in run.last_line(), run.err[-5:]
        assert took < 15.0, took  # far less than one 1 s retry budget per remaining step
        assert_finalised(run.bag, 50)
    finally:
        run.kill_all()


@pytest.mark.parametrize("how", ["run_ends", "plant_killed"])
def test_a_recorder_left_without_messages_ends_after_peer_timeout_with_a_finalised_bag(tmp_path, how):
    # nodes started by hand (no launcher): the recorder, then a plant with no controller (it runs
    # on the safe command); the recorder ends by itself 1 s (peer_timeout) after the last message
    from spline_stack.launch import node_command
    from spline_stack.scenario import scenario_path

    scn = str(scenario_path("slosh_siso_sin").resolve())
    bag = tmp_path / how
    common = {"scenario": scn, "mode": "realtime"}
    rec = subprocess.Popen(node_command("recorder", {**common, "bag": str(bag), "peer_timeout": 1.0}),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    plant = None
    try:
        assert rec.stdout.readline().startswith("READY"), rec.stderr.read()[-2000:]
        plant = subprocess.Popen(node_command("plant", {**common, "duration": 0.5 if how == "run_ends" else 60.0,
                                                        "wait_for_nodes": ["recorder"]}),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if how == "run_ends":
            assert plant.wait(60) == 0
        else:
            wait_states(20)
            plant.kill()
            plant.wait(10)
        t0 = time.monotonic()
        rc = rec.wait(30)
        took = time.monotonic() - t0
        out, err = rec.communicate(timeout=10)
        report = json.loads(out.strip().splitlines()[-1])
        assert took < 5.0, took  # peer_timeout 1 s, then the drain and the bag's summary
        if how == "run_ends":  # the plant's final status is in the bag: a complete run, exit 0
            assert rc == 0 and "error" not in report, (rc, err[-2000:])
            assert "recorder: error" not in err
        else:
            assert rc == 1, err[-2000:]
            lines = [ln for ln in err.splitlines() if ln.startswith("recorder: error:")]
            assert len(lines) == 1 and "no message for 1 s (peer_timeout)" in lines[0], err[-2000:]
            assert "the plant is gone before the end of its run" in report["error"]
        assert_finalised(bag, 20)
    finally:
        for p in (rec, plant):
            if p is not None and p.poll() is None:
                p.kill()
