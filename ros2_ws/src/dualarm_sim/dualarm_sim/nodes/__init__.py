"""ROS 2 shell of the simulator (one node per file)."""
