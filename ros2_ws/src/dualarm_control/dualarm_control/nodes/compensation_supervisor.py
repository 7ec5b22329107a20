"""compensation_supervisor: the strategy switch; the follower takes what the leader cannot carry.

Answers step k once it has the leader's state, reference, tracking (Eqs. 23-24) and wrist
reading and the follower's state and wrench, all stamped t_k; publishes, stamped t_k,
``/follower/compensation_wrench`` (WrenchStamped in ``world``, about the world origin: the
wrench the follower adds on the object, Eq. 28), ``/leader/feedforward_wrench`` (the same
kind: the leader's share under Strategy 1, its own measured wrench under
``wrench_feedforward``, zero otherwise) and ``/compensation/status``
(dualarm_msgs/CompensationStatus). The arms apply them at step k+1.

``strategy`` (settable at run time): ``none`` publishes zero, ``force_compensation`` runs
Eqs. 23-46 (Strategy 2), with ``direction: saturation`` (default; what works in the closed
loop) or ``direction: paper`` (Eqs. 42-46 as printed). ``load_estimation`` is Strategy 1:
``fallback`` (Strategy 2 or none) until ``/load_estimate`` (dualarm_msgs/LoadEstimate,
latched, in the follower's sensor frame) reports a converged, physically consistent load;
then the known load's wrench along the leader's plan is split by the optimal load
distribution, the follower's share and the leader's feed-forward. A later converged
estimate replaces the load; one that is not converged leaves the last converged one in use.
``wrench_feedforward`` (beyond the paper, a baseline with no model of the load): the leader
feeds forward its wrist reading, the follower is asked for ``feedforward_share`` of both
readings' total on the load. The laws: dualarm_control/supervisor.py.

Only ``strategy`` can be set at run time; the rest is read-only. ``position_error_bound``
(delta of Eqs. 23-24, what this node's overload detection compares the leader's reported
error with) is the supervisor's own value, separate from the leader_position_controller's
parameter of the same name (which the leader reports on ``/leader/tracking``; the scenario
sets both). It stays read-only here: the supervisor's core object
(dualarm_control.supervisor.Supervisor) builds both Strategy 2 laws and their overload
detectors with it and reports it in the status from its frozen settings, and has no setter
that changes them together (one would belong there, not in this shell).

Which inputs make a step (each stamp stepped once; in realtime the newest only) and what a
state the plant sends again makes it send again:
:class:`dualarm_control.supervisor_exchange.SupervisorExchange`, which this node wraps.
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dualarm_control.cell_parameters import control_node_parameters
from dualarm_control.distribution.load_sharing import KnownLoad
from dualarm_control.estimation.estimate_status import CONVERGED
from dualarm_control.exchange import SUPERVISOR_INPUT_DEPTH
from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.supervisor import (
    STRATEGIES,
    TrackingInput,
    supervisor_arms,
    supervisor_settings,
)
from dualarm_control.supervisor_exchange import SupervisorExchange
from dualarm_control.transport.qos import LATCHED_QOS, LOOP_QOS, loop_input_qos
from dualarm_control.transport.runner import run_node
from dualarm_msgs.msg import CompensationStatus, LeaderTracking, LoadEstimate

# the step's inputs (supervisor_exchange.STEP_INPUTS): name -> (type, topic); a step is
# computed once all six share a stamp
INPUTS = {
    'leader_state': (JointState, 'leader/joint_states'),
    'leader_reference': (JointState, 'leader/joint_reference'),
    'tracking': (LeaderTracking, 'leader/tracking'),
    'follower_state': (JointState, 'follower/joint_states'),
    'follower_wrench': (WrenchStamped, 'follower/wrench'),
    'leader_wrench': (WrenchStamped, 'leader/wrench'),
}


class CompensationSupervisor(Node):
    """ROS shell around :class:`dualarm_control.supervisor_exchange.SupervisorExchange`."""

    def __init__(self) -> None:
        """Declare parameters, load both arms' models, subscribe the step's inputs."""
        super().__init__('compensation_supervisor')
        values = declare_all(self, control_node_parameters()['compensation_supervisor'])
        self._leader, self._follower = supervisor_arms(values)
        self._exchange = SupervisorExchange(self._leader, self._follower,
                                            supervisor_settings(values),
                                            realtime=values['clock_mode'] == 'realtime')
        self.health = NodeHealth(self)
        self.health.on_restart = self._exchange.restart
        self.health.watch_together(
            [topic for _, topic in INPUTS.values()], float(values['input_timeout']),
            'no step computed: both arms fall back to zero compensation and feed-forward '
            'after their own timeouts')
        self.health.extra = self._exchange.diagnostics
        self._wrench_pub = self.create_publisher(WrenchStamped, 'follower/compensation_wrench',
                                                 LOOP_QOS)
        self._feedforward_pub = self.create_publisher(WrenchStamped,
                                                      'leader/feedforward_wrench', LOOP_QOS)
        self._status_pub = self.create_publisher(CompensationStatus, 'compensation/status',
                                                 LOOP_QOS)
        self._subs = [
            self.create_subscription(msg_type, topic,
                                     lambda m, name=name: self.input_callback(name, m),
                                     loop_input_qos(values['clock_mode'], SUPERVISOR_INPUT_DEPTH))
            for name, (msg_type, topic) in INPUTS.items()]
        self._estimate_sub = self.create_subscription(LoadEstimate, 'load_estimate',
                                                      self.estimate_callback, LATCHED_QOS)
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.get_logger().info(f"strategy {values['strategy']}, direction "
                               f"{values['direction']}, delta "
                               f"{values['position_error_bound'] * 1e3:.4f} mm")

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Switch the strategy at run time; anything else here is read-only."""
        for parameter in parameters:
            if parameter.name == 'strategy':
                if parameter.value not in STRATEGIES:
                    return SetParametersResult(
                        successful=False,
                        reason=f'strategy must be one of {list(STRATEGIES)}')
                self._exchange.supervisor.set_strategy(parameter.value)
                self.get_logger().info(f'strategy switched to {parameter.value}')
        return SetParametersResult(successful=True)

    def estimate_callback(self, msg: LoadEstimate) -> None:
        """Take a converged, physically consistent estimate as the known load."""
        frame = self._follower.sensor_frame
        if msg.header.frame_id != frame:
            self.health.reject('load_estimate', f'frame_id {msg.header.frame_id!r}, expected '
                         f'{frame!r}')
            return
        if msg.status != CONVERGED or not msg.physically_consistent:
            return                                   # the last converged load stays in use
        try:
            c = msg.center_of_mass
            com = conversions.checked(np.array([c.x, c.y, c.z]), 'centre of mass')
            inertia = conversions.checked(np.asarray(msg.inertia, dtype=float),
                                          'inertia').reshape(3, 3)
            mass = float(conversions.checked(np.array([msg.mass]), 'mass')[0])
            load = KnownLoad(mass, com, inertia)
        except ValueError as error:
            self.health.reject('load_estimate', str(error))
            return
        supervisor = self._exchange.supervisor
        if supervisor.load is None:
            self.get_logger().info(f'load known: {load.mass:.4f} kg (converged estimate of '
                                   f'{msg.sample_count} samples)', once=True)
        supervisor.offer_load(conversions.stamp_to_nanoseconds(msg.header.stamp), load)

    def _convert(self, name: str, msg):
        """Return one input's checked values (MessageError when it is malformed)."""
        if name == 'tracking':
            return TrackingInput(*conversions.tracking_values(msg, self._leader.joint_names))
        if name in ('follower_wrench', 'leader_wrench'):
            arm = self._follower if name == 'follower_wrench' else self._leader
            frame = arm.sensor_frame
            if msg.header.frame_id != frame:
                raise conversions.MessageError(f'frame_id {msg.header.frame_id!r}, expected '
                                               f'{frame!r}')
            return conversions.wrench_to_array(msg.wrench)
        names = (self._follower if name == 'follower_state' else self._leader).joint_names
        return (conversions.joint_values(msg, 'position', names),
                conversions.joint_values(msg, 'velocity', names))

    def input_callback(self, name: str, msg) -> None:
        """Check one input, gather the inputs of each step by stamp, compute once all are in.

        The plant may already send state k+1 before the leader's tracking of k comes in, so
        inputs of two steps can interleave.
        """
        topic = INPUTS[name][1]
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        try:
            value = self._convert(name, msg)
        except conversions.MessageError as error:
            self.health.reject(topic, str(error))
            return
        if not self.health.in_order(topic, stamp):
            return
        self.health.watchdogs[topic].feed()
        resend, inputs = self._exchange.offer(stamp, name, value)
        for sent in resend:                    # the plant sent state ``stamp`` again
            self._publish(sent)
        if inputs is None:
            return
        try:
            self._step(msg.header.stamp, stamp, inputs)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.health.reject('the step', f'{stamp} ns: {error}')

    def _step(self, header_stamp, stamp: int, inputs: dict[str, object]) -> None:
        output = self._exchange.step(stamp, inputs)
        sent = (conversions.make_wrench_stamped(output.follower_wrench, header_stamp, 'world'),
                conversions.make_wrench_stamped(output.leader_wrench, header_stamp, 'world'),
                CompensationStatus(
                    header=conversions.make_header(header_stamp, 'world'),
                    compensation_wrench=conversions.array_to_wrench(output.follower_wrench),
                    leader_feedforward_wrench=conversions.array_to_wrench(output.leader_wrench),
                    **self._exchange.status(output, inputs['tracking'])))
        self._exchange.sent.append(sent)       # stamps stepped only increase
        self._publish(sent)

    def _publish(self, sent: tuple) -> None:
        wrench, feedforward, status = sent
        self._wrench_pub.publish(wrench)
        self._feedforward_pub.publish(feedforward)
        self._status_pub.publish(status)


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(CompensationSupervisor, 'compensation_supervisor', args)


if __name__ == '__main__':
    main()
