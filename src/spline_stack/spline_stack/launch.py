"""``spline-stack launch``: the three nodes as separate processes plus the recorder.

Start order, each step gated on an event rather than a delay:

1. recorder (prints ``READY recorder`` once its subscriptions exist);
2. plant, which publishes its description on ``/plant/description`` (latched) at once, and
   ``x_0`` only when ``/plant/state`` has three subscribers, among them the recorder, the
   controller and the reference by name (so that another subscriber, a ``ros2 topic echo``,
   cannot start the run before the recorder listens), and its ``/controller/command``
   subscription sees the controller;
3. reference and controller, which build themselves from the plant's description and subscribe
   to ``/plant/state`` last, once their own links are matched (the reference's writer sees the
   recorder and the controller; the controller's sees the recorder and the plant, and its
   reader the reference), then print ``READY``. So the plant, which waits for both among its
   subscribers by name, cannot start the run before the whole loop is connected.

The plant exits at the end of the run; the launcher then stops the controller and reference
(SIGINT), and the recorder last, which finalises the bag. SIGINT to the launcher does the same
at once. A ROS 2 machine can use ``launch/stack.launch.py`` instead (``ros2 bag record -s mcap``).

Every node's exit code is reported (``returncodes``); ``failed`` lists each node that exited
non-zero or was killed by a signal, and the command line exits 1 if any did.

``backend`` picks the middleware of every node (``"rclpy"``, the default where rclpy is
importable, or ``"cyclone"``, the project's adapter), or of each node separately
(``{"plant": "cyclone", "controller": "rclpy", ...}``): the nodes speak the same RTPS wire, so
a mixed stack runs as one.

``realtime_priority=P`` (off by default; needs root or ``CAP_SYS_NICE``) runs the loop's
threads with ``SCHED_FIFO``: controller ``P+2`` (it must answer first), plant ``P+1``, reference
``P`` (it has a whole period of slack); the recorder keeps normal priority (deep queues).
"""
from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from spline_msgs_py.msg._backend import BACKENDS, backend_for

from .errors import StackError
from .launch_support import BagPathError

__all__ = ["LaunchError", "NodeProcess", "launch", "node_command", "node_backends", "describe_exit"]

NODE_MODULES = {
    "plant": "spline_plant.nodes.plant_node",
    "controller": "spline_controller.nodes.controller_node",
    "reference": "spline_controller.nodes.reference_node",
    "recorder": "spline_stack.nodes.recorder_node",
}


class LaunchError(StackError, RuntimeError):
    pass


def node_backends(backend: "str | Mapping[str, str] | None") -> dict[str, str | None]:
    """Backend of each node: one name for all, a mapping per node (missing nodes: the default),
    or None (each node's own default: ``SPLINE_STACK_BACKEND`` or rclpy where importable).

    Raises
    ------
    LaunchError
        For an unknown backend or node name (the message names it).
    """
    if backend is None or isinstance(backend, str):
        chosen = {name: backend for name in NODE_MODULES}
    else:
        unknown = sorted(set(backend) - set(NODE_MODULES))
        if unknown:
            raise LaunchError(f"backend: unknown node(s) {unknown}; nodes are {sorted(NODE_MODULES)}")
        chosen = {name: backend.get(name) for name in NODE_MODULES}
    for name, b in chosen.items():
        if b is not None and b not in BACKENDS:
            raise LaunchError(f"backend: {b!r} for {name} is not one of {BACKENDS}")
    return chosen


def describe_exit(returncode: int | None) -> str:
    """``"exit 0"``, ``"exit 2"``, ``"killed by SIGKILL"`` or ``"still running"``."""
    if returncode is None:
        return "still running"
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exit {returncode}"


def node_command(name: str, params: dict[str, object]) -> list[str]:
    """``python -m <module> --ros-args -p k:=v ...`` for one node."""
    cmd = [sys.executable, "-m", NODE_MODULES[name], "--ros-args"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={json.dumps(v) if not isinstance(v, str) else v}"]
    return cmd


@dataclass
class NodeProcess:
    """A node process whose stdout lines are collected by a thread (for READY and results)."""

    name: str
    proc: subprocess.Popen
    lines: "queue.Queue[str]" = field(default_factory=queue.Queue)
    output: list[str] = field(default_factory=list)

    @classmethod
    def start(cls, name: str, params: dict[str, object], env: dict[str, str], log_dir: Path | None) -> "NodeProcess":
        stderr = open(log_dir / f"{name}.log", "w") if log_dir else subprocess.DEVNULL  # noqa: SIM115
        proc = subprocess.Popen(node_command(name, params), stdout=subprocess.PIPE, stderr=stderr, text=True,
                                env=env, start_new_session=True)
        np_ = cls(name, proc)
        threading.Thread(target=np_._pump, daemon=True).start()
        return np_

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.output.append(line.rstrip("\n"))
            self.lines.put(line)

    def wait_line(self, prefix: str, timeout: float, watch: Sequence["NodeProcess"] = ()) -> str:
        """The first line starting with ``prefix``; a :class:`LaunchError` on timeout, or if this
        process or one of ``watch`` (the processes it depends on) exits first."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise LaunchError(f"{self.name}: no '{prefix}' within {timeout} s")
            try:
                line = self.lines.get(timeout=min(left, 0.2))
            except queue.Empty:
                for p in (self, *watch):
                    if p.proc.poll() is not None:
                        raise LaunchError(f"{p.name} exited with {p.proc.returncode} before "
                                          f"{self.name}'s '{prefix}'") from None
                continue
            if line.startswith(prefix):
                return line

    def stop(self, timeout: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def result(self, key: str) -> dict | None:
        for line in reversed(self.output):
            if line.startswith("{") and key in line:
                try:
                    return json.loads(line)[key]
                except (json.JSONDecodeError, KeyError):
                    return None
        return None


def _cpu(p: NodeProcess, key: str = "cpu_s") -> float | None:
    """CPU seconds a node reported when it ended: ``cpu_s`` (whole process) or ``cpu_s_run``
    (since its first sample: the run without start-up)."""
    for line in reversed(p.output):
        if line.startswith("{") and key in line:
            d = json.loads(line)
            for v in d.values():
                if isinstance(v, dict) and key in v:
                    return float(v[key])
            if f"recorder_{key}" in d:
                return float(d[f"recorder_{key}"])
    return None


def launch(
    scenario: str, *, mode: str = "realtime", duration: float = 0.0, bag: Path | None = None,
    rate_hz: float = 0.0, log_dir: Path | None = None, startup_timeout: float = 60.0,
    extra_params: dict[str, dict[str, object]] | None = None, on_started=None, realtime_priority: int = 0,
    backend: "str | Mapping[str, str] | None" = None,
) -> dict:
    """Run one scenario as four processes; return the plant's and recorder's final counters.

    ``on_started(procs)`` (tests) is called once the plant process is started (its run begins
    when the controller and reference are ready). ``realtime_priority``
    (0 = off): ``SCHED_FIFO`` base priority, see the module docstring. The result holds each
    node's CPU seconds (``cpu_s``) and those since its first sample (``cpu_run_s``: the run
    without start-up).
    """
    backends = node_backends(backend)
    if not 0 <= int(realtime_priority) <= 97:
        raise LaunchError(f"realtime_priority: must be 0 (off) or 1..97 (the controller gets +2), "
                          f"got {realtime_priority}")
    prio = {}
    if realtime_priority:
        p0 = int(realtime_priority)
        prio = {"reference": {"realtime_priority": p0}, "plant": {"realtime_priority": p0 + 1},
                "controller": {"realtime_priority": p0 + 2}}
    from .scenario import load_scenario, scenario_path

    scn = load_scenario(scenario)
    scn.plant_description  # noqa: B018  (builds the plant: a bad plant section fails here, naming the field)
    path = str(scenario_path(scenario).resolve())
    if bag is None:
        bag = Path("bags") / f"{scn.name}_{mode}_{time.strftime('%Y%m%d_%H%M%S')}"
    bag = Path(bag)
    if bag.exists():
        raise BagPathError(f"bag: {bag} already exists; nothing was overwritten. Pass a new --bag, or none "
                           "for a fresh bags/NAME_MODE_TIME")
    if log_dir is None:
        log_dir = bag.parent / f".{bag.name}.logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    common = {"scenario": path, "mode": mode, "duration": float(duration), "rate_hz": float(rate_hz)}
    extra = extra_params or {}
    procs: list[NodeProcess] = []
    interrupted = False

    def start(name: str, params: dict[str, object]) -> NodeProcess:
        node_env = dict(env, SPLINE_STACK_BACKEND=backends[name]) if backends[name] else env
        p = NodeProcess.start(name, {**common, **params, **prio.get(name, {}), **extra.get(name, {})}, node_env,
                              log_dir)
        procs.append(p)
        return p

    old = signal.getsignal(signal.SIGINT)

    def on_sigint(signum, frame):  # noqa: ANN001
        nonlocal interrupted
        interrupted = True

    signal.signal(signal.SIGINT, on_sigint)
    try:
        # the recorder subscribes to /plant/state once it has matched the writers of every other
        # stream of the run (its own view): the plant's run starts only then (the recorder is one
        # of the subscribers it waits for)
        rec = start("recorder", {"bag": str(bag), "wait_for_publishers": ["/controller/command", "/reference",
                                                                          "/clock", "/plant/state"]})
        rec.wait_line("READY", startup_timeout)
        plant = start("plant", {"wait_for_subscribers": 3, "wait_for_command_publishers": 1,
                                "wait_for_nodes": ["recorder", "controller", "reference"],
                                "startup_timeout": startup_timeout})
        if on_started is not None:
            on_started(procs)  # the list grows: the controller and reference are appended next
        # each subscribes to /plant/state last, once its own links are matched (the recorder and the
        # controller read /reference; the recorder and the plant read /controller/command)
        ref = start("reference", {"ready_subscribers": 2, "ready_state_publishers": 1,
                                  "description_timeout": startup_timeout})
        ctl = start("controller", {"ready_command_subscribers": 2, "ready_reference_publishers": 1,
                                   "ready_state_publishers": 1, "description_timeout": startup_timeout})
        ref.wait_line("READY", startup_timeout, watch=[plant])
        ctl.wait_line("READY", startup_timeout, watch=[plant])
        print(f"RUNNING {scn.name} mode={mode} bag={bag}", file=sys.stderr, flush=True)
        while plant.proc.poll() is None and not interrupted:
            try:
                plant.proc.wait(0.1)
            except subprocess.TimeoutExpired:
                pass
    finally:
        signal.signal(signal.SIGINT, old)
        rank = {"plant": 0, "controller": 1, "reference": 2, "recorder": 3}
        for p in sorted(procs, key=lambda q: rank.get(q.name, 0)):  # the recorder last
            p.stop()
    result = {
        "bag": str(bag), "mode": mode, "scenario": scn.name, "interrupted": interrupted,
        "plant": next((p.result("plant_done") for p in procs if p.name == "plant"), None),
        "recorder": next((p.result("recorder_done") for p in procs if p.name == "recorder"), None),
        "returncodes": {p.name: p.proc.returncode for p in procs},
        "failed": {p.name: describe_exit(p.proc.returncode) for p in procs if p.proc.returncode != 0},
        "backends": {p.name: backends[p.name] or backend_for(env) for p in procs},
        "cpu_s": {p.name: _cpu(p) for p in procs},
        "cpu_run_s": {p.name: _cpu(p, "cpu_s_run") for p in procs},
        "logs": str(log_dir),
    }
    return result


def main_args(args: Sequence[str] | None = None) -> None:  # pragma: no cover - convenience
    raise SystemExit("use `spline-stack launch`")
