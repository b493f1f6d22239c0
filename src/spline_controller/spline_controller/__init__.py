"""spline_controller."""
