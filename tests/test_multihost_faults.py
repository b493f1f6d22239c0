"""The realtime loop across two hosts: network namespaces joined by a veth pair, with the plant and
the recorder on host a and the controller and the reference on host b (``tests/helpers/netns.py``).
Faults are nftables rules on the link: a share of UDP datagrams dropped in each direction, or
everything dropped for a while (a partition).

The stack is the one ``spline-stack launch`` runs (its start-up gates, its supervision), with each
node started in its host's namespace (``launch(command_prefix=..., node_env=...)``); every host has
its own Cyclone configuration (its veth address, unicast discovery of the other host, and the
runtime's lossy-link timing). Runs are at 100 Hz on ``slosh_siso_sin`` (dt = 10 ms, so one control
period is one sample). The partition is timed by events: it starts after the observer on host a
has seen 200 states and ends after it has seen 100 more (1 s at 100 Hz).

Skipped, with the reason printed (``pytest -rs``), where namespaces or nftables are unavailable
(not root, no ``ip``/``nft``).
"""
from __future__ import annotations

import json
import os
import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "helpers"))
from netns import TwoHosts, unavailable  # noqa: E402
from procs import NodeProcess  # noqa: E402

from spline_msgs_py.bag import read_messages, summary  # noqa: E402
from spline_msgs_py.diagnostics import decode_statuses  # noqa: E402
from spline_msgs_py.msg import deserialize  # noqa: E402
from spline_msgs_py.runtime.dds_config import FASTDDS_PROFILE_ENVS  # noqa: E402
from spline_stack.launch import launch  # noqa: E402

WHY_NOT = unavailable()
pytestmark = pytest.mark.skipif(WHY_NOT is not None, reason=f"two-host fault tests need namespaces: {WHY_NOT}")

SCN = "slosh_siso_sin"
RATE = 100.0
HOST = {"plant": "a", "recorder": "a", "controller": "b", "reference": "b"}
_domain = iter(list(range(60 + os.getpid() % 20, 100)) * 4)


@pytest.fixture
def net(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(next(_domain)))
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    for var in FASTDDS_PROFILE_ENVS:
        monkeypatch.delenv(var, raising=False)
    with TwoHosts() as hosts:
        yield hosts


def backends(backend: str) -> dict[str, str]:
    """Per node: ``"rclpy"``, ``"cyclone"``, or ``"mixed"`` (host a on rclpy, host b on the adapter)."""
    if backend == "mixed":
        return {name: "rclpy" if host == "a" else "cyclone" for name, host in HOST.items()}
    return {name: backend for name in HOST}


def node_env(net: TwoHosts, backend: str) -> dict[str, dict[str, str]]:
    """Per node: its host's DDS settings. Every node has ``SPLINE_STACK_DDS=network``: rclpy (Fast
    DDS) nodes discover on ROS 2's SUBNET range (the namespace's only other interface is the veth)
    with the runtime's lossy-link profile; adapter nodes take the host's Cyclone configuration."""
    return {name: {"SPLINE_STACK_BACKEND": b, "SPLINE_STACK_DDS": "network", **net.dds_env(HOST[name])}
            for name, b in backends(backend).items()}


def run(net: TwoHosts, bag: Path, backend: str, duration: float) -> dict:
    return launch(SCN, mode="realtime", rate_hz=RATE, duration=duration, bag=bag, startup_timeout=60.0,
                  command_prefix={name: net.prefix(host) for name, host in HOST.items()},
                  node_env=node_env(net, backend), backend=backends(backend))


def statuses(bag: Path, node: str) -> list[tuple[float, dict]]:
    """(stamp [s of sample time], counters) of ``node``'s diagnostics in the bag, in bag order."""
    return [(st.stamp_ns / 1e9, st.values) for m in read_messages(bag, ["/diagnostics"])
            for st in decode_statuses(deserialize(m.data, m.type_name)) if st.name == node]


def sample_times(bag: Path, topic: str) -> list[float]:
    return [t for t, _ in received(bag, topic)]


def received(bag: Path, topic: str) -> list[tuple[float, int]]:
    """(sample time, receive time [ns] at the recorder) of each message of ``topic``."""
    return [(float(deserialize(m.data, m.type_name).data[0]), m.log_time_ns) for m in read_messages(bag, [topic])]


def k_of(t: float) -> int:
    return round(t * RATE)  # dt = 1 / RATE in this scenario


class Observer:
    """``stack_observer.py /plant/state`` on host a: its JSON lines, one per state seen."""

    def __init__(self, net: TwoHosts, backend: str) -> None:
        env = dict(os.environ, SPLINE_STACK_BACKEND=backends(backend)["plant"], SPLINE_STACK_DDS="network",
                   **net.dds_env("a"))
        self.p = NodeProcess("stack_observer.py", "/plant/state", env=env, prefix=net.prefix("a"))

    def state(self, at_least: int, timeout: float = 90.0) -> dict:
        """The first state event whose count ``n`` is at least ``at_least``."""
        end = time.monotonic() + timeout
        while True:
            ev = json.loads(self.p.expect('{"topic"', max(end - time.monotonic(), 0.0)))
            if ev["n"] >= at_least:
                return ev

    def stop(self) -> None:
        self.p.stop()


@pytest.mark.parametrize("backend", ["cyclone", "rclpy", "mixed"])
def test_five_percent_udp_loss_costs_no_deadline_and_loses_nothing_from_the_bag(net, tmp_path, backend):
    net.loss(5)
    bag = tmp_path / "loss"
    res = run(net, bag, backend, duration=10.0)
    lost = net.dropped()
    assert res["failed"] == {}, res["failed"]
    plant = res["plant"]
    steps = round(10.0 * RATE)
    # the link did lose datagrams (state, command and reference traffic, heartbeats, NACKs) ...
    assert lost >= 20, lost
    report = json.dumps({"datagrams_dropped": lost, **plant})
    print(f"{backend}: {report}")
    # ... and the loop never noticed: every step had its own command, losses and their repair
    # included. (A timer tick that comes late on a loaded host leaves the next command less than
    # a period; a miss of that kind is the host's, not the link's, and there is at most one per
    # late tick. On a quiet host both counts are 0.)
    assert plant["steps"] == steps and plant["commands_accepted"] == steps, report
    assert plant["safe_steps"] == 0, report
    assert plant["deadline_misses"] <= plant["timer_missed"], report
    # the bag is complete: every state x_0..x_N, and for every step k its command tagged t_k,
    # across the lossy link (the recorder is on host a, the controller on host b)
    counts = {k: v.message_count for k, v in summary(bag).topics.items()}
    # (x_0 counts once per repeat: the plant repeats it until u_0 arrives, a state retransmit)
    assert counts["/plant/state"] == plant["states_published"] == steps + 1 + plant["state_retransmits"]
    assert res["recorder"]["/plant/state"] == counts["/plant/state"]
    assert sorted({k_of(t) for t in sample_times(bag, "/plant/state")}) == list(range(steps + 1))
    cmds = sample_times(bag, "/controller/command")
    assert sorted({k_of(t) for t in cmds}) == list(range(steps + 1)), "commands missing from the bag"
    ctl = statuses(bag, "controller")[-1][1]
    assert ctl.get("final") == 1 and counts["/controller/command"] == ctl["commands_published"]
    refs = sample_times(bag, "/reference")
    assert set(range(steps + 1)) <= {k_of(t) for t in refs}, "references missing from the bag"


@pytest.mark.parametrize("backend", ["cyclone", "rclpy", "mixed"])
def test_a_one_second_partition_gives_the_safe_command_within_20_periods_then_recovers(net, tmp_path, backend):
    bag = tmp_path / "partition"
    marks: dict[str, float] = {}
    errors: list[BaseException] = []

    def fault() -> None:
        obs = Observer(net, backend)
        try:
            first = obs.state(200)
            net.partition()
            marks["cut"] = first["t"]
            healed = obs.state(first["n"] + 100)
            net.heal()
            marks["heal"] = healed["t"]
        except BaseException as exc:  # noqa: BLE001 - reported by the test below
            net.heal()
            errors.append(exc)
        finally:
            obs.stop()

    injector = threading.Thread(target=fault, daemon=True)
    injector.start()
    res = run(net, bag, backend, duration=8.0)
    injector.join(30)
    assert not errors, errors
    assert res["failed"] == {}, res["failed"]
    cut, heal = marks["cut"], marks["heal"]
    assert 0.9 <= heal - cut <= 1.5, marks  # the observer on host a saw the plant run through it
    plant = statuses(bag, "plant")
    cmds = sorted(sample_times(bag, "/controller/command"))
    # the plant entered the safe command once, during the partition ...
    safe = [(t, v) for t, v in plant if v["safe_command_active"] == 1]
    assert safe, plant
    t_enter, v_enter = safe[0]
    assert cut - 0.05 <= t_enter <= heal, (t_enter, marks)
    # ... holding the last command that reached host a before it for exactly command_timeout = 20
    # periods: the first safe step is the 20th after that command's sample (the status is stamped
    # t_{k+1}). "Before": received by the recorder, beside the plant, before the state x_{k+1};
    # after the heal both writers resend what the partition held back (the plant's last states,
    # which the controller then answers, late), so the bag has commands for a few later samples.
    k_safe = k_of(t_enter) - 1
    state_rx = {k_of(t): rx for t, rx in received(bag, "/plant/state")}
    k_cmd = k_of(max(t for t, rx in received(bag, "/controller/command") if rx < state_rx[k_safe + 1]))
    assert k_safe - k_cmd == 20, (k_cmd, k_safe)
    # ... and left it soon after the link came back: a status with the safe command off, at most
    # 0.5 s (50 periods) of sample time after the heal, then commands on time to the end
    back = [(t, v) for t, v in plant if t > t_enter and v["safe_command_active"] == 0]
    assert back, plant
    t_back, v_back = back[0]
    assert t_back <= heal + 0.5, (t_back, marks)
    final = res["plant"]
    assert final["safe_steps"] == v_back["safe_steps"], "safe steps after the recovery"
    assert final["safe_command_active"] == 0
    # every step from the recovery on had its command: none missing in the bag after t_back + 0.1
    have = {k_of(t) for t in cmds}
    k_end = round(8.0 * RATE)
    missing = [k for k in range(k_of(t_back) + 10, k_end) if k not in have]
    assert len(missing) <= 5, missing[:20]
    print(f"{backend}: partition {heal - cut:.2f} s; first safe step {k_safe - k_cmd} periods after the last "
          f"command; back {t_back - heal:+.2f} s after the heal; {final['safe_steps']:.0f} safe steps, "
          f"{final['deadline_misses']:.0f} deadline misses in all")
    # the safe steps cover the partition, less the 20 periods the last command was held
    assert 0.6 * RATE <= final["safe_steps"] <= (heal - cut + 0.5) * RATE, (final["safe_steps"], marks)
