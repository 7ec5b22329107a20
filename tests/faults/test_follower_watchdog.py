"""follower_force_controller's watchdog and input checks, the real node over DDS.

The test process plays the plant: it sends the follower's joint states with, then
without, then again with wrist readings, and a stream of malformed messages. Without
readings the node must hold position with its model's gravity torques (its safe state) and
say so on /diagnostics; with them back it must return to force control; a malformed or
out-of-order message must be counted and never answered.
"""

import math
import re
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
import numpy as np
from numpy.testing import assert_allclose
import pytest
from ros_graph import Listener, graph_environment, private_domain, start_node, stop
from sensor_msgs.msg import JointState

from dualarm_control.arm_description import load_arm
from dualarm_control.force_control import hold_torque
from dualarm_control.nodes import conversions
from dualarm_sim.plant import DualArmPlant

NAMES = [f'follower_joint_{j}' for j in range(1, 7)]
TIMEOUT = 0.3   # [s] the node's wrench_timeout in this test


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def test_without_wrist_readings_the_follower_holds_and_says_so(env):
    plant = DualArmPlant()
    plant.reset()
    q = plant.state.arms['follower'].q
    config = plant.config
    arm = load_arm('puma560', 'follower_', base_placement=config.follower_base,
                   gravity=config.gravity)
    # the test's node plays the plant: a publisher of another name than the plant's, which
    # the follower would refuse (tests/faults/test_strangers.py)
    node = start_node('dualarm_control', 'follower_force_controller', env, [],
                      [f'wrench_timeout:={TIMEOUT}', 'one_publisher:=false'])
    listener = Listener(env, {'/follower/effort_command': JointState,
                              '/diagnostics': DiagnosticArray})
    states = listener.node.create_publisher(JointState, '/follower/joint_states', 10)
    wrenches = listener.node.create_publisher(WrenchStamped, '/follower/wrench', 10)
    commands = listener.messages['/follower/effort_command']
    step = [0]

    def send(with_wrench: bool, state=None) -> int:
        step[0] += 1
        stamp = conversions.nanoseconds_to_stamp(step[0] * 1_000_000)
        states.publish(state or conversions.make_joint_state(
            NAMES, stamp, position=q, velocity=np.zeros(6)))
        if with_wrench:
            wrenches.publish(conversions.make_wrench_stamped(
                np.array([0.0, 0.0, 30.0, 0.0, 0.5, 0.0]), stamp, 'follower_ft_sensor'))
        return step[0]

    def answered(k: int) -> JointState | None:
        for msg in commands:
            if conversions.stamp_to_nanoseconds(msg.header.stamp) == k * 1_000_000:
                return msg
        return None

    def node_status() -> list[DiagnosticStatus]:
        return [status for msg in listener.messages['/diagnostics'] for status in msg.status
                if status.name == 'follower_force_controller']

    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not commands:    # discovery, then a loop
            send(True)
            listener.executor.spin_once(timeout_sec=0.05)
        assert commands, 'the follower never answered'
        k = send(True)
        listener.wait(lambda: answered(k) is not None, 5.0, 'force control answer')
        force_control = np.array(answered(k).effort)

        # the sensor goes silent; states keep coming (as a lockstep plant resends them)
        silent_from = time.monotonic()
        silent, held = [], None
        while time.monotonic() - silent_from < 5.0 and held is None:
            silent.append((send(False), time.monotonic()))
            listener.executor.spin_once(timeout_sec=0.05)
            held = next((answered(k) for k, _ in silent if answered(k) is not None), None)
        assert held is not None, 'no hold command without wrist readings'
        expected, _ = hold_torque(arm, q, np.zeros(6), q)
        assert_allclose(held.effort, expected, atol=1e-9)         # gravity torques at rest
        assert not np.allclose(held.effort, force_control, atol=1e-3)
        listener.wait(lambda: any(s.level == DiagnosticStatus.ERROR
                                  and '/follower/wrench' in s.message
                                  for s in node_status()), 5.0, 'ERROR on /diagnostics')

        # readings return: force control again (a state handled before the first reading
        # is still held: the executor takes the states' subscription first)
        resumed = []
        for _ in range(5):
            k = send(True)
            listener.wait(lambda k=k: answered(k) is not None, 5.0, 'an answer after recovery')
            resumed.append(not np.allclose(answered(k).effort, expected, atol=1e-6))
        assert resumed[-2:] == [True, True], resumed

        # malformed states: counted, never answered
        bad = []
        for value in (math.nan, math.inf):
            k = send(True, conversions.make_joint_state(
                NAMES, conversions.nanoseconds_to_stamp((step[0] + 1) * 1_000_000),
                position=[value] * 6, velocity=np.zeros(6)))
            bad.append(k)
        k = send(True, conversions.make_joint_state(
            NAMES[:5], conversions.nanoseconds_to_stamp((step[0] + 1) * 1_000_000),
            position=q[:5], velocity=np.zeros(5)))
        bad.append(k)
        old = conversions.make_joint_state(NAMES, conversions.nanoseconds_to_stamp(1_000_000),
                                           position=q, velocity=np.zeros(6))
        states.publish(old)                                         # a stamp from the past
        k = send(True)
        listener.wait(lambda: answered(k) is not None, 5.0, 'an answer after the bad ones')
        assert all(answered(b) is None for b in bad)
        listener.wait(lambda: any(
            int(next(v.value for v in s.values if v.key == 'rejected_total')) >= 4
            for s in node_status()), 5.0, 'the rejections counted on /diagnostics')
        for msg in commands:
            assert all(math.isfinite(v) for v in msg.effort)
            assert np.all(np.abs(msg.effort) <= arm.torque_limits + 1e-9)
    finally:
        listener.close()
        code, output = stop(node)
    assert code == 0, output
    assert 'holding position with gravity torques' in output
    ages = [float(a) for a in re.findall(r'/follower/wrench: nothing for ([0-9.]+) s', output)]
    assert ages and all(age >= TIMEOUT for age in ages)          # not before the timeout
    assert 'back after a stale period' in output
