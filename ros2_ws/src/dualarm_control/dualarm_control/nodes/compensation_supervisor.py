"""compensation_supervisor: Strategy 2, the follower takes over what the leader cannot carry.

Answers step k once it has the leader's state, reference and tracking (Eqs. 23-24) and the
follower's state and wrench, all stamped t_k; publishes, stamped t_k,
``/follower/compensation_wrench`` (WrenchStamped in ``world``, about the world origin: the
wrench the follower adds on the object, Eq. 28) and ``/compensation/status``
(dualarm_msgs/CompensationStatus). The follower applies it at step k+1.

``strategy`` (settable at run time): ``none`` publishes zero, ``force_compensation`` runs
Eqs. 23-46, with ``direction: saturation`` (default; what works in the closed loop) or
``direction: paper`` (Eqs. 42-46 as printed). See dualarm_control/compensation.py.
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pinocchio as pin
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dualarm_control.compensation import (
    STRATEGIES,
    ForceCompensation,
    SaturationCompensation,
    supervisor_parameters,
)
from dualarm_control.config import arm_from_parameters, role_arm_values
from dualarm_control.nodes import conversions
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.nodes.qos import LOOP_QOS
from dualarm_control.nodes.runner import run_node
from dualarm_control.trajectory import JointSample, end_effector_motion
from dualarm_msgs.msg import CompensationStatus, LeaderTracking

# the step's inputs: name -> (type, topic); a step is computed once all five share a stamp
INPUTS = {
    'leader_state': (JointState, '/leader/joint_states'),
    'leader_reference': (JointState, '/leader/joint_reference'),
    'tracking': (LeaderTracking, '/leader/tracking'),
    'follower_state': (JointState, '/follower/joint_states'),
    'follower_wrench': (WrenchStamped, '/follower/wrench'),
}


class CompensationSupervisor(Node):
    """ROS shell around the compensation laws of dualarm_control.compensation."""

    def __init__(self) -> None:
        """Declare parameters, load both arms' models, subscribe the step's inputs."""
        super().__init__('compensation_supervisor')
        values = declare_all(self, supervisor_parameters())
        defaults = {'gravity': values['leader_gravity'], 'torque_limits': []}
        self._leader = arm_from_parameters(role_arm_values(values, 'leader', defaults),
                                           'leader_')
        self._follower = arm_from_parameters(role_arm_values(values, 'follower', defaults),
                                             'follower_')
        self._strategy = values['strategy']
        self._direction = values['direction']
        self._bound = float(values['position_error_bound'])
        self._dt = float(values['dt'])
        release_steps = int(round(values['release_time'] / self._dt))
        self._paper = ForceCompensation(self._bound, values['kp'], values['damping'],
                                        release_steps=release_steps)
        self._saturation = SaturationCompensation(
            self._bound, self._dt, values['margin'], values['excess_rate'],
            values['error_gain'], values['damping'], release_steps=release_steps)
        self._gravity = np.asarray(values['leader_gravity'], dtype=float)
        self._inputs: dict[int, dict[str, object]] = {}     # by stamp, then by input
        self._previous_qd_reference: np.ndarray | None = None
        self.rejected = 0
        self._wrench_pub = self.create_publisher(WrenchStamped, '/follower/compensation_wrench',
                                                 LOOP_QOS)
        self._status_pub = self.create_publisher(CompensationStatus, '/compensation/status',
                                                 LOOP_QOS)
        self._subs = [
            self.create_subscription(msg_type, topic,
                                     lambda m, name=name: self.input_callback(name, m),
                                     LOOP_QOS)
            for name, (msg_type, topic) in INPUTS.items()]
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.get_logger().info(f'strategy {self._strategy}, direction {self._direction}, '
                               f'delta {self._bound * 1e3:.4f} mm')

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Switch the strategy at run time; anything else here is read-only."""
        for parameter in parameters:
            if parameter.name == 'strategy':
                if parameter.value not in STRATEGIES:
                    return SetParametersResult(
                        successful=False,
                        reason=f'strategy must be one of {list(STRATEGIES)}')
                self._strategy = parameter.value
                self._saturation.reset()
                self.get_logger().info(f'strategy switched to {self._strategy}')
        return SetParametersResult(successful=True)

    def input_callback(self, name: str, msg) -> None:
        """Gather the inputs of each step by stamp; compute once a step has all of them.

        The plant may already send state k+1 before the leader's tracking of k comes in, so
        inputs of two steps can interleave.
        """
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        inputs = self._inputs.setdefault(stamp, {})
        inputs[name] = msg
        if len(inputs) < len(INPUTS):
            return
        for old in [s for s in self._inputs if s <= stamp]:
            del self._inputs[old]
        try:
            self._step(msg.header.stamp, inputs)
        except conversions.MessageError as error:
            self.rejected += 1
            self.get_logger().warning(f'step {stamp} skipped: {error}',
                                      throttle_duration_sec=1.0)

    def _step(self, stamp, inputs: dict[str, object]) -> None:
        leader, follower = self._leader, self._follower
        leader_state = inputs['leader_state']
        reference = inputs['leader_reference']
        tracking: LeaderTracking = inputs['tracking']
        names = leader.joint_names
        q = conversions.joint_values(leader_state, 'position', names)
        qd = conversions.joint_values(leader_state, 'velocity', names)
        q_ref = conversions.joint_values(reference, 'position', names)
        qd_ref = conversions.joint_values(reference, 'velocity', names)
        qf = conversions.joint_values(inputs['follower_state'], 'position',
                                      follower.joint_names)
        sensor_wrench = conversions.wrench_to_array(inputs['follower_wrench'].wrench)
        # the reference's acceleration: a backward difference of its (smooth) velocity
        qdd_ref = (np.zeros_like(qd_ref) if self._previous_qd_reference is None
                   else (qd_ref - self._previous_qd_reference) / self._dt)
        self._previous_qd_reference = qd_ref
        jacobian = leader.jacobian(q)
        point = leader.placement(q).translation
        error = -np.array([tracking.position_error.x, tracking.position_error.y,
                           tracking.position_error.z])          # x1d - x1
        at_limit = np.array(tracking.joint_at_torque_limit, dtype=bool)
        zero = np.zeros(6)
        if self._strategy == 'none':
            result = None
        elif self._direction == 'saturation':
            result = self._saturation.update(jacobian, error,
                                             np.array(tracking.torque_required),
                                             np.array(tracking.torque_limit))
        else:
            worldMsensor = follower.placement(qf, follower.sensor_frame)
            on_object = worldMsensor.act(pin.Force(-sensor_wrench[:3], -sensor_wrench[3:]))
            w2 = np.concatenate([on_object.linear,
                                 on_object.angular - np.cross(point, on_object.linear)])
            _, planned_velocity, planned_acceleration = end_effector_motion(
                leader, JointSample(q_ref, qd_ref, qdd_ref))
            result = self._paper.update(
                jacobian, error, at_limit, leader.inverse_dynamics(q, qd, qdd_ref), w2,
                planned_acceleration, planned_velocity, self._gravity)
        at_point = result.follower_wrench if result is not None else zero
        about_origin = np.concatenate([at_point[:3], at_point[3:] + np.cross(point,
                                                                             at_point[:3])])
        self._wrench_pub.publish(conversions.make_wrench_stamped(about_origin, stamp, 'world'))
        status = CompensationStatus()
        status.header.stamp, status.header.frame_id = stamp, 'world'
        status.strategy = self._strategy
        status.compensation_active = bool(result is not None and result.active)
        status.position_error = float(np.linalg.norm(error))
        status.position_error_bound = self._bound
        status.joint_names = list(names)
        status.joint_at_torque_limit = [bool(v) for v in at_limit]
        if result is not None:
            status.torque_correction_norm = result.torque_correction_norm
            status.torque_correction = result.torque_correction.tolist()
            status.b1, status.b2 = result.split.b1, result.split.b2
        else:
            status.torque_correction = [0.0] * leader.nv
        conversions.array_to_wrench(about_origin, status.compensation_wrench)
        self._status_pub.publish(status)


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(CompensationSupervisor, 'compensation_supervisor', args)


if __name__ == '__main__':
    main()
