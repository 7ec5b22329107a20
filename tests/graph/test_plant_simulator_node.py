"""plant_simulator as `ros2 run dualarm_sim plant_simulator` starts it, driven over DDS.

The test process plays both controllers: it answers every state with effort commands.
"""

import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
from numpy.testing import assert_array_equal
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_graph import (
    executable,
    graph_environment,
    private_domain,
    share,
    spin_until,
    start_node,
    stop,
)
from sensor_msgs.msg import JointState

from dualarm_control.nodes import conversions
from dualarm_msgs.msg import LoadEstimate
from dualarm_sim.bringup.starter.dds_environment import use_dds_environment
from dualarm_sim.plant import DualArmPlant, PlantConfig

EXECUTABLE = executable('dualarm_sim', 'plant_simulator')
PARAMS_FILE = share('dualarm_sim', 'config', 'plant_simulator.yaml')
ROLES = ('leader', 'follower')
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def start_simulator(env, *parameters):
    # the test's node plays the controllers: a publisher of another name than theirs, which
    # the plant would refuse (tests/faults/test_strangers.py)
    return start_node('dualarm_sim', 'plant_simulator', env, [PARAMS_FILE],
                      [*parameters, 'one_publisher:=false'])


class Controllers:
    """Both arms' controllers in the test process: record states, answer with efforts."""

    def __init__(self, env, policy=None):
        use_dds_environment(env)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('test_controllers', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.policy = policy          # (role, step, names) -> efforts, or None: no answers
        self.states = {role: {} for role in ROLES}
        self.wrenches = {role: {} for role in ROLES}
        self.pubs = {role: self.node.create_publisher(JointState, f'/{role}/effort_command',
                                                      QOS) for role in ROLES}
        self.truth = []
        self.node.create_subscription(
            LoadEstimate, '/sim/load_parameters', self.truth.append,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        for role in ROLES:
            self.node.create_subscription(
                JointState, f'/{role}/joint_states',
                lambda msg, role=role: self.state_callback(role, msg), QOS)
            self.node.create_subscription(
                WrenchStamped, f'/{role}/wrench',
                lambda msg, role=role: self.wrenches[role].setdefault(
                    conversions.stamp_to_nanoseconds(msg.header.stamp), msg), QOS)

    def state_callback(self, role, msg):
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        self.states[role][stamp] = msg
        if self.policy is not None:
            efforts = self.policy(role, stamp // 1_000_000, list(msg.name))
            if efforts is not None:
                self.send(role, msg.name, efforts, msg.header.stamp)

    def send(self, role, names, efforts, stamp):
        self.pubs[role].publish(conversions.make_joint_state(names, stamp, effort=efforts))

    def wait(self, done, timeout, what):
        spin_until(self.executor, done, timeout, what)

    def close(self):
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def holding_policy(steps):
    """Holding torques of the default cell plus a small, step-dependent wiggle."""
    plant = DualArmPlant(PlantConfig())
    plant.reset()
    hold = plant.holding_torques()

    def policy(role, step, names):
        if step >= steps:
            return None
        wiggle = np.zeros(6)
        wiggle[0] = 2.0 * np.sin(0.05 * step) if role == 'leader' else 0.0
        return hold[role] + wiggle

    return policy


def run_lockstep(env, steps=150):
    simulator = start_simulator(env, 'seed:=4', f'duration:={steps * 1e-3}',
                                'leader_sensor_noise_sigma:=[0.5, 0.5, 0.5, 0.05, 0.05, 0.05]')
    controllers = Controllers(env, holding_policy(steps))
    try:
        controllers.wait(lambda: all(len(controllers.states[r]) > steps
                                     and len(controllers.wrenches[r]) > steps for r in ROLES)
                         or simulator.poll() is not None, 60.0, f'{steps} lockstep steps')
        assert simulator.poll() is None, simulator.communicate()[0]
    finally:
        controllers.close()
        code, output = stop(simulator)
    assert code == 0, output
    return controllers


def test_lockstep_runs_are_identical_for_one_seed(env):
    first = run_lockstep(env)
    second = run_lockstep(env)
    for role in ROLES:
        stamps = sorted(first.states[role])
        assert stamps[:151] == [k * 1_000_000 for k in range(151)]
        for stamp in stamps[:151]:
            a, b = first.states[role][stamp], second.states[role][stamp]
            assert_array_equal(a.position, b.position)
            assert_array_equal(a.effort, b.effort)
            assert a.name == b.name == [f'{role}_joint_{j}' for j in range(1, 7)]
            wa, wb = first.wrenches[role][stamp].wrench, second.wrenches[role][stamp].wrench
            assert_array_equal(conversions.wrench_to_array(wa),
                               conversions.wrench_to_array(wb))
        assert first.wrenches[role][0].header.frame_id == f'{role}_ft_sensor'
    # it moved: the wiggle on leader joint 1 turned it
    q = np.array([first.states['leader'][s].position for s in sorted(first.states['leader'])])
    assert np.ptp(q[:, 0]) > 1e-4


def test_bad_commands_are_rejected_and_never_applied(env):
    simulator = start_simulator(env)
    controllers = Controllers(env)
    names = [f'leader_joint_{j}' for j in range(1, 7)]
    follower_names = [f'follower_joint_{j}' for j in range(1, 7)]
    stamp0 = conversions.nanoseconds_to_stamp(0)
    try:
        controllers.wait(lambda: all(0 in controllers.states[r] for r in ROLES)
                         and controllers.truth, 30.0, 'the first state and the truth')
        truth = controllers.truth[0]
        assert truth.status == LoadEstimate.STATUS_GROUND_TRUTH
        assert truth.mass == 8.0 and truth.header.frame_id == 'follower_ft_sensor'
        assert truth.center_of_mass.z == pytest.approx(0.25)
        # our commands reach the plant once its reader has matched our writer too, which
        # nothing we see says: resend one bad command until /diagnostics counts it
        rejected = []
        controllers.node.create_subscription(
            DiagnosticArray, '/diagnostics', lambda msg: rejected.extend(
                int(v.value) for st in msg.status if st.name == 'plant_simulator'
                for v in st.values if v.key == 'rejected_total'), 10)
        give_up = time.monotonic() + 30.0
        while not any(rejected):
            assert time.monotonic() < give_up, 'the plant never heard our commands'
            controllers.send('leader', names, [np.nan] + [0.0] * 5, stamp0)
            until = time.monotonic() + 0.25
            controllers.wait(lambda until=until: any(rejected) or time.monotonic() >= until,
                             5.0, 'the plant to hear our commands')
        hold = holding_policy(10)
        follower_effort = hold('follower', 0, follower_names)
        bad_commands = [
            (names, [np.nan] + [0.0] * 5),                  # not finite
            (names[:5], [0.0] * 5),                          # a joint missing
            (names[:5] + ['leader_joint_7'], [0.0] * 6),     # an unknown joint
            (names, [0.0] * 5),                              # length does not match
        ]
        for bad_names, efforts in bad_commands:
            controllers.send('leader', bad_names, efforts, stamp0)
        controllers.send('follower', follower_names, follower_effort, stamp0)
        deadline = time.monotonic() + 1.0                    # bounded wait for a non-event
        controllers.wait(lambda: time.monotonic() > deadline
                         or 1_000_000 in controllers.states['leader'], 5.0, 'quiet')
        assert 1_000_000 not in controllers.states['leader'], 'a bad command was applied'
        # a command listed in another order is fine
        good = hold('leader', 0, names)
        order = [5, 4, 3, 2, 1, 0]
        controllers.send('leader', [names[i] for i in order], [good[i] for i in order], stamp0)
        controllers.wait(lambda: 1_000_000 in controllers.states['leader'], 10.0, 'step 1')
        assert_array_equal(controllers.states['leader'][1_000_000].effort, good)
        assert simulator.poll() is None
    finally:
        controllers.close()
        code, output = stop(simulator)
    assert code == 0, output
    assert output.count('rejected') >= 1


def test_realtime_without_commands_the_drives_hold(env):
    simulator = start_simulator(env, 'clock_mode:=realtime')
    controllers = Controllers(env)
    try:
        controllers.wait(lambda: len(controllers.states['leader']) > 600
                         or simulator.poll() is not None, 30.0, '600 realtime steps')
        assert simulator.poll() is None, simulator.communicate()[0]
    finally:
        controllers.close()
        code, output = stop(simulator)
    assert code == 0, output
    assert 'drives hold' in output
    for role in ROLES:
        states = [controllers.states[role][s] for s in sorted(controllers.states[role])]
        q0, last = np.array(states[0].position), states[-1]
        # the load's weight bends the stiff hold a little; nothing falls
        assert np.abs(np.array(last.position) - q0).max() < 0.05
        assert np.abs(np.array(last.velocity)).max() < 0.05
        # sim time moves in whole 1 ms steps (this listener may miss a few at 1 kHz: depth 10)
        steps = np.diff(sorted(controllers.states[role]))
        assert np.all(steps > 0) and np.all(steps % 1_000_000 == 0)


@pytest.mark.parametrize('parameter, named', [
    ('dt:=-1.0', 'dt'),
    ('clock_mode:=fast', 'clock_mode'),
    ('load_inertia:=[1.0, 2.0]', 'load_inertia'),
    ('load_mass:=-8.0', 'load_mass'),
    ('leader_arm:=puma600', 'unknown arm'),
    ('leader_initial_q:=[0.0, 0.0]', 'leader_initial_q'),
])
def test_bad_parameters_exit_naming_the_parameter(env, parameter, named):
    result = subprocess.run([str(EXECUTABLE), '--ros-args', '-p', parameter], env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode != 0
    assert named in result.stdout + result.stderr
