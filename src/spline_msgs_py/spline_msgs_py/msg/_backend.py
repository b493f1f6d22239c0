"""Which middleware backend this process uses: ``"rclpy"`` or ``"cyclone"``.

Decided once per process, before anything imports a DDS library:

* ``SPLINE_STACK_BACKEND=cyclone|rclpy`` forces a backend (``rclpy`` that cannot
  be imported is an error, not a silent fallback);
* otherwise ``rclpy`` when it is importable, else the Cyclone DDS adapter.

Both ``spline_msgs_py.msg`` and ``spline_msgs_py.runtime`` ask here, so message
classes and runtime always agree.
"""

from __future__ import annotations

import importlib.util
import os

__all__ = ["BACKEND_ENV", "BACKENDS", "selected_backend"]

BACKEND_ENV = "SPLINE_STACK_BACKEND"
BACKENDS = ("rclpy", "cyclone")

_selected: str | None = None


def _rclpy_importable() -> bool:
    try:
        return importlib.util.find_spec("rclpy") is not None
    except (ImportError, ValueError):
        return False


def selected_backend() -> str:
    """Return ``"rclpy"`` or ``"cyclone"`` (cached after the first call).

    Raises
    ------
    ValueError
        If ``SPLINE_STACK_BACKEND`` names no known backend, or names ``rclpy``
        while ``rclpy`` is not importable.
    """
    global _selected
    if _selected is None:
        forced = os.environ.get(BACKEND_ENV, "").strip().lower()
        if forced:
            if forced not in BACKENDS:
                raise ValueError(f"{BACKEND_ENV}={forced!r}: expected one of {BACKENDS}")
            if forced == "rclpy" and not _rclpy_importable():
                raise ValueError(f"{BACKEND_ENV}=rclpy but rclpy cannot be imported (source a ROS 2 setup)")
            _selected = forced
        else:
            _selected = "rclpy" if _rclpy_importable() else "cyclone"
    return _selected
