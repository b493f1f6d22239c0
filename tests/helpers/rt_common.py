"""Deterministic samples shared by the runtime test helpers and ``tests/test_runtime.py``, and
the helpers' common way to end.

Sample ``k`` (k = 1, 2, ...) is fully determined by ``k``, so the test regenerates, from the
index alone, the exact float64 values (and bytes) a talker sent.
"""

from __future__ import annotations

import math
from typing import Any

from procs import node_lifetime

from spline_msgs_py import runtime
from spline_msgs_py.convert import SignalLayout

LAYOUT = SignalLayout(("x.theta", "x.theta_dot", "u.torque"), ("rad", "rad/s", "N*m"))
DT = 0.001  # [s]; t_k = k * DT exactly as a sender computes it


def sample(k: int) -> tuple[float, list[float]]:
    """(t, values) of sample ``k``: values with full 53-bit mantissas, negative ones, tiny ones."""
    return k * DT, [math.sin(k) * 1e3, -1.0 / k, (k * 0.1 - 3.3) * 1e-300]


def string_sample(k: int) -> str:
    """std_msgs/String payload ``k``: lengths 1..7 (mostly odd with the NUL: exercises padding)."""
    return "s" * (1 + k % 7)


def exit_unmatched(missing: str) -> int:
    """Exit code of a helper whose wait for a match ended unmatched: 0 if a SIGINT/SIGTERM ended
    the wait (a normal stop), else 1 after printing ``NO <missing>``.  Shuts the runtime down."""
    stopped = not runtime.ok()
    if not stopped:
        print(f"NO {missing}", flush=True)
    runtime.shutdown()
    return 0 if stopped else 1


def spin_until_stopped(node: Any) -> int:
    """Spin ``node`` until SIGINT/SIGTERM, then destroy it and shut the runtime down; exit code 0."""
    with node_lifetime(node, runtime.shutdown):
        runtime.spin(node)
    return 0
