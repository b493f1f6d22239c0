"""Writer process for the kill -9 test: records 1 kHz ticks in wall-clock time.

Usage: ``python bag_writer_proc.py DIR [--seconds S] [--split S] [--flush S]``

Protocol on stdout (one line each, flushed):
``READY <t0_ns>``                          writer open, topics added
``PROGRESS <k> <t_k_ns> <cost_us_median>``  every 10th tick, *after* ``write()`` of every
                                           message of tick ``k`` returned (handed over)
``DONE <k>``                               only if it was not killed first

Tick ``k`` has log time ``t_k = t0 + k * 1 ms`` and is written at wall time ~``t_k``
(paced with ``time.monotonic``); its messages come from ``bag_messages``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import bag_messages as bm

from spline_msgs_py.bag import BagWriter


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("directory")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--split", type=float, default=1.0)
    parser.add_argument("--flush", type=float, default=0.5)
    args = parser.parse_args()

    writer = BagWriter(
        args.directory,
        split_seconds=args.split,
        flush_seconds=args.flush,
        metadata={"scenario": "kill_test", "signals": ["x", "u"], "units": ["m", "N"]},
    )
    for name, (type_name, qos) in bm.TOPICS.items():
        writer.add_topic(name, type_name, bm.schema(type_name), qos)
    n_ticks = int(args.seconds * 1000)
    t0 = time.time_ns()
    out = sys.stdout
    out.write(f"READY {t0}\n")
    out.flush()
    start = time.monotonic()
    costs: list[float] = []
    median_us = float("nan")
    perf = time.perf_counter_ns
    for k in range(n_ticks):
        # Serialise before the pacing sleep so rosbags' cost does not delay the writes.
        payloads = [(topic, bm.message_bytes(topic, k, t0)) for topic in bm.topics_at(k)]
        delay = start + k * 1e-3 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        t_k = t0 + k * bm.PERIOD_NS
        for topic, data in payloads:
            c0 = perf()
            writer.write(topic, t_k, data)
            costs.append((perf() - c0) * 1e-3)
        if k % 1000 == 999:
            median_us = statistics.median(costs[-3000:])
        if k % bm.REPORT_EVERY == bm.REPORT_EVERY - 1:
            out.write(f"PROGRESS {k} {t_k} {median_us:.2f}\n")
            out.flush()
    writer.finish()
    out.write(f"DONE {n_ticks - 1}\n")
    out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
