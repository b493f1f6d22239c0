"""Replay a recording.

- ``replay_bag``: publish a bag's topics with their recorded timing (``--rate`` scales it), like
  ``ros2 bag play``. Diagnostics topics are skipped unless asked for.
- ``replay_controller``: the offline regression check. Feed the recorded states and references
  into a freshly built controller (from the scenario stored in the bag, or another one) in sample
  order and compare its commands with the recorded ones.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from spline_msgs_py.bag import read_messages, summary
from spline_msgs_py.msg import deserialize

__all__ = ["replay_bag", "replay_controller", "scenario_from_bag"]


def scenario_from_bag(directory: str | Path):
    from .scenario import parse_scenario

    meta = summary(Path(directory)).metadata or {}
    text = meta.get("scenario_yaml")
    if not text:
        raise ValueError(f"bag: {directory} has no scenario_yaml in its run metadata")
    return parse_scenario(yaml.safe_load(text), f"{directory}:scenario_yaml")


def replay_bag(directory: str | Path, *, rate: float = 1.0, topics: list[str] | None = None,
               include_diagnostics: bool = False, wait_subscribers: int = 0, timeout: float = 30.0) -> dict[str, int]:
    """Publish the bag's messages with their recorded spacing divided by ``rate``."""
    from spline_msgs_py import runtime
    from spline_msgs_py.topics import TOPICS, spec_for

    if rate <= 0:
        raise ValueError(f"rate: must be > 0, got {rate}")
    directory = Path(directory)
    names = topics or [t for t in summary(directory).topics if t in TOPICS]
    if not include_diagnostics and topics is None:
        names = [t for t in names if not t.endswith("/diagnostics")]
    runtime.init(args=[])
    node = runtime.Node("replay")
    pubs = {t: node.create_publisher(spec_for(t).msg_type, t, spec_for(t).qos) for t in names}
    if wait_subscribers:
        for t, p in pubs.items():
            if not p.wait_for_subscriptions(wait_subscribers, timeout):
                raise TimeoutError(f"{t}: fewer than {wait_subscribers} subscribers after {timeout} s")
    counts = {t: 0 for t in names}
    t0_bag = None
    t0_wall = time.monotonic()
    try:
        for m in read_messages(directory, names):
            if t0_bag is None:
                t0_bag = m.log_time_ns
            due = t0_wall + (m.log_time_ns - t0_bag) / 1e9 / rate
            while True:
                left = due - time.monotonic()
                if left <= 0:
                    break
                time.sleep(min(left, 0.001) if left > 0.0015 else 0)
            pubs[m.topic].publish(bytes(m.data))  # the recorded CDR, as received
            counts[m.topic] += 1
        time.sleep(0.2)  # let reliable writers deliver the tail before the participant goes away
    finally:
        node.destroy_node()
        runtime.shutdown()
    return counts


def replay_controller(directory: str | Path, scenario: str | None = None) -> dict[str, Any]:
    """Recompute every recorded command offline; returns the largest difference and counts."""
    from spline_msgs_py.signals import layouts_for

    from .scenario import load_scenario

    directory = Path(directory)
    scn = load_scenario(scenario) if scenario else scenario_from_bag(directory)
    ctl = scn.build_controller()
    plant, order = scn.plant_description, scn.reference.order
    lay = layouts_for(plant, order)
    ctl.reset()
    states: dict[float, np.ndarray] = {}
    refs: dict[float, np.ndarray] = {}
    recorded: dict[float, np.ndarray] = {}
    rejected = 0
    from spline_msgs_py.convert import MessageRejected, decode

    for m in read_messages(directory, ["/plant/state", "/reference", "/controller/command"]):
        msg = deserialize(m.data, m.type_name)
        try:
            if m.topic == "/controller/command":
                t, u = decode(msg, lay.command)
                recorded.setdefault(t, u)
            elif m.topic == "/plant/state":
                t, v = decode(msg, lay.state)
                states.setdefault(t, v[: plant.n_states])
            else:
                t, v = decode(msg, lay.reference)
                refs.setdefault(t, v.reshape(plant.n_outputs, order + 1))
        except MessageRejected:
            rejected += 1
    # The live controller computed exactly the samples it has a command for, in sample order.
    computed: dict[float, np.ndarray] = {}
    for t in sorted(recorded):
        if t in states and t in refs:
            computed[t] = ctl.update(t, scn.dt, states[t], refs[t])
    common = sorted(set(recorded) & set(computed))
    diff = max((float(np.max(np.abs(recorded[t] - computed[t]))) for t in common), default=float("nan"))
    return {"scenario": scn.name, "compared": len(common), "recorded": len(recorded), "computed": len(computed),
            "max_abs_diff": diff, "rejected": rejected}
