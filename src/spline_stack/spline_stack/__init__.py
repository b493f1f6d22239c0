"""spline_stack."""
