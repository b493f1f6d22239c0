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
from collections.abc import Mapping

__all__ = ["BACKEND_ENV", "BACKENDS", "backend_for", "selected_backend"]

BACKEND_ENV = "SPLINE_STACK_BACKEND"
BACKENDS = ("rclpy", "cyclone")

_selected: str | None = None


def _rclpy_importable() -> bool:
    try:
        return importlib.util.find_spec("rclpy") is not None
    except (ImportError, ValueError):
        return False


def backend_for(environ: Mapping[str, str]) -> str:
    """The backend a process with environment ``environ`` selects (not cached).

    Raises
    ------
    ValueError
        If ``SPLINE_STACK_BACKEND`` names no known backend, or names ``rclpy``
        while ``rclpy`` is not importable.
    """
    forced = environ.get(BACKEND_ENV, "").strip().lower()
    if not forced:
        return "rclpy" if _rclpy_importable() else "cyclone"
    if forced not in BACKENDS:
        raise ValueError(f"{BACKEND_ENV}={forced!r}: expected one of {BACKENDS}")
    if forced == "rclpy" and not _rclpy_importable():
        raise ValueError(f"{BACKEND_ENV}=rclpy but rclpy cannot be imported (source a ROS 2 setup)")
    return forced


def selected_backend() -> str:
    """Return ``"rclpy"`` or ``"cyclone"`` for this process (:func:`backend_for` of
    ``os.environ``, cached after the first call)."""
    global _selected
    if _selected is None:
        _selected = backend_for(os.environ)
    return _selected
