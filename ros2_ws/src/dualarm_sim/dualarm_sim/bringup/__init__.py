"""Bringing the cell up and looking at it: the layer above the nodes.

The starter, the bag library and recorder, the live view, the ros2 verbs and the offline
replays.
"""
