"""Recorder node: every topic of the stack into an MCAP bag in rosbag2's layout.

``ros2 run spline_stack recorder_node --ros-args -p bag:=bags/run1 -p scenario:=NAME``. On a ROS 2
machine ``ros2 bag record -s mcap`` does the same job (the launch file uses it); this node is the
embedded default. The bag survives a kill -9 of this process up to the last flush (0.5 s by
default; ``spline-stack bag recover DIR`` repairs the unfinished file).
"""
from __future__ import annotations

import dataclasses
import json
import sys
import time

import yaml

from spline_msgs_py import runtime, topics
from spline_msgs_py.bag import BagWriter
from spline_msgs_py.msg import schema_text
from spline_plant.nodes.common import ReadyReporter, declare_run_parameters, layouts_for


RECORDER_DEPTH = 100_000  # samples kept per topic while the recorder catches up (100 s at 1 kHz)


class RecorderNode(runtime.Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        cfg = declare_run_parameters(self)
        bag = str(self.declare_parameter("bag", "", "output folder (must not exist)", read_only=True).value)
        if not bag:
            raise ValueError("bag: the output folder parameter is required")
        split = float(self.declare_parameter("split_seconds", 30.0, "start a new MCAP file every [s]",
                                             read_only=True).value)
        flush = float(self.declare_parameter("flush_seconds", 0.5, "hand data to the OS at least every [s]",
                                             read_only=True).value)
        rosbag2_version = self.declare_parameter(
            "rosbag2_version", 9, "metadata.yaml format: 9 (Jazzy), 8 (pre-Jazzy), 5 (Humble's ros2 bag reads it)",
            read_only=True).value
        scn = cfg.scenario
        plant = scn.build_plant()
        order = int(scn.raw.get("reference", {}).get("order", 2))
        lay = layouts_for(plant, order)
        meta = {
            "scenario": scn.name, "mode": cfg.mode, "dt": scn.dt, "duration": cfg.duration,
            "rate_hz": cfg.rate_hz, "settle_time": scn.settle_time,
            "layout./plant/state": lay.state.label, "layout./reference": lay.reference.label,
            "layout./controller/command": lay.command.label,
            "outputs": json.dumps(list(plant.outputs.names)), "inputs": json.dumps(list(plant.inputs.names)),
            "scenario_yaml": yaml.safe_dump(scn.raw, sort_keys=False),
        }
        self.writer = BagWriter(bag, split_seconds=split, flush_seconds=flush, metadata=meta,
                                rosbag2_version=rosbag2_version)
        self._cpu0: list[float] = []  # CPU time at the first message (run CPU without start-up)
        self.counts: dict[str, int] = {}
        for spec in topics.TOPICS.values():
            q = spec.qos
            self.writer.add_topic(spec.name, spec.msg_type_name, schema_text(spec.msg_type_name),
                                  {"history": q.history, "depth": q.depth, "reliability": q.reliability,
                                   "durability": q.durability})
            # Same reliability/durability as the topic (so it matches), but a deep reader history:
            # a reliable keep-last-10 reader loses samples whenever the recorder falls 10 behind.
            deep = dataclasses.replace(q, history="keep_last", depth=RECORDER_DEPTH)
            self.create_subscription(spec.msg_type, spec.name, self._writer_for(spec.name), deep, raw=True)
            self.counts[spec.name] = 0
        self.ready = ReadyReporter(self, lambda: True)

    def _writer_for(self, topic: str):
        write = self.writer.write
        counts = self.counts
        cpu0 = self._cpu0

        def on_raw(data: bytes) -> None:
            now = time.time_ns()
            if not cpu0:
                cpu0.append(time.process_time())
            write(topic, now, bytes(data), now)
            counts[topic] += 1

        return on_raw

    def destroy_node(self) -> None:
        if not hasattr(self, "writer"):  # start-up failed before the bag existed
            super().destroy_node()
            return
        try:
            # drain what is already queued, then finalise the bag
            deadline = time.monotonic() + 0.3
            while time.monotonic() < deadline:
                runtime.spin_once(self, timeout_sec=0.05)
        except Exception:  # noqa: BLE001 - shutting down; finalising the bag matters more
            pass
        self.writer.finish()
        cpu = time.process_time()
        print(json.dumps({"recorder_done": self.counts, "recorder_cpu_s": cpu,
                          "recorder_cpu_s_run": cpu - (self._cpu0[0] if self._cpu0 else 0.0)}), flush=True)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return runtime.run(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
