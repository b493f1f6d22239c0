"""Spline adaptive controller node: ``ros2 run spline_controller controller_node``.

Subscribes ``/plant/state`` and ``/reference``, computes the command for sample ``t_k`` once it
holds both ``x_k`` and ``r(t_k)`` (:class:`spline_controller.sync.SampleSync`), and publishes it on
``/controller/command`` tagged with the same ``t_k``. Malformed, wrong-length or non-finite
messages are rejected, counted and logged (throttled); the loop goes on.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np

from spline_msgs_py import runtime, topics
from spline_plant.nodes.common import (
    DiagnosticsPublisher, ReadyReporter, Rejections, declare_run_parameters, encode_cdr, layouts_for, writer_qos,
)

from ..builders import build_controller, build_reference
from ..sync import SampleSync


class ControllerNode(runtime.Node):
    def __init__(self) -> None:
        super().__init__("controller")
        self.cfg = declare_run_parameters(self)
        scn = self.cfg.scenario
        plant = scn.build_plant()  # names, units and the model used for offline fits
        self.dt = scn.dt
        self.controller = build_controller(scn, plant)
        order = build_reference(scn).order
        self.layouts = layouts_for(plant, order)
        self.n_out, self.order = plant.n_outputs, order
        self.n_x = plant.n_states
        self._warm_up(plant)
        self.sync = SampleSync()
        self.rejects = Rejections(self)
        self.published = 0
        self.resent = 0
        self.cmd_pub = self.create_publisher(topics.CONTROLLER_COMMAND.msg_type, topics.CONTROLLER_COMMAND.name,
                                             writer_qos(topics.CONTROLLER_COMMAND))
        self.diag = DiagnosticsPublisher(self, topics.CONTROLLER_DIAGNOSTICS)
        # raw: CDR bytes straight into convert.decode (no IDL deserialization on the hot path)
        self.create_subscription(topics.PLANT_STATE.msg_type, topics.PLANT_STATE.name, self.on_state,
                                 topics.PLANT_STATE.qos, raw=True)
        self.ref_sub = self.create_subscription(topics.REFERENCE.msg_type, topics.REFERENCE.name, self.on_reference,
                                                topics.REFERENCE.qos, raw=True)
        self.create_timer(1.0, self.publish_diagnostics)
        need_cmd = int(self.declare_parameter("ready_command_subscribers", 0,
                                              "report READY once /controller/command has this many subscribers").value)
        need_ref = int(self.declare_parameter("ready_reference_publishers", 0,
                                              "... and /reference this many publishers").value)
        self.ready = ReadyReporter(self, lambda: self.cmd_pub.get_subscription_count() >= need_cmd
                                   and self.ref_sub.get_publisher_count() >= need_ref)
        self._last_t = None
        self._last_u = None
        self._cpu0: float | None = None  # CPU time at the first state (run CPU without start-up)

    def _warm_up(self, plant) -> None:
        """One throw-away update (compiles kernels, fills caches), then reset."""
        r = np.zeros((self.n_out, self.order + 1))
        self.controller.update(0.0, self.dt, np.asarray(plant.default_x0(), float), r)
        self.controller.reset()

    def on_state(self, msg) -> None:
        if self._cpu0 is None:
            self._cpu0 = time.process_time()
        got = self.rejects.decode(topics.PLANT_STATE.name, msg, self.layouts.state)
        if got is None:
            return
        if got[0] == self._last_t:  # a retransmitted state (lockstep retry): resend, do not re-adapt
            self.cmd_pub.publish(encode_cdr(self.layouts.command, self._last_t, self._last_u))
            self.resent += 1
            return
        self.compute(self.sync.add_state(got[0], got[1][: self.n_x]))

    def on_reference(self, msg) -> None:
        got = self.rejects.decode(topics.REFERENCE.name, msg, self.layouts.reference)
        if got is not None:
            self.compute(self.sync.add_reference(got[0], got[1].reshape(self.n_out, self.order + 1)))

    def compute(self, match) -> None:
        if match is None:
            return
        t, x, r = match
        u = self.controller.update(t, self.dt, x, r)
        self.cmd_pub.publish(encode_cdr(self.layouts.command, t, u))
        self.published += 1
        self._last_t, self._last_u = t, u

    def counters(self) -> dict[str, float]:
        c: dict[str, float] = {"commands_published": self.published + self.resent, "commands_resent": self.resent,
                               "rejected_total": self.rejects.total}
        c.update(self.rejects.counts)
        c.update(self.sync.counters)
        diag = getattr(self.controller, "diagnostics", None)
        if diag is not None:
            c.update({f"controller_{k}": v for k, v in diag().items()})
        return c

    def publish_diagnostics(self) -> None:
        self.diag.publish(self.published * self.dt, self.counters())

    def destroy_node(self) -> None:
        try:
            if not hasattr(self, "diag"):  # start-up failed half-way: nothing to report
                return
            self.publish_diagnostics()
            cpu = time.process_time()
            print(json.dumps({"controller_done": {"cpu_s": cpu, "cpu_s_run": cpu - (self._cpu0 or 0.0)}}), flush=True)
        finally:
            super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return runtime.run(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
