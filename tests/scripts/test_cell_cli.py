"""scripts/cell.py: the ros2 verbs (topic, param, bag info) against real nodes over DDS."""

from pathlib import Path
import subprocess
import sys

import pytest
from ros_graph import graph_environment, private_domain, share, start_node, stop

from dualarm_control.starter.install_paths import scenario_path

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
    missing = cli(graph, 'param', 'get', 'nobody', 'x', timeout=30)
    assert missing.returncode == 1 and 'no service /nobody/get_parameters' in missing.stderr


def test_bag_info_reads_a_bag_as_ros2_bag_info_prints_it():
    info = cli(None, 'bag', 'info', ROOT / 'bags' / 'sample')
    assert info.returncode == 0, info.stderr
    assert 'Storage id:        mcap' in info.stdout and 'Messages:' in info.stdout
    assert 'Topic: /leader/joint_states | Type: sensor_msgs/msg/JointState | Count: ' \
        in info.stdout
