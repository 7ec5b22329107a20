"""Core algorithms of the dual-arm unknown-load cell (no ROS here; nodes live in nodes/)."""
