"""Each dualarm_msgs message crosses DDS between two real processes, every field intact."""

from pathlib import Path

import message_samples
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from ros_graph import graph_environment, private_domain, spin_until, start_python, stop

from dualarm_msgs.msg import CompensationStatus, LoadEstimate
from dualarm_sim.bringup.starter.dds_environment import DDS_VARIABLES


@pytest.fixture
def domain_id():
    with private_domain() as domain:
        yield domain


def test_messages_cross_between_processes(domain_id, monkeypatch):
    env = graph_environment(domain_id)
    for key in DDS_VARIABLES:     # this process's own participant: the graph's set-up
        if key in env:
            monkeypatch.setenv(key, env[key])
        else:
            monkeypatch.delenv(key, raising=False)
    publisher = start_python(Path(message_samples.__file__), env=env)
    context = rclpy.Context()
    rclpy.init(context=context)
    received = {}
    try:
        node = rclpy.create_node('sample_listener', context=context)
        node.create_subscription(LoadEstimate, message_samples.LOAD_ESTIMATE_TOPIC,
                                 lambda msg: received.setdefault('estimate', msg), 10)
        node.create_subscription(CompensationStatus, message_samples.COMPENSATION_STATUS_TOPIC,
                                 lambda msg: received.setdefault('status', msg), 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        spin_until(executor, lambda: len(received) == 2 or publisher.poll() is not None,
                   timeout=30.0, what='both sample messages from the publisher process')
        assert publisher.poll() is None, 'the publisher process died'
    finally:
        rclpy.shutdown(context=context)
        code, output = stop(publisher)
    assert code == 0, output
    assert received['estimate'] == message_samples.sample_load_estimate()
    assert received['status'] == message_samples.sample_compensation_status()
    assert received['estimate'].STATUS_CONVERGED == 1
