"""Test helper process: subscribes to stack topics and prints one JSON line per event.

usage: stack_observer.py TOPIC[:EVERY] ...   e.g. /plant/state:100 /plant/diagnostics
Prints {"ready": true} once its subscriptions exist, then {"topic", "t", "data"} lines (every
EVERY-th message of that topic; diagnostics as name -> value dicts).
"""
import json
import sys

from spline_msgs_py import runtime, topics
from spline_msgs_py.convert import SignalLayout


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
            data = list(msg.data)
            out = {"topic": spec.name, "n": n + 1, "t": data[0] if data else None}
            if spec.name.endswith("diagnostics"):
                lay = SignalLayout.parse(msg.layout.dim[0].label)
                out["diag"] = {k.removeprefix("diag."): v for k, v in zip(lay.names, data[1:])}
            else:
                out["data"] = data
            print(json.dumps(out), flush=True)
        return cb

    for spec, every in specs:
        node.create_subscription(spec.msg_type, spec.name, make(spec, every), spec.qos)
    print(json.dumps({"ready": True}), flush=True)
    try:
        runtime.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        runtime.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
