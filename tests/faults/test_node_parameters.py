"""Bad parameters, at start and at run time, for each of the cell's nodes (real processes).

At start a bad value makes the executable exit 2 with a message naming the parameter and
what it accepts. At run time (the rcl_interfaces SetParameters service, as `ros2 param set`
calls it) a good value of a tunable parameter (a gain, a bound, the forgetting factor) is
taken and used from the next step on, a bad one is refused with its reason and the old
value stays; a structural parameter is read-only.
"""

from geometry_msgs.msg import WrenchStamped
import numpy as np
from numpy.testing import assert_allclose
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from ros_graph import Listener, graph_environment, private_domain, share, start_node, stop
from sensor_msgs.msg import JointState

from dualarm_control.nodes import conversions
from dualarm_sim.plant import DualArmPlant

PLANT_DEFAULTS = share('dualarm_sim', 'config', 'plant_simulator.yaml')
NODES = {   # node -> (package, params files)
    'plant_simulator': ('dualarm_sim', [PLANT_DEFAULTS]),
    'leader_position_controller': ('dualarm_control', []),
    'follower_force_controller': ('dualarm_control', []),
    'compensation_supervisor': ('dualarm_control', []),
    'load_estimator': ('dualarm_control', []),
    'ros2_control_adapter': ('dualarm_control', []),
}
BAD_AT_START = {   # node -> (override, words the message must hold)
    'plant_simulator': ('dt:=-0.001', ('dt',)),
    'leader_position_controller': ('omega:=-5.0', ('omega',)),
    'follower_force_controller': ('force_kp:=1.5', ('force_kp',)),
    'compensation_supervisor': ('strategy:=bogus', ('strategy', 'none', 'load_estimation')),
    'load_estimator': ('forgetting:=2.0', ('forgetting',)),
    'ros2_control_adapter': ('leader_wrench_reports:=tool_side',
                             ('leader_wrench_reports', 'arm_on_tool')),
}


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def test_a_bad_value_at_start_exits_2_naming_it(env):
    processes = {name: start_node(package, name, env, files, [BAD_AT_START[name][0]])
                 for name, (package, files) in NODES.items()}
    for name, process in processes.items():
        output, _ = process.communicate(timeout=60)
        assert process.returncode == 2, (name, output)
        for word in BAD_AT_START[name][1]:
            assert word in output, (name, word, output)


def _double(value: float) -> ParameterValue:
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)


def _string(value: str) -> ParameterValue:
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)


def _integer(value: int) -> ParameterValue:
    return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)


class ParameterClient:
    """Set and get one node's parameters through its services, as `ros2 param` does."""

    def __init__(self, listener: Listener) -> None:
        self._listener = listener
        self._clients = {}

    def call(self, service_type, name, request):
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self._listener.node.create_client(service_type, name)
        self._listener.wait(client.service_is_ready, 30.0, name)
        future = client.call_async(request)
        self._listener.wait(future.done, 30.0, f'the answer of {name}')
        return future.result()

    def set_one(self, target, name, value):
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        return self.call(SetParameters, f'/{target}/set_parameters', request).results[0]

    def get_one(self, target, name):
        request = GetParameters.Request(names=[name])
        return self.call(GetParameters, f'/{target}/get_parameters', request).values[0]


def test_a_bad_value_at_run_time_is_refused_and_the_old_one_stays(env):
    processes = {name: start_node(package, name, env, files, [])
                 for name, (package, files) in NODES.items()}
    listener = Listener(env, {})
    parameters = ParameterClient(listener)
    set_one, get_one = parameters.set_one, parameters.get_one

    try:
        # settable, out of range: refused with the range, the old value stays
        result = set_one('leader_position_controller', 'omega', _double(-5.0))
        assert not result.successful, result
        assert 'omega' in result.reason or 'range' in result.reason, result.reason
        assert get_one('leader_position_controller', 'omega').double_value == 60.0
        # settable, in range: taken
        assert set_one('leader_position_controller', 'omega', _double(50.0)).successful
        assert get_one('leader_position_controller', 'omega').double_value == 50.0
        # a strategy that does not exist: refused naming the strategies
        result = set_one('compensation_supervisor', 'strategy', _string('bogus'))
        assert not result.successful and 'load_estimation' in result.reason
        assert get_one('compensation_supervisor', 'strategy').string_value == \
            'force_compensation'
        assert set_one('compensation_supervisor', 'strategy', _string('none')).successful
        # the follower's gains: taken; a force_ki its relation refuses (2000 1/s * 1 ms = 2,
        # each in range alone) is refused naming both, the old one stays
        follower = 'follower_force_controller'
        assert set_one(follower, 'force_kp', _double(0.5)).successful
        assert get_one(follower, 'force_kp').double_value == 0.5
        assert set_one(follower, 'force_ki', _double(5.0)).successful
        result = set_one(follower, 'force_ki', _double(2000.0))
        assert not result.successful, result
        assert "'force_ki'" in result.reason and 'control_period' in result.reason, \
            result.reason
        assert get_one(follower, 'force_ki').double_value == 5.0
        assert get_one(follower, 'force_kp').double_value == 0.5
        # the estimator's forgetting factor: taken in range, refused outside it
        assert set_one('load_estimator', 'forgetting', _double(0.99)).successful
        assert get_one('load_estimator', 'forgetting').double_value == 0.99
        result = set_one('load_estimator', 'forgetting', _double(0.0))
        assert not result.successful, result
        assert 'forgetting' in result.reason or 'range' in result.reason, result.reason
        assert get_one('load_estimator', 'forgetting').double_value == 0.99
        # structure is read-only at run time, in every node; so is the supervisor's delta
        # (its core object has no setter for it: nodes/compensation_supervisor.py)
        for target, name, value in (('plant_simulator', 'dt', _double(0.002)),
                                    ('leader_position_controller', 'leader_arm', _string('ur5')),
                                    (follower, 'follower_arm', _string('ur5')),
                                    (follower, 'control_period', _double(0.002)),
                                    ('load_estimator', 'filter_half_window', _integer(3)),
                                    ('compensation_supervisor', 'follower_arm',
                                     _string('ur5')),
                                    ('compensation_supervisor', 'position_error_bound',
                                     _double(1e-3))):
            result = set_one(target, name, value)
            assert not result.successful and 'read-only' in result.reason, (target, result)
        assert get_one(follower, 'follower_arm').string_value == 'puma560'
        assert get_one('compensation_supervisor', 'position_error_bound').double_value == \
            pytest.approx(1.016e-4, rel=1e-12)
        assert all(p.poll() is None for p in processes.values())
    finally:
        listener.close()
        results = {name: stop(process) for name, process in processes.items()}
    for name, (code, output) in results.items():
        assert code == 0, (name, output[-2000:])


def test_a_value_its_relation_refuses_at_start_exits_2_naming_it(env):
    """force_ki * control_period >= 1, checked alone each is in range: the spec's relation
    (config.ParameterSpec.relation), as the starter checks it before any node starts."""
    process = start_node('dualarm_control', 'follower_force_controller', env, [],
                         ['force_ki:=2000.0', 'control_period:=0.001'])
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    assert "parameter 'force_ki' = 2000.0" in output and 'control_period' in output, output


def test_a_gain_set_at_run_time_takes_effect_at_the_next_step_with_the_integral_kept(env):
    """The test's node plays the plant: the follower at rest with a constant wrist reading.

    With q, qd and the wrench error e fixed, two answers one step apart differ only by the
    integral's growth, J2^T ki dt e; the step after force_kp went from 0.8 to 0.4 also by
    J2^T (0.4 - 0.8) e, so (0.002 - 0.4) / 0.002 = -199 times the step before (were the
    integral dropped with the change, it would not be); the step after that is back to one
    integral step. No model needed: the oracle is the node's own answers.
    """
    plant = DualArmPlant()
    plant.reset()
    q = plant.state.arms['follower'].q
    names = [f'follower_joint_{j}' for j in range(1, 7)]
    node = start_node('dualarm_control', 'follower_force_controller', env, [],
                      ['one_publisher:=false', 'wrench_timeout:=10.0'])   # no hold here
    listener = Listener(env, {'/follower/effort_command': JointState})
    parameters = ParameterClient(listener)
    states = listener.node.create_publisher(JointState, '/follower/joint_states', 10)
    wrenches = listener.node.create_publisher(WrenchStamped, '/follower/wrench', 10)
    commands = listener.messages['/follower/effort_command']
    step = [0]

    def send() -> int:
        step[0] += 1
        stamp = conversions.nanoseconds_to_stamp(step[0] * 1_000_000)
        states.publish(conversions.make_joint_state(names, stamp, position=q,
                                                    velocity=np.zeros(6)))
        wrenches.publish(conversions.make_wrench_stamped(
            np.array([0.0, 0.0, 10.0, 0.0, 0.2, 0.0]), stamp, 'follower_ft_sensor'))
        return step[0]

    def answer(k: int) -> np.ndarray | None:
        for msg in commands:
            if conversions.stamp_to_nanoseconds(msg.header.stamp) == k * 1_000_000:
                return np.array(msg.effort)
        return None

    def step_answer() -> np.ndarray:
        k = send()
        listener.wait(lambda: answer(k) is not None, 5.0, f'the answer to state {k}')
        return answer(k)

    try:
        # discovery: a state and its reading every spin until the follower answers
        listener.wait(lambda: send() > 0 and bool(commands), 30.0, 'a first answer')
        before = [step_answer() for _ in range(4)][1:]    # each one step after an answer
        result = parameters.set_one('follower_force_controller', 'force_kp', _double(0.4))
        assert result.successful, result
        after = [step_answer() for _ in range(2)]
        integral_step = before[2] - before[1]
        assert np.abs(integral_step).max() > 1e-4, integral_step      # the integral grows
        assert_allclose(before[1] - before[0], integral_step, rtol=1e-6, atol=1e-9)
        assert_allclose(after[0] - before[2], -199.0 * integral_step, rtol=1e-6, atol=1e-8)
        assert_allclose(after[1] - after[0], integral_step, rtol=1e-6, atol=1e-9)
    finally:
        listener.close()
        code, output = stop(node)
    assert code == 0, output
    assert 'gains set: kp 0.4, ki 2 1/s' in output, output[-2000:]
