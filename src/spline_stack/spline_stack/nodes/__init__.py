"""Nodes of spline_stack: the recorder."""
