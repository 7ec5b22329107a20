"""Sample dualarm_msgs messages with every field set; run as a script it publishes them.

    python tests/support/message_samples.py    # publishes both on /samples/* at 10 Hz until SIGINT
"""

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3, Wrench
from std_msgs.msg import Header

from dualarm_msgs.msg import CompensationStatus, LoadEstimate

LOAD_ESTIMATE_TOPIC = '/samples/load_estimate'
COMPENSATION_STATUS_TOPIC = '/samples/compensation_status'


def sample_load_estimate() -> LoadEstimate:
    msg = LoadEstimate()
    msg.header = Header(stamp=Time(sec=12, nanosec=345_000_000), frame_id='follower_ft_sensor')
    msg.status = LoadEstimate.STATUS_CONVERGED
    msg.status_message = 'converged after 2000 samples'
    msg.mass = 8.0
    msg.center_of_mass = Vector3(x=0.1, y=-0.2, z=0.25)
    msg.inertia = [0.1, 0.01, 0.02, 0.01, 0.2, 0.03, 0.02, 0.03, 0.3]
    msg.parameters = [8.0, 0.8, -1.6, 2.0, 0.9, 0.1, 0.2, 1.1, 0.3, 1.2]
    msg.parameter_covariance = [1e-4 * (i % 11 == 0) + 1e-7 * i for i in range(100)]
    msg.condition_number = 42.5
    msg.sample_count = 2000
    msg.residual_rms = [0.1, 0.2, 0.3, 0.01, 0.02, math.inf]
    msg.physically_consistent = True
    return msg


def sample_compensation_status() -> CompensationStatus:
    msg = CompensationStatus()
    msg.header = Header(stamp=Time(sec=3, nanosec=1_000), frame_id='leader_tool0')
    msg.strategy = 'force_compensation'
    msg.compensation_active = True
    msg.position_error = 2.5e-4
    msg.position_error_bound = 1.016e-4
    msg.joint_names = [f'leader_joint_{j}' for j in range(1, 7)]
    msg.joint_at_torque_limit = [False, False, False, False, False, True]
    msg.torque_correction_norm = 1.5
    msg.torque_correction = [0.1, -0.2, 0.3, -0.4, 0.5, -1.2]
    msg.b1 = 0.75
    msg.b2 = -2.25
    msg.compensation_wrench = Wrench(force=Vector3(x=1.0, y=-2.0, z=3.0),
                                     torque=Vector3(x=-0.1, y=0.2, z=-0.3))
    msg.load_known = True
    msg.load_mass = 7.98
    msg.handover = 0.5
    msg.leader_feedforward_wrench = Wrench(force=Vector3(x=0.5, y=0.25, z=39.0),
                                           torque=Vector3(x=0.1, y=-0.05, z=0.0))
    msg.distribution_min_margin = -0.125
    msg.distribution_feasible = False
    return msg


def main(args=None):
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    class SamplePublisher(Node):
        def __init__(self):
            super().__init__('sample_publisher')
            self._estimate_pub = self.create_publisher(LoadEstimate, LOAD_ESTIMATE_TOPIC, 10)
            self._status_pub = self.create_publisher(
                CompensationStatus, COMPENSATION_STATUS_TOPIC, 10)
            self._publish_timer = self.create_timer(0.1, self.publish_callback)

        def publish_callback(self):
            self._estimate_pub.publish(sample_load_estimate())
            self._status_pub.publish(sample_compensation_status())

    rclpy.init(args=args)
    node = SamplePublisher()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
