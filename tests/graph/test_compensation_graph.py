"""Strategy 2 in the closed loop: the paper's 8 kg scenario with and without compensation.

All four nodes (plant, leader, follower, supervisor) as processes over DDS, lockstep,
3.9 s of Eqs. 47-50; the follower waits for each step's compensating wrench so the run is
deterministic.
"""

import numpy as np
import pytest
from ros_graph import graph_environment, private_domain, run_lockstep_graph, share

from dualarm_msgs.msg import CompensationStatus, LeaderTracking

SCENARIO = share('dualarm_control', 'scenarios', 'paper_section4.yaml')
PLANT_DEFAULTS = share('dualarm_sim', 'config', 'plant_simulator.yaml')
STEPS = 3900


@pytest.fixture(scope='module')
def runs():
    results = {}
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        for strategy in ('none', 'force_compensation'):
            messages = run_lockstep_graph(
                env,
                [('dualarm_control', 'leader_position_controller', [SCENARIO], []),
                 ('dualarm_control', 'follower_force_controller', [SCENARIO],
                  ['wait_for_compensation:=true']),
                 ('dualarm_control', 'compensation_supervisor', [SCENARIO],
                  [f'strategy:={strategy}']),
                 ('dualarm_sim', 'plant_simulator', [PLANT_DEFAULTS, SCENARIO],
                  ['autostart:=false'])],
                {'/leader/tracking': LeaderTracking,
                 '/compensation/status': CompensationStatus}, STEPS)
            tracking = messages['/leader/tracking']
            results[strategy] = {
                'ratio': max(float(np.max(np.abs(m.torque_required) / m.torque_limit))
                             for m in tracking),
                'eps': max(m.position_error_norm for m in tracking),
                'at_limit': sum(any(m.joint_at_torque_limit) for m in tracking),
                'active': sum(m.compensation_active
                              for m in messages['/compensation/status']),
                'delta': tracking[0].position_error_bound,
            }
    return results


def test_without_compensation_the_leader_saturates(runs):
    none = runs['none']
    assert none['ratio'] > 1.5                  # joint 6 asks ~2x its 3 N m
    assert none['eps'] > 1.5 * none['delta']
    assert none['active'] == 0


def test_compensation_keeps_the_leader_within_its_limits(runs):
    none, compensated = runs['none'], runs['force_compensation']
    assert compensated['active'] > 0
    assert compensated['ratio'] < 1.0           # no joint reaches its limit
    assert compensated['at_limit'] == 0
    assert compensated['ratio'] < 0.6 * none['ratio']
    # the error passes delta only while compensation starts (it reacts to that crossing)
    assert compensated['eps'] < 1.05 * compensated['delta']
    assert compensated['eps'] < 0.6 * none['eps']
