"""ROS 2 nodes of spline_plant (thin: parameters -> core -> messages)."""
