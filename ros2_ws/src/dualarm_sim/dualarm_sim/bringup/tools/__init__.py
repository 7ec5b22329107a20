"""Tooling that stands in for the ROS 2 command line where the wheels lack it (rclpy, not core)."""
