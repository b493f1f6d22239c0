"""spline_msgs_py."""

from .convert import MessageRejected
from .errors import SplineMsgsError

__all__ = ["SplineMsgsError", "MessageRejected"]
