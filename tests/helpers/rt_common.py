"""Deterministic samples shared by the runtime test helpers and ``tests/test_runtime.py``.

Sample ``k`` (k = 1, 2, ...) is fully determined by ``k``, so the test regenerates, from the
index alone, the exact float64 values (and bytes) a talker sent.
"""

from __future__ import annotations

import math

from spline_msgs_py.convert import SignalLayout

LAYOUT = SignalLayout(("x.theta", "x.theta_dot", "u.torque"), ("rad", "rad/s", "N*m"))
DT = 0.001  # [s]; t_k = k * DT exactly as a sender computes it


def sample(k: int) -> tuple[float, list[float]]:
    """(t, values) of sample ``k``: values with full 53-bit mantissas, negative ones, tiny ones."""
    return k * DT, [math.sin(k) * 1e3, -1.0 / k, (k * 0.1 - 3.3) * 1e-300]


def string_sample(k: int) -> str:
    """std_msgs/String payload ``k``: lengths 1..7 (mostly odd with the NUL: exercises padding)."""
    return "s" * (1 + k % 7)
