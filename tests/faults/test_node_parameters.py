"""Bad parameters, at start and at run time, for each of the cell's nodes (real processes).

At start a bad value makes the executable exit 2 with a message naming the parameter and
what it accepts. At run time (the rcl_interfaces SetParameters service, as `ros2 param set`
calls it) a bad value is refused with its reason and the old value stays; a structural
parameter is read-only.
"""

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from ros_graph import Listener, graph_environment, private_domain, share, start_node, stop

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


def test_a_bad_value_at_run_time_is_refused_and_the_old_one_stays(env):
    processes = {name: start_node(package, name, env, files, [])
                 for name, (package, files) in NODES.items()}
    listener = Listener(env, {})
    node = listener.node

    def call(service_type, name, request):
        client = node.create_client(service_type, name)
        listener.wait(client.service_is_ready, 30.0, name)
        future = client.call_async(request)
        listener.wait(future.done, 30.0, f'the answer of {name}')
        return future.result()

    def set_one(target, name, value):
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        return call(SetParameters, f'/{target}/set_parameters', request).results[0]

    def get_one(target, name):
        request = GetParameters.Request(names=[name])
        return call(GetParameters, f'/{target}/get_parameters', request).values[0]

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
        # structure is read-only at run time, in every node
        for target, name, value in (('plant_simulator', 'dt', _double(0.002)),
                                    ('follower_force_controller', 'force_kp', _double(0.5)),
                                    ('load_estimator', 'forgetting', _double(0.99)),
                                    ('compensation_supervisor', 'position_error_bound',
                                     _double(1e-3))):
            result = set_one(target, name, value)
            assert not result.successful and 'read-only' in result.reason, (target, result)
        assert get_one('follower_force_controller', 'force_kp').double_value == 0.8
        assert all(p.poll() is None for p in processes.values())
    finally:
        listener.close()
        results = {name: stop(process) for name, process in processes.items()}
    for name, (code, output) in results.items():
        assert code == 0, (name, output[-2000:])
