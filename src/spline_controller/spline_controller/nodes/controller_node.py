"""Spline adaptive controller node: ``ros2 run spline_controller controller_node``.

Builds its controller from the plant's description (``/plant/description``: names, units and
the nominal model; it waits for it at start-up). Subscribes ``/plant/state`` and ``/reference``,
computes the command for sample ``t_k`` once it
holds both ``x_k`` and ``r(t_k)`` (:class:`spline_controller.sync.SampleSync`), and publishes it on
``/controller/command`` tagged with the same ``t_k``. Malformed, wrong-length or non-finite
messages are rejected, counted and logged (throttled); the loop goes on.

Live gains: every tunable gain of the controller (``controller.tunables()``, e.g. ``lam`` and
``f_hat.gamma``) is a parameter ``gain.<name>`` that is not read-only, declared with the
scenario's value. An on-set-parameters callback validates each new value (number, finite, in
range) and applies it from the next update, or rejects it with a reason; a bad value given at
start-up (``-p gain.lam:=-1.0``) fails start-up naming the parameter. Each accepted change is
logged once and published at once in the node's diagnostics, whose ``gain.<name>`` entries
always carry the values in effect (that status is stamped with the sample from which the new
value applies; ``gain_changes`` counts the accepted changes). Everything else (scenario, mode,
...) is read-only.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from spline_msgs_py import runtime, topics
from spline_msgs_py.validate import integer_parameter
from spline_msgs_py.node import (
    DiagnosticsPublisher, ReadyReporter, Rejections, ReportingNode, encode_cdr, layouts_for, reader_qos,
    wait_for_description, writer_qos,
)

from ..builders import build_controller
from ..config import BuildContext, ControllerConfig, ReferenceConfig
from ..sync import SampleSync

#: Prefix of the live-gain parameters (``gain.<tunable name>``).
GAIN_PREFIX = "gain."


class ControllerNode(ReportingNode, runtime.Node):
    done_key = "controller_done"

    def __init__(self) -> None:
        super().__init__("controller")
        scn = self.cfg.scenario
        ref_cfg = ReferenceConfig.parse(scn.section("reference"))
        order = ref_cfg.order
        plant = wait_for_description(self)  # names, units and nominal model of the plant
        self.dt = scn.timing.dt
        self.controller = build_controller(ControllerConfig.parse(scn.section("controller")), plant,
                                           BuildContext(order, ref_cfg.type))
        self.layouts = layouts_for(plant, order)
        self.n_out, self.order = plant.n_outputs, order
        self.n_x = plant.n_states
        self._warm_up(plant)
        self.published = 0
        self.gain_changes = 0
        self._declare_gains()
        self.sync = SampleSync()
        self.rejects = Rejections(self)
        self.resent = 0
        self.cmd_pub = self.create_publisher(topics.CONTROLLER_COMMAND.msg_type, topics.CONTROLLER_COMMAND.name,
                                             writer_qos(topics.CONTROLLER_COMMAND))
        self.diag = DiagnosticsPublisher(self, scn.name)
        # raw: CDR bytes straight into convert.decode (no IDL deserialization on the hot path)
        self.ref_sub = self.create_subscription(topics.REFERENCE.msg_type, topics.REFERENCE.name, self.on_reference,
                                                reader_qos(topics.REFERENCE, self.cfg.mode), raw=True)
        self.create_timer(1.0, self.publish_diagnostics)
        need_cmd = integer_parameter(self.declare_parameter("ready_command_subscribers", 0,
                                              "subscribe to /plant/state and report READY once /controller/command "
                                              "has this many subscribers", read_only=True))
        need_ref = integer_parameter(self.declare_parameter("ready_reference_publishers", 0,
                                              "... and /reference this many publishers", read_only=True))
        need_state = integer_parameter(self.declare_parameter(
            "ready_state_publishers", 0, "... and this node has discovered this many /plant/state writers (so that "
            "its new reader matches them at once)", read_only=True))
        self.ready = ReadyReporter(self, lambda: self.cmd_pub.get_subscription_count() >= need_cmd
                                   and self.ref_sub.get_publisher_count() >= need_ref
                                   and self.count_publishers(topics.PLANT_STATE.name) >= need_state,
                                   self._subscribe_state)
        self._last_t = None
        self._last_u = None
        self._cpu0: float | None = None  # CPU time at the first state (run CPU without start-up)
        self.publish_diagnostics()  # at once: a recording starts with the gains in effect before any change

    def _subscribe_state(self) -> None:
        """The last endpoint: a plant that waits for this node among its subscribers starts only
        once the command and reference links are matched."""
        self.create_subscription(topics.PLANT_STATE.msg_type, topics.PLANT_STATE.name, self.on_state,
                                 reader_qos(topics.PLANT_STATE, self.cfg.mode), raw=True)

    def _warm_up(self, plant) -> None:
        """One throw-away update (compiles kernels, fills caches), then reset."""
        r = np.zeros((self.n_out, self.order + 1))
        self.controller.update(0.0, self.dt, np.asarray(plant.x0, float), r)
        self.controller.reset()

    # -- live gains ----------------------------------------------------------------------------
    def _declare_gains(self) -> None:
        """``gain.<name>`` for every tunable gain, default the scenario's value. The callback is
        registered first, so a start-up override is vetted (and applied) like a later change."""
        self.add_on_set_parameters_callback(self._on_set_parameters)
        descriptions = self.controller.tunable_descriptions()
        for name, value in self.controller.tunables().items():
            self.declare_parameter(GAIN_PREFIX + name, value, f"{descriptions[name]} (live: applies from the next "
                                   "update)")

    def _on_set_parameters(self, params: list) -> runtime.SetParametersResult:
        """Validate and apply ``gain.*`` values, all or none (other parameters are not vetted here)."""
        gains = [(p.name[len(GAIN_PREFIX):], p.value) for p in params if p.name.startswith(GAIN_PREFIX)]
        if not gains:
            return runtime.SetParametersResult(successful=True)
        before = self.controller.tunables()
        applied: list[tuple[str, float, float]] = []
        try:
            for name, value in gains:
                if name not in before:
                    raise ValueError(f"{name}: not a tunable gain of this controller")
                old = self.controller.tunables()[name]
                applied.append((name, old, self.controller.set_tunable(name, value, dt=self.dt)))
        except ValueError as exc:
            for name, old, _ in reversed(applied):  # back through states that were accepted on the way
                self.controller.set_tunable(name, old, dt=self.dt)
            return runtime.SetParametersResult(successful=False, reason=f"{GAIN_PREFIX}{exc}")
        changed = [(n, old, new) for n, old, new in applied if new != old]
        if changed:
            k = self.published
            for name, old, new in changed:
                self.get_logger().info(f"{GAIN_PREFIX}{name}: {old!r} -> {new!r} from sample {k} "
                                       f"(t = {k * self.dt:.9g} s)")
            self.gain_changes += len(changed)
            if hasattr(self, "diag"):  # after start-up: the change into the recording at once
                self.publish_diagnostics()
        return runtime.SetParametersResult(successful=True)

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
        c["gain_changes"] = self.gain_changes
        c.update({f"{GAIN_PREFIX}{k}": v for k, v in self.controller.tunables().items()})
        return c

    def sample_time(self) -> float:
        return self.published * self.dt


def main(args: list[str] | None = None) -> int:
    return runtime.run(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
