"""Exceptions of ``spline_stack``: one root, :class:`StackError`, with specific subclasses."""

from __future__ import annotations

__all__ = ["StackError"]


class StackError(Exception):
    """Root of every exception raised by ``spline_stack`` (launching, bag paths)."""
