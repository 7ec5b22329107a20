"""follower_force_controller: the follower holds on to the object by force control (Fig. 2).

Answers state k (``/follower/joint_states`` and ``/follower/wrench`` stamped t_k, both
needed) with ``/follower/effort_command`` stamped t_k, and publishes the wrench error F_f of
Eq. 27 on ``/follower/wrench_error`` (sensor frame). The wrench it exerts on the load is
the desired wrench (``/follower/desired_wrench``, latched, default zero) plus the
compensating wrench dF1 of the supervisor (``/follower/compensation_wrench``, default zero;
older than ``compensation_timeout`` it falls back to zero). Both are WrenchStamped in the
follower's sensor frame (``follower_ft_sensor``) or in ``world`` (about the world origin).

A state answered once is answered again with the same command if it is sent again (the
lockstep plant resends unanswered states): the integral does not count it twice.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pinocchio as pin
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dualarm_control.config import arm_from_parameters
from dualarm_control.force_control import FOLLOWER_PARAMETERS, FollowerController, FollowerGains
from dualarm_control.nodes import conversions
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.nodes.qos import LATCHED_QOS, LOOP_QOS
from dualarm_control.nodes.runner import run_node


class FollowerForceController(Node):
    """ROS shell around :class:`dualarm_control.force_control.FollowerController`."""

    def __init__(self) -> None:
        """Declare parameters, load the follower's own model, subscribe its inputs."""
        super().__init__('follower_force_controller')
        values = declare_all(self, FOLLOWER_PARAMETERS)
        self._arm = arm_from_parameters(values, 'follower_')
        self._names = self._arm.joint_names
        self._sensor_frame = self._arm.sensor_frame
        self._controller = FollowerController(
            self._arm, float(values['dt']), FollowerGains(values['force_kp'],
                                                          values['force_ki']))
        self._compensation_timeout = float(values['compensation_timeout'])
        self._wait_for_compensation = bool(values['wait_for_compensation'])
        self._deferred_since: float | None = None
        # the newest state by stamp: (q, qd, its header stamp)
        self._states: dict[int, tuple[np.ndarray, np.ndarray, object]] = {}
        self._wrenches: dict[int, np.ndarray] = {}
        self._desired: WrenchStamped | None = None
        # compensating wrenches by stamp, with their arrival (wall) time: state k uses the
        # one of step k-1, as the design's lockstep says
        self._compensations: dict[int, tuple[WrenchStamped, float]] = {}
        self._answered: tuple[int, JointState] | None = None
        self.rejected = 0
        self._command_pub = self.create_publisher(JointState, '/follower/effort_command', LOOP_QOS)
        self._error_pub = self.create_publisher(WrenchStamped, '/follower/wrench_error', LOOP_QOS)
        self._subs = [
            self.create_subscription(JointState, '/follower/joint_states',
                                     self.joint_state_callback, LOOP_QOS),
            self.create_subscription(WrenchStamped, '/follower/wrench', self.wrench_callback,
                                     LOOP_QOS),
            self.create_subscription(WrenchStamped, '/follower/desired_wrench',
                                     self.desired_wrench_callback, LATCHED_QOS),
            self.create_subscription(WrenchStamped, '/follower/compensation_wrench',
                                     self.compensation_wrench_callback, LOOP_QOS),
        ]
        self._step_ns = int(round(float(values['dt']) * conversions.NANOSECONDS))
        if self._wait_for_compensation:
            self._wait_timer = self.create_timer(0.05, self.wait_timer_callback)
        self.get_logger().info(f"{values['arm']} follower, kp {values['force_kp']:g}, "
                               f"ki {values['force_ki']:g} 1/s")

    # --- inputs ------------------------------------------------------------------------
    def _reject(self, topic: str, reason: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f'{topic} rejected: {reason}', throttle_duration_sec=1.0)

    def _check_frame(self, msg: WrenchStamped, topic: str, allowed: tuple[str, ...]) -> bool:
        if msg.header.frame_id not in allowed:
            self._reject(topic, f'frame_id {msg.header.frame_id!r} is not one of {allowed}')
            return False
        try:
            conversions.wrench_to_array(msg.wrench)
        except conversions.MessageError as error:
            self._reject(topic, str(error))
            return False
        return True

    def joint_state_callback(self, msg: JointState) -> None:
        """Keep state k's joints; answer when its wrench is in too."""
        try:
            q = conversions.joint_values(msg, 'position', self._names)
            qd = conversions.joint_values(msg, 'velocity', self._names)
        except conversions.MessageError as error:
            self._reject('/follower/joint_states', str(error))
            return
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        self._states = {stamp: (q, qd, msg.header.stamp)}
        self._answer(stamp, msg.header.stamp, resent=True)

    def wrench_callback(self, msg: WrenchStamped) -> None:
        """Keep state k's sensor wrench; answer when its joints are in too."""
        if not self._check_frame(msg, '/follower/wrench', (self._sensor_frame,)):
            return
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        self._wrenches = {stamp: conversions.wrench_to_array(msg.wrench)}
        self._answer(stamp, msg.header.stamp)

    def desired_wrench_callback(self, msg: WrenchStamped) -> None:
        """Take a new desired wrench F_d (kept until the next one)."""
        if self._check_frame(msg, '/follower/desired_wrench', (self._sensor_frame, 'world')):
            self._desired = msg

    def compensation_wrench_callback(self, msg: WrenchStamped) -> None:
        """Take the supervisor's compensating wrench dF1 (Eq. 28)."""
        if self._check_frame(msg, '/follower/compensation_wrench',
                             (self._sensor_frame, 'world')):
            stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
            self._compensations[stamp] = (msg, time.monotonic())
            for old in [s for s in self._compensations if s < stamp - 4 * self._step_ns]:
                del self._compensations[old]
            for stamp, (_, _, header_stamp) in self._states.items():
                self._answer(stamp, header_stamp)

    # --- the step ----------------------------------------------------------------------
    def _in_sensor_frame(self, msg: WrenchStamped | None, q: np.ndarray) -> np.ndarray:
        """Return a wrench (6,) in the sensor frame, at its origin; zero for None."""
        if msg is None:
            return np.zeros(6)
        wrench = conversions.wrench_to_array(msg.wrench)
        if msg.header.frame_id == self._sensor_frame:
            return wrench
        worldMsensor = self._arm.placement(q, self._sensor_frame)
        return worldMsensor.actInv(pin.Force(wrench[:3], wrench[3:])).vector

    def _compensation_for(self, stamp: int) -> tuple[WrenchStamped | None, bool]:
        """Return the compensating wrench that state ``stamp`` uses, and whether to wait.

        It is the one of the previous step. Without wait_for_compensation, the newest one
        older than this step, if it came within compensation_timeout; with it, exactly the
        previous step's, waited for up to compensation_timeout (then none, with a warning).
        """
        now = time.monotonic()
        previous = stamp - self._step_ns
        if self._wait_for_compensation and stamp > 0:
            if previous in self._compensations:
                self._deferred_since = None
                return self._compensations[previous][0], False
            if self._deferred_since is None:
                self._deferred_since = now
            if now - self._deferred_since < self._compensation_timeout:
                return None, True
            self.get_logger().warning('no compensating wrench for the previous step: '
                                      'answering without it', throttle_duration_sec=1.0)
            self._deferred_since = None
            return None, False
        older = [s for s in self._compensations if s < stamp]
        if not older:
            return None, False
        msg, received = self._compensations[max(older)]
        return (msg if now - received <= self._compensation_timeout else None), False

    def wait_timer_callback(self) -> None:
        """Answer a deferred state once waiting for the compensation has timed out."""
        for stamp, (_, _, header_stamp) in self._states.items():
            self._answer(stamp, header_stamp)

    def _answer(self, stamp: int, header_stamp, resent: bool = False) -> None:
        """Answer state ``stamp`` once its inputs are in; again only if it is resent."""
        if stamp not in self._states or stamp not in self._wrenches:
            return
        if self._answered is not None and self._answered[0] == stamp:
            if resent:
                self._command_pub.publish(self._answered[1])   # the plant sent it again
            return
        compensation, wait = self._compensation_for(stamp)
        if wait:
            return
        q, qd, _ = self._states[stamp]
        output = self._controller.update(q, qd, self._wrenches[stamp],
                                         self._in_sensor_frame(self._desired, q),
                                         self._in_sensor_frame(compensation, q))
        command = conversions.make_joint_state(self._names, header_stamp,
                                               effort=output.torque)
        self._command_pub.publish(command)
        self._answered = (stamp, command)
        self._error_pub.publish(conversions.make_wrench_stamped(
            output.wrench_error, header_stamp, self._sensor_frame))


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(FollowerForceController, 'follower_force_controller', args)


if __name__ == '__main__':
    main()
