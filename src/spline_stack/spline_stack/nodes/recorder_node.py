"""Recorder node: every topic of the stack into an MCAP bag in rosbag2's layout.

``ros2 run spline_stack recorder_node --ros-args -p bag:=bags/run1 -p scenario:=NAME``. On a ROS 2
machine ``ros2 bag record -s mcap`` does the same job (the launch file uses it); this node is the
embedded default. The bag survives a kill -9 of this process up to the last flush (0.5 s by
default; ``spline-stack bag recover DIR`` repairs the unfinished file).

Disk full or an I/O error while writing (see ``docs/recording.md``, "Disk full"): the recorder
prints one line on stderr (``recorder: error: disk full at t = 33.2 s: ...``), puts
``"error": "disk full at t = 33.2 s"`` (t: sample time of the last ``/plant/state`` in the bag)
into its final JSON line, writes nothing more, releases the bag (so ``bag recover`` can repair
it at once) and stays alive until the run ends, counting what it drops (``"recorder_dropped"``,
per topic: handed to the writer but lost with the open chunk, or received after the failure).
It then exits 1. Staying alive keeps the run's peers unchanged: the plant finishes its run.

Lost peers: once the first ``/plant/state`` is in (the run has begun; start-up may take as long
as it takes), the recorder ends by itself when no message at all has arrived for
``peer_timeout`` seconds (default 10; finite and > 0): with exit code 0 if the plant's final
status (its ``/diagnostics`` with ``final`` = 1, sent at the end of its run) is in the bag, since
the run is over and recorded, else with exit code 1 and ``"error": "no message for 10 s
(peer_timeout) after t = ...: the plant is gone before the end of its run"``. Either way the bag
is finalised. ``spline-stack launch`` stops the recorder long before that.
"""
from __future__ import annotations

import dataclasses
import json
import sys
import time

from spline_msgs_py import runtime, topics
from spline_msgs_py.bag import BagWriter
from spline_msgs_py.bag.writer import BagWriteError
from spline_msgs_py.convert import decode
from spline_msgs_py.diagnostics import decode_statuses
from spline_msgs_py.msg import deserialize, schema_text
from spline_msgs_py.validate import timeout_parameter
from spline_msgs_py.node import ReadyReporter, declare_run_parameters, layouts_for

from ..scenario import parse_document_sections


RECORDER_DEPTH = 100_000  # samples kept per topic while the recorder catches up (100 s at 1 kHz)


class RecorderNode(runtime.Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        cfg = declare_run_parameters(self)
        bag = str(self.declare_parameter("bag", "", "output folder (must not exist)", read_only=True).value)
        if not bag:
            raise ValueError("bag: the output folder parameter is required")
        split = timeout_parameter(self.declare_parameter("split_seconds", 30.0, "start a new MCAP file every [s]",
                                                         read_only=True))
        flush = timeout_parameter(self.declare_parameter("flush_seconds", 0.5, "hand data to the OS at least every [s]",
                                                         read_only=True))
        rosbag2_version = self.declare_parameter(
            "rosbag2_version", 9, "metadata.yaml format: 9 (Jazzy), 8 (pre-Jazzy), 5 (Humble's ros2 bag reads it)",
            read_only=True).value
        scn = cfg.scenario
        full = parse_document_sections(scn)
        plant = full.plant_description
        lay = layouts_for(plant, full.reference.order)
        meta = {
            "scenario": scn.name, "mode": cfg.mode, "dt": scn.timing.dt, "duration": cfg.duration,
            "rate_hz": cfg.rate_hz, "settle_time": scn.settle_time,
            "layout./plant/state": lay.state.label, "layout./reference": lay.reference.label,
            "layout./controller/command": lay.command.label,
            "outputs": json.dumps(list(plant.outputs.names)), "inputs": json.dumps(list(plant.inputs.names)),
            "scenario_yaml": scn.to_yaml(),
        }
        self._state_layout = lay.state
        self.error: str | None = None  # "disk full at t = 33.2 s" once writing failed
        self.dropped: dict[str, int] = {}  # per topic: received, not in the bag
        self.writer = BagWriter(bag, split_seconds=split, flush_seconds=flush, metadata=meta,
                                rosbag2_version=rosbag2_version)
        self._cpu0: list[float] = []  # CPU time at the first message (run CPU without start-up)
        wait_for = [str(t) for t in self.declare_parameter(
            "wait_for_publishers", [""], "subscribe to /plant/state only once each of these topics has a matched "
            "publisher (this reader's view), so that the plant, which waits for the recorder among its "
            "subscribers, starts when every writer of the run is recorded from its first sample; [''] = none",
            read_only=True).value if t]
        for t in wait_for:
            topics.spec_for(t)  # a KeyError naming the topic and the known ones
        self.counts: dict[str, int] = {}
        self.subs: dict[str, object] = {}
        for spec in topics.TOPICS.values():
            q = spec.qos
            self.writer.add_topic(spec.name, spec.msg_type_name, schema_text(spec.msg_type_name),
                                  {"history": q.history, "depth": q.depth, "reliability": q.reliability,
                                   "durability": q.durability})
            self.counts[spec.name] = 0
            self.dropped[spec.name] = 0
            if spec is not topics.PLANT_STATE or not wait_for:
                self._subscribe(spec)
        self.peer_timeout = timeout_parameter(self.declare_parameter(
            "peer_timeout", 10.0, "once the first state is in: end after this many seconds without any message "
            "(exit 0 if the plant's final status was recorded, else 1) [s]", read_only=True))
        self._last_rx = 0.0  # monotonic time of the latest message since the first state (0: no state yet)
        self.plant_final = False  # the plant's final status (end of its run) is in the bag
        self.exit_code = 0
        self.create_timer(min(0.25, self.peer_timeout / 4), self._check_peers)
        self.ready = ReadyReporter(self, lambda: True)
        if wait_for:
            self.gate = ReadyReporter(self, lambda: all(self._writer_count(t) >= 1 for t in wait_for),
                                      lambda: self._subscribe(topics.PLANT_STATE), quiet=True)

    def _writer_count(self, topic: str) -> int:
        """Writers of ``topic`` matched by this node's reader, or (for /plant/state, not read yet)
        discovered by this node, so that the reader created next matches them at once."""
        sub = self.subs.get(topic)
        return sub.get_publisher_count() if sub is not None else self.count_publishers(topic)

    def _subscribe(self, spec: topics.TopicSpec) -> None:
        # Same reliability/durability as the topic (so it matches), but a deep reader history:
        # a reliable keep-last-10 reader loses samples whenever the recorder falls 10 behind.
        deep = dataclasses.replace(spec.qos, history="keep_last", depth=RECORDER_DEPTH)
        self.subs[spec.name] = self.create_subscription(spec.msg_type, spec.name, self._writer_for(spec.name), deep,
                                                        raw=True)

    def _writer_for(self, topic: str):
        write = self.writer.write
        counts = self.counts
        cpu0 = self._cpu0

        is_diagnostics = topic == topics.DIAGNOSTICS_TOPIC.name
        is_state = topic == topics.PLANT_STATE.name

        def on_raw(data: bytes) -> None:
            now = time.time_ns()
            if is_state or self._last_rx:  # the peer clock runs from the first state on (the run)
                self._last_rx = time.monotonic()
            if is_diagnostics and not self.plant_final:
                self.plant_final = _is_plant_final(data)
            if not cpu0:
                cpu0.append(time.process_time())
            if self.error is not None:  # the bag failed: drop, count, go on
                self.dropped[topic] += 1
                return
            try:
                write(topic, now, bytes(data), now)
            except BagWriteError as exc:
                self._write_failed(exc)
                self.dropped[topic] += 1
                return
            counts[topic] += 1

        return on_raw

    def _last_saved_state(self, at: str, none: str) -> str:
        """``at`` formatted with the sample time of the last state in the bag (``none`` if there is
        none; ``after N states`` if it does not decode)."""
        n_state, last = self.writer.saved(topics.PLANT_STATE.name)
        if last is None:
            return none
        try:
            return at.format(decode(last, self._state_layout)[0])
        except Exception:  # noqa: BLE001 - the state was recorded as received, whatever it was
            return f"after {n_state} states"

    def _check_peers(self) -> None:
        """End once nothing has arrived for ``peer_timeout`` s after recording began."""
        if not self._last_rx or time.monotonic() - self._last_rx < self.peer_timeout:
            return
        where = self._last_saved_state(" after t = {:.3f} s", "")
        if self.plant_final:
            self.get_logger().info(f"no message for {self.peer_timeout:g} s{where} and the plant's run is over: "
                                   "finalising the bag")
        else:
            message = (f"no message for {self.peer_timeout:g} s (peer_timeout){where}: the plant is gone before the "
                       "end of its run")
            self.error = self.error or message
            self.exit_code = 1
            print(f"recorder: error: {message}", file=sys.stderr, flush=True)
        self._last_rx = 0.0
        runtime.request_shutdown()

    def _write_failed(self, exc: BagWriteError) -> None:
        """Once: say why (stderr and the final report), release the bag, count the loss."""
        where = self._last_saved_state("at t = {:.1f} s", "before the first state was recorded")
        what = "disk full" if exc.disk_full else f"I/O error ({exc.strerror or exc})"
        self.error = f"{what} {where}"
        # messages handed to the writer after its last complete chunk are lost with the failure
        for name in self.counts:
            saved = self.writer.saved(name)[0]
            self.dropped[name] = self.counts[name] - saved
            self.counts[name] = saved
        try:
            self.writer.finish()  # releases the directory lock: `bag recover` may run now
        except BagWriteError:
            pass
        print(f"recorder: error: {self.error}: {exc}; dropping every message from now on",
              file=sys.stderr, flush=True)
        self.exit_code = 1  # runtime.run returns it: the run failed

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
        if self.error is None:
            try:
                self.writer.finish()
            except BagWriteError as exc:  # the summary or footer did not fit
                self._write_failed(exc)
        cpu = time.process_time()
        report = {"recorder_done": self.counts, "recorder_cpu_s": cpu,
                  "recorder_cpu_s_run": cpu - (self._cpu0[0] if self._cpu0 else 0.0)}
        if self.error is not None:
            report.update(error=self.error, recorder_dropped=self.dropped)
        print(json.dumps(report), flush=True)
        super().destroy_node()


def _is_plant_final(data: bytes) -> bool:
    """Does this ``/diagnostics`` message (CDR) carry the plant's final status?"""
    try:
        msg = deserialize(bytes(data), topics.DIAGNOSTICS_TOPIC.msg_type_name)
        return any(st.name == "plant" and st.values.get("final") == 1 for st in decode_statuses(msg))
    except Exception:  # noqa: BLE001 - a foreign or damaged status is recorded, not understood
        return False


def main(args: list[str] | None = None) -> int:
    return runtime.run(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
