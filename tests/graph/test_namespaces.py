"""Two cells share one ROS domain in namespaces of their own, and neither hears the other.

Every topic and service of the cell is relative, so ``-r __ns:=/cell1`` (run_cell.py
--namespace) moves the whole cell; /clock goes along, /diagnostics stays the graph's, as do
rcl's /rosout and /parameter_events: the cell's bag has them as a cell at the root has, with
its own nodes' messages only.
Lockstep makes crosstalk loud: a plant that took another cell's commands, or a controller
another plant's states, would step twice or stall, and each cell carries a load of its own.
"""

import json
from pathlib import Path
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rcl_interfaces.msg import Log, ParameterEvent
from rclpy.serialization import deserialize_message
from ros_graph import graph_environment, private_domain

from dualarm_sim.bringup.bag import (
    GRAPH_TOPICS,
    KEEP_LAST,
    TRANSIENT_LOCAL,
    bag_file,
    cell_topic,
    offered_profile,
    read_messages,
    read_run,
    read_topics,
)
from dualarm_sim.bringup.starter.dds_environment import DomainLock

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
LOOP = ('/leader/joint_states', '/follower/joint_states', '/leader/wrench', '/follower/wrench',
        '/leader/effort_command', '/follower/effort_command', '/leader/tracking',
        '/compensation/status')


def _start(report: Path, *args: str, env: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(SCRIPT), '--duration', '0.3', '--report',
                             str(report), *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def test_two_cells_on_one_domain_keep_to_their_namespaces(tmp_path):
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        runs = {'/cell1': _start(tmp_path / 'cell1', '--domain-id', str(domain_id),
                                 '--namespace', '/cell1', '-p',
                                 'plant_simulator.load_mass:=6.0', env=env),
                '/cell2': _start(tmp_path / 'cell2', '--domain-id', str(domain_id),
                                 '--namespace', '/cell2', '-p',
                                 'plant_simulator.load_mass:=9.0', env=env),
                '/': _start(tmp_path / 'root', '-p', 'plant_simulator.load_mass:=6.0',
                            env=env)}     # its own private domain: the same cell, no namespace
        outputs = {ns: run.communicate(timeout=400)[0] for ns, run in runs.items()}
    for namespace, run in runs.items():
        assert run.returncode == 0, f'{namespace}:\n{outputs[namespace]}'
    assert f'ROS_DOMAIN_ID={domain_id}, namespace /cell1,' in outputs['/cell1']
    reports = {ns: json.loads((tmp_path / name / 'report.json').read_text())
               for ns, name in (('/cell1', 'cell1'), ('/cell2', 'cell2'), ('/', 'root'))}
    # each plant carried its own load, and each cell's starter heard its own plant's truth
    assert reports['/cell1']['load_truth']['mass_kg'] == 6.0
    assert reports['/cell2']['load_truth']['mass_kg'] == 9.0
    for namespace, report in reports.items():
        assert report['steps'] == 300 and report['verdict']['verdict'] == 'within_bounds'
        assert all(count == 300 for count in report['steps_received'].values()), namespace
        assert report['parameters']['plant_simulator']['load_mass'] == (
            9.0 if namespace == '/cell2' else 6.0)
        # the report names the cell's topics as in the cell, whatever its namespace
        assert set(LOOP) <= set(report['messages_recorded']), namespace
    # the namespace moves the cell, nothing else: the same lockstep run to the bit
    for figure in ('leader_position_error_max_m', 'leader_torque_over_limit_max'):
        assert reports['/cell1'][figure] == reports['/'][figure], figure
    assert reports['/cell1']['leader_position_error_max_m'] != (
        reports['/cell2']['leader_position_error_max_m'])           # a heavier load
    root_topics = read_topics(bag_file(tmp_path / 'root' / 'run'))
    assert {'/diagnostics', '/rosout', '/parameter_events'} <= set(root_topics)
    for namespace in ('/cell1', '/cell2'):
        bag = bag_file(tmp_path / namespace.strip('/') / 'run')
        topics = read_topics(bag)
        # the recorder in a namespace keeps its own cell's topics, its clock among them, and
        # the graph-wide ones its nodes publish at the root: what a cell at the root records
        assert all(topic.startswith(namespace + '/') or topic in GRAPH_TOPICS
                   for topic in topics), sorted(topics)
        assert f'{namespace}/clock' in topics and f'{namespace}/sim/load_parameters' in topics
        assert {cell_topic(topic, namespace) for topic in topics} == set(root_topics)
        # a latched topic is recorded with the depth its publisher keeps, as at the root
        for qos_text in (topics[f'{namespace}/sim/load_parameters'][1],
                         root_topics['/sim/load_parameters'][1]):
            recorded = offered_profile(qos_text)
            assert (recorded.durability, recorded.history, recorded.depth) == (
                TRANSIENT_LOCAL, KEEP_LAST, 1)
        assert read_run(bag)['namespace'] == namespace
        stamps, senders = {}, {topic: set() for topic in GRAPH_TOPICS}
        for topic, _type, data, _log, published in read_messages(bag, namespace):
            stamps.setdefault(topic, set()).add(published)
            if topic == '/rosout':
                senders[topic].add(deserialize_message(data, Log).name.split('.')[0])
            elif topic == '/diagnostics':
                senders[topic].update(status.name.split('/')[0] for status in
                                      deserialize_message(data, DiagnosticArray).status)
            elif topic == '/parameter_events':
                senders[topic].add(deserialize_message(data, ParameterEvent).node.split('/')[1])
        for topic in LOOP:     # every step of every loop topic, once: no other cell's
            assert stamps[topic] >= {k * 1_000_000 for k in range(300)}, topic
        # the graph-wide topics hold this cell's nodes' messages, none of the other cell's
        assert senders['/rosout'] and senders['/diagnostics'], senders
        for topic, names in senders.items():
            assert names <= {namespace.strip('/')}, (topic, names)


def test_a_namespace_holds_its_part_of_a_domain_only():
    with private_domain() as domain_id:
        first = DomainLock(domain_id, '/cell1')
        try:
            with pytest.raises(RuntimeError, match='namespace /cell1'):
                DomainLock(domain_id, '/cell1')
            DomainLock(domain_id, '/cell2').release()
        finally:
            first.release()


def test_a_namespace_ros_would_refuse_is_refused_with_its_reason(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), '--namespace', 'cell1',
                             '--report', str(tmp_path)], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 1
    assert "--namespace 'cell1': Invalid namespace: namespace must be absolute" in (
        result.stderr)
