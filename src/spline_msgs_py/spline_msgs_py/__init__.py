"""spline_msgs_py."""

from .convert import MessageRejected, SplineMsgsError

__all__ = ["SplineMsgsError", "MessageRejected"]
