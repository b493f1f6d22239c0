"""The root of every exception raised by ``spline_msgs_py``.

Each part of the package has its own branch below :class:`SplineMsgsError`:
:class:`~spline_msgs_py.convert.MessageRejected` (signal convention),
:class:`~spline_msgs_py.bag.BagError` (bag tools) and
:class:`~spline_msgs_py.runtime.SplineRuntimeError` (runtime).  Classes that also mean a
built-in error keep that base too (e.g. ``BagExistsError`` is a ``FileExistsError``), so
``except FileExistsError`` still catches them.
"""

from __future__ import annotations

__all__ = ["SplineMsgsError"]


class SplineMsgsError(Exception):
    """Root of every exception raised by ``spline_msgs_py``."""
