"""spline_plant."""
