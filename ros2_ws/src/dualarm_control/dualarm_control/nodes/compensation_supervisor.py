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

Which inputs make a step is the exchange protocol's StampJoin: in ``clock_mode: realtime``
a step is computed only for the newest stamp it has heard of (a backlog is dropped, not
answered late: its inputs keep the newest few messages), in lockstep for every stamp in
order. Each stamp is stepped once. A state the plant sends again (lockstep: unanswered for its
resend period) is not stepped again (the laws integrate: a second step of the same state
changed what followed, and the run differed from its twin; tests/test_lockstep_resend.py);
its arrival republishes the messages of the step before, which the arms answer it with,
and of its own step if computed: one of them lost (a reader that matched late at the
start, say) is sent again within the plant's resend period.
"""

from __future__ import annotations

from collections import deque

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState

from dualarm_control.config import arm_from_parameters, role_arm_values
from dualarm_control.distribution.load_sharing import KnownLoad
from dualarm_control.exchange import SUPERVISOR_INPUT_DEPTH, StampJoin
from dualarm_control.load_estimator import CONVERGED
from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import WATCHDOG_PARAMETERS, NodeHealth
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.nodes.qos import LATCHED_QOS, LOOP_QOS, loop_input_qos
from dualarm_control.nodes.runner import run_node
from dualarm_control.supervisor import (
    STRATEGIES,
    Supervisor,
    TrackingInput,
    supervisor_parameters,
    supervisor_settings,
)
from dualarm_msgs.msg import CompensationStatus, LeaderTracking, LoadEstimate

# the step's inputs: name -> (type, topic); a step is computed once all six share a stamp
INPUTS = {
    'leader_state': (JointState, 'leader/joint_states'),
    'leader_reference': (JointState, 'leader/joint_reference'),
    'tracking': (LeaderTracking, 'leader/tracking'),
    'follower_state': (JointState, 'follower/joint_states'),
    'follower_wrench': (WrenchStamped, 'follower/wrench'),
    'leader_wrench': (WrenchStamped, 'leader/wrench'),
}


class CompensationSupervisor(Node):
    """ROS shell around :class:`dualarm_control.supervisor.Supervisor`."""

    def __init__(self) -> None:
        """Declare parameters, load both arms' models, subscribe the step's inputs."""
        super().__init__('compensation_supervisor')
        values = declare_all(self, supervisor_parameters() + WATCHDOG_PARAMETERS)
        defaults = {'gravity': values['leader_gravity'], 'torque_limits': []}
        self._leader = arm_from_parameters(role_arm_values(values, 'leader', defaults),
                                           'leader_')
        self._follower = arm_from_parameters(role_arm_values(values, 'follower', defaults),
                                             'follower_')
        self._settings = supervisor_settings(values)
        self._supervisor = Supervisor(self._leader, self._follower, self._settings)
        self._join = StampJoin(INPUTS, newest_only=values['clock_mode'] == 'realtime',
                               lead='tracking')
        self._state_stamp: int | None = None                  # the newest state's stamp
        self._sent: deque[tuple] = deque(maxlen=2)   # the messages of the last two steps
        self.health = NodeHealth(self)
        self.health.on_restart = self.restart
        self.health.watch_together(
            [topic for _, topic in INPUTS.values()], float(values['input_timeout']),
            'no step computed: both arms fall back to zero compensation and feed-forward '
            'after their own timeouts')
        self.health.extra = lambda: {
            'strategy': self._supervisor.strategy,
            'load_known': self._supervisor.load is not None,
            'load_mass_kg': 0.0 if self._supervisor.load is None else self._supervisor.load.mass,
            'steps skipped (a newer one came)': self._join.skipped}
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
                self._supervisor.set_strategy(parameter.value)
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
        if self._supervisor.load is None:
            self.get_logger().info(f'load known: {load.mass:.4f} kg (converged estimate of '
                                   f'{msg.sample_count} samples)', once=True)
        self._supervisor.offer_load(conversions.stamp_to_nanoseconds(msg.header.stamp), load)

    def restart(self) -> None:
        """Start afresh (time started again): nothing integrated, no known load."""
        strategy = self._supervisor.strategy
        self._supervisor = Supervisor(self._leader, self._follower, self._settings)
        self._supervisor.set_strategy(strategy)
        self._join.reset()
        self._state_stamp = None
        self._sent.clear()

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
        if name == 'leader_state':
            if stamp == self._state_stamp:     # the plant sent state ``stamp`` again
                self._resend()
            self._state_stamp = stamp
        inputs = self._join.offer(stamp, name, value)
        if inputs is None:
            return
        try:
            self._step(msg.header.stamp, stamp, inputs)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.health.reject('the step', f'{stamp} ns: {error}')

    def _step(self, header_stamp, stamp: int, inputs: dict[str, object]) -> None:
        (q1, qd1), (q1_ref, qd1_ref) = inputs['leader_state'], inputs['leader_reference']
        q2, qd2 = inputs['follower_state']
        tracking = inputs['tracking']
        output = self._supervisor.step(stamp, q1, qd1, q1_ref, qd1_ref, tracking, q2, qd2,
                                       inputs['follower_wrench'], inputs['leader_wrench'])
        sent = (conversions.make_wrench_stamped(output.follower_wrench, header_stamp, 'world'),
                conversions.make_wrench_stamped(output.leader_wrench, header_stamp, 'world'),
                self._status(header_stamp, output, tracking))
        self._sent.append(sent)                # stamps stepped only increase
        self._publish(sent)

    def _publish(self, sent: tuple) -> None:
        wrench, feedforward, status = sent
        self._wrench_pub.publish(wrench)
        self._feedforward_pub.publish(feedforward)
        self._status_pub.publish(status)

    def _resend(self) -> None:
        """Republish the last two steps' messages, oldest first (the newest state resent).

        The arms answer state k with the messages of step k - 1: those go out again whether
        or not step k was computed yet (it waits for the leader's answer, which may wait
        for them); no step newer than the newest state is ever computed.
        """
        for sent in self._sent:
            self._publish(sent)

    def _status(self, stamp, output, tracking: TrackingInput) -> CompensationStatus:
        supervisor, result = self._supervisor, output.compensation
        load = supervisor.load
        load_known = supervisor.strategy == 'load_estimation' and load is not None
        fields = {}
        if result is not None:
            fields.update(torque_correction_norm=result.torque_correction_norm,
                          torque_correction=result.torque_correction,
                          b1=result.split.b1, b2=result.split.b2)
        else:
            fields['torque_correction'] = [0.0] * self._leader.nv
        step = output.strategy1
        if step is not None and step.share is not None:
            fields.update(handover=step.handover,
                          distribution_min_margin=step.share.distribution.min_margin,
                          distribution_feasible=step.share.distribution.feasible)
        return conversions.build_message(
            CompensationStatus, header=conversions.make_header(stamp, 'world'),
            strategy=supervisor.strategy,
            compensation_active=bool(result is not None and result.active),
            position_error=float(np.linalg.norm(output.error)),
            position_error_bound=supervisor.settings.bound,
            joint_names=self._leader.joint_names,
            joint_at_torque_limit=[bool(v) for v in tracking.at_limit],
            compensation_wrench=conversions.array_to_wrench(output.follower_wrench),
            leader_feedforward_wrench=conversions.array_to_wrench(output.leader_wrench),
            load_known=load_known, load_mass=float(load.mass) if load_known else 0.0,
            **fields)


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(CompensationSupervisor, 'compensation_supervisor', args)


if __name__ == '__main__':
    main()
