"""plant_simulator: the simulated cell, publishing exactly what hardware drivers would.

Publishes per control period ``/leader/joint_states``, ``/follower/joint_states``
(JointState: position [rad], velocity [rad/s], effort [N m] the drives applied),
``/follower/wrench``, ``/leader/wrench`` (WrenchStamped in the sensor frame: the wrench the
load exerts on the arm), ``/clock``, and the truth under ``/sim/`` (``load_pose``,
``load_twist``, and, latched, ``load_parameters``). Subscribes ``/leader/effort_command``
and ``/follower/effort_command`` (JointState with names and efforts [N m]), and
``/leader/joint_reference`` (the leader's reference, for the protective stop).

State k is stamped t_k = k ``control_period``, a whole number of physics steps ``dt``
over which the commands are held. Which commands a step uses is the exchange protocol
(dualarm_control/exchange.py), by ``clock_mode``:

- ``lockstep``: the plant steps from state k once both effort commands stamped t_k are in
  (LockstepGate): one exchange a step, and a run that depends on its inputs alone. It
  starts at the first complete pair of commands; afterwards a command missing for
  ``lockstep_timeout`` wall seconds makes that arm's drives hold, and the step is taken
  (counted as missed). A state no one answered is sent again every 0.25 s, for nodes
  that join late.
- ``realtime``: the plant steps on a wall-clock timer of ``control_period`` with each
  arm's newest command by stamp (CommandChoice); one that does not answer the state
  before the step is counted late, and none within ``command_timeout`` makes that arm's
  drives hold (counted missing).

A command with a non-finite effort, missing or unknown joint names, a length that does not
match, or a stamp from the future is rejected, counted and never applied.

The protective stop (dualarm_sim/safety.py: the leader's following error, a drive held at
its torque limit, the grasp wrenches, a non-finite state; bounds ``safety_*``) holds both
arms' drives whatever comes, says why on /diagnostics (ERROR) and /sim/status, and ends
the run ``safety_stop_time`` later.

``/sim/status`` (std_msgs/String, JSON, latched) says at /sim/start and when the run ends:
the clock mode, the control period, the step, whether it finished, the protective stop
(reason, time, step, or null), the counters above per arm (rejected, stale, late,
missed, at_limit: steps whose command was at its limit or beyond), the leader's largest
following error seen, and the wall-clock period between steps (count, mean, std, min,
max, p50, p99, and p50 and p99 of its deviation from the control period, ``deviation_p50``
and ``deviation_p99`` [s]; kept in an array preallocated for the run) with the wall time
from the start to that step: what a run achieved in ``realtime``.
"""

from __future__ import annotations

import json
import math
import struct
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
from dualarm_control.exchange import CommandChoice, LockstepGate
from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import NodeHealth, wall_timer
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.nodes.qos import LATCHED_QOS, LOOP_QOS, loop_input_qos
from dualarm_control.nodes.runner import run_node
from dualarm_msgs.msg import LeaderTracking, LoadEstimate
from dualarm_sim.config import SIMULATOR_PARAMETERS, simulator_settings
from dualarm_sim.drives import HoldingDrives
from dualarm_sim.plant import ARM_ROLES, DualArmPlant
from dualarm_sim.safety import References, SafetyMonitor
from dualarm_sim.timing import TimingRecord

RESEND_PERIOD = 0.25   # [s] wall time between resends of an unanswered lockstep state
PERIODS_KEPT = 1 << 20  # step periods kept for their percentiles without a duration
REFERENCES_KEPT = 8     # the leader's newest references, by stamp
_CDR_STAMP = struct.Struct('<iI')   # builtin_interfaces/Time in little-endian CDR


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
        self._substeps = params.substeps
        # the state at t = duration (in control periods): the plant stops stepping there
        self._last_step = (round(params.duration / params.control_period)
                           if params.duration else None)
        self._gate = LockstepGate(ARM_ROLES, params.lockstep_timeout)
        self._choice = CommandChoice(ARM_ROLES, params.command_timeout)
        self._safety = SafetyMonitor(params.safety, arms['leader'],
                                     {role: arms[role].torque_limits for role in ARM_ROLES})
        self._references = References(REFERENCES_KEPT)
        self._period_ns = self._dt_ns * self._substeps
        self._timing = TimingRecord(self._last_step + 1 if self._last_step else 0)
        self._drives = HoldingDrives(arms, params.hold)
        self.health = NodeHealth(self)
        self.health.extra = lambda: {'step': self.step, **self.counters,
                                     'protective_stop': self._stop_text()}
        # shown on /diagnostics: stale while that arm's drives hold for want of a command
        self._holding = {role: self.health.watch(f'{role}/effort_command', math.inf,
                                                 'drives hold') for role in ARM_ROLES}
        self.counters = {f'{role}_{kind}': 0 for role in ARM_ROLES
                         for kind in ('rejected', 'stale', 'late', 'missed', 'at_limit')}
        self._running = params.autostart  # false until /sim/start when not autostart
        if not self._running:                 # /diagnostics WARN and a log line until then
            start = self.resolve_service_name('sim/start')
            self.health.waiting = (f'{start} (autostart is false): the starter calls it; '
                                   f'by hand: call the service {start} '
                                   '(std_srvs/Trigger) or set autostart:=true')
        self._finished = False
        self._last_step_wall = time.monotonic()
        self._start_wall = self._last_step_wall
        self._periods = [0, 0.0, 0.0, math.inf, 0.0]   # count, sum, sum of squares, min, max
        # every step period [s] for its percentiles, preallocated (the newest PERIODS_KEPT
        # when the run has no duration)
        self._period_values = np.zeros(self._last_step or PERIODS_KEPT)

        # the order the controllers need them in: each arm's joints, the follower's wrist
        self._joint_state_pubs = {role: self.create_publisher(
            JointState, f'{role}/joint_states', LOOP_QOS) for role in ARM_ROLES}
        self._wrench_pubs = {role: self.create_publisher(
            WrenchStamped, f'{role}/wrench', LOOP_QOS) for role in ('follower', 'leader')}
        self._clock_pub = self.create_publisher(Clock, '/clock', LOOP_QOS)
        self._load_pose_pub = self.create_publisher(PoseStamped, 'sim/load_pose', LOOP_QOS)
        self._load_twist_pub = self.create_publisher(TwistStamped, 'sim/load_twist',
                                                     LOOP_QOS)
        self._truth_pub = self.create_publisher(LoadEstimate, 'sim/load_parameters',
                                                LATCHED_QOS)
        self._status_pub = self.create_publisher(String, 'sim/status', LATCHED_QOS)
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
        self._publish_truth()
        self._publish_state()
        self.get_logger().info(
            f'{params.clock_mode} every {params.control_period * 1e3:g} ms '
            f'(physics dt {params.plant.dt * 1e3:g} ms), load '
            f'{params.plant.load.mass:g} kg, gravity {list(params.plant.gravity)}, '
            f'follower closed the chain with residual {residual:.1e}')

    def on_shutdown(self) -> None:
        """Say where the run stopped and what was counted."""
        self.get_logger().info(f'stopped at step {self.step}; counters {self.counters}')

    @property
    def step(self) -> int:
        """Return the index k of the plant's present state (in control periods)."""
        return self._plant.state.step // self._substeps

    def _state_stamp(self) -> int:
        return self._plant.state.step * self._dt_ns

    def _stop_text(self) -> str:
        stop = self._safety.stop
        return 'none' if stop is None else f'{stop.reason} at {stop.time:.3f} s'

    def start_callback(self, request: Trigger.Request, response: Trigger.Response):
        """Start stepping (autostart false): answers to state 0 from before are dropped."""
        del request
        if self._running:
            response.success, response.message = True, 'already running'
            return response
        self._running = True
        self.health.waiting = None
        self._last_step_wall = self._start_wall = time.monotonic()
        self._gate.restart(self._start_wall)
        self._choice.reset()
        self._publish_state()                 # state 0 again, for everyone now listening
        self._publish_status()
        self.get_logger().info(f"started by {self.resolve_service_name('sim/start')}")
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
        now = self._state_stamp()
        if stamp > now:
            self._reject(role, f'stamp {stamp * 1e-9:.6f} s is ahead of the plant '
                               f'({now * 1e-9:.6f} s)')
            return
        self._holding[role].feed()
        if self._params.clock_mode == 'realtime':
            now = time.monotonic()
            if self._running:
                self._timing.note(role, stamp // self._period_ns, now)
            self._choice.offer(role, stamp, effort, now)
            return
        if not self._running:
            return
        due = self._gate.offer(role, stamp, effort, now)
        if due is None:
            self.counters[f'{role}_stale'] += 1
        elif due:
            self._advance(self._gate.take(time.monotonic()))

    def reference_callback(self, msg: JointState) -> None:
        """Keep the leader's reference q_d of a state (the protective stop's following error)."""
        try:
            q = conversions.joint_values(msg, 'position', self._names['leader'])
            qd = conversions.joint_values(msg, 'velocity', self._names['leader'])
        except conversions.MessageError as error:
            self.health.reject('leader/joint_reference', str(error))
            return
        self._references.add(conversions.stamp_to_nanoseconds(msg.header.stamp), q, qd)

    def probe_callback(self, name: str, data: bytes) -> None:
        """Note when the leader's tracking or the supervisor's wrench of a step came (raw)."""
        if self._running and len(data) >= 12:
            sec, nanosec = _CDR_STAMP.unpack_from(data, 4)     # the header's, first field
            self._timing.note(name, (sec * conversions.NANOSECONDS + nanosec)
                              // self._period_ns, time.monotonic())

    def _reject(self, role: str, reason: str) -> None:
        self.counters[f'{role}_rejected'] += 1
        self.health.reject(f'{role}/effort_command', reason)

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
            self.get_logger().info(f'waiting for {self.health.waiting}',
                                   throttle_duration_sec=10.0)
            return
        now = time.monotonic()
        if not self._gate.started:               # step 0 waits for both arms' first answer
            self.health.waiting = (f'effort commands from {", ".join(self._gate.missing())} '
                                   '(lockstep: step 0 is taken once both arms answer it)')
        missing = self._gate.overdue(now)
        if missing:
            self.get_logger().warning(
                f'no effort command from {missing} for {now - self._gate.last_step:.2f} s: '
                'their drives hold', throttle_duration_sec=5.0)
            for role in missing:
                self.counters[f'{role}_missed'] += 1
            self.health.waiting = (f'effort commands from {", ".join(missing)} (lockstep: a '
                                   'step waits lockstep_timeout for both, then holds)')
            self._advance(self._gate.take(now))
        elif now - self._last_step_wall > RESEND_PERIOD:
            self._publish_state()

    def realtime_callback(self) -> None:
        """Realtime: step with each arm's newest command, or hold."""
        if self._finished or not self._running:
            return
        now, stamp = time.monotonic(), self._state_stamp()
        commands = {}
        for role in ARM_ROLES:
            commands[role], kind, _ = self._choice.choose(role, stamp, now)
            if kind == CommandChoice.MISSING:
                self.counters[f'{role}_missed'] += 1
            elif kind == CommandChoice.LATE:
                self.counters[f'{role}_late'] += 1
        self._advance(commands)

    def _advance(self, commands: dict[str, np.ndarray | None]) -> None:
        """Step the plant one control period with ``commands`` (holding where None).

        The protective stop checks the state and these commands first; once tripped, both
        arms hold whatever came.
        """
        if all(command is not None for command in commands.values()) and self._running:
            self.health.waiting = None
        state = self._plant.state
        stamp = self._state_stamp()
        tripped = self._safety.check(stamp * 1e-9, self.step, state, commands,
                                     self._references.at(stamp))
        if tripped is not None:
            self.get_logger().error(f'protective stop at {tripped.time:.3f} s: '
                                    f'{tripped.reason}; both arms hold')
            self.health.fault = f'protective stop: {tripped.reason}'
            self.health.publish()                # at once, not at the next period
        if self._safety.tripped:
            commands = dict.fromkeys(ARM_ROLES)
        efforts, changes = self._drives.efforts(state, commands)
        for role, holding in changes.items():
            if holding:
                self.get_logger().warning(f'{role} drives hold ({self._params.hold.mode})')
            else:
                self.get_logger().info(f'{role} commands are back: drives follow them')
            self._holding[role].stale = holding
        for role in ARM_ROLES:        # commands at their limit, the protective stop's count
            self.counters[f'{role}_at_limit'] = self._safety.saturated_steps[role]
        self._plant.advance(efforts['leader'], efforts['follower'], self._substeps)
        now = time.monotonic()
        if self.step > 1:                      # the first step follows /sim/start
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
        stop = self._safety.stop
        if stop is not None and self._state_stamp() * 1e-9 >= (
                stop.time + self._params.safety.stop_time - 1e-12):
            self._finish(f'protective stop ({stop.reason}): the drives held '
                         f'{self._params.safety.stop_time:g} s, stopped stepping')
        elif self._last_step is not None and self.step >= self._last_step:
            self._finish(f'reached duration {self._params.duration:g} s: stopped stepping')

    def _finish(self, why: str) -> None:
        self._finished = True
        self._publish_status()
        self.get_logger().info(f'{why}; counters {self.counters}')

    # --- outputs -----------------------------------------------------------------------
    def _publish_state(self) -> None:
        """Publish state k: both arms' joints, then their wrenches, /clock, the load's truth.

        The topics only the recorder or a viewer takes (/clock, /sim/load_*) are built and
        sent only while someone subscribes (volatile: nobody could get them afterwards).
        Every message is a new one: a composed cell hands it to its subscribers as it is
        (nodes/intra_process.py).
        """
        state = self._plant.state
        if self._running:
            self._timing.note('published', self.step, time.monotonic())
        stamp = conversions.nanoseconds_to_stamp(state.step * self._dt_ns)
        for role, publisher in self._joint_state_pubs.items():
            arm = state.arms[role]
            publisher.publish(conversions.make_joint_state(self._names[role], stamp, arm.q,
                                                           arm.qd, arm.effort))
        for role, publisher in self._wrench_pubs.items():
            publisher.publish(conversions.make_wrench_stamped(
                state.arms[role].wrench, stamp, self._sensor_frames[role]))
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
        stop = self._safety.stop
        count, total, squares, low, high = self._periods
        mean = total / count if count else 0.0
        period = {'count': count, 'mean': mean,
                  'std': math.sqrt(max(squares / count - mean * mean, 0.0)) if count else 0.0,
                  'min': low if count else 0.0, 'max': high, **self._period_percentiles()}
        self._status_pub.publish(String(data=json.dumps({
            'clock_mode': self._params.clock_mode, 'dt': self._params.plant.dt,
            'control_period': self._params.control_period,
            'step': self.step, 'finished': self._finished,
            'protective_stop': None if stop is None else stop.as_dict(),
            'position_error_max_m': self._safety.position_error_max,
            'counters': self.counters,
            'timing': (self._timing.status(self._period_values[:min(count, len(
                self._period_values))]) if self._params.clock_mode == 'realtime' else None),
            'step_period_s': period, 'wall_time_s': self._last_step_wall - self._start_wall,
        })))

    def _period_percentiles(self) -> dict[str, float]:
        """Return p50 and p99 of the step period and of its deviation from the period [s]."""
        periods = self._period_values[:min(self._periods[0], len(self._period_values))]
        if not len(periods):
            return {'p50': 0.0, 'p99': 0.0, 'deviation_p50': 0.0, 'deviation_p99': 0.0}
        p50, p99 = np.percentile(periods, (50, 99)).tolist()
        d50, d99 = np.percentile(np.abs(periods - self._params.control_period),
                                 (50, 99)).tolist()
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
