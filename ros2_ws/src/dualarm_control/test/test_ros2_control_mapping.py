"""ros2_control's names, signs, order and stamps mapped to the cell's (ros2_control_mapping)."""

import math

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from dualarm_control.arm_description import load_arm
from dualarm_control.config import ConfigError
from dualarm_control.ros2_control_mapping import (
    ADAPTER_PARAMETERS,
    MappingError,
    Ros2ControlMapping,
)

S = 1_000_000_000
T0 = 1_797_000_000 * S            # a controller manager's ROS time [ns]


def joints(role, prefix=None):
    prefix = f'{role}_' if prefix is None else prefix
    return [f'{prefix}joint_{i}' for i in range(1, 7)]


def values_of(role):
    """Distinct values per arm and joint: position 1.k, velocity 10 + k, effort 100 + k."""
    base = 0.5 if role == 'follower' else 0.0
    return {name: (base + 1 + 0.1 * k, base + 10 + k, base + 100 + k)
            for k, name in enumerate(joints(role, ''), start=1)}


def message(order, prefixes=None):
    """Return (names, position, velocity, effort) of the joints ``order`` = [(role, j)]."""
    prefixes = prefixes or {}
    names, columns = [], ([], [], [])
    for role, name in order:
        names.append(prefixes.get(role, f'{role}_') + name)
        for column, value in zip(columns, values_of(role)[name], strict=True):
            column.append(value)
    return (names, *columns)


def both_shuffled():
    order = [(role, f'joint_{i}') for role in ('leader', 'follower') for i in range(1, 7)]
    rng = np.random.default_rng(3)
    return [order[i] for i in rng.permutation(len(order))]


def test_the_defaults_are_the_cell_and_ros2_control_names():
    mapping = Ros2ControlMapping({})
    arm = load_arm('puma560', 'leader_')
    leader = mapping.arms['leader']
    assert list(leader.joints) == arm.joint_names and leader.sensor_frame == arm.sensor_frame
    assert leader.state_topic == '/joint_states'
    assert leader.wrench_topic == '/leader_ft_broadcaster/wrench'
    assert leader.command_topic == '/leader_effort_controller/commands'
    assert list(mapping.topics) == ['/joint_states']           # one manager for both arms
    assert {spec.name for spec in ADAPTER_PARAMETERS} >= {'time_origin', 'command_timeout'}


def test_one_message_of_both_arms_in_any_order_gives_each_arm_in_the_cell_order():
    mapping = Ros2ControlMapping({})
    stamp, arms = mapping.joint_states('/joint_states', T0, *message(both_shuffled()))
    assert stamp == 0                                   # the first message: time origin
    for role in ('leader', 'follower'):
        expected = np.array([values_of(role)[name] for name in joints(role, '')])
        assert_array_equal(arms[role].position, expected[:, 0])
        assert_array_equal(arms[role].velocity, expected[:, 1])
        assert_array_equal(arms[role].effort, expected[:, 2])
    stamp, arms = mapping.joint_states('/joint_states', T0 + 4_000_000,
                                       *message([('follower', n) for n in joints('f', '')]))
    assert stamp == 4_000_000 and set(arms) == {'follower'}     # one arm alone is fine


def test_one_controller_manager_per_arm_with_unprefixed_names():
    mapping = Ros2ControlMapping({
        'leader_driver_prefix': '', 'follower_driver_prefix': '',
        'leader_joint_states_topic': '/leader_arm/joint_states',
        'follower_joint_states_topic': '/follower_arm/joint_states',
        'leader_command_joints': joints('leader', ''),
        'follower_command_joints': joints('follower', '')[::-1], 'time_origin': 'driver'})
    order = [('leader', f'joint_{i}') for i in (4, 1, 6, 2, 5, 3)]
    stamp, arms = mapping.joint_states('/leader_arm/joint_states', T0,
                                       *message(order, {'leader': ''}))
    assert stamp == T0 and set(arms) == {'leader'}              # 'driver': stamps as sent
    assert_array_equal(arms['leader'].position, [values_of('leader')[n][0]
                                                 for n in joints('leader', '')])
    # the leader's topic does not know the follower's (unprefixed) names as the leader's
    with pytest.raises(MappingError, match='unknown joints'):
        mapping.joint_states('/leader_arm/joint_states', T0,
                             *message([('follower', n) for n in joints('f', '')]))
    mapping.joint_states('/follower_arm/joint_states', T0,
                         *message([('follower', n) for n in joints('f', '')], {'follower': ''}))
    effort = np.arange(1.0, 7.0)                 # the cell's order: joint_1 .. joint_6
    assert mapping.command('follower', T0, effort) == [6.0, 5.0, 4.0, 3.0, 2.0, 1.0]


def test_both_arms_unprefixed_on_one_topic_is_refused_at_start():
    with pytest.raises(ConfigError, match='driver_prefix or joint_states_topic'):
        Ros2ControlMapping({'leader_driver_prefix': '', 'follower_driver_prefix': '',
                            'leader_command_joints': joints('leader', ''),
                            'follower_command_joints': joints('follower', '')})


def test_command_joints_must_be_the_driver_joints_once():
    for given in (joints('leader')[:5], joints('leader')[:5] + ['leader_joint_1'],
                  joints('leader', '')):
        with pytest.raises(ConfigError, match='leader_command_joints'):
            Ros2ControlMapping({'leader_command_joints': given})


@pytest.mark.parametrize('change, reason', [
    (lambda m: (m[0][:-1], m[1][:-1], m[2][:-1], m[3][:-1]), 'missing joints'),
    (lambda m: (m[0][:-1] + ['leader_joint_9'], *m[1:]), 'unknown joints'),
    (lambda m: (m[0][:-1] + [m[0][0]], *m[1:]), 'duplicate'),
    (lambda m: (m[0], m[1][:-1], m[2], m[3]), 'position has'),
    (lambda m: (m[0], m[1], m[2], []), 'effort has'),
    (lambda m: (m[0], [math.nan] + m[1][1:], m[2], m[3]), 'position is not finite'),
    (lambda m: (m[0], m[1], m[2][:-1] + [math.inf], m[3]), 'velocity is not finite'),
    (lambda m: ([], [], [], []), 'no joints'),
])
def test_a_joint_state_that_cannot_be_mapped_is_refused_with_its_reason(change, reason):
    mapping = Ros2ControlMapping({})
    with pytest.raises(MappingError, match=reason):
        mapping.joint_states('/joint_states', T0, *change(message(both_shuffled())))
    assert mapping.newest_state == {'leader': None, 'follower': None}   # nothing kept


def test_the_wrench_keeps_or_flips_its_sign_and_must_come_in_its_frame():
    mapping = Ros2ControlMapping({'leader_wrench_reports': 'arm_on_tool',
                                  'follower_wrench_frame': 'fts_link'})
    wrench = [1.0, -2.0, 3.0, 0.1, -0.2, 0.3]
    stamp, leader = mapping.wrench('leader', T0 + 5, 'leader_ft_sensor', wrench)
    assert stamp == 0
    assert_array_equal(leader, -np.array(wrench))
    stamp, follower = mapping.wrench('follower', T0 + 9, 'fts_link', wrench)
    assert stamp == 4
    assert_array_equal(follower, wrench)
    with pytest.raises(MappingError, match="'follower_ft_sensor' is not 'fts_link'"):
        mapping.wrench('follower', T0 + 9, 'follower_ft_sensor', wrench)
    with pytest.raises(MappingError, match='not finite'):
        mapping.wrench('leader', T0 + 9, 'leader_ft_sensor', wrench[:5] + [math.nan])
    with pytest.raises(MappingError, match='before the first message'):
        mapping.wrench('leader', T0, 'leader_ft_sensor', wrench)


def test_a_state_and_its_wrench_keep_one_stamp_in_cell_time():
    mapping = Ros2ControlMapping({})
    first, _ = mapping.wrench('follower', T0 + 3 * S, 'follower_ft_sensor', [0.0] * 6)
    state, _ = mapping.joint_states('/joint_states', T0 + 3 * S, *message(both_shuffled()))
    assert first == state == 0
    later, _ = mapping.wrench('follower', T0 + 3 * S + 4_000_000, 'follower_ft_sensor',
                              [0.0] * 6)
    assert later == 4_000_000


def test_a_command_goes_out_in_the_controllers_order_and_never_ahead_of_a_state():
    order = ['leader_joint_3', 'leader_joint_1', 'leader_joint_6', 'leader_joint_2',
             'leader_joint_5', 'leader_joint_4']
    mapping = Ros2ControlMapping({'leader_command_joints': order})
    effort = np.array([11.0, 12.0, 13.0, 14.0, 15.0, 16.0])     # leader_joint_1 .. 6
    with pytest.raises(MappingError, match='no leader state'):
        mapping.command('leader', 0, effort)
    mapping.joint_states('/joint_states', T0, *message(both_shuffled()))
    mapping.joint_states('/joint_states', T0 + 4_000_000, *message(both_shuffled()))
    data = mapping.command('leader', 4_000_000, effort)
    # the mapping's invariant: data[i] is the cell's effort of the joint the controller
    # names i-th
    for i, name in enumerate(order):
        assert data[i] == effort[int(name[-1]) - 1]
    assert mapping.command('leader', 0, effort) == data          # an older state's: fine
    with pytest.raises(MappingError, match='ahead of the newest leader state'):
        mapping.command('leader', 8_000_000, effort)


def test_the_wrench_sign_option_makes_the_load_weight_come_out_as_the_cells():
    # at rest the load's weight m g_vec (world) is what the two cell wrenches sum to; a
    # sensor reporting the wrench on its tool gives the opposite, the option undoes it
    mapping = Ros2ControlMapping({'leader_wrench_reports': 'arm_on_tool',
                                  'follower_wrench_reports': 'arm_on_tool'})
    weight = np.array([0.0, 0.0, -9.81 * 8.0])
    share = {'leader': 0.3, 'follower': 0.7}
    total = np.zeros(3)
    for role, fraction in share.items():
        tool_side = np.concatenate([-fraction * weight, np.zeros(3)])
        _, cell = mapping.wrench(role, T0, f'{role}_ft_sensor', tool_side)
        total += cell[:3]
    assert_allclose(total, weight, atol=1e-12)
