"""spline_msgs_py."""
