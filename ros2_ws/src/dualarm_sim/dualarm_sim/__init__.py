"""Simulated plant of the dual-arm cell (core modules: no ROS; the node lives in nodes/)."""
