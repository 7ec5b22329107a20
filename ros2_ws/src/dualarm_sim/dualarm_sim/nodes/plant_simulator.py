"""plant_simulator: the simulated cell, publishing exactly what hardware drivers would.

Publishes per step ``/leader/joint_states``, ``/follower/joint_states`` (JointState:
position [rad], velocity [rad/s], effort [N m] the drives applied), ``/leader/wrench``,
``/follower/wrench`` (WrenchStamped in the sensor frame: the wrench the load exerts on the
arm), ``/clock``, and the truth under ``/sim/`` (``load_pose``, ``load_twist``, and, latched,
``load_parameters``). Subscribes ``/leader/effort_command`` and ``/follower/effort_command``
(JointState with names and efforts [N m]).

Clock modes (parameter ``clock_mode``):

- ``lockstep``: state k is stamped t_k = k dt. The plant steps to k+1 when both effort
  commands stamped t_k have arrived: one exchange a step, and a run that depends on its
  inputs alone. It starts stepping at the first complete pair of commands; afterwards a
  command missing for ``lockstep_timeout`` wall seconds makes that arm's drives hold, and
  the step is taken (counted as missed). A state no one answered is sent again every
  0.25 s, for nodes that join late.
- ``realtime``: the plant steps on a wall-clock timer with the latest command of each arm;
  a command not stamped with the previous state's time is counted late, and one older than
  ``command_timeout`` makes that arm's drives hold (counted missing).

A command with a non-finite effort, missing or unknown joint names, a length that does not
match, or a stamp from the future is rejected, counted and never applied.

``/sim/status`` (std_msgs/String, JSON, latched) says at /sim/start and when the run reaches
``duration``: the clock mode, the step, whether it finished, the counters above per arm
(rejected, stale, late, missed), and the wall-clock period between steps (count, mean, std,
min, max, p50, p99, and p50 and p99 of its deviation from dt, ``deviation_p50`` and
``deviation_p99`` [s]; the periods are kept in an array preallocated for the run) with
the wall time from the start to that step: what a run achieved in ``realtime``.
"""

from __future__ import annotations

import json
import math
import time

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
import numpy as np
import pinocchio as pin
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from dualarm_control.config import ConfigError
from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.nodes.qos import LATCHED_QOS, LOOP_QOS
from dualarm_control.nodes.runner import run_node
from dualarm_msgs.msg import LoadEstimate
from dualarm_sim.config import SIMULATOR_PARAMETERS, simulator_settings
from dualarm_sim.drives import hold_torque
from dualarm_sim.plant import ARM_ROLES, DualArmPlant

RESEND_PERIOD = 0.25   # [s] wall time between resends of an unanswered lockstep state
PERIODS_KEPT = 1 << 20  # step periods kept for their percentiles without a duration (17 min)


class PlantSimulator(Node):
    """The ROS shell around :class:`dualarm_sim.plant.DualArmPlant`."""

    def __init__(self) -> None:
        """Declare parameters, build and place the plant, start publishing."""
        super().__init__('plant_simulator')
        self._params = params = simulator_settings(declare_all(self, SIMULATOR_PARAMETERS))
        try:
            self._plant = DualArmPlant(params.plant)
        except (ValueError, KeyError, FileNotFoundError) as error:
            raise ConfigError(f'cannot build the plant: {error}') from error
        arms = self._plant.arms
        self._names = {role: arms[role].joint_names for role in ARM_ROLES}
        self._sensor_frames = {role: arms[role].sensor_frame for role in ARM_ROLES}
        for name, role in (('leader_initial_q', 'leader'),
                           ('follower_initial_q_guess', 'follower')):
            value = (params.leader_initial_q if role == 'leader'
                     else params.plant.follower_q_guess)
            if value is not None and len(value) != arms[role].nq:
                raise ConfigError(f'parameter {name!r} needs {arms[role].nq} values, got '
                                  f'{len(value)}')
        residual = self._plant.reset(np.asarray(params.leader_initial_q))
        if residual > 1e-6:
            raise ConfigError(f'the follower cannot close the chain from leader_initial_q: '
                                 f'inverse kinematics residual {residual:.3g} (> 1e-6); '
                                 'check the bases, the grasps or follower_initial_q_guess')
        self._dt_ns = int(round(params.plant.dt * conversions.NANOSECONDS))
        self._last_step = int(params.duration / params.plant.dt) if params.duration else None
        self._pending: dict[str, np.ndarray | None] = {role: None for role in ARM_ROLES}
        self._latest: dict[str, tuple[np.ndarray, int, float] | None] = {
            role: None for role in ARM_ROLES}
        self._q_hold: dict[str, np.ndarray | None] = {role: None for role in ARM_ROLES}
        self.health = NodeHealth(self)
        self.health.extra = lambda: {'step': self.step, **self.counters}
        # shown on /diagnostics: stale while that arm's drives hold for want of a command
        self._holding = {role: self.health.watch(f'/{role}/effort_command', math.inf,
                                                 'drives hold') for role in ARM_ROLES}
        self.counters = {f'{role}_{kind}': 0 for role in ARM_ROLES
                         for kind in ('rejected', 'stale', 'late', 'missed')}
        self._started = False             # lockstep: the first pair of commands came
        self._running = params.autostart  # false until /sim/start when not autostart
        self._finished = False
        self._last_step_wall = time.monotonic()
        self._start_wall = self._last_step_wall
        self._periods = [0, 0.0, 0.0, math.inf, 0.0]   # count, sum, sum of squares, min, max
        # every step period [s] for its percentiles, preallocated (the newest PERIODS_KEPT
        # when the run has no duration)
        self._period_values = np.zeros(self._last_step or PERIODS_KEPT)

        self._joint_state_pubs = {role: self.create_publisher(
            JointState, f'/{role}/joint_states', LOOP_QOS) for role in ARM_ROLES}
        self._wrench_pubs = {role: self.create_publisher(
            WrenchStamped, f'/{role}/wrench', LOOP_QOS) for role in ARM_ROLES}
        self._clock_pub = self.create_publisher(Clock, '/clock', LOOP_QOS)
        self._load_pose_pub = self.create_publisher(PoseStamped, '/sim/load_pose', LOOP_QOS)
        self._load_twist_pub = self.create_publisher(TwistStamped, '/sim/load_twist',
                                                     LOOP_QOS)
        self._truth_pub = self.create_publisher(LoadEstimate, '/sim/load_parameters',
                                                LATCHED_QOS)
        self._status_pub = self.create_publisher(String, '/sim/status', LATCHED_QOS)
        self._command_subs = [
            self.create_subscription(JointState, f'/{role}/effort_command',
                                     lambda msg, role=role: self.command_callback(role, msg),
                                     LOOP_QOS)
            for role in ARM_ROLES]
        if params.clock_mode == 'lockstep':
            self._resend_timer = self.create_timer(RESEND_PERIOD, self.resend_callback)
        else:
            self._step_timer = self.create_timer(params.plant.dt, self.realtime_callback)
        self._start_srv = self.create_service(Trigger, '/sim/start', self.start_callback)
        if params.clock_mode == 'realtime' and not params.autostart:
            self._prime_timer = self.create_timer(RESEND_PERIOD, self.resend_callback)
        self._publish_truth()
        self._publish_state()
        self.get_logger().info(
            f'{params.clock_mode} at dt = {params.plant.dt * 1e3:g} ms, load '
            f'{params.plant.load.mass:g} kg, gravity {list(params.plant.gravity)}, '
            f'follower closed the chain with residual {residual:.1e}')

    def on_shutdown(self) -> None:
        """Say where the run stopped and what was counted."""
        self.get_logger().info(f'stopped at step {self.step}; counters {self.counters}')

    @property
    def step(self) -> int:
        """Return the index k of the plant's present state."""
        return self._plant.state.step

    def start_callback(self, request: Trigger.Request, response: Trigger.Response):
        """Start stepping (autostart false): answers to state 0 from before are dropped."""
        del request
        if self._running:
            response.success, response.message = True, 'already running'
            return response
        self._running = True
        self._pending = {role: None for role in ARM_ROLES}
        self._last_step_wall = self._start_wall = time.monotonic()
        self._publish_state()                 # state 0 again, for everyone now listening
        self._publish_status()
        self.get_logger().info('started by /sim/start')
        response.success, response.message = True, 'started'
        return response

    # --- inputs ------------------------------------------------------------------------
    def command_callback(self, role: str, msg: JointState) -> None:
        """Check one effort command; in lockstep, step once both for t_k are in."""
        if self._finished:
            return
        try:
            effort = conversions.joint_values(msg, 'effort', self._names[role])
        except conversions.MessageError as error:
            self._reject(role, str(error))
            return
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        now = self._plant.state.step * self._dt_ns
        if stamp > now:
            self._reject(role, f'stamp {stamp * 1e-9:.6f} s is ahead of the plant '
                               f'({now * 1e-9:.6f} s)')
            return
        self._holding[role].feed()
        if self._params.clock_mode == 'realtime':
            self._latest[role] = (effort, stamp, time.monotonic())
            return
        if not self._running:
            return
        if stamp < now:
            self.counters[f'{role}_stale'] += 1
            return
        self._pending[role] = effort
        if all(self._pending[r] is not None for r in ARM_ROLES):
            self._started = True
            self._advance()

    def _reject(self, role: str, reason: str) -> None:
        self.counters[f'{role}_rejected'] += 1
        self.health.reject(f'/{role}/effort_command', reason)

    # --- stepping ----------------------------------------------------------------------
    def resend_callback(self) -> None:
        """Lockstep: resend an unanswered state; hold the drives of a silent arm.

        Before /sim/start, state 0 goes out every RESEND_PERIOD: every node answers it, and
        a starter that has heard every node's answer knows that all data paths are up.
        """
        if self._finished:
            return
        if not self._running:
            self._publish_state()
            return
        waited = time.monotonic() - self._last_step_wall
        if self._started and waited > self._params.lockstep_timeout:
            missing = [role for role in ARM_ROLES if self._pending[role] is None]
            self.get_logger().warning(
                f'no effort command from {missing} for {waited:.2f} s: their drives hold',
                throttle_duration_sec=5.0)
            for role in missing:
                self.counters[f'{role}_missed'] += 1
            self._advance()
        elif waited > RESEND_PERIOD:
            self._publish_state()

    def realtime_callback(self) -> None:
        """Realtime: step with the latest command of each arm, or hold."""
        if self._finished or not self._running:
            return
        previous = self._plant.state.step * self._dt_ns
        for role in ARM_ROLES:
            latest = self._latest[role]
            if latest is None or time.monotonic() - latest[2] > self._params.command_timeout:
                self.counters[f'{role}_missed'] += 1
                self._pending[role] = None
                continue
            if latest[1] != previous:
                self.counters[f'{role}_late'] += 1
            self._pending[role] = latest[0]
        self._advance()

    def _advance(self) -> None:
        """Step the plant once with the pending commands (holding where there is none)."""
        state = self._plant.state
        efforts = {}
        for role in ARM_ROLES:
            command = self._pending[role]
            arm_state = state.arms[role]
            if command is None:
                if self._q_hold[role] is None:
                    self._q_hold[role] = arm_state.q.copy()
                    self.get_logger().warning(f'{role} drives hold ({self._params.hold.mode})')
                    self._holding[role].stale = True
                command = hold_torque(self._plant.arms[role], self._params.hold, arm_state.q,
                                      arm_state.qd, self._q_hold[role])
            elif self._q_hold[role] is not None:
                self._q_hold[role] = None
                self.get_logger().info(f'{role} commands are back: drives follow them')
                self._holding[role].stale = False
            efforts[role] = command
        self._plant.step(efforts['leader'], efforts['follower'])
        self._pending = {role: None for role in ARM_ROLES}
        now = time.monotonic()
        if self._plant.state.step > 1:        # the first step follows /sim/start, not a step
            period = now - self._last_step_wall
            stats = self._periods
            stats[0] += 1
            stats[1] += period
            stats[2] += period * period
            stats[3] = min(stats[3], period)
            stats[4] = max(stats[4], period)
            values = self._period_values
            values[(stats[0] - 1) % len(values)] = period
        self._last_step_wall = now
        self._publish_state()
        if self._last_step is not None and self._plant.state.step >= self._last_step:
            self._finished = True
            self._publish_status()
            self.get_logger().info(f'reached duration {self._params.duration:g} s: stopped '
                                   f'stepping; counters {self.counters}')

    # --- outputs -----------------------------------------------------------------------
    def _publish_state(self) -> None:
        """Publish state k: both arms' joints and wrenches, /clock, the load's truth.

        The topics only the recorder or a viewer takes (/clock, /sim/load_*) are built and
        sent only while someone subscribes (volatile: nobody could get them afterwards).
        Every message is a new one: a composed cell hands it to its subscribers as it is
        (nodes/intra_process.py).
        """
        state = self._plant.state
        stamp = conversions.nanoseconds_to_stamp(state.step * self._dt_ns)
        for role in ARM_ROLES:
            arm = state.arms[role]
            self._joint_state_pubs[role].publish(conversions.make_joint_state(
                self._names[role], stamp, arm.q, arm.qd, arm.effort))
            self._wrench_pubs[role].publish(conversions.make_wrench_stamped(
                arm.wrench, stamp, self._sensor_frames[role]))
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

    def _publish_status(self) -> None:
        count, total, squares, low, high = self._periods
        mean = total / count if count else 0.0
        period = {'count': count, 'mean': mean,
                  'std': math.sqrt(max(squares / count - mean * mean, 0.0)) if count else 0.0,
                  'min': low if count else 0.0, 'max': high, **self._period_percentiles()}
        self._status_pub.publish(String(data=json.dumps({
            'clock_mode': self._params.clock_mode, 'dt': self._params.plant.dt,
            'step': self.step, 'finished': self._finished, 'counters': self.counters,
            'step_period_s': period, 'wall_time_s': self._last_step_wall - self._start_wall,
        })))

    def _period_percentiles(self) -> dict[str, float]:
        """Return p50 and p99 of the step period and of its deviation |period - dt| [s]."""
        periods = self._period_values[:min(self._periods[0], len(self._period_values))]
        if not len(periods):
            return {'p50': 0.0, 'p99': 0.0, 'deviation_p50': 0.0, 'deviation_p99': 0.0}
        p50, p99 = np.percentile(periods, (50, 99)).tolist()
        d50, d99 = np.percentile(np.abs(periods - self._params.plant.dt), (50, 99)).tolist()
        return {'p50': p50, 'p99': p99, 'deviation_p50': d50, 'deviation_p99': d99}

    def _publish_truth(self) -> None:
        mass, com, inertia, parameters = self._plant.true_load_parameters('follower')
        self._truth_pub.publish(conversions.make_load_estimate(
            mass, com, inertia, parameters, conversions.nanoseconds_to_stamp(0),
            self._sensor_frames['follower'], LoadEstimate.STATUS_GROUND_TRUTH,
            'true load of the simulator'))


def main(args=None):
    """Run the node (exit 2 naming the parameter when one is wrong)."""
    run_node(PlantSimulator, 'plant_simulator', args)


if __name__ == '__main__':
    main()
