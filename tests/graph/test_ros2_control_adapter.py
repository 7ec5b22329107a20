"""ros2_control_adapter between a ros2_control cell and the cell's controllers, in real time.

A stand-in cell (tests/support/ros2_control_standin.py: the project's plant stepped on wall time
behind exactly ros2_control's topics and types: /joint_states with both arms' prefixed
joints scrambled in one message, each wrist's wrench on /<broadcaster>/wrench with the tool
side's sign in its own frame, Float64MultiArray commands in a joint order that is not the
cell's), the adapter, and the cell's leader, follower and supervisor in realtime at 250 Hz,
each process with the scheduling class the starter gives it.
The leader rests until TRAJECTORY_START (the fixture hands the load over first), then
follows the paper's path. What must hold:

- the leader tracks within REALTIME_FACTOR of the twin's eps in lockstep over the same run;
- the controllers' commands are the cell's in their joint order (data[i] is the cell's
  effort of the joint the controller names i-th, to the bit), and the stand-in applied a
  new one in most steps;
- at rest the two wrist forces, rotated to world, sum to the load's weight m g_vec (the
  sign option undid the sensors');
- a bad /joint_states (NaN, a joint missing) is refused on /diagnostics with its reason,
  nothing of it reaches the cell, and the adapter lives on and exits 0.
"""

import json
import math
import struct
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pinocchio as pin
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from ros_graph import (
    ROOT,
    Listener,
    executable,
    graph_environment,
    private_domain,
    stop,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dualarm_control.arm_description import load_arm
from dualarm_control.nodes.conversions import make_joint_state, nanoseconds_to_stamp
from dualarm_control.transport import scheduling
from dualarm_msgs.msg import LeaderTracking
from dualarm_sim.bringup.starter.node_arguments import REALTIME_SETTINGS
from dualarm_sim.closed_loop import run_scenario
from dualarm_sim.margin import EPS_ALLOWANCE

STANDIN = ROOT / 'tests' / 'support' / 'ros2_control_standin.py'
PERIOD = 0.004             # [s] the exchange, as five realtime processes run it (250 Hz)
LIFT = 0.5                 # [s] the fixture hands the load over within this
TRAJECTORY_START = 5.0     # [s] cell time: the leader rests before
END = 7.0                  # [s] cell time the run is listened to
LOAD_WEIGHT = np.array([0.0, 0.0, -9.81 * 8.0])     # [N] the default 8 kg load, m g_vec
S = 1_000_000_000
REALTIME_FACTOR = 5.0      # eps may be this many times the twin's in lockstep (see its use)
COMMAND_JOINTS = {          # the stand-in's controllers (ros2_control_standin.py)
    'leader': [f'leader_joint_{i}' for i in (6, 5, 4, 3, 2, 1)],
    'follower': [f'follower_joint_{i}' for i in (2, 4, 6, 1, 3, 5)],
}
ADAPTER_OVERRIDES = [
    *(f'{role}_{name}:={value}' for role in ('leader', 'follower') for name, value in (
        ('wrench_reports', 'arm_on_tool'), ('wrench_frame', f'{role}_ft_link'),
        ('command_joints', '[' + ', '.join(COMMAND_JOINTS[role]) + ']'))),
]
TOPICS = {
    '/leader/joint_states': JointState, '/follower/joint_states': JointState,
    '/leader/wrench': WrenchStamped, '/follower/wrench': WrenchStamped,
    '/leader/effort_command': JointState, '/follower/effort_command': JointState,
    '/leader_effort_controller/commands': Float64MultiArray,
    '/follower_effort_controller/commands': Float64MultiArray,
    '/leader/tracking': LeaderTracking,
}
CDR_STAMP = struct.Struct('<iI')     # builtin_interfaces/Time after the 4-byte CDR header


def stamp_of(msg) -> int:
    return msg.header.stamp.sec * S + msg.header.stamp.nanosec


def start(name: str, args: list[str], env: dict[str, str]) -> subprocess.Popen:
    """Start a process of the graph with the class the starter gives it (scheduling.py)."""
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, preexec_fn=scheduling.preexec(name))


def node_args(name: str, overrides: list[str]) -> list[str]:
    return [str(executable('dualarm_control', name)), '--ros-args',
            *(a for o in overrides for a in ('-p', o))]


def controllers() -> list[tuple[str, list[str]]]:
    """The cell's loop nodes as the starter runs them in realtime, at PERIOD."""
    nodes = []
    for name in ('leader_position_controller', 'follower_force_controller',
                 'compensation_supervisor'):
        overrides = [*REALTIME_SETTINGS[f'dualarm_control/{name}'], f'control_period:={PERIOD}']
        if name == 'leader_position_controller':
            overrides.append(f'trajectory_start:={TRAJECTORY_START}')
        nodes.append((name, overrides))
    return nodes


def adapter_status(listener) -> dict[str, str]:
    """Return the adapter's newest /diagnostics key-values (empty before one came)."""
    for msg in reversed(listener.messages['/diagnostics']):
        for status in msg.status:
            if status.name == 'ros2_control_adapter':
                return {kv.key: kv.value for kv in status.values}
    return {}


def bad_joint_states(kind: str) -> JointState:
    """A /joint_states of both arms, stamped now, with a NaN or with a joint missing."""
    names = [f'{role}_joint_{i}' for role in ('leader', 'follower') for i in range(1, 7)]
    position = [0.1] * 12
    if kind == 'nan':
        position[3] = math.nan
    else:
        names, position = names[:-1], position[:-1]
    return make_joint_state(names, nanoseconds_to_stamp(time.time_ns()), position,
                            [0.0] * len(names), [0.0] * len(names))


def refuse(listener, publisher, kind: str, reason: str) -> str:
    """Publish a bad /joint_states until the adapter's /diagnostics names ``reason``."""
    deadline = time.monotonic() + 30.0
    while reason not in adapter_status(listener).get('rejected /joint_states', ''):
        assert time.monotonic() < deadline, (kind, adapter_status(listener))
        publisher.publish(bad_joint_states(kind))
        pause = time.monotonic() + 0.3
        listener.wait(lambda pause=pause: time.monotonic() > pause, 1.0, 'a pause')
    return adapter_status(listener)['rejected /joint_states']


def world_forces(states, wrenches, arm) -> dict[int, np.ndarray]:
    """Return, by stamp, an arm's wrist force rotated to world [N]."""
    by_stamp = {stamp_of(m): m for m in states}
    forces = {}
    for msg in wrenches:
        state = by_stamp.get(stamp_of(msg))
        if state is not None:
            rotation = arm.placement(np.array(state.position), arm.sensor_frame).rotation
            force = msg.wrench.force
            forces[stamp_of(msg)] = rotation @ np.array([force.x, force.y, force.z])
    return forces


def newest_stamp(raw: list[bytes]) -> int:
    """Return the newest header stamp [ns] of serialized messages (CDR: the header first)."""
    return max((sec * S + nanosec for sec, nanosec in (CDR_STAMP.unpack_from(data, 4)
                                                       for data in raw)), default=-1)


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    status_path = tmp_path_factory.mktemp('standin') / 'status.json'
    # the listener takes ten of the loop's topics, serialized (deserialized after the run),
    # below the loop's scheduling classes and above ordinary work: on a loaded machine it
    # fell behind for good otherwise, and the loop's writers dropped what it had not taken
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        listener = Listener(env, {'/diagnostics': DiagnosticArray})
        raw = {topic: [] for topic in TOPICS}
        qos = QoSProfile(depth=4000, reliability=ReliabilityPolicy.RELIABLE)
        for topic, msg_type in TOPICS.items():
            listener.node.create_subscription(msg_type, topic, raw[topic].append, qos, raw=True)
        scheduling.prioritize('compensation_supervisor')
        processes = {'standin': start('plant_simulator', [
            sys.executable, str(STANDIN), '--status', str(status_path), '--period',
            str(PERIOD), '--lift', str(LIFT)], env)}       # the clock, as a driver's bus
        processes.update({name: start(name, node_args(name, overrides), env)
                          for name, overrides in controllers()})
        try:
            # the controllers are up (their /diagnostics) before the adapter starts the
            # cell's time: they answer its first states
            def up(names):
                heard = {s.name for m in listener.messages['/diagnostics'] for s in m.status}
                return set(names) <= heard
            listener.wait(lambda: up(n for n, _ in controllers()), 60.0, 'the controllers')
            processes['adapter'] = start('ros2_control_adapter', node_args(
                'ros2_control_adapter', ADAPTER_OVERRIDES), env)
            listener.wait(lambda: newest_stamp(raw['/leader/tracking'][-20:]) >= END * S
                          or any(p.poll() is not None for p in processes.values()),
                          90.0, f'the leader tracking to {END} s')
            assert all(p.poll() is None for p in processes.values()), \
                {n: stop(p)[1][-3000:] for n, p in processes.items()}
            # the run is heard; the listener hears /diagnostics alone
            for subscription in list(listener.node.subscriptions):
                if subscription.topic_name != '/diagnostics':
                    listener.node.destroy_subscription(subscription)
            publisher = listener.node.create_publisher(JointState, '/joint_states', 10)
            refused = {kind: refuse(listener, publisher, kind, reason) for kind, reason in
                       (('nan', 'position is not finite'), ('missing', 'missing joints'))}
            alive = processes['adapter'].poll() is None
        finally:
            scheduling.relinquish()
            listener.close()
            results = {name: stop(process) for name, process in processes.items()}
    for name, (code, output) in results.items():
        assert code == 0, (name, output[-3000:])
    messages = {topic: [deserialize_message(data, TOPICS[topic]) for data in raw[topic]]
                for topic in TOPICS}
    yield {'messages': messages, 'refused': refused, 'alive': alive,
           'standin': json.loads(status_path.read_text()),
           'adapter_log': results['adapter'][1]}


def released_at(messages) -> float:
    """Return the cell time [s] at which both arms had a command (the brakes released)."""
    return max(min(stamp_of(m) for m in messages[f'/{role}/effort_command'])
               for role in ('leader', 'follower')) / S


def test_the_leader_tracks_as_the_twin_does_in_lockstep(run):
    messages = run['messages']
    release = released_at(messages)
    assert release < TRAJECTORY_START - LIFT - 0.7, f'released at {release:.3f} s: too late'
    tracking = [m for m in messages['/leader/tracking'] if stamp_of(m) <= END * S]
    eps = max(m.position_error_norm for m in tracking)
    twin = run_scenario({'plant_simulator': {'load_lift_time': LIFT},
                         'leader_position_controller': {
                             'trajectory_start': TRAJECTORY_START - release}},
                        duration=END - release, control_period=PERIOD)
    reference = twin['leader_position_error_max_m']
    print(f'eps max {eps * 1e3:.3f} mm (twin in lockstep {reference * 1e3:.3f} mm), '
          f'released at {release:.3f} s, {len(tracking)} tracking messages')
    # a command that comes a period late is the one before applied again: on this machine
    # under load (others' realtime graphs) 2-12 % of the steps, eps 1.0-2.4 times the
    # twin's; an arm mapped wrong (joint order, wrench sign) went past 60 mm within 1 s
    assert eps <= REALTIME_FACTOR * reference + EPS_ALLOWANCE
    assert len(tracking) > 100     # heard (the stand-in counts what was answered)


def test_commands_reach_the_driver_in_its_joint_order(run):
    messages, standin = run['messages'], run['standin']
    for role, order in COMMAND_JOINTS.items():
        cell = {tuple(dict(zip(m.name, m.effort, strict=True))[name] for name in order)
                for m in messages[f'/{role}/effort_command']}
        sent = [tuple(m.data) for m in messages[f'/{role}_effort_controller/commands']]
        assert len(sent) > 50, role
        # data[i] is the cell's effort of the joint the controller names i-th, to the bit
        # (a listener starved on a loaded machine misses cell commands: their reliable
        # writer drops what a reader 1000 messages behind has not taken)
        matched = sum(data in cell for data in sent) / len(sent)
        print(f'{role}: {len(sent)} controller commands, {matched:.1%} equal to a cell command '
              'heard, mapped')
        assert matched >= 0.5, role          # a wrong order matches none
        in_cell_order = {tuple(m.effort) for m in messages[f'/{role}/effort_command']}
        assert not set(sent) & in_cell_order, role                  # it was reordered
        counts = standin['counts'][role]
        assert counts['refused'] == 0 and counts['received'] >= 0.5 * standin['steps']
        assert counts['held'] < standin['steps'] / 2, counts
    rate = standin['steps'] / standin['wall_time_s']
    print(f"stand-in: {standin['steps']} steps at {rate:.1f} Hz (target {1 / PERIOD:g}), "
          f"period p99 {standin['period_p99_s'] * 1e3:.2f} ms, counts {standin['counts']}")
    assert 0.5 / PERIOD < rate <= 1.02 / PERIOD


def test_at_rest_the_wrist_forces_sum_to_the_load_weight(run):
    messages = run['messages']
    # from 1 s after the fixture let go (a starved listener misses states: a long window)
    window = (int((released_at(messages) + LIFT + 1.0) * S), TRAJECTORY_START * S)
    assert window[1] - window[0] >= 0.3 * S, window
    forces = {}
    for role, base in (('leader', None), ('follower', (0.8, 0.0, 0.3))):
        arm = load_arm('puma560', f'{role}_', base_placement=pin.SE3(
            np.eye(3), np.array(base or (0.0, 0.0, 0.0))))
        assert all(m.header.frame_id == f'{role}_ft_sensor'
                   for m in messages[f'/{role}/wrench'])
        forces[role] = world_forces(messages[f'/{role}/joint_states'],
                                    messages[f'/{role}/wrench'], arm)
    stamps = [s for s in forces['leader'] if s in forces['follower']
              and window[0] <= s < window[1]]
    assert len(stamps) > 20
    total = np.mean([forces['leader'][s] + forces['follower'][s] for s in stamps], axis=0)
    print(f'at rest: sum of the wrist forces in world {total.round(3).tolist()} N over '
          f'{len(stamps)} states')
    # within 10 % of m g (the load still settles, the grasp's drift correction acts): a
    # sign flipped on either wrist is off by twice its share
    np.testing.assert_allclose(total, LOAD_WEIGHT, atol=0.1 * np.linalg.norm(LOAD_WEIGHT))


def test_a_bad_joint_state_is_refused_with_its_reason_and_the_adapter_lives_on(run):
    assert run['alive']
    assert 'position is not finite' in run['refused']['nan']
    assert 'missing joints' in run['refused']['missing']
    for role in ('leader', 'follower'):
        for msg in run['messages'][f'/{role}/joint_states']:
            assert len(msg.name) == 6 and np.all(np.isfinite(msg.position))
    assert '/joint_states rejected' in run['adapter_log']
