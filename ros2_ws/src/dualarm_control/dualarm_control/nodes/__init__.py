"""ROS 2 shells of the cell's nodes (one node per file) and the message conversions."""
