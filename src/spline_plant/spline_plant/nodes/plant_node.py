"""Plant simulator node: ``ros2 run spline_plant plant_node --ros-args -p scenario:=NAME``.

Publishes its description on ``/plant/description`` (latched, once), ``/plant/state`` (x and y
at t = k dt; with measurement noise in the scenario's ``plant.noise``, the measured ones the
controller sees, see :mod:`spline_plant.noise`) and ``/clock``, applies the latest
``/controller/command`` with zero-order hold (see :mod:`spline_plant.stepper` for the late-command
and safe-command rules), publishes its counters on ``/diagnostics``, and exits when the run
is over.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np

from spline_msgs_py import runtime, topics
from spline_msgs_py.msg import Clock
from spline_msgs_py.validate import integer_parameter, timeout_parameter

from ..config import PlantConfig
from ..description import describe
from ..lockstep import GateAction, LatencyLog, LockstepRetry, RetryAction, StartGate
from ..stepper import LATE, SAFE, PlantStepper, StepperConfig, safe_command_values
from spline_msgs_py.node import (
    DiagnosticsPublisher, Rejections, Throttle, clock_cdr, declare_run_parameters, encode_cdr, layouts_for,
    publish_description, reader_qos, writer_qos,
)


#: realtime start-up: x_0 is published again every X0_REPEAT s [wall] until u_0 arrives
X0_REPEAT = 0.25


class PlantNode(runtime.Node):
    def __init__(self) -> None:
        super().__init__("plant")
        self.cfg = declare_run_parameters(self)
        scn = self.cfg.scenario
        wait_subs = integer_parameter(self.declare_parameter(
            "wait_for_subscribers", 1, "start once /plant/state has this many subscribers", read_only=True))
        wait_cmd_pubs = integer_parameter(self.declare_parameter(
            "wait_for_command_publishers", 0, "... and /controller/command this many publishers (so that the "
            "first commands are not sent before the controller's writer knows this reader)", read_only=True))
        wait_nodes = tuple(str(n) for n in self.declare_parameter(
            "wait_for_nodes", [""], "... and these nodes (by name) among the subscribers of /plant/state, "
            "e.g. ['recorder']: another subscriber (a `ros2 topic echo`) must not start the run before the "
            "recorder listens; [''] = none", read_only=True).value if n)
        startup_timeout = timeout_parameter(self.declare_parameter(
            "startup_timeout", 30.0, "give up waiting for subscribers after this [s]", read_only=True))
        self.gate = StartGate(wait_subs, wait_cmd_pubs, wait_nodes, startup_timeout, time.monotonic())
        safe = self.declare_parameter("safe_command", list(scn.realtime.safe_command or [0.0]),
                                      "command applied after command_timeout "
                                      "(one value per input, or a single value for all inputs; default "
                                      "[0.0]: all zeros)", read_only=True).value
        pcfg = PlantConfig.parse(scn.section("plant"))
        plant = pcfg.build()
        safe = safe_command_values(safe, plant.inputs.names)
        self.stepper = PlantStepper(plant, pcfg.initial_state(plant), StepperConfig(
            scn.timing.dt, scn.timing.substeps, self.cfg.duration, self.cfg.command_timeout, tuple(safe)),
            pcfg.perturbations(plant, scn.timing.dt))
        self.layouts = layouts_for(plant)
        self.description_pub = publish_description(self, describe(plant, pcfg.model))
        self.rejects = Rejections(self)
        self.state_pub = self.create_publisher(topics.PLANT_STATE.msg_type, topics.PLANT_STATE.name,
                                               writer_qos(topics.PLANT_STATE))
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK_TOPIC.name, writer_qos(topics.CLOCK_TOPIC))
        self.diag = DiagnosticsPublisher(self, scn.name)
        self.cmd_sub = self.create_subscription(topics.CONTROLLER_COMMAND.msg_type, topics.CONTROLLER_COMMAND.name,
                                                self.on_command, reader_qos(topics.CONTROLLER_COMMAND, self.cfg.mode), raw=True)
        self._dt_ns = int(round(scn.timing.dt * 1e9))
        self._cpu0 = 0.0
        self.published = 0
        max_retries = integer_parameter(self.declare_parameter(
            "lockstep_retries", 5, "lockstep: resend x_k this many times (one per timeout) before "
            "applying the safe command", read_only=True))
        self.started = False
        period = 1.0 / self.cfg.rate_hz if self.cfg.mode == "realtime" else 0.05
        self.timer = self.create_timer(period, self.on_timer)
        self.create_timer(0.5, lambda: self.started and self.diag.publish(self.stepper.t, self.counters()))
        self.latency = LatencyLog(self.stepper.cfg.n_steps + 1)  # first send of x_k -> its command
        self._t_first = 0.0
        self._x0_repeats = 0  # realtime: repeats of x_0 while waiting for u_0
        # lockstep: no command within max(command_timeout, 1 s) of wall time -> resend x_k, then the safe rule
        self.retry = LockstepRetry(max(self.cfg.command_timeout, 1.0), max_retries, time.monotonic())
        self._reported = False
        self.error = ""  # why the run failed, for the final report (empty: it did not)
        self.exit_code = 0
        self._late_log = Throttle(1.0)

    # -- helpers ---------------------------------------------------------------------------------
    def publish_sample(self) -> None:
        # x_k first (the controller waits for it), then /clock = t_k; both as CDR bytes
        st = self.stepper
        data = encode_cdr(self.layouts.state, st.t, np.concatenate(st.measured()))
        now = time.monotonic()
        self.retry.sent(now)
        self.latency.record_sent(st.k, now)  # the first send of x_k only; a resend keeps its time
        self.state_pub.publish(data)
        self.clock_pub.publish(clock_cdr(st.k * self._dt_ns))
        self.published += 1

    def counters(self) -> dict[str, float]:
        c = dict(self.stepper.counters)
        c["states_published"] = self.published
        c["state_retransmits"] = self.retry.retransmits + self._x0_repeats
        c["timer_missed"] = getattr(self.timer, "missed", 0)
        c["rejected_total"] = self.rejects.total
        c["safe_command_active"] = int(self.stepper.last_status == SAFE)
        c.update(self.rejects.counts)
        return c

    def finish(self) -> None:
        """End of the run (or of the wait for peers): report, then stop spinning; the final
        diagnostics go out from :meth:`destroy_node`, while the context is still valid."""
        if self._reported:
            return
        self._reported = True
        report = self.counters()
        report.update(self.latency.summary())
        wall = time.monotonic() - self._t_first if self.started else 0.0  # no run: no wall time
        if self.error:
            report["error"] = self.error
        report.update(wall_s=wall, steps_per_s=self.stepper.counters["steps"] / wall if wall > 0 else 0.0,
                      cpu_s=time.process_time(), cpu_s_run=time.process_time() - self._cpu0)
        print(json.dumps({"plant_done": report}), flush=True)
        self.timer.cancel()
        runtime.request_shutdown()

    def destroy_node(self) -> None:
        try:
            if hasattr(self, "diag"):  # start-up got that far
                self.finish()
                self.diag.publish_final(self.stepper.t, self.counters())
        finally:
            super().destroy_node()

    def try_start(self) -> bool:
        if self.started:
            return True
        seen = (self.state_pub.get_subscription_count(), self.cmd_sub.get_publisher_count(),
                {i.node_name for i in self.get_subscriptions_info_by_topic(topics.PLANT_STATE.name)}
                if self.gate.nodes else frozenset())
        action = self.gate.poll(*seen, time.monotonic())
        if action is GateAction.GIVE_UP:  # a start-up failure: exit 1 with the reason in the report
            self.error = f"start-up: {self.gate.shortfall(*seen)}"
            self.exit_code = 1
            self.get_logger().error(self.error)
            self.finish()
        if action is not GateAction.START:
            return False
        self.started = True
        self._t_first = time.monotonic()
        self._cpu0 = time.process_time()
        self.publish_sample()  # x_0 at t_0
        return True

    def step_and_publish(self) -> None:
        self.retry.advanced()
        previous = self.stepper.last_status
        status = self.stepper.advance()
        if (status == SAFE) != (previous == SAFE):  # entering or leaving the safe command: tell now
            self.diag.publish(self.stepper.t, self.counters())
            self.get_logger().warn(f"t={self.stepper.t:.3f}: {'applying the safe command' if status == SAFE else 'controller back'}")
        if status in (LATE, SAFE) and self._late_log():
            self.get_logger().warn(f"t={self.stepper.t:.3f}: command {status} "
                                   f"(misses {self.stepper.counters['deadline_misses']})")
        if self.stepper.done:
            self.publish_sample()
            self.finish()
            return
        self.publish_sample()


    # -- callbacks ------------------------------------------------------------------------------
    def on_command(self, msg) -> None:
        got = self.rejects.decode(topics.CONTROLLER_COMMAND.name, msg, self.layouts.command)
        if got is None:
            return
        t, u = got
        self.latency.record_command(int(round(t / self.stepper.cfg.dt)), time.monotonic())
        self.stepper.command(t, u)
        if self.cfg.mode == "lockstep" and self.started and not self.stepper.done and self.stepper.has_current_command():
            self.step_and_publish()

    def on_timer(self) -> None:
        if not self.started:
            if self.try_start() and self.cfg.mode == "realtime":
                self.timer.reset()  # x_0 just sent: the first tick is one period later (a full period for u_0)
            return
        if self.stepper.done:
            return
        if self.cfg.mode == "realtime":
            if self.stepper.k == 0 and not self.stepper.has_current_command():
                waited = time.monotonic() - self._t_first
                if waited < max(self.cfg.command_timeout, 1.0):
                    # the fixed rate starts with the loop closed: u_0 is the controller's first
                    # answer. x_0 is repeated every X0_REPEAT s meanwhile (counted as a
                    # retransmit): the reference answers a repeated state with r(t_k) again and
                    # the controller from its cache, so a first sample or reference that a new
                    # match did not deliver is made good within X0_REPEAT
                    if waited >= X0_REPEAT * (self._x0_repeats + 1):
                        self._x0_repeats += 1
                        self.publish_sample()
                    return
            self.step_and_publish()
            return
        # lockstep, no command for t_k yet: after each timeout resend x_k (the controller answers a
        # repeated t_k with its cached command); once the resends are used up, apply the safe rule
        action = self.retry.poll(time.monotonic())
        if action is RetryAction.RESEND:
            self.publish_sample()
        elif action is RetryAction.GIVE_UP:
            self.step_and_publish()


def main(args: list[str] | None = None) -> int:
    return runtime.run(PlantNode, args)


if __name__ == "__main__":
    sys.exit(main())
