"""Test helper process: the controller node in-process, its gains set through the runtime API.

usage: gains_inprocess.py SCENARIO

Builds ``ControllerNode`` on whatever backend ``SPLINE_STACK_BACKEND`` selects, then calls
``set_parameters`` (one parameter per call) and ``set_parameters_atomically`` the way a parameter
service would, and prints one line ``RESULT {json}`` with the backend, the results, the declared
gain parameters (value, read-only flag where the backend can tell) and the controller's tunables.
"""
from __future__ import annotations

import json
import math
import sys

from procs import node_lifetime

from spline_msgs_py import runtime

P = runtime.Parameter


def main() -> int:
    scenario = sys.argv[1]
    runtime.init(args=["--ros-args", "-p", f"scenario:={scenario}"])
    from spline_controller.nodes.controller_node import ControllerNode
    from spline_msgs_py.node import publish_description
    from spline_stack.scenario import load_scenario

    # the plant's description, which the controller builds from (published in this process)
    source = runtime.Node("plant")
    source.description_pub = publish_description(source, load_scenario(scenario).plant_description)
    node = ControllerNode()
    with node_lifetime(node, runtime.shutdown):
        start = dict(node.controller.tunables())
        single = [
            ("valid", P("gain.f_hat.gamma", value=0.0)),
            ("negative", P("gain.f_hat.gamma", value=-1.0)),
            ("nan", P("gain.f_hat.gamma", value=math.nan)),
            ("string", P("gain.f_hat.gamma", value="fast")),
            ("zero_lam", P("gain.lam", value=0.0)),
            ("read_only", P("scenario", value="adaptive_fg")),
            ("lam", P("gain.lam", value=2.5)),
        ]
        results = {}
        for key, p in single:
            r = node.set_parameters([p])[0]
            results[key] = [bool(r.successful), str(r.reason)]
        # all or nothing: a valid gain together with a bad one leaves both unchanged
        r = node.set_parameters_atomically([P("gain.f_hat.gamma", value=7.0), P("gain.lam", value=-3.0)])
        results["atomic"] = [bool(r.successful), str(r.reason)]
        params = {n: node.get_parameter(n).value for n in ("gain.f_hat.gamma", "gain.lam", "scenario")}
        out = {"backend": runtime.BACKEND, "start": start, "results": results, "params": params,
               "tunables": node.controller.tunables(), "counters": node.counters()}
        print("RESULT", json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
