"""A node declaring one parameter of each type; prints them as JSON.

Usage: rt_param_node.py [--spin] [--ros-args ...]
Prints ``PARAMS {"name": [value, "TYPE"], ...}``; then exits 0 (default) or, with --spin,
spins until SIGINT/SIGTERM.  Start-up errors (bad/unknown parameters) exit 2 via runtime.run.
"""

from __future__ import annotations

import json
import sys

from spline_msgs_py import runtime


class ParamNode(runtime.Node):
    def __init__(self, spin: bool) -> None:
        super().__init__("param_node")
        self.add_on_set_parameters_callback(self._vet)
        declared = [
            self.declare_parameter("gain", 1.5, "feedback gain [1/s], >= 0"),
            self.declare_parameter("count", 3, "number of things"),
            self.declare_parameter("label", "plant", "a name"),
            self.declare_parameter("enabled", False, "a switch"),
            self.declare_parameter("weights", [1.0, 2.0], "weights [1]"),
            self.declare_parameter("knots", [0.0, 0.5, 1.0], "knot vector [s]", read_only=True),
            self.declare_parameter("gains.kp", 2.0, "nested gain"),
        ]
        out = {p.name: [p.value, runtime.ParameterType(p.type_).name] for p in declared}
        out["_use_sim_time"] = self.get_parameter("use_sim_time").value
        # run-time changes: read-only rejected, callback rejection, type error, accepted change
        results = self.set_parameters([
            runtime.Parameter("knots", value=[0.0, 1.0]),
            runtime.Parameter("gain", value=-1.0),
            runtime.Parameter("count", value="many"),
            runtime.Parameter("gain", value=0.25),
        ])
        out["_set"] = [[r.successful, r.reason] for r in results]
        out["_gain_after_set"] = self.get_parameter("gain").value
        print("PARAMS", json.dumps(out), flush=True)
        if not spin:
            self.create_timer(1e-4, runtime.shutdown)  # exit right after start-up checks

    def _vet(self, params: list) -> runtime.SetParametersResult:
        for p in params:
            if p.name == "gain" and p.value < 0:
                return runtime.SetParametersResult(successful=False, reason="gain must be >= 0")
        return runtime.SetParametersResult(successful=True)


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    return runtime.run(lambda: ParamNode("--spin" in runtime.remove_ros_args(argv)), argv)


if __name__ == "__main__":
    sys.exit(main())
