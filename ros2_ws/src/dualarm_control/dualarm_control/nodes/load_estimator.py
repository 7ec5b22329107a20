"""load_estimator: Strategy 1's estimate of the unknown load, from the cell's sensors.

Subscribes ``/leader/joint_states``, ``/follower/joint_states``, ``/leader/wrench`` and
``/follower/wrench``; once all four of a stamp are in, they are one sample of the core
estimator (dualarm_control/estimation/: differentiation, Eqs. 7-8 and 19, recursive least
squares in square-root form). At its first sample, and then at every multiple of
``publish_period`` in data time (so that a replayed bag gives the same messages), it publishes
``/load_estimate`` (dualarm_msgs/LoadEstimate, latched: the newest estimate with its
covariance, condition number and status, in the follower's sensor frame). Services
(std_srvs/Trigger): ``~/reset`` forgets every sample, ``~/freeze`` holds the estimate,
``~/resume`` takes samples again. A message that fails validation is counted and skipped.

``forgetting`` can be set at run time (``param set``): checked as at start, refused with the
reason otherwise (the old value stays), used from the next sample on with what was taken
kept (LoadEstimator.set_forgetting). The rest is read-only.
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from dualarm_control.cell_parameters import control_node_parameters
from dualarm_control.config import resolve
from dualarm_control.estimation.estimate_status import STATUS_NAMES
from dualarm_control.estimation.estimate_stream import EstimationStream
from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.transport.qos import LATCHED_QOS, LOOP_QOS
from dualarm_control.transport.runner import run_node
from dualarm_msgs.msg import LoadEstimate

# one sample: name -> (type, topic); a sample is taken once all four share a stamp
INPUTS = {
    'leader_state': (JointState, 'leader/joint_states'),
    'follower_state': (JointState, 'follower/joint_states'),
    'leader_wrench': (WrenchStamped, 'leader/wrench'),
    'follower_wrench': (WrenchStamped, 'follower/wrench'),
}
TUNABLE = ('forgetting',)


def estimator_input(estimator, name: str, msg):
    """Return one checked input of EstimationStream from its message (MessageError if bad).

    A wrench must be in its arm's sensor frame; a state needs every joint, finite.
    """
    if name.endswith('_wrench'):
        arm = estimator.leader if name == 'leader_wrench' else estimator.follower
        if msg.header.frame_id != arm.sensor_frame:
            raise conversions.MessageError(f'frame {msg.header.frame_id!r}, expected '
                                           f'{arm.sensor_frame!r}')
        return conversions.wrench_to_array(msg.wrench)
    arm = estimator.leader if name == 'leader_state' else estimator.follower
    names = arm.joint_names
    return (conversions.joint_values(msg, 'position', names),
            conversions.joint_values(msg, 'velocity', names))


class LoadEstimatorNode(Node):
    """ROS shell around dualarm_control.estimation.online_estimator.LoadEstimator."""

    def __init__(self, **kwargs) -> None:
        """Declare parameters, build both arms' models, subscribe, offer the services."""
        super().__init__('load_estimator', **kwargs)
        self._specs = control_node_parameters()['load_estimator']
        self._values = values = declare_all(self, self._specs)
        self._stream = EstimationStream.from_parameters(values)
        self._estimator = self._stream.estimator
        self._frame = self._estimator.follower.sensor_frame
        self.health = NodeHealth(self)
        self.health.watch_together([topic for _, topic in INPUTS.values()],
                                   float(values['input_timeout']),
                                   'no samples: the estimate is held')
        self.health.on_restart = self._stream.reset
        self._estimate_pub = self.create_publisher(LoadEstimate, 'load_estimate', LATCHED_QOS)
        self._subs = [
            self.create_subscription(msg_type, topic,
                                     lambda m, name=name: self.input_callback(name, m),
                                     LOOP_QOS)
            for name, (msg_type, topic) in INPUTS.items()]
        # (not self._services: that is rclpy's own list, parameter services included)
        self._trigger_services = [
            self.create_service(Trigger, '~/reset', self.reset_callback),
            self.create_service(Trigger, '~/freeze', self.freeze_callback),
            self.create_service(Trigger, '~/resume', self.resume_callback),
        ]
        self._last_status: int | None = None
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.get_logger().info(
            f'estimating in {self._frame}: {self._estimator.unknowns} unknowns, '
            f'window {2 * self._estimator.settings.filter_half_window + 1} samples, '
            f'wrench delay {self._estimator.settings.wrench_delay * 1e3:g} ms')

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Accept a new forgetting factor at run time if valid; keep the old one if not."""
        changed = {p.name: p.value for p in parameters if p.name in TUNABLE}
        if not changed:
            return SetParametersResult(successful=True)
        try:
            values = resolve(self._specs, {**self._values, **changed})
            self._estimator.set_forgetting(float(values['forgetting']))
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._values = values
        self.get_logger().info(f"forgetting set to {values['forgetting']:g} from the next "
                               'sample on')
        return SetParametersResult(successful=True)

    # --- inputs -------------------------------------------------------------------------
    def input_callback(self, name: str, msg) -> None:
        """Convert and check one input; publish when the stream says an estimate is due."""
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        try:
            value = estimator_input(self._estimator, name, msg)
        except conversions.MessageError as error:
            self.health.reject(INPUTS[name][1], f'at {stamp} ns: {error}')
            return
        if not self.health.in_order(INPUTS[name][1], stamp):
            return
        self.health.watchdogs[INPUTS[name][1]].feed()
        estimate = self._stream.offer(stamp, name, value)
        if estimate is not None:
            self._publish(estimate)

    # --- output -------------------------------------------------------------------------
    def publish(self) -> None:
        """Publish the estimate now."""
        self._publish(self._estimator.estimate())

    def _publish(self, estimate) -> None:
        """Publish ``estimate``; log when its status changes."""
        self._estimate_pub.publish(conversions.estimate_to_message(estimate, self._frame))
        if estimate.status != self._last_status:
            self._last_status = estimate.status
            self.get_logger().info(f'estimate {STATUS_NAMES[estimate.status]}: '
                                   f'{estimate.message}; m = {estimate.mass:.4g} kg')

    def reset_callback(self, _request, response):
        """Forget every sample (and the stamps seen: a restarted plant or a looped bag)."""
        self._stream.reset()
        self.health.forget_order()
        self.publish()
        response.success, response.message = True, 'estimator reset'
        return response

    def freeze_callback(self, _request, response):
        """Hold the estimate; samples are ignored until resumed."""
        self._estimator.freeze(True)
        self.publish()
        response.success = True
        response.message = f'frozen at {self._estimator.samples} samples'
        return response

    def resume_callback(self, _request, response):
        """Take samples again (the differentiation window restarts)."""
        self._estimator.freeze(False)
        self.publish()
        response.success, response.message = True, 'resumed'
        return response

    def on_shutdown(self) -> None:
        """Publish the estimate of every sample, if new, and go."""
        try:
            for estimate in self._stream.close():
                self._publish(estimate)
        except Exception:           # noqa: BLE001 - the context may already be down
            pass


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(LoadEstimatorNode, 'load_estimator', args)


if __name__ == '__main__':
    main()
