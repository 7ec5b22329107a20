"""scripts/cell.py: the ros2 verbs (node, topic, service, param, bag info) against real nodes.

Over DDS, on a private domain: a plant waiting for /sim/start and a leader, and beside them
a node of this test process with a stray second publisher, a publisher that never sends, a
best-effort one and a subscription nobody publishes to.
"""

from pathlib import Path
import subprocess
import sys

import pytest
from rcl_interfaces.msg import ParameterType
from ros_graph import Listener, graph_environment, private_domain, share, start_node, stop

from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.bringup.tools.ros2_verbs import fill_message, parameter_value

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'cell.py'


def cli(env, *args, timeout=60):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def graph():
    """A plant waiting for /sim/start (it sends state 0 again and again) and a leader."""
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        plant = start_node('dualarm_sim', 'plant_simulator', env,
                           [share('dualarm_sim', 'config', 'plant_simulator.yaml')],
                           ['clock_mode:=realtime', 'autostart:=false'])
        leader = start_node('dualarm_control', 'leader_position_controller', env,
                            [scenario_path('paper_section4')], ['clock_mode:=realtime'])
        try:
            # both up: the plant's latched truth is out, the leader answers its services
            assert cli(env, 'topic', 'echo', '/sim/load_parameters', '--once', '--timeout',
                       '60', timeout=90).returncode == 0
            for _ in range(6):
                if cli(env, 'param', 'list', 'leader_position_controller').returncode == 0:
                    break
            yield env
        finally:
            stop(leader)
            stop(plant)


def test_topic_list_echo_and_hz(graph):
    listed = cli(graph, 'topic', 'list', '-t')
    assert listed.returncode == 0, listed.stderr
    assert '/leader/joint_states [sensor_msgs/msg/JointState]' in listed.stdout
    assert '/sim/status [std_msgs/msg/String]' in listed.stdout
    latched = cli(graph, 'topic', 'echo', '/sim/load_parameters', '--once')
    assert latched.returncode == 0, latched.stderr
    assert 'mass: 8.0' in latched.stdout and latched.stdout.count('---') == 1
    states = cli(graph, 'topic', 'echo', '/leader/joint_states', '-n', '2')
    assert states.returncode == 0, states.stderr
    assert states.stdout.count('---') == 2 and 'name:\n- leader_joint_1' in states.stdout
    rate = cli(graph, 'topic', 'hz', '/leader/joint_states', '--duration', '3')
    assert rate.returncode == 0, rate.stderr
    assert 'average rate: ' in rate.stdout


@pytest.fixture
def stray(graph):
    """A node of this process (/test_listener) with the endpoints a user trips over."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    listener = Listener(graph, {})
    node = listener.node
    best_effort = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    keep = [node.create_publisher(JointState, '/leader/joint_states', best_effort),
            node.create_publisher(String, '/test/quiet', 10),
            node.create_publisher(String, '/test/best_effort', best_effort),
            node.create_subscription(String, '/test/unpublished', lambda _: None, 10)]
    try:
        yield keep
    finally:
        listener.close()


def test_node_list_prints_fully_qualified_names_sorted(graph):
    listed = cli(graph, 'node', 'list')
    assert listed.returncode == 0, listed.stderr
    names = listed.stdout.splitlines()
    assert '/leader_position_controller' in names and '/plant_simulator' in names, names
    assert names == sorted(names) and all(name.startswith('/') for name in names)
    assert not any('cell_cli' in name for name in names)        # its own node is hidden
    counted = cli(graph, 'node', 'list', '-c')
    assert counted.returncode == 0 and int(counted.stdout) == len(names)


def test_topic_info_shows_a_stray_second_publisher_and_its_qos(graph, stray):
    short = cli(graph, 'topic', 'info', '/leader/joint_states')
    assert short.returncode == 0, short.stderr
    assert short.stdout.startswith('Type: sensor_msgs/msg/JointState\nPublisher count: 2\n'
                                   'Subscription count: '), short.stdout
    verbose = cli(graph, 'topic', 'info', '/leader/joint_states', '-v')
    assert verbose.returncode == 0, verbose.stderr
    out = verbose.stdout
    assert out.startswith('Type: sensor_msgs/msg/JointState\n\nPublisher count: 2\n\n'), out
    publishers = out.split('Subscription count:')[0].split('\n\nNode name: ')[1:]
    assert sorted(block.splitlines()[0] for block in publishers) == \
        ['plant_simulator', 'test_listener'], out
    stray_block = next(b for b in publishers if b.startswith('test_listener'))
    for line in ('Node namespace: /', 'Topic type: sensor_msgs/msg/JointState',
                 'Endpoint type: PUBLISHER', 'QoS profile:', '  Reliability: BEST_EFFORT',
                 '  Durability: VOLATILE',
                 '  Lifespan: Infinite', '  Deadline: Infinite', '  Liveliness: AUTOMATIC',
                 '  Liveliness lease duration: Infinite'):
        assert line in stray_block.splitlines(), (line, stray_block)
    # DDS discovery carries no history: ros2 prints it as UNKNOWN too
    assert '  History (Depth): ' in stray_block, stray_block
    gid = next(line for line in stray_block.splitlines() if line.startswith('GID: '))
    assert len(gid[5:].split('.')) >= 16, gid
    assert 'Endpoint type: SUBSCRIPTION' in out.split('Subscription count:')[1]
    unknown = cli(graph, 'topic', 'info', '/no/such/topic')
    assert unknown.returncode == 1 and "Unknown topic '/no/such/topic'" in unknown.stderr


GIVE_UP = 8      # [s] echo's timeout: discovery of the test's node takes seconds when slow


def test_topic_echo_says_what_it_waits_for_and_why_nothing_came(graph, stray):
    cases = {   # topic -> extra arguments, what stderr says when it gives up
        '/test/quiet': ((), ['1 publisher(s) (/test_listener), ', ' matched, sent nothing']),
        '/test/best_effort': (('--qos-reliability', 'reliable'),
                              ['QoS mismatch: subscribed reliable, volatile, depth 100',
                               '/test_listener: asked reliable, it offers best effort']),
        '/test/unpublished': ((), ['no publisher of /test/unpublished (only subscriptions: '
                                   '/test_listener)']),
    }
    runs = {topic: subprocess.Popen([sys.executable, str(SCRIPT), 'topic', 'echo', topic,
                                     '--once', '--timeout', str(GIVE_UP), *extra], env=graph,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for topic, (extra, _) in cases.items()}
    for topic, run in runs.items():
        out, err = run.communicate(timeout=60)
        assert run.returncode == 1 and out == '', (topic, out, err)
        assert f'cell.py: waiting for {topic} [std_msgs/msg/String]: ' in err, (topic, err)
        assert f'cell.py: no message on {topic} within {GIVE_UP} s: ' in err, (topic, err)
        for words in cases[topic][1]:
            assert words in err, (topic, words, err)


def test_param_values_are_read_as_ros2_param_set_reads_them():
    expected = {'50': (ParameterType.PARAMETER_INTEGER, 'integer_value', 50),
                '50.0': (ParameterType.PARAMETER_DOUBLE, 'double_value', 50.0),
                '1.0e-3': (ParameterType.PARAMETER_DOUBLE, 'double_value', 1e-3),
                '1e3': (ParameterType.PARAMETER_STRING, 'string_value', '1e3'),
                'true': (ParameterType.PARAMETER_BOOL, 'bool_value', True),
                'none': (ParameterType.PARAMETER_STRING, 'string_value', 'none'),
                'null': (ParameterType.PARAMETER_STRING, 'string_value', 'null'),
                '[1.0, 2.0]': (ParameterType.PARAMETER_DOUBLE_ARRAY, 'double_array_value',
                               [1.0, 2.0]),
                '[1, 2]': (ParameterType.PARAMETER_INTEGER_ARRAY, 'integer_array_value',
                           [1, 2]),
                '[1, 2.5]': (ParameterType.PARAMETER_STRING, 'string_value', '[1, 2.5]'),
                '[a, b]': (ParameterType.PARAMETER_STRING_ARRAY, 'string_array_value',
                           ['a', 'b'])}
    for text, (kind, field, value) in expected.items():
        got = parameter_value(text)
        assert got.type == kind, text
        assert list(getattr(got, field)) == value if isinstance(value, list) else \
            getattr(got, field) == value, text


def test_service_values_fill_the_request_as_yaml():
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.srv import GetParameters, SetParameters

    request = GetParameters.Request()
    fill_message(request, {'names': ['omega', 'zeta']})
    assert list(request.names) == ['omega', 'zeta']
    wrench = WrenchStamped()
    fill_message(wrench, {'header': {'frame_id': 'world'}, 'wrench': {'force': {'z': 2}}})
    assert wrench.header.frame_id == 'world' and wrench.wrench.force.z == 2.0
    with pytest.raises(ValueError, match='no field'):
        fill_message(wrench, {'torque': {}})
    request = SetParameters.Request()
    fill_message(request, {'parameters': [{'name': 'omega',
                                           'value': {'type': 3, 'double_value': 50}}]})
    assert request.parameters[0].name == 'omega'
    assert request.parameters[0].value.double_value == 50.0


def test_param_list_get_describe_and_set(graph):
    names = cli(graph, 'param', 'list', 'plant_simulator')
    assert names.returncode == 0 and '  load_mass' in names.stdout.splitlines()
    got = cli(graph, 'param', 'get', 'plant_simulator', 'load_mass')
    assert got.returncode == 0 and got.stdout.strip() == 'Double value is: 8.0'
    described = cli(graph, 'param', 'describe', 'plant_simulator', 'load_mass')
    assert described.returncode == 0
    assert 'Type: double' in described.stdout and 'Read only: true' in described.stdout
    assert 'Min value: 1e-06' in described.stdout
    refused = cli(graph, 'param', 'set', 'plant_simulator', 'load_mass', '3.0')
    assert refused.returncode == 1 and 'Setting parameter failed' in refused.stderr
    changed = cli(graph, 'param', 'set', 'leader_position_controller', 'omega', '50.0')
    assert changed.returncode == 0, changed.stderr
    assert changed.stdout.strip() == 'Set parameter successful'
    got = cli(graph, 'param', 'get', 'leader_position_controller', 'omega')
    assert got.stdout.strip() == 'Double value is: 50.0'
    # as ros2 param set: 45 is an integer, which a double parameter refuses, with a hint
    integer = cli(graph, 'param', 'set', 'leader_position_controller', 'omega', '45')
    assert integer.returncode == 1, integer.stdout
    assert integer.stderr.startswith('Setting parameter failed: Wrong parameter type'), \
        integer.stderr
    assert "omega is a double parameter; '45' was read as an integer" in integer.stderr
    undeclared = cli(graph, 'param', 'set', 'leader_position_controller', 'no_such', '1')
    assert undeclared.returncode == 1
    assert undeclared.stderr.splitlines()[0] == "Setting parameter failed: parameter " \
        "'no_such' not declared on /leader_position_controller", undeclared.stderr
    assert 'load_mass is read-only' in refused.stderr, refused.stderr
    assert cli(graph, 'param', 'get', 'leader_position_controller', 'omega').stdout.strip() \
        == 'Double value is: 50.0'
    missing = cli(graph, 'param', 'get', 'nobody', 'x', timeout=30)
    assert missing.returncode == 1 and 'no service /nobody/get_parameters' in missing.stderr


def test_service_call_prints_request_and_response_as_ros2_does(graph):
    """Last of the graph's tests: it starts the plant."""
    got = cli(graph, 'service', 'call', '/leader_position_controller/get_parameters',
              'rcl_interfaces/srv/GetParameters', '{names: [zeta]}')
    assert got.returncode == 0, got.stderr
    assert "requester: making request: rcl_interfaces.srv.GetParameters_Request(names=" \
        "['zeta'])\n\nresponse:\nrcl_interfaces.srv.GetParameters_Response(values=[" \
        "rcl_interfaces.msg.ParameterValue(type=3, " in got.stdout, got.stdout
    missing = cli(graph, 'service', 'call', '/nobody/start', 'std_srvs/srv/Trigger',
                  '--timeout', '2')
    assert missing.returncode == 1, missing.stdout
    assert 'cell.py: service /nobody/start did not appear within 2 s on ROS_DOMAIN_ID=' \
        in missing.stderr and missing.stderr.endswith(': is its node running?\n'), \
        missing.stderr
    wrong = cli(graph, 'service', 'call', '/sim/start', 'std_srvs/srv/Nope')
    assert wrong.returncode == 1 and 'the passed service type is invalid' in wrong.stderr
    started = cli(graph, 'service', 'call', '/sim/start', 'std_srvs/srv/Trigger')
    assert started.returncode == 0, started.stderr
    assert 'requester: making request: std_srvs.srv.Trigger_Request()\n\n' in started.stdout
    assert 'response:\nstd_srvs.srv.Trigger_Response(success=True, ' in started.stdout


def test_bag_info_reads_a_bag_as_ros2_bag_info_prints_it():
    info = cli(None, 'bag', 'info', ROOT / 'bags' / 'sample')
    assert info.returncode == 0, info.stderr
    assert 'Storage id:        mcap' in info.stdout and 'Messages:' in info.stdout
    assert 'Topic: /leader/joint_states | Type: sensor_msgs/msg/JointState | Count: ' \
        in info.stdout
