"""1,000 malformed messages on every topic that a node of a running graph subscribes.

The five nodes run the paper scenario in lockstep over DDS. Interleaved with the real
traffic, and paced so that every reader keeps up (12 topics, one message each every 20 ms;
a reader's queue holds 100), the test publishes messages with NaN, Inf, no joints, wrong or
unknown joint names, wrong lengths, implausibly large values, a wrong frame, or an old
stamp. Every node must stay alive and keep the cell stepping, count every malformed message
it received (its /diagnostics), and no command may leave its bounds: the plant applies
nothing beyond a joint's limit and no NaN anywhere. The nodes take a second publisher's
messages here (``one_publisher:=false``): the test's, on the same topics as the cell's.
"""

import math
import random
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from ros_graph import (
    Listener,
    graph_environment,
    lockstep_cell,
    private_domain,
    share,
    start_node,
    stop,
)
from sensor_msgs.msg import JointState

from dualarm_control.arm_description import load_arm
from dualarm_control.nodes import conversions
from dualarm_msgs.msg import LeaderTracking, LoadEstimate

SCENARIO = share('dualarm_control', 'scenarios', 'paper_section4.yaml')
NODES = lockstep_cell(SCENARIO)   # name -> (package, files, overrides)
LEADER = [f'leader_joint_{j}' for j in range(1, 7)]
FOLLOWER = [f'follower_joint_{j}' for j in range(1, 7)]
# topic -> (type, the nodes that subscribe it)
TARGETS = {
    '/leader/joint_states': (JointState, ('leader_position_controller',
                                          'compensation_supervisor', 'load_estimator')),
    '/follower/joint_states': (JointState, ('follower_force_controller',
                                            'compensation_supervisor', 'load_estimator')),
    '/leader/wrench': (WrenchStamped, ('compensation_supervisor', 'load_estimator')),
    '/follower/wrench': (WrenchStamped, ('follower_force_controller',
                                         'compensation_supervisor', 'load_estimator')),
    '/leader/effort_command': (JointState, ('plant_simulator',)),
    '/follower/effort_command': (JointState, ('plant_simulator',)),
    '/leader/joint_reference': (JointState, ('compensation_supervisor',)),
    '/leader/tracking': (LeaderTracking, ('compensation_supervisor',)),
    '/follower/compensation_wrench': (WrenchStamped, ('follower_force_controller',)),
    '/follower/desired_wrench': (WrenchStamped, ('follower_force_controller',)),
    '/leader/feedforward_wrench': (WrenchStamped, ('leader_position_controller',)),
    '/load_estimate': (LoadEstimate, ('compensation_supervisor',)),
}
PER_TOPIC = 1000
LATCHED = ('/follower/desired_wrench', '/load_estimate')   # their readers keep one message
BAD_NUMBERS = (math.nan, math.inf, -math.inf, 1e9, -1e12)


def bad_joint_state(rng: random.Random, names: list[str], field: str) -> JointState:
    """A JointState wrong in one way, with a plausible-looking stamp or an old one."""
    kind = rng.randrange(6)
    values = [0.1] * 6
    msg_names = list(names)
    if kind == 0:                                     # a non-finite or huge value
        values[rng.randrange(6)] = rng.choice(BAD_NUMBERS)
    elif kind == 1:                                   # empty
        msg_names, values = [], []
    elif kind == 2:                                   # a wrong name
        msg_names[rng.randrange(6)] = 'joint_x'
    elif kind == 3:                                   # one value too few
        values = values[:5]
    elif kind == 4:                                   # a joint twice
        msg_names[0] = msg_names[1]
    else:                                             # the other arm's joints
        msg_names = [n.replace('leader', 'other').replace('follower', 'other')
                     for n in names]
    msg = JointState(name=msg_names)
    if field == 'effort':
        msg.effort = values
    else:
        msg.position, msg.velocity = values, list(values)
    msg.header.stamp = conversions.nanoseconds_to_stamp(rng.randrange(10) * 1_000_000)
    return msg


def bad_wrench(rng: random.Random, frame: str) -> WrenchStamped:
    values = np.zeros(6)
    kind = rng.randrange(3)
    if kind < 2:
        values[rng.randrange(6)] = rng.choice(BAD_NUMBERS)
    msg = conversions.make_wrench_stamped(values, conversions.nanoseconds_to_stamp(
        rng.randrange(10) * 1_000_000), frame if kind < 2 else 'not_a_frame')
    return msg


def bad_tracking(rng: random.Random) -> LeaderTracking:
    msg = LeaderTracking(joint_names=list(LEADER), torque_required=[0.0] * 6,
                         torque_limit=[1.0] * 6, joint_at_torque_limit=[False] * 6)
    kind = rng.randrange(3)
    if kind == 0:
        msg.position_error.x = rng.choice(BAD_NUMBERS)
    elif kind == 1:
        msg.torque_required = [0.0] * 5
    else:
        msg.joint_names = list(FOLLOWER)
    msg.header.stamp = conversions.nanoseconds_to_stamp(10 ** 12 + rng.randrange(10 ** 6))
    return msg


def bad_estimate(rng: random.Random) -> LoadEstimate:
    msg = LoadEstimate(status=LoadEstimate.STATUS_CONVERGED, physically_consistent=True,
                       mass=8.0, inertia=[0.1, 0, 0, 0, 0.1, 0, 0, 0, 0.1])
    msg.header.frame_id = 'follower_ft_sensor'
    kind = rng.randrange(3)
    if kind == 0:
        msg.mass = rng.choice(BAD_NUMBERS + (-1.0,))
    elif kind == 1:
        msg.center_of_mass.y = rng.choice(BAD_NUMBERS)
    else:
        msg.header.frame_id = 'world'
    return msg


def malformed(rng: random.Random, topic: str):
    if topic == '/leader/tracking':
        return bad_tracking(rng)
    if topic == '/load_estimate':
        return bad_estimate(rng)
    if TARGETS[topic][0] is JointState:
        names = LEADER if topic.startswith('/leader') else FOLLOWER
        return bad_joint_state(rng, names, 'effort' if 'effort' in topic else 'state')
    frame = 'leader_ft_sensor' if topic.startswith('/leader') else 'follower_ft_sensor'
    return bad_wrench(rng, frame)


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def test_malformed_messages_are_counted_and_change_nothing(env):
    rng = random.Random(11)
    listener = Listener(env, {'/leader/joint_states': JointState,
                              '/follower/joint_states': JointState,
                              '/diagnostics': DiagnosticArray}, depth=100_000)
    # the test's publishers are a second one of each topic: a stranger, whose topic every
    # node would refuse whole (tests/faults/test_strangers.py); here each message is checked
    processes = {name: start_node(package, name, env, files,
                                  [*overrides, 'one_publisher:=false'])
                 for name, (package, files, overrides) in NODES.items()}
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publishers = {topic: listener.node.create_publisher(
        msg_type, topic, latched if topic in LATCHED else 100)
        for topic, (msg_type, _) in TARGETS.items()}
    states = listener.stamps['/leader/joint_states']
    try:
        listener.wait_for_first_messages(60.0)
        listener.start_plant()
        listener.wait(lambda: len(states) > 100, 60.0, 'the first 100 steps')
        for topic in TARGETS:                     # every fuzz writer matched its readers
            listener.wait(lambda t=topic: publishers[t].get_subscription_count() >=
                          len(TARGETS[t][1]), 30.0, f'readers of {topic}')
        time.sleep(1.0)
        before = len(states)
        for _ in range(PER_TOPIC):
            for topic, publisher in publishers.items():
                publisher.publish(malformed(rng, topic))
            _spin_for(listener, 0.02)          # paced: every reader keeps up
        end = time.monotonic() + 10.0            # let every node drain its queues
        while time.monotonic() < end:
            listener.executor.spin_once(timeout_sec=0.05)
        assert len(states) > before + 50, 'the cell stopped stepping under the fuzz'
        assert all(p.poll() is None for p in processes.values()), \
            {n: stop(p)[1][-2000:] for n, p in processes.items() if p.poll() is not None}
        counts = _latest_counts(listener)
    finally:
        listener.close()
        outputs = {name: stop(process) for name, process in processes.items()}
    for name, (code, output) in outputs.items():
        assert code == 0, (name, output[-3000:])

    # every malformed message reached its readers and was counted there
    for topic, (_, readers) in TARGETS.items():
        for node in readers:
            counted = counts[node].get(f'rejected {topic}', 0)
            if node == 'plant_simulator':        # an old stamp counts as stale there
                role = topic.split('/')[1]
                counted += counts[node].get(f'{role}_stale', 0)
            print(node, topic, counted)
            # a latched topic's reader keeps only the newest message (depth 1), so a burst
            # can overwrite one before it is read: it never reaches the node
            least = 0.85 * PER_TOPIC if topic in LATCHED else PER_TOPIC
            assert counted >= least, (node, topic, counted, counts[node])

    # nothing out of bounds reached the arms
    arms = {role: load_arm('puma560', f'{role}_') for role in ('leader', 'follower')}
    limits = {'leader': np.array([97.6, 186.4, 89.4, 24.2, 20.1, 3.0]),
              'follower': arms['follower'].torque_limits}
    for role, names in (('leader', LEADER), ('follower', FOLLOWER)):
        # the plant's states (the fuzz's own on these topics carry no effort)
        plant = [msg for msg in listener.messages[f'/{role}/joint_states']
                 if list(msg.name) == names and len(msg.effort) == 6]
        assert len(plant) > 200
        applied = np.array([msg.effort for msg in plant])
        assert np.all(np.isfinite(applied))
        assert np.all(np.abs(applied) <= limits[role] + 1e-9), role
        assert np.all(np.isfinite(np.array([msg.position for msg in plant])))


def _latest_counts(listener) -> dict[str, dict[str, int]]:
    """Return each node's newest /diagnostics key-values as integers (counts)."""
    counts: dict[str, dict[str, int]] = {name: {} for name in NODES}
    for msg in listener.messages['/diagnostics']:
        for status in msg.status:
            if status.name in counts:
                values = {}
                for kv in status.values:
                    head = kv.value.split(' ', 1)[0]
                    if head.lstrip('-').isdigit():
                        values[kv.key] = int(head)
                counts[status.name] = values
    return counts


def _spin_for(listener, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        listener.executor.spin_once(timeout_sec=max(end - time.monotonic(), 0.0))
