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
(SIGINT), and the recorder last, which finalises the bag. SIGINT, SIGTERM or SIGHUP to the
launcher does the same at once (also during start-up). A ROS 2 machine can use
``launch/stack.launch.py`` instead (``ros2 bag record -s mcap``).

Supervision: the nodes run in their own session (a Ctrl-C in the terminal reaches only the
launcher, which stops them in order), and each gets the launcher's pid in
``SPLINE_STACK_SUPERVISOR_PID``: if the launcher dies anyhow (kill -9 included), each node stops
as on SIGINT within a fraction of a second (:mod:`spline_msgs_py.runtime.supervision`), and the
recorder finalises the bag. The nodes are started from the calling (main) thread, whose exit is
what the kernel's parent-death signal follows.

Every node's exit code is reported (``returncodes``); ``failed`` maps each node that exited
non-zero, was killed by a signal, or reported an ``"error"`` in its final JSON line, to why
(``"killed by SIGKILL"``, ``"exit 1: disk full at t = 33.2 s"``), and the command line exits 1
if any did. A node that ends while the run goes on is reported on stderr at once.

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
from spline_msgs_py.runtime.supervision import SUPERVISOR_ENV

from .errors import StackError
from .launch_support import BagPathError

__all__ = ["LaunchError", "NodeProcess", "launch", "node_command", "node_backends", "describe_exit",
           "STOP_SIGNALS"]

#: Signals the launcher turns into an orderly stop (as SIGINT).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

NODE_MODULES = {
    "plant": "spline_plant.nodes.plant_node",
    "controller": "spline_controller.nodes.controller_node",
    "reference": "spline_controller.nodes.reference_node",
    "recorder": "spline_stack.nodes.recorder_node",
}


class LaunchError(StackError, RuntimeError):
    pass


class _Interrupted(StackError):
    """A stop signal arrived while the launcher waited for a start-up event."""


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
    _pump_thread: "threading.Thread | None" = None

    @classmethod
    def start(cls, name: str, params: dict[str, object], env: dict[str, str], log_dir: Path | None,
              prefix: Sequence[str] = ()) -> "NodeProcess":
        stderr = open(log_dir / f"{name}.log", "w") if log_dir else subprocess.DEVNULL  # noqa: SIM115
        proc = subprocess.Popen([*prefix, *node_command(name, params)], stdout=subprocess.PIPE, stderr=stderr,
                                text=True, env=env, start_new_session=True)
        np_ = cls(name, proc)
        np_._pump_thread = threading.Thread(target=np_._pump, daemon=True)
        np_._pump_thread.start()
        return np_

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.output.append(line.rstrip("\n"))
            self.lines.put(line)

    def wait_line(self, prefix: str, timeout: float, watch: Sequence["NodeProcess"] = (),
                  interrupted=None) -> str:  # noqa: ANN001
        """The first line starting with ``prefix``; a :class:`LaunchError` on timeout, or if this
        process or one of ``watch`` (the processes it depends on) exits first (naming how, and the
        node's own error). ``interrupted()`` true ends the wait early (the launcher got a stop signal)."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if interrupted is not None and interrupted():
                raise _Interrupted
            if left <= 0:
                raise LaunchError(f"{self.name}: no '{prefix}' within {timeout} s")
            try:
                line = self.lines.get(timeout=min(left, 0.1))
            except queue.Empty:
                for p in (self, *watch):
                    if p.proc.poll() is not None:
                        p.drain()
                        raise LaunchError(f"{p.why()} before {self.name}'s '{prefix}'") from None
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

    def drain(self, timeout: float = 1.0) -> None:
        """Wait (briefly) until the output of an ended process is read to its end."""
        deadline = time.monotonic() + timeout
        while self._pump_thread is not None and self._pump_thread.is_alive() and time.monotonic() < deadline:
            self._pump_thread.join(0.05)

    def error(self) -> str | None:
        """The ``"error"`` of the node's last JSON line that has one (at the top level or in its
        report), or None."""
        for line in reversed(self.output):
            if not line.startswith("{"):
                continue
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                continue
            if not isinstance(d, dict):
                continue
            for v in (d, *d.values()):
                if isinstance(v, dict) and v.get("error"):
                    return str(v["error"])
        return None

    def why(self) -> str:
        """``"controller: killed by SIGKILL"``, ``"plant: exit 1: start-up: after 60 s: ..."``."""
        err = self.error()
        return f"{self.name}: {describe_exit(self.proc.returncode)}" + (f": {err}" if err else "")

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
    command_prefix: "Mapping[str, Sequence[str]] | None" = None,
    node_env: "Mapping[str, Mapping[str, str]] | None" = None,
) -> dict:
    """Run one scenario as four processes; return the plant's and recorder's final counters.

    ``on_started(procs)`` (tests) is called once the plant process is started (its run begins
    when the controller and reference are ready). ``realtime_priority``
    (0 = off): ``SCHED_FIFO`` base priority, see the module docstring. The result holds each
    node's CPU seconds (``cpu_s``) and those since its first sample (``cpu_run_s``: the run
    without start-up).

    ``command_prefix`` maps a node name to words put before its command line (``["ip", "netns",
    "exec", "host_b"]`` runs it in another network namespace, ``["taskset", "-c", "1"]`` pins it);
    ``node_env`` maps a node name to extra environment variables for it alone (a per-host
    ``CYCLONEDDS_URI``). Unknown node names in either fail with a :class:`LaunchError`.
    """
    backends = node_backends(backend)
    prefixes = {name: list(map(str, words)) for name, words in (command_prefix or {}).items()}
    envs = {name: {str(k): str(v) for k, v in extra_env.items()} for name, extra_env in (node_env or {}).items()}
    for what, given in (("command_prefix", prefixes), ("node_env", envs)):
        unknown = sorted(set(given) - set(NODE_MODULES))
        if unknown:
            raise LaunchError(f"{what}: unknown node(s) {unknown}; nodes are {sorted(NODE_MODULES)}")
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
    from spline_msgs_py.node.config import check_run_overrides
    check_run_overrides(scn.doc, duration, rate_hz)  # the nodes' checks of --duration/--rate, before any start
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
    env[SUPERVISOR_ENV] = str(os.getpid())  # the nodes stop when this process is gone
    common = {"scenario": path, "mode": mode, "duration": float(duration), "rate_hz": float(rate_hz)}
    extra = extra_params or {}
    procs: list[NodeProcess] = []
    interrupted = False

    def start(name: str, params: dict[str, object]) -> NodeProcess:
        this_env = dict(env, SPLINE_STACK_BACKEND=backends[name]) if backends[name] else dict(env)
        this_env.update(envs.get(name, {}))
        p = NodeProcess.start(name, {**common, **params, **prio.get(name, {}), **extra.get(name, {})}, this_env,
                              log_dir, prefixes.get(name, ()))
        procs.append(p)
        return p

    def on_stop_signal(signum, frame):  # noqa: ANN001
        nonlocal interrupted
        interrupted = True

    def is_interrupted() -> bool:
        return interrupted

    # SIGINT, SIGTERM, SIGHUP: an orderly stop (also while the nodes are being stopped: a repeated
    # signal does not cut the stop short; the nodes would stop on their own anyway, see above)
    old = {sig: signal.signal(sig, on_stop_signal) for sig in STOP_SIGNALS}
    reported: set[str] = set()
    try:
        # the recorder subscribes to /plant/state once it has matched the writers of every other
        # stream of the run (its own view): the plant's run starts only then (the recorder is one
        # of the subscribers it waits for)
        rec = start("recorder", {"bag": str(bag), "wait_for_publishers": ["/controller/command", "/reference",
                                                                          "/clock", "/plant/state"]})
        rec.wait_line("READY", startup_timeout, interrupted=is_interrupted)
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
        ref.wait_line("READY", startup_timeout, watch=[plant, rec], interrupted=is_interrupted)
        ctl.wait_line("READY", startup_timeout, watch=[plant, rec], interrupted=is_interrupted)
        print(f"RUNNING {scn.name} mode={mode} bag={bag}", file=sys.stderr, flush=True)
        stalled = False
        while plant.proc.poll() is None and not interrupted and not stalled:
            try:
                plant.proc.wait(0.1)
            except subprocess.TimeoutExpired:
                pass
            for p in procs:  # a node that ends during the run: say so now (realtime: the plant goes on safely)
                if p is not plant and p.name not in reported and p.proc.poll() is not None:
                    reported.add(p.name)
                    p.drain()
                    # lockstep waits for every command: without the controller or the reference each
                    # step would take the plant's full retry budget, so the run is stopped instead
                    stalled = mode == "lockstep" and p.name in ("controller", "reference")
                    print(f"spline-stack: {p.why()} during the run"
                          + ("; a lockstep run cannot go on without it: stopping" if stalled else ""),
                          file=sys.stderr, flush=True)
    except _Interrupted:
        pass
    finally:
        try:
            rank = {"plant": 0, "controller": 1, "reference": 2, "recorder": 3}
            for p in sorted(procs, key=lambda q: rank.get(q.name, 0)):  # the recorder last
                p.stop()
            for p in procs:
                p.drain()
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)
    result = {
        "bag": str(bag), "mode": mode, "scenario": scn.name, "interrupted": interrupted,
        "plant": next((p.result("plant_done") for p in procs if p.name == "plant"), None),
        "recorder": next((p.result("recorder_done") for p in procs if p.name == "recorder"), None),
        "returncodes": {p.name: p.proc.returncode for p in procs},
        "failed": {p.name: p.why().split(": ", 1)[1] for p in procs if p.proc.returncode != 0 or p.error()},
        "backends": {p.name: backends[p.name] or backend_for(env) for p in procs},
        "cpu_s": {p.name: _cpu(p) for p in procs},
        "cpu_run_s": {p.name: _cpu(p, "cpu_s_run") for p in procs},
        "logs": str(log_dir),
    }
    return result


def main_args(args: Sequence[str] | None = None) -> None:  # pragma: no cover - convenience
    raise SystemExit("use `spline-stack launch`")
