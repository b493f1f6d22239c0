"""Test helper process: subscribes to stack topics and prints one JSON line per event.

usage: stack_observer.py TOPIC[:EVERY] ...   e.g. /plant/state:100 /diagnostics
Prints {"ready": true} once its subscriptions exist, then {"topic", "t", "data"} lines (every
EVERY-th message of that topic); for /diagnostics one {"topic", "node", "level", "diag"} line
per status, the counters as a name -> value dict.
"""
import json
import sys

from procs import node_lifetime

from spline_msgs_py import runtime, topics
from spline_msgs_py.diagnostics import decode_statuses


def main() -> int:
    specs = []
    for arg in sys.argv[1:]:
        name, _, every = arg.partition(":")
        specs.append((topics.spec_for(name), int(every or 1)))
    runtime.init(args=[])
    node = runtime.Node("observer")
    counts = {}

    def make(spec, every):
        def cb(msg):
            n = counts.get(spec.name, 0)
            counts[spec.name] = n + 1
            if n % every:
                return
            if spec is topics.DIAGNOSTICS_TOPIC:
                for st in decode_statuses(msg):
                    print(json.dumps({"topic": spec.name, "n": n + 1, "t": st.stamp_ns / 1e9, "node": st.name,
                                      "level": st.level, "diag": st.values}), flush=True)
                return
            data = list(msg.data)
            print(json.dumps({"topic": spec.name, "n": n + 1, "t": data[0] if data else None, "data": data}),
                  flush=True)
        return cb

    for spec, every in specs:
        node.create_subscription(spec.msg_type, spec.name, make(spec, every), spec.qos)
    print(json.dumps({"ready": True}), flush=True)
    with node_lifetime(node, runtime.shutdown, quiet=(KeyboardInterrupt,)):
        runtime.spin(node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
