"""Reference generator node: ``ros2 run spline_controller reference_node``.

Waits for the plant's description (``/plant/description``: the names and units of its outputs,
and the nominal model a reference model is designed from, e.g. the aircraft's (6.24)), then publishes ``/reference`` (y_d and the derivatives the controller needs) on the plant's sample
clock: on each ``/plant/state`` at ``t_k`` it publishes ``r(t_{k+1})`` one sample ahead (and
``r(t_k)`` if that one was never sent, e.g. at the start), so the reference is normally waiting
when the next state reaches the controller. Times are exact sample times ``k dt``.
"""
from __future__ import annotations

import sys
import time

from spline_msgs_py import runtime, topics
from spline_msgs_py.validate import integer_parameter
from spline_msgs_py.node import (
    DiagnosticsPublisher, ReadyReporter, Rejections, ReportingNode, encode_cdr, layouts_for, reader_qos,
    wait_for_description, writer_qos,
)

from ..builders import build_reference
from ..config import ReferenceConfig
from ..sync import ReferenceSchedule


class ReferenceNode(ReportingNode, runtime.Node):
    done_key = "reference_done"

    def __init__(self) -> None:
        super().__init__("reference")
        scn = self.cfg.scenario
        self.dt = scn.timing.dt
        plant = wait_for_description(self)  # output names and units; the nominal model of a reference model
        self.reference = build_reference(ReferenceConfig.parse(scn.section("reference")), plant, self.dt)
        self.layouts = layouts_for(plant, self.reference.order)
        self.rejects = Rejections(self)
        lookahead = int(self.declare_parameter(
            "lookahead", 0, "samples of the reference sent ahead of the state: 1..63, 0 = auto (1 in lockstep, "
            "10 in realtime, so a late reference never holds up a command)", read_only=True).value)
        if not 0 <= lookahead <= 63:
            raise ValueError(f"lookahead: must be 0 (auto) or 1..63 (the controller buffers 64), got {lookahead}")
        self.lookahead = lookahead or (1 if self.cfg.mode == "lockstep" else 10)
        self.schedule = ReferenceSchedule(self.lookahead)
        self.published = 0
        self.pub = self.create_publisher(topics.REFERENCE.msg_type, topics.REFERENCE.name, writer_qos(topics.REFERENCE))
        self.diag = DiagnosticsPublisher(self, scn.name)
        self._cpu0: float | None = None  # CPU time at the first state (run CPU without start-up)
        self.create_timer(1.0, self.publish_diagnostics)
        need = integer_parameter(self.declare_parameter("ready_subscribers", 0, "subscribe to /plant/state and report READY once "
                                          "/reference has this many subscribers"))
        need_state = integer_parameter(self.declare_parameter(
            "ready_state_publishers", 0, "... and this node has discovered this many /plant/state writers (so that "
            "its new reader matches them at once)", read_only=True))
        self.ready = ReadyReporter(self, lambda: self.pub.get_subscription_count() >= need
                                   and self.count_publishers(topics.PLANT_STATE.name) >= need_state,
                                   self._subscribe_state)

    def _subscribe_state(self) -> None:
        """The last endpoint: a plant that waits for this node among its subscribers starts only
        once the reference's readers are matched."""
        self.create_subscription(topics.PLANT_STATE.msg_type, topics.PLANT_STATE.name, self.on_state,
                                 reader_qos(topics.PLANT_STATE, self.cfg.mode), raw=True)  # CDR bytes into convert.decode

    def send(self, k: int) -> None:
        t = k * self.dt
        self.pub.publish(encode_cdr(self.layouts.reference, t, self.reference.evaluate(t).ravel()))
        self.published += 1

    def on_state(self, msg) -> None:
        if self._cpu0 is None:
            self._cpu0 = time.process_time()
        got = self.rejects.decode(topics.PLANT_STATE.name, msg, self.layouts.state)
        if got is None:
            return
        for j in self.schedule.on_state(int(round(got[0] / self.dt))):  # r(t_k) .. r(t_{k+L}), each once
            self.send(j)

    def counters(self) -> dict[str, float]:
        c = {"references_published": self.published, "references_resent": self.schedule.resent,
             "rejected_total": self.rejects.total}
        c.update(self.rejects.counts)
        return c

    def sample_time(self) -> float:
        return max(self.schedule.last_sent, 0) * self.dt


def main(args: list[str] | None = None) -> int:
    return runtime.run(ReferenceNode, args)


if __name__ == "__main__":
    sys.exit(main())
