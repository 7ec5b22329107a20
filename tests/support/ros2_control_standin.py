"""A stand-in for a ros2_control cell: the project's plant behind ros2_control's topics.

One controller manager for both arms, as a URDF with prefixed joints gives: every period
of wall time (``--period``) it publishes ``/joint_states`` (sensor_msgs/JointState, both
arms in one message in a scrambled order, stamped with an epoch-based clock as a manager's
ROS time is), ``/leader_ft_broadcaster/wrench`` and ``/follower_ft_broadcaster/wrench``
(WrenchStamped, frame_id ``<role>_ft_link``, the wrench the arm exerts on the tool: the
cell's sign negated), and takes ``/<role>_effort_controller/commands``
(std_msgs/Float64MultiArray in its controller's joint order, COMMAND_JOINTS, which is not
the cell's), as JointGroupEffortController does: a message of the wrong length is ignored.

The arms are braked (the plant does not step, its state goes out with fresh stamps) until
both have a command, as drives that are enabled when their controllers start; then the
plant (dualarm_sim.plant.DualArmPlant, the default cell with ``--lift`` s of fixture) steps
one period each tick of a wall-clock timer, as plant_simulator does in realtime (stamps:
the wall clock at the release plus the plant's time), with each arm's newest command, or
holds an arm (HoldingDrives) that had none for ``--command-timeout`` s. On SIGINT it
writes what it counted to ``--status`` (JSON): steps, wall time, period statistics, per
arm the commands taken, the steps that applied a new one, the last again, or held; the
refused ones.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dualarm_control.nodes import conversions
from dualarm_control.nodes.health import wall_timer
from dualarm_control.transport.runner import run_node
from dualarm_sim.drives import HoldingDrives
from dualarm_sim.plant import ARM_ROLES, DualArmPlant
from dualarm_sim.simulator_parameters import simulator_settings

# the controllers' joints parameters: an order that is not the cell's
COMMAND_JOINTS = {
    'leader': [f'leader_joint_{i}' for i in (6, 5, 4, 3, 2, 1)],
    'follower': [f'follower_joint_{i}' for i in (2, 4, 6, 1, 3, 5)],
}
STATE_ORDER = np.random.default_rng(7).permutation(12)     # the broadcaster's joint order
SYSTEM_DEFAULTS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class Ros2ControlStandIn(Node):
    """The plant, stepped on wall time, behind ros2_control's topics and types."""

    def __init__(self, options: argparse.Namespace) -> None:
        """Build the default plant; publish and take what ros2_control would."""
        super().__init__('ros2_control_standin')
        self._options = options
        settings = simulator_settings({'load_lift_time': options.lift,
                                       'control_period': options.period})
        self._plant = DualArmPlant(settings.plant)
        self._plant.reset(np.asarray(settings.leader_initial_q))
        self._substeps = settings.substeps
        self._dt_ns = round(settings.plant.dt * 1e9)
        self._epoch: int | None = None     # the clock's reading [ns] at the release
        self._drives = HoldingDrives(self._plant.arms, settings.hold)
        self._names = {role: self._plant.arms[role].joint_names for role in ARM_ROLES}
        names = self._names['leader'] + self._names['follower']
        self._state_names = [names[i] for i in STATE_ORDER]
        self._order = {role: [self._names[role].index(n) for n in COMMAND_JOINTS[role]]
                       for role in ARM_ROLES}
        self._commands: dict[str, tuple[np.ndarray, float] | None] = dict.fromkeys(ARM_ROLES)
        self.counts = {role: {'received': 0, 'refused': 0, 'fresh': 0, 'repeated': 0,
                              'held': 0}
                       for role in ARM_ROLES}
        self._fresh = dict.fromkeys(ARM_ROLES, False)
        self._periods: list[float] = []
        self._released: float | None = None
        self._last: float | None = None
        self._state_pub = self.create_publisher(JointState, '/joint_states', SYSTEM_DEFAULTS)
        self._wrench_pubs = {role: self.create_publisher(
            WrenchStamped, f'/{role}_ft_broadcaster/wrench', SYSTEM_DEFAULTS)
            for role in ARM_ROLES}
        self._command_subs = [self.create_subscription(
            Float64MultiArray, f'/{role}_effort_controller/commands',
            lambda msg, role=role: self.command_callback(role, msg), SYSTEM_DEFAULTS)
            for role in ARM_ROLES]
        self._step_timer = wall_timer(self, options.period, self.step_callback)

    def command_callback(self, role: str, msg: Float64MultiArray) -> None:
        """Keep the newest command of an arm (in the controller's order) in the arm's."""
        data = list(msg.data)
        if len(data) != len(self._order[role]) or not np.all(np.isfinite(data)):
            self.counts[role]['refused'] += 1
            return
        effort = np.empty(len(data))
        effort[self._order[role]] = data
        self._commands[role] = (effort, time.monotonic())
        self.counts[role]['received'] += 1
        self._fresh[role] = True

    def step_callback(self) -> None:
        """Step once with the newest commands (once both arms had one), then publish."""
        now = time.monotonic()
        if self._released is None and all(self._commands.values()):
            self._released, self._epoch = now, time.time_ns()
        if self._released is not None:
            commands = {}
            for role, kept in self._commands.items():
                applied = kept is not None and now - kept[1] <= self._options.command_timeout
                commands[role] = kept[0] if applied else None
                kind = ('fresh' if self._fresh[role] else 'repeated') if applied else 'held'
                self.counts[role][kind] += 1
                self._fresh[role] = False
            efforts, _ = self._drives.efforts(self._plant.state, commands)
            self._plant.advance(efforts['leader'], efforts['follower'], self._substeps)
            if self._last is not None:
                self._periods.append(now - self._last)
            self._last = now
        # the manager's clock: the wall clock's, which from the release on advances with
        # the plant's time (a late tick is a slow clock, as the simulator's realtime is)
        self._publish(time.time_ns() if self._epoch is None
                      else self._epoch + self._plant.state.step * self._dt_ns)

    def _publish(self, stamp_ns: int) -> None:
        state = self._plant.state
        stamp = conversions.nanoseconds_to_stamp(stamp_ns)
        columns = [np.concatenate([getattr(state.arms['leader'], f),
                                   getattr(state.arms['follower'], f)])[STATE_ORDER]
                   for f in ('q', 'qd', 'effort')]
        self._state_pub.publish(conversions.make_joint_state(self._state_names, stamp,
                                                             *columns))
        for role, publisher in self._wrench_pubs.items():     # the tool side's sign
            publisher.publish(conversions.make_wrench_stamped(
                -state.arms[role].wrench, stamp, f'{role}_ft_link'))

    def on_shutdown(self) -> None:
        """Write what was counted."""
        periods = np.array(self._periods or [0.0])
        Path(self._options.status).write_text(json.dumps({
            'steps': len(self._periods) + (self._released is not None),
            'wall_time_s': (self._last - self._released) if self._released and self._last
            else 0.0,
            'period_mean_s': float(periods.mean()),
            'period_p99_s': float(np.percentile(periods, 99)),
            'counts': self.counts}))


def main() -> None:
    """Run the stand-in (its own options, then --ros-args)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--status', required=True)
    parser.add_argument('--period', type=float, default=0.004)
    parser.add_argument('--lift', type=float, default=0.5)
    parser.add_argument('--command-timeout', type=float, default=0.1)
    options, rest = parser.parse_known_args()
    run_node(lambda: Ros2ControlStandIn(options), 'ros2_control_standin', [sys.argv[0], *rest])


if __name__ == '__main__':
    main()
