"""What only a simulator publishes: /clock and /sim/* (the load's truth, the run's status).

A real cell's drivers publish the arms' joint states and wrist wrenches and take their
effort commands; they have no sim time to give and do not know where the load is or what
it weighs. plant_simulator publishes these besides, for the recorder, a viewer and the
evaluation: ``/clock`` (sim time, the state's stamp), ``/sim/load_pose`` (PoseStamped in
``world``: the load's centre of mass [m] and orientation), ``/sim/load_twist``
(TwistStamped in ``world`` [m/s, rad/s]), latched ``/sim/load_parameters``
(dualarm_msgs/LoadEstimate, STATUS_GROUND_TRUTH, in the follower's sensor frame) and
latched ``/sim/status`` (std_msgs/String, JSON).
"""

from __future__ import annotations

import json

from geometry_msgs.msg import PoseStamped, TwistStamped
import pinocchio as pin
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from dualarm_control.nodes import conversions
from dualarm_control.transport.qos import LATCHED_QOS, LOOP_QOS
from dualarm_msgs.msg import LoadEstimate
from dualarm_sim.plant import DualArmPlant
from dualarm_sim.plant_state import PlantState


class SimulatorTopics:
    """The publishers of /clock and /sim/* of a plant node."""

    def __init__(self, node: Node) -> None:
        """Create the publishers on ``node``."""
        self._clock_pub = node.create_publisher(Clock, '/clock', LOOP_QOS)
        self._load_pose_pub = node.create_publisher(PoseStamped, 'sim/load_pose', LOOP_QOS)
        self._load_twist_pub = node.create_publisher(TwistStamped, 'sim/load_twist',
                                                     LOOP_QOS)
        self._truth_pub = node.create_publisher(LoadEstimate, 'sim/load_parameters',
                                                LATCHED_QOS)
        self._status_pub = node.create_publisher(String, 'sim/status', LATCHED_QOS)

    def publish_state(self, state: PlantState, stamp) -> None:
        """Publish /clock and the load's motion of ``state`` (builtin_interfaces/Time ``stamp``).

        They are built and sent only while someone subscribes (volatile: nobody could get
        them afterwards).
        """
        if self._clock_pub.get_subscription_count():
            self._clock_pub.publish(Clock(clock=stamp))
        if self._load_pose_pub.get_subscription_count():
            pose = PoseStamped()
            pose.header.stamp, pose.header.frame_id = stamp, 'world'
            position, orientation = pose.pose.position, pose.pose.orientation
            (position.x, position.y, position.z, orientation.x, orientation.y, orientation.z,
             orientation.w) = pin.SE3ToXYZQUAT(state.load_pose).tolist()
            self._load_pose_pub.publish(pose)
        if self._load_twist_pub.get_subscription_count():
            twist = TwistStamped()
            twist.header.stamp, twist.header.frame_id = stamp, 'world'
            linear, angular = twist.twist.linear, twist.twist.angular
            linear.x, linear.y, linear.z, angular.x, angular.y, angular.z = (
                state.load_twist.tolist())
            self._load_twist_pub.publish(twist)

    def publish_truth(self, plant: DualArmPlant, frame_id: str) -> None:
        """Publish the true load in the follower's sensor frame ``frame_id`` (latched)."""
        mass, com, inertia, parameters = plant.true_load_parameters('follower')
        self._truth_pub.publish(conversions.make_load_estimate(
            mass, com, inertia, parameters, conversions.nanoseconds_to_stamp(0), frame_id,
            LoadEstimate.STATUS_GROUND_TRUTH, status_message='true load of the simulator'))

    def publish_status(self, status: dict) -> None:
        """Publish /sim/status: ``status`` as JSON (latched)."""
        self._status_pub.publish(String(data=json.dumps(status)))
