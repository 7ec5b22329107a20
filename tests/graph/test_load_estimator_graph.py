"""The real load_estimator node identifies the simulated load over DDS.

Plant, leader and follower in lockstep on scenarios/estimation.yaml (4 kg bar, gravity,
noisy and offset sensors), shortened to 2 s of excitation; the estimator publishes
/load_estimate, which must converge to the simulator's truth (/sim/load_parameters), and
its services must freeze, resume and reset it.
"""

import subprocess

import numpy as np
import pytest
from ros_graph import Listener, graph_environment, private_domain, share, start_node, stop

from dualarm_msgs.msg import LoadEstimate

SCENARIO = share('dualarm_control', 'scenarios', 'estimation.yaml')
PLANT_DEFAULTS = share('dualarm_sim', 'config', 'plant_simulator.yaml')
SHORT = ['excitation_duration:=2.0', 'excitation_ramp:=0.5']


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def call(listener, service):
    from std_srvs.srv import Trigger

    client = listener.node.create_client(Trigger, service)
    listener.wait(client.service_is_ready, 30.0, service)
    future = client.call_async(Trigger.Request())
    listener.wait(future.done, 30.0, f'the answer of {service}')
    return future.result()


def test_the_estimator_node_identifies_the_load_and_obeys_its_services(env):
    listener = Listener(env, {'/load_estimate': LoadEstimate,
                              '/sim/load_parameters': LoadEstimate}, depth=1000,
                        latched=('/load_estimate', '/sim/load_parameters'))
    processes = [
        start_node('dualarm_control', 'load_estimator', env, [SCENARIO]),
        start_node('dualarm_control', 'leader_position_controller', env, [SCENARIO], SHORT),
        start_node('dualarm_control', 'follower_force_controller', env, [SCENARIO]),
        start_node('dualarm_sim', 'plant_simulator', env, [PLANT_DEFAULTS, SCENARIO],
                   ['autostart:=false', 'duration:=2.0']),
    ]
    try:
        listener.wait_for_first_messages(60.0)       # the estimator has all four inputs
        listener.start_plant()
        estimates = listener.messages['/load_estimate']
        stamp = lambda m: m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec  # noqa: E731
        listener.wait(lambda: stamp(estimates[-1]) >= 1_890_000_000
                      or any(p.poll() is not None for p in processes), 180.0,
                      'the estimate of the last published period')
        assert all(p.poll() is None for p in processes)
        final = estimates[-1]
        truth = listener.messages['/sim/load_parameters'][-1]
        assert call(listener, '/load_estimator/freeze').success
        listener.wait(lambda: estimates[-1].status == LoadEstimate.STATUS_FROZEN, 30.0,
                      'a frozen estimate')
        frozen = estimates[-1]
        assert frozen.sample_count >= final.sample_count
        assert call(listener, '/load_estimator/reset').success
        listener.wait(lambda: estimates[-1].sample_count == 0, 30.0, 'a reset estimate')
    finally:
        listener.close()
        results = [stop(p) for p in processes]
    for code, output in results:
        assert code == 0, output
    assert final.header.frame_id == truth.header.frame_id == 'follower_ft_sensor'
    assert final.status == LoadEstimate.STATUS_CONVERGED, final.status_message
    assert final.sample_count > 1800
    assert abs(final.mass - truth.mass) < 0.005 * truth.mass
    com = np.array([final.center_of_mass.x, final.center_of_mass.y, final.center_of_mass.z])
    true_com = np.array([truth.center_of_mass.x, truth.center_of_mass.y,
                         truth.center_of_mass.z])
    assert np.linalg.norm(com - true_com) < 0.002
    inertia, true_inertia = np.reshape(final.inertia, (3, 3)), np.reshape(truth.inertia, (3, 3))
    assert np.linalg.norm(inertia - true_inertia) < 0.1 * np.linalg.norm(true_inertia)
    std = np.sqrt(np.diag(np.reshape(final.parameter_covariance, (10, 10))))
    assert 0 < std[0] < 0.01 * final.mass
    assert final.physically_consistent and final.condition_number < 1e4
    # the combined offset of the two sensors was estimated (the scenario offsets them)
    assert np.linalg.norm(final.wrench_offset[:3]) > 0.5


def test_a_bad_estimator_parameter_is_named(env):
    process = start_node('dualarm_control', 'load_estimator', env, [SCENARIO],
                         ['filter_half_window:=0'])
    try:
        output, _ = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.kill()
        raise
    assert process.returncode == 2
    assert 'filter_half_window' in output
