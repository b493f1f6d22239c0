"""Cost of ``BagWriter.write`` at 1 kHz with 4 topics (3 at 1 kHz, 1 at 10 Hz).

Usage: ``python tests/helpers/bag_bench.py [--seconds 5] [--split 1] [--flush 0.5] [--dir D]``

Paces ticks in wall-clock time like a control loop and prints one JSON line with the
median / p99 / max cost of ``write()`` [us] (the max includes the periodic chunk flush and
the file splits) and the number of messages and files.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import bag_messages as bm

from spline_msgs_py.bag import BagWriter


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--split", type=float, default=1.0)
    parser.add_argument("--flush", type=float, default=0.5)
    parser.add_argument("--compression", default="zstd")
    parser.add_argument("--dir", default=None)
    args = parser.parse_args()
    root = Path(args.dir) if args.dir else Path(tempfile.mkdtemp(prefix="bag_bench_"))
    directory = root / "bench"
    writer = BagWriter(
        directory,
        split_seconds=args.split,
        flush_seconds=args.flush,
        compression=args.compression,
    )
    for name, (type_name, qos) in bm.TOPICS.items():
        writer.add_topic(name, type_name, bm.schema(type_name), qos)
    n_ticks = int(args.seconds * 1000)
    t0 = time.time_ns()
    payloads = {
        topic: [bm.message_bytes(topic, k, t0) for k in range(1000)] for topic in bm.TOPICS
    }
    costs: list[float] = []
    perf = time.perf_counter_ns
    start = time.monotonic()
    late = 0
    for k in range(n_ticks):
        delay = start + k * 1e-3 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -2e-3:
            late += 1
        t_k = t0 + k * bm.PERIOD_NS
        for topic in bm.topics_at(k):
            c0 = perf()
            writer.write(topic, t_k, payloads[topic][k % 1000])
            costs.append((perf() - c0) * 1e-3)
    c0 = perf()
    writer.finish()
    finish_ms = (perf() - c0) * 1e-6
    costs.sort()
    print(
        json.dumps(
            {
                "messages": len(costs),
                "files": len(writer.files),
                "write_us_median": round(statistics.median(costs), 2),
                "write_us_p99": round(costs[int(0.99 * len(costs))], 2),
                "write_us_p999": round(costs[int(0.999 * len(costs))], 2),
                "write_us_max": round(costs[-1], 1),
                "writes_over_1ms": sum(c > 1000 for c in costs),
                "ticks_late_over_2ms": late,
                "finish_ms": round(finish_ms, 2),
                "directory": str(directory),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
