"""ROS 2 nodes of spline_controller (thin: parameters -> core -> messages)."""
