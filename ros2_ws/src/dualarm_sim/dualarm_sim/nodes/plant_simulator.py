"""plant_simulator: the simulated cell, publishing exactly what hardware drivers would.

Publishes per control period ``/leader/joint_states``, ``/follower/joint_states``
(JointState: position [rad], velocity [rad/s], effort [N m] the drives applied),
``/follower/wrench``, ``/leader/wrench`` (WrenchStamped in the sensor frame: the wrench the
load exerts on the arm), ``/clock``, and the truth under ``/sim/`` (``load_pose``,
``load_twist``, and, latched, ``load_parameters``). Subscribes ``/leader/effort_command``
and ``/follower/effort_command`` (JointState with names and efforts [N m]), and
``/leader/joint_reference`` (the leader's reference, for the protective stop).

When the plant steps and with which commands (``clock_mode``), the protective stop and
what is counted: :class:`dualarm_sim.plant_stepping.PlantStepping`, which this node wraps.
A command with a non-finite effort, missing or unknown joint names, a length that does not
match, or a stamp from the future is rejected, counted and never applied. A protective
stop says why on /diagnostics (ERROR) and /sim/status (std_msgs/String, JSON, latched:
:meth:`PlantStepping.status`, at /sim/start and when the run ends).
"""

from __future__ import annotations

import math

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth, wall_timer
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.transport.cdr import cdr_stamp
from dualarm_control.transport.qos import LOOP_QOS, loop_input_qos
from dualarm_control.transport.runner import run_node
from dualarm_msgs.msg import LeaderTracking
from dualarm_sim.nodes.simulator_topics import SimulatorTopics
from dualarm_sim.plant import ARM_ROLES
from dualarm_sim.plant_stepping import RESEND_PERIOD, Commands, PlantStepping
from dualarm_sim.simulator_parameters import SIMULATOR_PARAMETERS, simulator_settings


class PlantSimulator(Node):
    """The ROS shell around :class:`dualarm_sim.plant_stepping.PlantStepping`."""

    def __init__(self) -> None:
        """Declare parameters, build and place the plant, start publishing."""
        super().__init__('plant_simulator')
        self._params = params = simulator_settings(declare_all(self, SIMULATOR_PARAMETERS))
        self._stepping = stepping = PlantStepping(params)
        arms = stepping.plant.arms
        self._names = {role: arms[role].joint_names for role in ARM_ROLES}
        self._sensor_frames = {role: arms[role].sensor_frame for role in ARM_ROLES}
        self.health = NodeHealth(self)
        self.health.extra = stepping.diagnostics
        self.health.on_contested = self._contested
        # shown on /diagnostics: stale while that arm's drives hold for want of a command
        self._holding = {role: self.health.watch(f'{role}/effort_command', math.inf,
                                                 'drives hold') for role in ARM_ROLES}
        if not stepping.running:              # /diagnostics WARN and a log line until then
            start = self.resolve_service_name('sim/start')
            self.health.waiting = (f'{start} (autostart is false): the starter calls it; '
                                   f'by hand: call the service {start} '
                                   '(std_srvs/Trigger) or set autostart:=true')

        # the order the controllers need them in: each arm's joints, the follower's wrist
        self._joint_state_pubs = {role: self.create_publisher(
            JointState, f'{role}/joint_states', LOOP_QOS) for role in ARM_ROLES}
        self._wrench_pubs = {role: self.create_publisher(
            WrenchStamped, f'{role}/wrench', LOOP_QOS) for role in ('follower', 'leader')}
        self._sim_topics = SimulatorTopics(self)     # /clock, /sim/*: a simulator's only
        inputs = loop_input_qos(params.clock_mode)
        self._command_subs = [
            self.create_subscription(JointState, f'{role}/effort_command',
                                     lambda msg, role=role: self.command_callback(role, msg),
                                     inputs)
            for role in ARM_ROLES]
        self._reference_sub = self.create_subscription(
            JointState, 'leader/joint_reference', self.reference_callback, inputs)
        if params.timing_probe:
            self._probe_subs = [self.create_subscription(
                msg_type, topic, lambda data, name=name: self.probe_callback(name, data),
                inputs, raw=True)
                for name, msg_type, topic in (('tracking', LeaderTracking, 'leader/tracking'),
                                              ('supervisor', WrenchStamped,
                                               'follower/compensation_wrench'))]
        if params.clock_mode == 'lockstep':
            self._resend_timer = wall_timer(self, RESEND_PERIOD, self.resend_callback)
        else:
            self._step_timer = wall_timer(self, params.control_period, self.realtime_callback)
        self._start_srv = self.create_service(Trigger, 'sim/start', self.start_callback)
        if params.clock_mode == 'realtime' and not params.autostart:
            self._prime_timer = wall_timer(self, RESEND_PERIOD, self.resend_callback)
        self._sim_topics.publish_truth(stepping.plant, self._sensor_frames['follower'])
        self._publish_state()
        self.get_logger().info(
            f'{params.clock_mode} every {params.control_period * 1e3:g} ms '
            f'({params.plant.physics} physics, dt {params.plant.dt * 1e3:g} ms), load '
            f'{params.plant.load.mass:g} kg, gravity {list(params.plant.gravity)}, '
            f'follower closed the chain with residual {stepping.residual:.1e}')

    def on_shutdown(self) -> None:
        """Say where the run stopped and what was counted."""
        self.get_logger().info(f'stopped at step {self._stepping.step}; counters '
                               f'{self._stepping.counters}')

    def start_callback(self, request: Trigger.Request, response: Trigger.Response):
        """Start stepping (autostart false): answers to state 0 from before are dropped."""
        del request
        if not self._stepping.start():
            # a second call: whoever made it is not the one who started the run
            self.get_logger().warning(f"{self.resolve_service_name('sim/start')} called "
                                      'again while running: refused')
            response.success = False
            response.message = ('already running: started by an earlier call (autostart, '
                                'or another caller on this domain)')
            return response
        self.health.waiting = None
        self._publish_state()                 # state 0 again, for everyone now listening
        self._publish_status()
        self.get_logger().info(f"started by {self.resolve_service_name('sim/start')}")
        response.success, response.message = True, 'started'
        return response

    # --- inputs ------------------------------------------------------------------------
    def command_callback(self, role: str, msg: JointState) -> None:
        """Check one effort command; in lockstep, step once both for t_k are in."""
        if self._stepping.finished:
            return
        try:
            effort = conversions.joint_values(msg, 'effort', self._names[role])
        except conversions.MessageError as error:
            self._reject(role, str(error))
            return
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        refusal = self._stepping.refusal(stamp)
        if refusal is not None:
            self._reject(role, refusal)
            return
        self._holding[role].feed()
        commands = self._stepping.offer(role, stamp, effort)
        if commands is not None:
            self._advance(commands)

    def reference_callback(self, msg: JointState) -> None:
        """Keep the leader's reference q_d of a state (the protective stop's following error)."""
        try:
            q = conversions.joint_values(msg, 'position', self._names['leader'])
            qd = conversions.joint_values(msg, 'velocity', self._names['leader'])
        except conversions.MessageError as error:
            self.health.reject('leader/joint_reference', str(error))
            return
        self._stepping.references.add(conversions.stamp_to_nanoseconds(msg.header.stamp),
                                      q, qd)

    def probe_callback(self, name: str, data: bytes) -> None:
        """Note when the leader's tracking or the supervisor's wrench of a step came (raw)."""
        if len(data) >= 12:
            self._stepping.note(name, cdr_stamp(data))

    def _contested(self, topic: str, publishers: list[str]) -> None:
        """More than one node commands an arm (or gives its reference): stop both arms."""
        reason = f"publishers of {topic}, where the cell has one: {', '.join(publishers)}"
        if self._stepping.distrust(reason) is not None:
            self.get_logger().error(f'protective stop at step {self._stepping.step}: '
                                    f'{reason}; both arms hold')
            self.health.fault = f'protective stop: {reason}'
            self.health.publish()
            self._publish_status()

    def _reject(self, role: str, reason: str) -> None:
        self._stepping.rejected(role)
        self.health.reject(f'{role}/effort_command', reason)

    # --- stepping ----------------------------------------------------------------------
    def resend_callback(self) -> None:
        """Lockstep: resend an unanswered state (state 0 until /sim/start); hold a silent arm."""
        stepping = self._stepping
        if stepping.finished:
            return
        poll = stepping.poll()
        if poll.waiting is not None:
            self.health.waiting = poll.waiting
        if poll.missing:
            self.get_logger().warning(
                f'no effort command from {poll.missing} for {poll.waited:.2f} s: '
                'their drives hold', throttle_duration_sec=5.0)
            self._advance(poll.commands)
        elif poll.resend:
            self._publish_state()
        if not stepping.running:
            self.get_logger().info(f'waiting for {self.health.waiting}',
                                   throttle_duration_sec=10.0)

    def realtime_callback(self) -> None:
        """Realtime: step with each arm's newest command, or hold."""
        if not self._stepping.finished and self._stepping.running:
            self._advance(self._stepping.realtime_commands())

    def _advance(self, commands: Commands) -> None:
        """Step the plant one control period with ``commands`` (holding where None)."""
        stepping = self._stepping
        if all(command is not None for command in commands.values()) and stepping.running:
            self.health.waiting = None
        tripped, commands = stepping.protect(commands)
        if tripped is not None:
            self.get_logger().error(f'protective stop at {tripped.time:.3f} s: '
                                    f'{tripped.reason}; both arms hold')
            self.health.fault = f'protective stop: {tripped.reason}'
            self.health.publish()                # at once, not at the next period
        for role, holding in stepping.advance(commands).items():
            if holding:
                self.get_logger().warning(f'{role} drives hold ({self._params.hold.mode})')
            else:
                self.get_logger().info(f'{role} commands are back: drives follow them')
            self._holding[role].stale = holding
        self._publish_state()
        why = stepping.end()
        if why is not None:
            self._publish_status()
            self.get_logger().info(f'{why}; counters {stepping.counters}')

    # --- outputs -----------------------------------------------------------------------
    def _publish_state(self) -> None:
        """Publish state k: both arms' joints, then their wrenches, /clock, the load's truth.

        /clock and /sim/load_* go out only while someone subscribes (simulator_topics.py).
        Every message is a new one: a composed cell hands it to its subscribers as it is
        (transport/intra_process.py).
        """
        state = self._stepping.plant.state
        self._stepping.note_published()
        stamp = conversions.nanoseconds_to_stamp(self._stepping.state_stamp())
        for role, publisher in self._joint_state_pubs.items():
            arm = state.arms[role]
            publisher.publish(conversions.make_joint_state(self._names[role], stamp, arm.q,
                                                           arm.qd, arm.effort))
        for role, publisher in self._wrench_pubs.items():
            publisher.publish(conversions.make_wrench_stamped(
                state.arms[role].wrench, stamp, self._sensor_frames[role]))
        self._sim_topics.publish_state(state, stamp)

    def _publish_status(self) -> None:
        status = self._stepping.status()
        if self.health.contested:       # inputs with more publishers than the cell's one
            status['contested'] = dict(self.health.contested)
        self._sim_topics.publish_status(status)


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(PlantSimulator, 'plant_simulator', args)


if __name__ == '__main__':
    main()
