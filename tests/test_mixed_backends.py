"""Mixed stacks: the plant (and the recorder) on one backend, the controller and the reference on
the other. This is the Fast DDS <-> Cyclone DDS wire check: rclpy's rmw_fastrtps_cpp and the
project's Cyclone adapter exchange every signal, and the lockstep run still equals the
in-process run.

Each test runs on its own ROS_DOMAIN_ID, loopback only (the adapter's loopback configuration,
and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` for Fast DDS, set by the runtime), and
synchronises on events (READY lines, process exits).
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from spline_msgs_py.bag import read_messages, summary
from spline_msgs_py.msg import deserialize
from spline_stack.launch import launch
from spline_stack.replay import replay_controller
from spline_stack.scenario import load_scenario
from spline_stack.simulate import run_scenario

_domain = iter(range(100 + os.getpid() % 40, 150))

DIRECTIONS = [("rclpy", "cyclone"), ("cyclone", "rclpy")]


@pytest.fixture(autouse=True)
def own_domain(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(next(_domain)))
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    monkeypatch.setenv("SPLINE_STACK_DDS", "loopback")
    monkeypatch.delenv("SPLINE_STACK_BACKEND", raising=False)
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)


def _states(bag) -> np.ndarray:
    rows = [list(deserialize(m.data, m.type_name).data) for m in read_messages(bag, ["/plant/state"])]
    return np.array(rows)


def _split(plant_side: str, controller_side: str) -> dict[str, str]:
    return {"plant": plant_side, "recorder": plant_side, "controller": controller_side,
            "reference": controller_side}


@pytest.mark.parametrize("plant_side,controller_side", DIRECTIONS)
@pytest.mark.parametrize("name,duration", [("intro_spline_adaptive", 1.0), ("slosh_gimbal_track", 1.0)])
def test_mixed_lockstep_stack_equals_in_process(tmp_path, plant_side, controller_side, name, duration):
    bag = tmp_path / "bag"
    res = launch(name, mode="lockstep", duration=duration, bag=bag, backend=_split(plant_side, controller_side))
    assert res["returncodes"] == {"recorder": 0, "reference": 0, "controller": 0, "plant": 0}, res["failed"]
    assert res["backends"] == _split(plant_side, controller_side)
    scn = load_scenario(name).replace(duration=duration)
    ref = run_scenario(scn)
    A = _states(bag)
    assert A.shape[0] == len(ref.t)
    np.testing.assert_array_equal(A[:, 0], ref.t)  # exact sample times, nothing lost or repeated
    n = ref.x.shape[1]
    assert np.max(np.abs(A[:, 1:1 + n] - ref.x)) <= 1e-9 * max(1.0, float(np.max(np.abs(ref.x))))
    # every command crossed the vendor boundary and is the one the controller computes offline
    counts = {k: v.message_count for k, v in summary(bag).topics.items()}
    assert counts["/controller/command"] == counts["/plant/state"] == len(ref.t)
    rep = replay_controller(bag)
    assert rep["compared"] == len(ref.t) and rep["max_abs_diff"] == 0.0


@pytest.mark.parametrize("plant_side,controller_side", DIRECTIONS)
def test_mixed_realtime_stack_keeps_its_rate_and_answers_every_state(tmp_path, plant_side, controller_side):
    bag = tmp_path / "rt"
    res = launch("intro_spline_adaptive", mode="realtime", duration=1.0, rate_hz=200.0, bag=bag,
                 backend=_split(plant_side, controller_side))
    assert res["returncodes"] == {"recorder": 0, "reference": 0, "controller": 0, "plant": 0}, res["failed"]
    plant = res["plant"]
    assert plant["steps"] == 1000  # 1 s of simulated time at dt = 1 ms
    # a safe step is a stall of 20 periods (100 ms) without a command: a load figure on a shared
    # 2-core host like the misses below, bounded here so that a starved loop still fails
    assert plant["safe_steps"] <= 0.01 * plant["steps"]
    # the controller answered (nearly) every state on time across the vendor boundary; misses
    # are a load figure (bench/loop.py), here only: the loop is not starved
    assert plant["deadline_misses"] <= 0.1 * plant["steps"]
    t_log = np.array([m.log_time_ns for m in read_messages(bag, ["/plant/state"])]) / 1e9
    assert abs(np.median(np.diff(t_log)) - 0.005) < 0.0005
